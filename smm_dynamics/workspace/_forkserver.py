"""Preloaded by the maps' fork server only: quiet the children whose parent has gone (private).

A worker that the fork server forks while the main process is being interrupted (Ctrl-C or
SIGTERM while the pool starts) finds the pipe that should carry its start-up data closed: it
reads ``EOFError`` (or a broken pipe or reset connection) and exits. ``multiprocessing``'s fork
server would print that child's traceback through :data:`sys.excepthook` on the terminal the
interrupted command shares. This module, imported only in the fork server (and so inherited by
the processes it forks), drops the tracebacks of those three errors, which mean "the parent is
gone" and have nobody to report to; every other error is printed as before. Never imported by the
main process.
"""

from __future__ import annotations

import sys
from types import TracebackType

#: What a process reads or writes when the process at the other end of its pipe has ended.
PARENT_GONE = (EOFError, BrokenPipeError, ConnectionResetError)

_default_hook = sys.excepthook


def quiet_parent_gone(kind: type[BaseException], value: BaseException, tb: TracebackType | None) -> None:
    """:data:`sys.excepthook` of the fork server's processes: silent for :data:`PARENT_GONE`, else the default."""
    if issubclass(kind, PARENT_GONE):
        return
    _default_hook(kind, value, tb)


sys.excepthook = quiet_parent_gone
