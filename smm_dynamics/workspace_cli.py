"""The ``smm map`` subcommand: workspace / PDW / PIW map of a model, written to a folder.

``smm map MODEL [--resolution N] [--mode free-floating|attitude-controlled]
[--limit JOINT=LO:HI ...] [--ee-frame FRAME] [--hold JOINT=VALUE ...] [--workers K]
[--scheduler ADDRESS] [--out DIR] [--json]``

On a multi-arm model ``--ee-frame`` picks the arm mapped (default the first end
effector); the other arms are held at ``--hold`` values (default neutral).

Writes into ``DIR`` (default ``map-MODEL``): ``map.npz`` (reload with
``smm.WorkspaceMap.load``), the PNG figures, and ``summary.json`` last; each
file atomically, and nothing at all before the computation has finished, so an
interrupted run leaves no half-written output. Limits are in radians (metres for
prismatic joints) and accept ``pi`` expressions: ``--limit joint1=-pi/2:pi/2``,
``--hold right_elbow_joint=pi/4``.
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import errno
import json
import math
import operator
import os
import signal
import stat
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from smm_dynamics._io import check_destination
from smm_dynamics.exceptions import InvalidParameter, OutputError

if TYPE_CHECKING:
    from smm_dynamics.workspace.result import WorkspaceMap

__all__ = ["add_map_parser", "parse_hold", "parse_limit", "run_map"]

_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv}


def _number(text: str) -> float:
    """Evaluate a number such as ``1.5``, ``-pi/2`` or ``3*pi/4`` (no other names or calls)."""

    def ev(node: ast.AST) -> float:
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and type(node.value) in (int, float):
            return float(node.value)
        if isinstance(node, ast.Name) and node.id == "pi":
            return math.pi
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.left), ev(node.right))
        raise ValueError(text)

    if len(text) > 200 or not text.isascii() or "_" in text:
        raise InvalidParameter("--limit", text, "not a number (ASCII, at most 200 characters; e.g. 1.2, -pi/2)")
    try:
        value = ev(ast.parse(text.strip(), mode="eval"))
    except (SyntaxError, ValueError, ZeroDivisionError, OverflowError, RecursionError, MemoryError, TypeError):
        raise InvalidParameter("--limit", text, "not a number (use e.g. 1.2, -pi/2, 3*pi/4)") from None
    if not math.isfinite(value):
        raise InvalidParameter("--limit", text, "must be a finite number")
    return value


def _ascii_int(text: str) -> int:
    """An integer written in ASCII digits (``int()`` would also take e.g. Arabic-Indic digits), at most 30 of them."""
    t = text.strip()
    body = t[1:] if t[:1] in "+-" else t
    if not (t.isascii() and body.isdigit() and len(body) <= 30):
        raise argparse.ArgumentTypeError(f"not an integer (ASCII digits): {text!r}")
    return int(t)


def _ascii_float(text: str) -> float:
    """A finite number in ASCII, as C's strtod reads it (no ``inf``/``nan``, digit separators or non-ASCII digits)."""
    t = text.strip()
    try:
        if not t.isascii() or "_" in t or len(t) > 64:
            raise ValueError(text)
        value = float(t)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return value


def parse_limit(text: str) -> tuple[str, tuple[float, float]]:
    """Parse ``JOINT=LO:HI`` into ``(joint, (lo, hi))``.

    Raises:
        InvalidParameter: Malformed text.
    """
    if not isinstance(text, str) or "=" not in text or ":" not in text.split("=", 1)[1]:
        raise InvalidParameter("--limit", text, "expected JOINT=LO:HI, e.g. joint1=-pi/2:pi/2")
    name, rng = text.split("=", 1)
    lo, hi = rng.split(":", 1)
    return name.strip(), (_number(lo), _number(hi))


def parse_hold(text: str) -> tuple[str, float]:
    """Parse ``JOINT=VALUE`` into ``(joint, value)`` [rad or m]; ``pi`` expressions allowed.

    Raises:
        InvalidParameter: Malformed text.
    """
    if not isinstance(text, str) or "=" not in text:
        raise InvalidParameter("--hold", text, "expected JOINT=VALUE, e.g. right_elbow_joint=pi/4")
    name, value = text.split("=", 1)
    try:
        return name.strip(), _number(value)
    except InvalidParameter as exc:  # _number names --limit
        raise InvalidParameter("--hold", text, exc.reason) from None


def add_map_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``map`` subcommand to an argparse subparsers object; returns its parser."""
    p = subparsers.add_parser(
        "map",
        help="reachable workspace, PDW and PIW map of a model",
        description="Map the reachable workspace, Path Dependent and Path Independent Workspace of an SMM.",
    )
    p.add_argument("model", help="bundled model name or URDF path")
    p.add_argument("--resolution", type=_ascii_int, default=None, help="grid points per arm joint (default 181)")
    p.add_argument("--samples", type=_ascii_int, default=None, help="use this many scrambled Sobol samples instead")
    p.add_argument("--mode", choices=("free-floating", "attitude-controlled"), default="free-floating")
    p.add_argument(
        "--limit", action="append", default=[], metavar="JOINT=LO:HI", help="joint limit [rad or m]; repeatable"
    )
    p.add_argument("--ee-frame", default=None, metavar="FRAME", help="end effector whose arm is mapped")
    p.add_argument(
        "--hold", action="append", default=[], metavar="JOINT=VALUE", help="held joint of another arm; repeatable"
    )
    p.add_argument("--workers", type=_ascii_int, default=None, help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler address (tcp://host:8786)")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder (default map-MODEL)")
    p.add_argument(
        "--memory-budget",
        type=_ascii_float,
        default=None,
        metavar="GIB",
        help="memory the samples may take [GiB] (default: half the available memory, or $SMM_MEMORY_BUDGET)",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run_map)
    return p


def _fmt(iv: list[tuple[float, float]]) -> str:
    if not iv:
        return "none"
    return ", ".join(f"[{a:.4f}, {b:.4f}]" if b > a else f"{{{a:.4f}}}" for a, b in iv)


#: Files ``smm map`` writes; a folder holding anything else is never replaced.
OUTPUT_NAMES = frozenset({"map.npz", "summary.json", "joint_space.png", "workspace.png", "radial_profile.png"})


def _check_output_folder(out: Path) -> None:
    """Refuse, before any work, an output path that ``smm map`` must not replace.

    The path must be new, or a folder holding only files of a previous ``smm
    map`` run (:data:`OUTPUT_NAMES`); its parent must be a writable folder.

    Raises:
        OutputError: Naming the path: a file, device node, FIFO, socket or
            symbolic link is in the way, the folder holds other files, or the
            parent is missing, not a folder or not writable.
    """
    try:
        st = os.lstat(out)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise OutputError(str(out), exc.strerror or str(exc)) from None
    if st is not None:
        if not stat.S_ISDIR(st.st_mode):
            check_destination(out)  # names what it is
            raise OutputError(str(out), "a file is in the way; --out must be a folder")
        try:
            other = sorted(set(os.listdir(out)) - OUTPUT_NAMES)
        except OSError as exc:
            raise OutputError(str(out), exc.strerror or str(exc)) from None
        if other:
            raise OutputError(str(out), f"the folder holds files smm map did not write ({', '.join(other[:3])})")
    parent = out.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(str(parent), exc.strerror or str(exc)) from None
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(str(parent), "the folder is not writable")


def _clean_stale_stages(out: Path) -> list[Path]:
    """Remove staging folders ``.OUT.partial-PID-*`` next to ``out`` whose process has ended.

    Folders of a process that still runs (a concurrent ``smm map``) are kept;
    so are paths that are not folders of this user.

    Returns:
        The folders removed.
    """
    import shutil

    removed = []
    prefix = f".{out.name}.partial-"
    try:
        entries = list(os.scandir(out.parent))
    except OSError:
        return removed
    for e in entries:
        if not e.name.startswith(prefix) or not e.is_dir(follow_symlinks=False):
            continue
        pid = e.name[len(prefix) :].split("-", 1)[0]
        try:
            if e.stat(follow_symlinks=False).st_uid != os.getuid():
                continue
        except OSError:
            continue
        if pid.isdigit() and _pid_alive(int(pid)):
            continue
        shutil.rmtree(e.path, ignore_errors=True)
        removed.append(Path(e.path))
    return removed


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _exchange(a: Path, b: Path) -> bool:
    """Atomically swap two paths (Linux ``renameat2(RENAME_EXCHANGE)``); False where unsupported."""
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    if fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _commit(stage: Path, out: Path) -> None:
    """Make ``stage`` the folder ``out`` with one rename; the previous ``out`` (if any) ends up at ``stage``."""
    for _ in range(3):  # a concurrent run may create or replace ``out`` between the attempts
        if os.path.lexists(out):
            _check_output_folder(out)
            if _exchange(stage, out):
                return
            old = stage.with_name(stage.name + "-old")
            os.rename(out, old)  # fallback without RENAME_EXCHANGE: two renames
            os.rename(stage, out)
            os.rename(old, stage)
            return
        try:
            os.rename(stage, out)
            os.mkdir(stage)  # the caller removes ``stage``; keep the invariant that it exists
            return
        except OSError as exc:
            if exc.errno not in (errno.ENOTEMPTY, errno.EEXIST):
                raise
    raise OutputError(str(out), "another process keeps replacing the folder")


def _write_outputs(wmap: WorkspaceMap, out: Path, *, plots: bool) -> tuple[list[Path], dict[str, Any]]:
    """Write ``map.npz``, the figures and ``summary.json`` into a staging folder, then replace ``out`` with it.

    The staging folder ``.OUT.partial-PID-XXXX`` lives next to ``out``; once
    every file is in it, it becomes ``out`` by one atomic rename (an exchange
    with the previous folder, which is then removed), so ``out`` always holds
    one run's complete set, also when runs race. Interruptions are held off
    during the rename; on any error or interruption the staging folder is
    removed and the previous ``out`` is untouched.
    """
    import shutil
    import tempfile

    from smm_dynamics._io import write_json

    _check_output_folder(out)
    try:
        stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-{os.getpid()}-", dir=out.parent))
    except OSError as exc:
        raise OutputError(str(out.parent), exc.strerror or str(exc)) from None
    try:
        staged = [wmap.save(stage / "map.npz")]
        if plots:
            staged += wmap.plot(stage)
        summary = wmap.to_json()
        summary["files"] = [str(out / p.name) for p in staged] + [str(out / "summary.json")]
        staged.append(write_json(stage / "summary.json", summary))
        with _signals_held():
            try:
                _commit(stage, out)
            except OSError as exc:
                if isinstance(exc, OutputError):
                    raise
                raise OutputError(str(out), exc.strerror or str(exc)) from None
            _STATE["committed"] = True
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return [out / p.name for p in staged], summary


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Block SIGINT and SIGTERM (delivered after the block) where the platform allows it."""
    sigs = {signal.SIGINT, signal.SIGTERM}
    try:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    except (AttributeError, OSError, ValueError):
        yield
        return
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


class _Terminated(KeyboardInterrupt):
    """SIGTERM, turned into an interruption of the main thread."""


#: ``committed``: the output folder has been replaced (later signals no longer interrupt).
_STATE = {"committed": False}


def _on_signal(signum: int, frame: Any) -> None:
    if _STATE["committed"]:
        return  # the output is complete: finish normally
    raise _Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


@contextlib.contextmanager
def _interruptible() -> Iterator[None]:
    """SIGINT and SIGTERM raise in the main thread while ``smm map`` runs (restored afterwards)."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _STATE["committed"] = False
    old = {s: signal.signal(s, _on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def run_map(args: argparse.Namespace) -> int:
    """Run ``smm map``; returns the exit status (0 ok, 130 SIGINT, 143 SIGTERM). SMMErrors propagate.

    On an interruption at any moment every child process (workers, fork
    server) is ended and the previous output folder is left as it was.
    """
    from smm_dynamics.workspace.parallel import end_workers

    with _interruptible():
        try:
            try:
                return _run_map(args)
            except ImportError as exc:  # a signal inside a C extension's init (lazy scipy import) comes
                if isinstance(exc.__cause__, KeyboardInterrupt):  # back as ImportError from the interruption
                    raise exc.__cause__ from None
                raise
        except KeyboardInterrupt as exc:
            end_workers(helpers=True)
            where = getattr(args, "out", None) or "the output folder"
            print(f"smm map: interrupted; {where} was not changed", file=sys.stderr)
            return 143 if isinstance(exc, _Terminated) else 130
        except BaseException:
            end_workers(helpers=True)
            raise


def _run_map(args: argparse.Namespace) -> int:
    from smm_dynamics.model import load
    from smm_dynamics.workspace import MapOptions, workspace_map
    from smm_dynamics.workspace.options import DEFAULT_RESOLUTION

    limits: dict[str, tuple[float, float]] = {}
    for text in args.limit or []:
        name, rng = parse_limit(text)
        limits[name] = rng
    held = dict(parse_hold(text) for text in getattr(args, "hold", None) or [])
    robot = load(args.model)
    out = Path(args.out) if args.out else Path(f"map-{Path(str(args.model)).stem}")
    _check_output_folder(out)  # before any work
    _clean_stale_stages(out)
    options = MapOptions(
        resolution=args.resolution if args.resolution is not None else DEFAULT_RESOLUTION,
        samples=args.samples,
        mode=args.mode,
        joint_limits=limits or None,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.json or sys.stderr.isatty(),
        memory_budget=_budget(args),
        ee_frame=getattr(args, "ee_frame", None),
        held=held or None,
    )
    wmap = workspace_map(robot, options)
    written, summary = _write_outputs(wmap, out, plots=not args.no_plots)
    if args.json:
        print(json.dumps(summary, indent=2, default=str))
        return 0
    kind = "area" if wmap.planar else "volume"
    print(f"model        {wmap.model}   ({wmap.mode})")
    if wmap.info.get("held"):
        print(f"arm          {wmap.info['ee_frame']}: {len(wmap.joint_names)} joints; {len(wmap.info['held'])} held")
    print(
        f"samples      {summary['n_samples']} ({wmap.kind}) in {wmap.info['evaluation_seconds']:.2f} s "
        f"({wmap.info['configurations_per_second']:.3g} configurations/s), total {wmap.info['total_seconds']:.2f} s"
    )
    print(f"singular     {len(wmap.singular)} configurations (sigma_min < 1e-9), {wmap.info['n_components']} pieces")
    print(f"reachable    {_fmt(wmap.reachable)} m from the system CoM")
    print(f"PDW          {_fmt(wmap.pdw)} m")
    print(f"PIW          {_fmt(wmap.piw)} m")
    print(f"PDW fraction {wmap.pdw_fraction:.4f} of the reachable {kind}")
    for p in written:
        print(f"wrote {p}")
    return 0


def _budget(args: argparse.Namespace) -> float | None:
    """``--memory-budget`` in bytes (given in GiB), or None for the default."""
    gib = getattr(args, "memory_budget", None)
    if gib is None:
        return None
    if not (math.isfinite(gib) and 0 < gib <= 2**20):
        raise InvalidParameter("--memory-budget", gib, "must be a positive number of GiB, at most 2**20")
    return gib * 2**30
