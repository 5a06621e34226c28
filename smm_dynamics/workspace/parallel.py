"""Chunked evaluation of the map's samples: in process, on local processes, or on a Dask cluster (private).

The sample set is cut into chunks of :data:`CHUNK` consecutive samples; the
chunk boundaries do not depend on the number of workers and every chunk is
evaluated by the same top-level function :func:`evaluate_chunk`, so the result
is bit-for-bit identical for one worker, many workers or a Dask cluster.

Local workers are a ``concurrent.futures.ProcessPoolExecutor`` started with
``forkserver`` (POSIX; the server preloads this module, so a pool starts in
milliseconds after the first map) or ``spawn`` elsewhere; neither inherits
threads or state from the caller. Dask is imported only when a scheduler is given.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import TYPE_CHECKING, Any

import numpy as np

from smm_dynamics.exceptions import InvalidParameter
from smm_dynamics.workspace.kinematics import evaluate, sigma_min, signed_det
from smm_dynamics.workspace.sampling import Design, points

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = ["CHUNK", "Progress", "connect", "evaluate_chunk", "evaluate_samples", "run_calls"]

#: Samples per chunk (fixed: results must not depend on the worker count).
CHUNK = 1 << 15
#: With ``workers=None``, maps of fewer chunks than this run in this process.
AUTO_MIN_CHUNKS = 4
#: Sub-block evaluated at once inside a chunk (keeps the work arrays in cache).
BLOCK = 4096


def evaluate_chunk(
    robot: SpaceManipulator, design: Design, start: int, stop: int, mode: str, pts: np.ndarray | None = None
) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """Evaluate samples ``start..stop-1``: smallest singular value, end-effector radius, determinant.

    Top-level and free of global state, so it can run in a spawned process or on a Dask worker.

    Args:
        robot: The SpaceManipulator.
        design: The sample design.
        start: First sample index.
        stop: One past the last sample index.
        mode: ``"free-floating"`` or ``"attitude-controlled"``.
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
        ctx.set_forkserver_preload(["smm_dynamics.workspace.parallel"])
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


def _chunks(size: int) -> Iterator[tuple[int, int]]:
    for a in range(0, size, CHUNK):
        yield a, min(a + CHUNK, size)


def default_workers() -> int:
    """All local cores (``os.cpu_count()``, at least 1)."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # pragma: no cover - non-Linux
        return max(os.cpu_count() or 1, 1)


def evaluate_samples(
    robot: SpaceManipulator,
    design: Design,
    mode: str,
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
        nw = default_workers() if len(chunks) >= AUTO_MIN_CHUNKS else 1
    else:
        nw = int(workers)
    nw = min(nw, len(chunks))
    if nw <= 1:
        for a, b in chunks:
            store(evaluate_chunk(robot, design, a, b, mode, arg(a, b)))
        return sig, rad, det
    ctx = _context()
    with ProcessPoolExecutor(max_workers=nw, mp_context=ctx) as pool:
        with _single_threaded_blas():  # the worker processes inherit this environment
            futs = [pool.submit(evaluate_chunk, robot, design, a, b, mode, arg(a, b)) for a, b in chunks]
        try:
            for f in as_completed(futs):
                store(f.result())
        except BaseException:
            for f in futs:
                f.cancel()
            raise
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
    mode: str,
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
        nw = (default_workers() if len(calls) > 1 else 1) if workers is None else int(workers)
        nw = min(nw, len(calls))
        if nw <= 1:
            for i, a in enumerate(calls):
                out[i] = fn(*a)
                _tick(progress)
            return out
        with ProcessPoolExecutor(max_workers=nw, mp_context=_context()) as pool:
            with _single_threaded_blas():
                futs = {pool.submit(fn, *a): i for i, a in enumerate(calls)}
            try:
                for f in as_completed(futs):
                    out[futs[f]] = f.result()
                    _tick(progress)
            except BaseException:
                for f in futs:
                    f.cancel()
                raise
        return out
    finally:
        if progress is not None:
            progress.close()


def _tick(progress: Progress | None) -> None:
    if progress is not None:
        progress.update(1)
