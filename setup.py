"""Optional C extensions; all metadata is in pyproject.toml.

``optional=True``: on a machine without a C compiler the build skips the extension with a
warning and the package installs and runs its pure-Python/NumPy paths (``docs/jacobians.md``).
In a source tree: ``python setup.py build_ext --inplace``.
"""

import sys

from setuptools import Extension, setup

# plain IEEE double arithmetic (no fused multiply-add): single and stacked results agree bit for bit
_FP = [] if sys.platform == "win32" else ["-ffp-contract=off"]

setup(
    ext_modules=[
        Extension(
            "smm_dynamics.jacobians._native_gjm",
            ["smm_dynamics/jacobians/_native_gjm.c"],
            extra_compile_args=_FP,
            optional=True,
        ),
    ]
)
