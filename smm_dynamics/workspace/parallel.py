"""Chunked evaluation of the map's samples: in process, on local processes, or on a Dask cluster (private).

The sample set is cut into chunks of :data:`CHUNK` consecutive samples; the
chunk boundaries do not depend on the number of workers and every chunk is
evaluated by the same top-level function :func:`evaluate_chunk`, so the result
is bit-for-bit identical for one worker, many workers or a Dask cluster. Local
workers receive the map's robot, design and mode as one pickle with each chunk and
unpickle it once per map (:func:`_evaluate_packed`).

Local workers are one persistent ``concurrent.futures.ProcessPoolExecutor``
per process (:func:`start_pool`; started on first use, or beforehand by the
caller, e.g. outside a timed region), with ``forkserver`` (POSIX; the server
preloads this module) or ``spawn`` elsewhere; neither inherits threads or
state from the caller. Workers ignore SIGINT: the parent decides. On an
interruption, :func:`end_workers` ends the workers and the fork server without
waiting on locks the interrupted code may hold (multiprocessing's resource
tracker then ends with the last process holding its pipe). Dask is imported only when a scheduler is given.
"""

from __future__ import annotations

import contextlib
import hashlib
import multiprocessing
import os
import pickle
import signal
import sys
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from smm_dynamics.exceptions import InvalidParameter
from smm_dynamics.workspace.kinematics import Spec, evaluate, signed_det
from smm_dynamics.workspace.measure import sigma_min
from smm_dynamics.workspace.sampling import Design, points

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = [
    "CHUNK",
    "Progress",
    "connect",
    "end_workers",
    "evaluate_chunk",
    "evaluate_samples",
    "run_calls",
    "start_pool",
]

#: Samples per chunk (fixed: results must not depend on the worker count).
CHUNK = 1 << 15
#: The last :data:`TAIL` to ``TAIL + 1`` times :data:`CHUNK` samples go in chunks of :data:`TAIL_CHUNK`, so
#: that workers finish together (the boundaries still depend on the sample count only).
TAIL = 4
#: Samples per chunk in the tail: a multiple of :data:`BLOCK`, so every block boundary stays where it was.
TAIL_CHUNK = 1 << 13
#: With ``workers=None``, maps of at most ``AUTO_MIN_CHUNKS - 1`` times :data:`CHUNK` samples run in this process.
AUTO_MIN_CHUNKS = 4
#: Sub-block evaluated at once inside a chunk (keeps the work arrays in cache).
BLOCK = 4096


def evaluate_chunk(
    robot: SpaceManipulator, design: Design, start: int, stop: int, mode: str | Spec, pts: np.ndarray | None = None
) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """Evaluate samples ``start..stop-1``: smallest singular value, end-effector radius, determinant.

    Top-level and free of global state, so it can run in a spawned process or on a Dask worker.

    Args:
        robot: The SpaceManipulator.
        design: The sample design.
        start: First sample index.
        stop: One past the last sample index.
        mode: A mode name or a :class:`~smm_dynamics.workspace.kinematics.Spec` (e.g. one arm of several).
        pts: The samples themselves (stop - start, n) for designs that are not
            generated from indices (Sobol), else None.

    Returns:
        ``(start, sigma, rho, det)``: sigma_min of the Jacobian (-), distance of
        the end effector from the system CoM [m], and the determinant of a square
        Jacobian (NaN when it is not square), each (stop - start,).
    """
    theta = points(design, start, stop) if pts is None else np.asarray(pts, dtype=float)
    n = stop - start
    sig = np.empty(n)
    rad = np.empty(n)
    det = np.full(n, np.nan)
    for a in range(0, n, BLOCK):
        b = min(a + BLOCK, n)
        J, rho = evaluate(robot, theta[a:b], mode)
        sig[a:b] = sigma_min(J)
        rad[a:b] = np.sqrt(np.einsum("ni,ni->n", rho, rho))
        d = signed_det(J)
        if d is not None:
            det[a:b] = d
    return start, sig, rad, det


#: In a worker: the last map's ``(digest, (robot, design, mode))``, unpickled once (see :func:`_evaluate_packed`).
_UNPACKED: tuple[bytes, tuple[Any, ...]] | None = None


def _pack(robot: SpaceManipulator, design: Design, mode: str | Spec) -> tuple[bytes, bytes]:
    """``(digest, pickle)`` of what every chunk of one map shares, for :func:`_evaluate_packed`."""
    blob = pickle.dumps((robot, design, mode), protocol=pickle.HIGHEST_PROTOCOL)
    return hashlib.blake2b(blob, digest_size=16).digest(), blob


def _evaluate_packed(
    digest: bytes, blob: bytes, start: int, stop: int, pts: np.ndarray | None
) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`evaluate_chunk` in a pool worker, the map's robot, design and mode unpickled once per map.

    A fresh robot per chunk costs its buffers anew (measured 0.8 ms on a 10 ms ``titus_rr`` chunk
    of 8192 samples); the pickle is keyed by its BLAKE2 digest, so another map (or another robot)
    is never mistaken for the last one.
    """
    global _UNPACKED
    if _UNPACKED is None or _UNPACKED[0] != digest:
        _UNPACKED = (digest, pickle.loads(blob))
    robot, design, mode = _UNPACKED[1]
    return evaluate_chunk(robot, design, start, stop, mode, pts)


@dataclass(frozen=True)
class Execution:
    """Where a map's chunks run and whether it reports progress.

    Attributes:
        workers: Local worker processes; None = all cores, 1 = this process.
        scheduler: A ``dask.distributed.Client`` (or address), or None for local processes.
        progress: Show progress bars and stage notes on stderr (runs longer than 2 s).
        address: The scheduler address when the caller gave one (recorded in ``info``).
    """

    workers: int | None = None
    scheduler: Any = None
    progress: bool = False
    address: str | None = None


class Progress:
    """A plain-text progress bar on stderr, shown only once a run has taken longer than ``delay`` seconds.

    Args:
        total: Number of items.
        label: Text in front of the bar.
        enabled: False silences it.
        delay: Seconds before the bar first appears [s].
        stream: Output stream (default ``sys.stderr``).
    """

    def __init__(self, total: int, label: str = "map", enabled: bool = True, delay: float = 2.0, stream: Any = None):
        self.total = max(int(total), 1)
        self.label = label
        self.enabled = enabled
        self.delay = delay
        self.stream = stream if stream is not None else sys.stderr
        self.done = 0
        self.t0 = time.perf_counter()
        self.shown = False
        self._last = 0.0

    def update(self, k: int) -> None:
        """Advance by ``k`` items and redraw at most every 0.2 s."""
        self.done += k
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self.t0 < self.delay or (now - self._last < 0.2 and self.done < self.total):
            return
        self._last = now
        self.shown = True
        frac = self.done / self.total
        el = now - self.t0
        eta = el / frac - el if frac > 0 else float("nan")
        bar = "#" * int(30 * frac)
        self.stream.write(f"\r{self.label} [{bar:<30s}] {100 * frac:5.1f}%  {el:6.1f} s elapsed, ~{eta:5.1f} s left")
        self.stream.flush()

    def close(self) -> None:
        """End the bar line (if it was shown)."""
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()


def _context() -> Any:
    """Process start method: ``forkserver`` where available, else ``spawn``.

    The fork server is fast after the first map and passes on no threads; both
    methods need only the picklable top-level :func:`evaluate_chunk`.
    """
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        # _forkserver: no traceback from a worker forked while this process is being interrupted
        ctx.set_forkserver_preload(["smm_dynamics.workspace.parallel", "smm_dynamics.workspace._forkserver"])
        return ctx
    return multiprocessing.get_context("spawn")


@contextlib.contextmanager
def _single_threaded_blas() -> Iterator[None]:
    """One BLAS/OpenMP thread per worker process (the processes are the parallelism)."""
    keys = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
    old = {k: os.environ.get(k) for k in keys}
    os.environ.update({k: "1" for k in keys})
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


#: The persistent local pool of this process and its size (see :func:`start_pool`).
_POOL: ProcessPoolExecutor | None = None
_POOL_SIZE = 0


def _worker_init() -> None:
    """Worker set-up: ignore SIGINT, and die with the fork server.

    A terminal's Ctrl-C reaches the whole process group; the parent decides and
    ends the workers. On Linux each worker also asks the kernel for SIGKILL when
    its parent (the fork server, which ends with the main process) ends
    (``prctl(PR_SET_PDEATHSIG)``), so no worker outlives an interrupted map,
    even one blocked while handing back a result nobody reads any more.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    parent = os.getppid()
    if sys.platform.startswith("linux"):
        import ctypes

        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    if os.getppid() != parent or parent == 1:  # the parent ended before the request took effect
        os._exit(1)


def _ready() -> int:
    return os.getpid()


def start_pool(workers: int) -> ProcessPoolExecutor:
    """The process-wide pool of ``workers`` local processes, started (all workers running) if needed.

    A pool of another size is ended first. The fork server and the workers get
    one BLAS/OpenMP thread each (the processes are the parallelism).

    Args:
        workers: Number of processes (>= 1).

    Returns:
        The pool (kept until :func:`end_workers` or interpreter exit).

    Raises:
        InvalidParameter: ``workers`` is not a positive integer.
    """
    global _POOL, _POOL_SIZE
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidParameter("workers", workers, "must be a positive integer")
    if _POOL is not None and _POOL_SIZE == workers and not getattr(_POOL, "_broken", False):
        return _POOL
    end_workers(helpers=False)
    with _single_threaded_blas():  # inherited by the fork server and the workers it forks
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=_context(), initializer=_worker_init)
        _POOL, _POOL_SIZE = pool, workers
        for f in [pool.submit(_ready) for _ in range(workers)]:  # start every worker now
            f.result()
    return pool


def end_workers(helpers: bool = True, timeout: float = 2.0) -> None:
    """End the local pool's processes and, with ``helpers``, the fork server.

    Safe at any moment, including from an interruption of :func:`start_pool`:
    processes are terminated (SIGTERM, then SIGKILL after ``timeout`` [s]) and
    the fork server is stopped by closing its pipe, without taking the locks of
    ``multiprocessing``, which the interrupted code may hold. The resource
    tracker ends by itself once this process and the workers have ended.
    """
    global _POOL, _POOL_SIZE
    pool, _POOL, _POOL_SIZE = _POOL, None, 0
    procs = list((getattr(pool, "_processes", None) or {}).values()) if pool is not None else []
    for p in procs:
        with contextlib.suppress(Exception):
            p.terminate()
    if pool is not None:
        with contextlib.suppress(Exception):
            pool.shutdown(wait=False, cancel_futures=True)
    pids = [p.pid for p in procs if p.pid]
    if helpers:
        pids += _stop_helpers()
    _reap(pids, timeout)


def _stop_helpers() -> list[int]:
    """Close the pipe that keeps the fork server alive; its pid (or none).

    multiprocessing's resource tracker is left alone: it ends by itself once
    every process holding its pipe (this one, the workers) has ended, after
    unlinking what they leaked; closing it earlier would unlink the semaphores
    this process still finalises.
    """
    from multiprocessing import forkserver

    pids = []
    fs = forkserver._forkserver
    if getattr(fs, "_forkserver_pid", None):
        pids.append(fs._forkserver_pid)
        with contextlib.suppress(OSError, TypeError):
            os.close(fs._forkserver_alive_fd)
        address = fs._forkserver_address
        fs._forkserver_pid = fs._forkserver_alive_fd = fs._forkserver_address = None
        with contextlib.suppress(OSError, TypeError, ValueError):
            if isinstance(address, str) and not address.startswith("\0"):
                os.unlink(address)
    return pids


def _reap(pids: list[int], timeout: float) -> None:
    """Wait up to ``timeout`` [s] for ``pids`` to end (reaping our own children), then SIGKILL the rest."""
    left = set(pids)
    t_end = time.monotonic() + timeout
    while left and time.monotonic() < t_end:
        for pid in list(left):
            if not _alive(pid):
                left.discard(pid)
        if left:
            time.sleep(0.01)
    for pid in left:
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)
    for pid in left:
        _alive(pid)


def _alive(pid: int) -> bool:
    """Whether ``pid`` still runs; reaps it if it is a finished child of this process."""
    try:
        done, _ = os.waitpid(pid, os.WNOHANG)
        return done == 0
    except ChildProcessError:  # not our child (a worker forked by the fork server)
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True
        try:
            with open(f"/proc/{pid}/stat") as fh:
                return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
        except OSError:
            return True
    except OSError:
        return False


def _chunks(size: int) -> Iterator[tuple[int, int]]:
    """``(start, stop)`` of each chunk: :data:`CHUNK` samples, then :data:`TAIL_CHUNK` for the last ones.

    The large chunks stop at the largest multiple of :data:`CHUNK` that leaves at least
    :data:`TAIL` x :data:`CHUNK` samples (all of them for a map of fewer); those, between
    :data:`TAIL` and ``TAIL + 1`` times :data:`CHUNK`, go in chunks of :data:`TAIL_CHUNK`.

    Chunks are handed to the workers in this order, so the small ones come last and the workers end
    within about one small chunk of each other (measured on ``titus_rr`` 720 x 720, 16 chunks of
    50 ms: the two workers ended up to one large chunk apart). Every start is a multiple of
    :data:`BLOCK`, so the blocks :func:`evaluate_chunk` evaluates, and so the results, are the same.
    """
    tail = max(size - TAIL * CHUNK, 0)
    tail -= tail % CHUNK  # the large chunks end at a multiple of CHUNK
    for a in range(0, tail, CHUNK):
        yield a, a + CHUNK
    for a in range(tail, size, TAIL_CHUNK):
        yield a, min(a + TAIL_CHUNK, size)


def _default_workers() -> int:
    """All local cores (``os.cpu_count()``, at least 1)."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # pragma: no cover - non-Linux
        return max(os.cpu_count() or 1, 1)


def evaluate_samples(
    robot: SpaceManipulator,
    design: Design,
    mode: str | Spec,
    *,
    pts: np.ndarray | None = None,
    workers: int | None = None,
    scheduler: Any = None,
    progress: Progress | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Evaluate every sample of ``design``; see :func:`evaluate_chunk` for the outputs (each (size,)).

    Args:
        robot: The SpaceManipulator.
        design: The sample design.
        mode: Jacobian kind.
        pts: All samples (size, n) when the design is not index-generated (Sobol).
        workers: Local processes; None = all cores; 1 = in this process.
        scheduler: A Dask scheduler address (``"tcp://host:8786"``) or a
            ``dask.distributed.Client``; overrides ``workers``.
        progress: Progress reporter, or None.

    Raises:
        InvalidParameter: ``workers`` < 1.
    """
    size = design.size
    sig = np.empty(size)
    rad = np.empty(size)
    det = np.empty(size)
    chunks = list(_chunks(size))

    def store(res: tuple[int, np.ndarray, np.ndarray, np.ndarray]) -> None:
        a, s, r, d = res
        sig[a : a + len(s)], rad[a : a + len(s)], det[a : a + len(s)] = s, r, d
        if progress is not None:
            progress.update(len(s))

    def arg(a: int, b: int) -> np.ndarray | None:
        return None if pts is None else pts[a:b]

    if scheduler is not None:
        _run_dask(scheduler, robot, design, mode, chunks, arg, store)
        return sig, rad, det
    if workers is not None and (isinstance(workers, bool) or int(workers) != workers or workers < 1):
        raise InvalidParameter("workers", workers, "must be a positive integer")
    if workers is None:
        # all cores, but small maps are not worth starting processes for (same result either way)
        nw = _default_workers() if size > (AUTO_MIN_CHUNKS - 1) * CHUNK else 1  # as with 4 chunks of CHUNK
    else:
        nw = int(workers)
    nw = min(nw, len(chunks))
    if nw <= 1:
        for a, b in chunks:
            store(evaluate_chunk(robot, design, a, b, mode, arg(a, b)))
        return sig, rad, det
    digest, blob = _pack(robot, design, mode)
    calls = [(digest, blob, a, b, arg(a, b)) for a, b in chunks]
    for res in _on_pool(_evaluate_packed, calls, nw):
        store(res[1])
    return sig, rad, det


def _dask_client() -> Any:
    """``dask.distributed.Client``, or an ImportError with the install hint."""
    try:
        from dask.distributed import Client
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "the distributed workspace map needs dask.distributed: pip install 'dask[distributed]'"
        ) from exc
    return Client


def connect(address: str, timeout: float = 10.0) -> Any:
    """Connect to the Dask scheduler at ``address`` (e.g. ``"tcp://host:8786"``).

    Raises:
        InvalidParameter: No scheduler answers there within ``timeout`` [s].
    """
    Client = _dask_client()
    try:
        return Client(address, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        raise InvalidParameter("scheduler", address, f"cannot connect to a Dask scheduler there ({exc})") from None


def _run_dask(
    scheduler: Any,
    robot: SpaceManipulator,
    design: Design,
    mode: str | Spec,
    chunks: list[tuple[int, int]],
    arg: Callable[[int, int], np.ndarray | None],
    store: Callable[[Any], None],
) -> None:
    Client = _dask_client()
    from dask.distributed import as_completed as dask_completed

    own = not isinstance(scheduler, Client)
    if own and not isinstance(scheduler, str):
        raise InvalidParameter("scheduler", scheduler, "must be a Dask scheduler address or a dask.distributed.Client")
    client = connect(scheduler) if own else scheduler
    try:
        futs = [client.submit(evaluate_chunk, robot, design, a, b, mode, arg(a, b), pure=False) for a, b in chunks]
        try:
            for f in dask_completed(futs):
                store(f.result())
        except BaseException:
            client.cancel(futs)
            raise
    finally:
        if own:
            client.close()


def run_calls(
    fn: Callable[..., Any],
    calls: list[tuple[Any, ...]],
    *,
    workers: int | None = None,
    scheduler: Any = None,
    progress: Progress | None = None,
    batch: Callable[[list[tuple[Any, ...]]], list[Any]] | None = None,
) -> list[Any]:
    """``[fn(*args) for args in calls]``, on local processes or a Dask cluster; results in call order.

    Used for the refinement stages of Sobol maps (Newton from seed chunks,
    tracing). The calls are fixed by the caller, independent of the number of
    workers, so the results are too.

    Args:
        fn: A picklable top-level function.
        calls: Argument tuples.
        workers: Local processes; None = all cores (in process for a single call); 1 = this process.
        scheduler: Dask scheduler address or client, or None.
        progress: Advanced by one per finished call (closed at the end), or None.
        batch: When the calls run in this process, ``batch(calls)`` instead of one
            call after the other: the same results (each call's rows are computed
            independently of the others') from fewer, larger vectorised passes. None: call by call.
    """
    out: list[Any] = [None] * len(calls)
    try:
        if scheduler is not None:
            own = not isinstance(scheduler, _dask_client())
            client = connect(scheduler) if own else scheduler
            from dask.distributed import as_completed as dask_completed

            try:
                futs = {client.submit(fn, *a, pure=False): i for i, a in enumerate(calls)}
                try:
                    for f in dask_completed(list(futs)):
                        out[futs[f]] = f.result()
                        _tick(progress)
                except BaseException:
                    client.cancel(list(futs))
                    raise
            finally:
                if own:
                    client.close()
            return out
        nw = (_default_workers() if len(calls) > 1 else 1) if workers is None else int(workers)
        nw = min(nw, len(calls))
        if nw <= 1 and batch is not None and len(calls) > 1:
            out = list(batch(calls))
            for _ in calls:
                _tick(progress)
            return out
        if nw <= 1:
            for i, a in enumerate(calls):
                out[i] = fn(*a)
                _tick(progress)
            return out
        for i, res in _on_pool(fn, calls, nw):
            out[i] = res
            _tick(progress)
        return out
    finally:
        if progress is not None:
            progress.close()


def _on_pool(fn: Callable[..., Any], calls: list[tuple[Any, ...]], workers: int) -> Iterator[tuple[int, Any]]:
    """``(i, fn(*calls[i]))`` in completion order, on the persistent pool of ``workers`` processes.

    On any exception or interruption the pool's processes are ended (the next
    call starts a fresh pool) before it propagates; a pool whose worker died is
    reported as :class:`~smm_dynamics.exceptions.WorkerError`.
    """
    from concurrent.futures.process import BrokenProcessPool

    from smm_dynamics.exceptions import WorkerError

    try:
        pool = start_pool(workers)
        futs = {pool.submit(fn, *a): i for i, a in enumerate(calls)}
        for f in as_completed(futs):
            yield futs[f], f.result()
    except BrokenProcessPool as exc:
        end_workers(helpers=False)
        raise WorkerError(f"a worker process ended unexpectedly ({exc})") from None
    except BaseException:
        end_workers(helpers=False)
        raise


def _tick(progress: Progress | None) -> None:
    if progress is not None:
        progress.update(1)
