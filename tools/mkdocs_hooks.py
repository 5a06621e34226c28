"""MkDocs hook: render the Sphinx roles of the docstrings (``:func:`x```) as plain code.

The docstrings are Google style but cross-reference with Sphinx roles (``:func:``, ``:class:``,
``:mod:``...), which Markdown shows literally. This hook drops the role prefix in front of the code
span and applies Sphinx's ``~`` shortening (``~a.b.C`` shows ``C``). Registered in ``mkdocs.yml``.
"""

from __future__ import annotations

import re
from typing import Any

_ROLE = re.compile(r":(?:func|class|meth|mod|attr|data|exc|obj|const|py:\w+):(?=<code>)")
_TILDE = re.compile(r"<code>~(?:[\w.]+\.)?(\w+(?:\(\))?)</code>")


def on_page_content(html: str, **kwargs: Any) -> str:
    """The page's HTML with the role prefixes removed (MkDocs ``on_page_content`` event)."""
    return _TILDE.sub(r"<code>\1</code>", _ROLE.sub("", html))
