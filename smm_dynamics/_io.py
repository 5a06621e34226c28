"""Atomic file output.

Every file the toolkit writes goes through these helpers: the content is
written to a temporary file in the destination folder, flushed, and renamed
over the destination, so an interrupted run never leaves a half-written file.
"""

from __future__ import annotations

import io
import json
import math
import os
import stat
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np

from smm_dynamics.exceptions import OutputError

__all__ = ["atomic_write", "check_destination", "save_figure", "write_bytes", "write_json", "write_npz", "write_text"]


def _read_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


# read once at import (setting the umask to read it is not thread-safe)
_UMASK = _read_umask()


def _default_mode() -> int:
    """Permissions of a newly created file under the process umask (mkstemp would give 0600)."""
    return 0o666 & ~_UMASK


def check_destination(dest: Path) -> None:
    """Refuse a destination that exists and is not a regular file (a folder, device node, FIFO, socket).

    Such a path is never replaced: renaming a file over ``/dev/null`` or a FIFO
    would swap the node for a regular file.

    Raises:
        OutputError: Naming the path and what it is.
    """
    try:
        st = os.lstat(dest)
    except FileNotFoundError:
        return
    except OSError as exc:
        raise OutputError(str(dest), exc.strerror or str(exc)) from None
    if stat.S_ISREG(st.st_mode):
        return
    kind = (
        "a directory"
        if stat.S_ISDIR(st.st_mode)
        else "a symbolic link"
        if stat.S_ISLNK(st.st_mode)
        else "a FIFO"
        if stat.S_ISFIFO(st.st_mode)
        else "a device node"
        if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode)
        else "a socket"
        if stat.S_ISSOCK(st.st_mode)
        else "not a regular file"
    )
    raise OutputError(str(dest), f"it is {kind}; only regular files or new paths are written")


def atomic_write(path: str | os.PathLike[str], writer: Callable[[IO[bytes]], None]) -> Path:
    """Write a file atomically.

    Args:
        path: Destination path; its parent folder is created if missing. It must
            be new or a regular file (never a folder, symbolic link, device node, FIFO or socket).
        writer: Called with a binary file object open on a temporary file in the
            destination folder; it writes the whole content.

    Returns:
        The destination path.

    Raises:
        OutputError: The folder cannot be created (e.g. a file is in the way),
            the destination is not a regular file, or writing fails (no space
            left, no permission, read-only file system); the previous file is kept.
    """
    dest = Path(path)
    try:
        dest.parent.mkdir(parents=True, exist_ok=True)
        check_destination(dest)
        fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent)
    except OutputError:
        raise
    except OSError as exc:
        raise OutputError(str(dest), exc.strerror or str(exc)) from None
    try:
        with os.fdopen(fd, "wb") as fh:
            writer(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, _default_mode())
        check_destination(dest)  # still not replaced by a special file meanwhile
        os.replace(tmp, dest)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            raise OutputError(str(dest), exc.strerror or str(exc)) from None
        raise
    return dest


def write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Atomically write ``data`` to ``path``."""
    return atomic_write(path, lambda fh: fh.write(data))


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Atomically write UTF-8 ``text`` to ``path``."""
    return write_bytes(path, text.encode("utf-8"))


def to_jsonable(obj: Any) -> Any:
    """Plain-JSON copy of ``obj``.

    Numpy arrays and scalars become lists and numbers, paths strings, mapping keys
    strings, and NaN or infinities ``None`` (JSON has neither).
    """
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item())
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def write_json(path: str | os.PathLike[str], obj: Any, *, indent: int = 2) -> Path:
    """Atomically write ``obj`` as strict JSON (converted by :func:`to_jsonable`)."""
    return write_text(path, json.dumps(to_jsonable(obj), indent=indent, allow_nan=False) + "\n")


def write_npz(path: str | os.PathLike[str], arrays: Mapping[str, Any], *, compressed: bool = True) -> Path:
    """Atomically write a NumPy ``.npz`` archive of ``arrays``."""
    buf = io.BytesIO()
    (np.savez_compressed if compressed else np.savez)(buf, **{k: np.asarray(v) for k, v in arrays.items()})
    return write_bytes(path, buf.getvalue())


def save_figure(fig: Any, path: str | os.PathLike[str], **kwargs: Any) -> Path:
    """Atomically save a matplotlib figure; the format is taken from the suffix of ``path``."""
    dest = Path(path)
    fmt = kwargs.pop("format", dest.suffix.lstrip(".") or "png")
    return atomic_write(dest, lambda fh: fig.savefig(fh, format=fmt, **kwargs))
