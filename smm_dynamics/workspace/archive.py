"""Reading ``.npz`` archives defensively: regular files only, no pickles, sizes checked before decompressing (private).

``numpy.load`` trusts the archive: a 3 MB member can inflate to gigabytes, an
object array would need pickle, a truncated member raises whatever ``zipfile``
or ``zlib`` raise. :func:`read_npz` instead

* opens only regular files (a FIFO would block, a device never ends),
* reads each member's ``.npy`` header first and refuses object dtypes and
  arrays whose size (shape x item size) would take the total over ``budget``
  bytes, before any data are decompressed, and
* turns every failure of the container or a member into
  :class:`~smm_dynamics.exceptions.CorruptFile` naming the file and the member.
"""

from __future__ import annotations

import os
import stat
import zipfile
import zlib
from pathlib import Path

import numpy as np

from smm_dynamics.exceptions import CorruptFile

__all__ = ["read_npz"]


def read_npz(path: str | os.PathLike[str], budget: float) -> dict[str, np.ndarray]:
    """All arrays of an ``.npz`` archive, after size and type checks.

    Args:
        path: The archive (a regular file).
        budget: Most bytes the decompressed arrays may take together.

    Returns:
        ``{name: array}`` (member names without ``.npy``).

    Raises:
        CorruptFile: Not a regular file, not a zip archive, a member that is not
            an ``.npy`` array, an object (pickle) array, arrays larger than
            ``budget``, or a truncated or damaged member.
    """
    p = Path(path)
    try:
        st = os.stat(p)
    except OSError as exc:
        raise CorruptFile(str(p), exc.strerror or str(exc)) from None
    if not stat.S_ISREG(st.st_mode):
        raise CorruptFile(str(p), "not a regular file")
    out: dict[str, np.ndarray] = {}
    total = 0
    try:
        with zipfile.ZipFile(p) as zf:
            for info in zf.infolist():
                name = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
                with zf.open(info) as fh:
                    shape, dtype = _header(fh, p, name)
                    nbytes = int(np.prod(shape, dtype=object)) * dtype.itemsize
                    total += nbytes
                    if total > budget:
                        raise CorruptFile(
                            str(p), f"member {name!r} would decompress to {total / 2**20:.4g} MiB in all, "
                            f"over the budget of {budget / 2**20:.4g} MiB"
                        )  # fmt: skip
                    out[name] = _data(fh, shape, dtype, p, name)
    except CorruptFile:
        raise
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, NotImplementedError) as exc:
        raise CorruptFile(str(p), f"not a readable .npz archive ({type(exc).__name__}: {exc})") from None
    return out


def _header(fh: zipfile.ZipExtFile, p: Path, name: str) -> tuple[tuple[int, ...], np.dtype]:
    """Shape and dtype from a member's ``.npy`` header; refuses object dtypes and bad headers."""
    fmt = np.lib.format
    try:
        version = fmt.read_magic(fh)
        if version == (1, 0):
            shape, fortran, dtype = fmt.read_array_header_1_0(fh)
        elif version in ((2, 0), (3, 0)):
            shape, fortran, dtype = fmt.read_array_header_2_0(fh)
        else:
            raise ValueError(f"unsupported .npy version {version}")
    except (ValueError, EOFError, SyntaxError, TypeError) as exc:
        raise CorruptFile(str(p), f"member {name!r} is not an .npy array ({exc})") from None
    if dtype.hasobject or dtype.kind not in "biufcUSV" or fortran:
        raise CorruptFile(str(p), f"member {name!r} has dtype {dtype} (object or Fortran arrays are not read)")
    return tuple(int(s) for s in shape), dtype


def _data(fh: zipfile.ZipExtFile, shape: tuple[int, ...], dtype: np.dtype, p: Path, name: str) -> np.ndarray:
    """The member's data (exactly ``prod(shape)`` items); CorruptFile if it ends early."""
    n = int(np.prod(shape, dtype=np.int64))
    raw = fh.read(n * dtype.itemsize)
    if len(raw) != n * dtype.itemsize:
        raise CorruptFile(str(p), f"member {name!r} is truncated ({len(raw)} of {n * dtype.itemsize} bytes)")
    return np.frombuffer(raw, dtype=dtype).reshape(shape).copy()
