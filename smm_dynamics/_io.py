"""Atomic file output.

Every file the toolkit writes goes through these helpers: the content is
written to a temporary file in the destination folder, flushed, and renamed
over the destination, so an interrupted run never leaves a half-written file.

Folder rule: only the final folder is ever created. A file goes into an existing
folder, or into a new folder whose own parent exists (``Result.save("run1")``
creates ``run1``); a missing grandparent (``/nonexistent/dir/x.html``) is refused,
never created: it is far more often a typo than a request. The ``smm`` options that
name a file (``--html``, ``bench --out``) are stricter, :func:`check_file_path`:
the file's folder must exist. Nothing but a regular file is replaced.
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

__all__ = [
    "atomic_write",
    "check_destination",
    "check_file_path",
    "check_folder_path",
    "make_folder",
    "save_figure",
    "write_bytes",
    "write_json",
    "write_npz",
    "write_text",
]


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
    raise OutputError(str(dest), f"it is {kind}, not a regular file; only regular files or new paths are written")


def _as_path(path: Any, what: str) -> Path:
    if not isinstance(path, (str, os.PathLike)) or isinstance(os.fspath(path), bytes) or not os.fspath(path):
        raise OutputError(repr(path), f"{what} must be a non-empty str or os.PathLike")
    return Path(path)


def _check_parent_folder(parent: Path, dest: Path) -> None:
    """Refuse ``dest`` unless ``parent`` is an existing, writable folder."""
    try:
        st = os.stat(parent)
    except FileNotFoundError:
        raise OutputError(str(dest), f"the folder {parent} does not exist (only the final folder is created)") from None
    except OSError as exc:
        raise OutputError(str(dest), exc.strerror or str(exc)) from None
    if not stat.S_ISDIR(st.st_mode):
        raise OutputError(str(dest), f"{parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(str(dest), f"the folder {parent} is not writable")


def check_file_path(path: str | os.PathLike[str]) -> Path:
    """Check, before any work, a file the user named: new or a regular file, in an existing writable folder.

    Raises:
        OutputError: Naming the path: not a path, a folder, device node, FIFO,
            socket or symbolic link, or its folder is missing, not a folder or not writable.
    """
    dest = _as_path(path, "the output file")
    check_destination(dest)
    _check_parent_folder(dest.parent, dest)
    return dest


def check_folder_path(path: str | os.PathLike[str]) -> Path:
    """Check, before any work, an output folder: an existing writable folder, or new with an existing parent.

    Raises:
        OutputError: Naming the path: not a path, a file (or device node, FIFO,
            socket, symbolic link) is in the way, or the folder (or, if it is new,
            its parent) is missing, not a folder or not writable.
    """
    d = _as_path(path, "the output folder")
    try:
        st = os.stat(d)  # a symbolic link to a folder is a folder to write into
    except FileNotFoundError:
        if os.path.lexists(d):
            raise OutputError(str(d), "it is a dangling symbolic link") from None
        _check_parent_folder(d.parent, d)
        return d
    except OSError as exc:
        raise OutputError(str(d), exc.strerror or str(exc)) from None
    if not stat.S_ISDIR(st.st_mode):
        check_destination(d)  # names a device, FIFO, socket or link
        raise OutputError(str(d), "a file is in the way; a folder is expected")
    if not os.access(d, os.W_OK | os.X_OK):
        raise OutputError(str(d), "the folder is not writable")
    return d


def make_folder(path: str | os.PathLike[str]) -> Path:
    """Create the output folder ``path`` if missing (one level only: its parent must exist).

    Raises:
        OutputError: As :func:`check_folder_path`, or the folder cannot be created.
    """
    d = check_folder_path(path)
    try:
        os.mkdir(d)
    except FileExistsError:
        check_folder_path(d)  # created meanwhile: fine if it is a folder
    except OSError as exc:
        raise OutputError(str(d), exc.strerror or str(exc)) from None
    return d


def atomic_write(path: str | os.PathLike[str], writer: Callable[[IO[bytes]], None]) -> Path:
    """Write a file atomically.

    Args:
        path: Destination path. It must be new or a regular file (never a folder,
            symbolic link, device node, FIFO or socket); its folder is created if
            missing, but only if that folder's parent exists (:func:`make_folder`).
        writer: Called with a binary file object open on a temporary file in the
            destination folder; it writes the whole content.

    Returns:
        The destination path.

    Raises:
        OutputError: The folder cannot be created (a file is in the way, its
            parent is missing), the destination is not a regular file, or writing fails (no space
            left, no permission, read-only file system); the previous file is kept.
    """
    dest = _as_path(path, "the output file")
    check_destination(dest)
    make_folder(dest.parent)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent)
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
