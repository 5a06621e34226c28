"""``workspace_map``: reachable workspace, PDW and PIW of a satellite-mounted manipulator (Titus 1998, Sec. 4).

A dynamically singular arm configuration ``theta_s`` of a free-floating SMM
(``sigma_min`` of the GJM is zero) maps, as the base attitude ranges over all
values, to a circle (planar) or sphere (spatial) of end-effector positions about
the system centre of mass, of radius ``|r_ee - r_com|(theta_s)``: the CoM does
not move when the linear momentum is zero, and the base attitude only rotates
the whole system about it (Titus 1998, Sec. 4.1 and Eq. 125). The union of these
circles over the singular set is the Path Dependent Workspace (PDW), the rest
of the reachable workspace the Path Independent Workspace (PIW). Both, and the
reachable workspace, are therefore unions of annuli/shells about the CoM,
described here by intervals of that radius.

Algorithm:

1. sample the arm joint box (full grid up to three coordinates, scrambled
   Sobol beyond) and evaluate ``sigma_min`` (and ``det`` for square
   Jacobians) and the radius, in fixed chunks on local processes or Dask;
2. locate the singular set: roots of ``det`` along grid edges with a sign
   change (square Jacobians), Gauss-Newton on the bordered minors from slice
   minima of ``sigma_min`` or the lowest Sobol samples (wide Jacobians), each
   accepted only at ``sigma_min < 1e-9``;
3. connect the singular configurations (neighbours within two grid cells),
   take the radius range of each connected piece and polish its ends by SLSQP on
   the singular set; the reachable range likewise over the box;
4. PDW = union of the pieces' ranges; PIW = reachable minus PDW.
"""

from __future__ import annotations

import sys
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from smm_dynamics.exceptions import InvalidModel, InvalidParameter
from smm_dynamics.workspace import intervals as iv
from smm_dynamics.workspace.arms import ArmSelection, select_arm
from smm_dynamics.workspace.kinematics import Spec, base_dim, evaluate, task_dim
from smm_dynamics.workspace.measure import MAP_MODES, MODES, check_mode, sigma_min
from smm_dynamics.workspace.options import DEFAULT_RESOLUTION, MapOptions, with_changes
from smm_dynamics.workspace.parallel import Execution, Progress, connect, evaluate_samples
from smm_dynamics.workspace.refine import SIGMA_TOL, Search, polish_extreme
from smm_dynamics.workspace.result import WorkspaceMap
from smm_dynamics.workspace.sampling import Design, make_design, points, resolve_limits
from smm_dynamics.workspace.singular import (
    canonical,
    components,
    singular_from_samples,
    singular_on_grid,
    traced_bands,
)

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = ["DEFAULT_RESOLUTION", "MAP_MODES", "MODES", "MapOptions", "workspace_map"]

#: Radii closer than this are the same circle or sphere [m].
RADIUS_TOL = 1e-9


def _check_inputs(robot: SpaceManipulator, mode: str, workers: Any, scheduler: Any) -> Any:
    if isinstance(robot, str):
        from smm_dynamics.model import load

        robot = load(robot)
    if robot.model.nq - robot.n_base_q != robot.n_arm:  # e.g. unbounded revolute joints (cos, sin)
        raise InvalidModel(f"{robot.name}: workspace maps need arm joints of one coordinate (revolute, prismatic)")
    check_mode(mode, MAP_MODES)  # "attitude-held": the base attitude does not sweep the singular circles
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int | np.integer) or workers < 1):
        raise InvalidParameter("workers", workers, "must be a positive integer (or None for all cores)")
    if scheduler is not None and not isinstance(scheduler, str) and not hasattr(scheduler, "submit"):
        raise InvalidParameter("scheduler", scheduler, "must be a Dask scheduler address or a dask.distributed.Client")
    return robot


def workspace_map(robot: SpaceManipulator | str, options: MapOptions | None = None, **changes: Any) -> WorkspaceMap:
    """Map the reachable workspace, PDW and PIW of an SMM over its arm joint space.

    On a multi-arm SMM the map is of one arm, the one carrying ``ee_frame``
    (its joints: those supporting that frame); every other arm joint is held
    fixed at ``held`` and moves with the base, counted in the system's mass,
    CoM and inertia. The mapped Jacobian is that arm's columns of the
    full-system one for ``ee_frame`` (the other arms' rates zero).

    Args:
        robot: A SpaceManipulator, or a bundled model name / URDF path for ``smm.load``.
        options: A :class:`~smm_dynamics.workspace.options.MapOptions` (resolution or
            samples, mode, joint limits, end effector and held arms, workers, Dask
            scheduler, progress, memory budget); None: the defaults.
        **changes: Fields of ``options`` to replace, by name
            (``workspace_map(robot, samples=10**6, workers=2)``).

    Returns:
        The :class:`WorkspaceMap`. Identical for any ``workers``/``scheduler``.

    Raises:
        UnknownModel: ``robot`` names no model.
        NoActuatedJoint: The model has no arm joint.
        InvalidModel: An arm joint has more than one coordinate.
        UnknownFrame: ``ee_frame`` is not a frame of the model.
        UnknownJoint: A limit names a joint that is not a mapped arm joint, or
            ``held`` one that is not an arm joint.
        InvalidParameter: ``options`` is not a MapOptions or a keyword names no
            field of it; ``held`` names a mapped joint or a value outside its limits;
            bad mode, resolution, samples, workers, scheduler
            (including an address no Dask scheduler answers at within 10 s) or
            limits (all checked before any work starts).
        ResourceLimit: The map would exceed the memory budget.
    """
    o = with_changes(options, changes)
    mode, workers, scheduler, progress, resolution = o.mode, o.workers, o.scheduler, o.progress, o.resolution
    t0 = time.perf_counter()
    robot = _check_inputs(robot, mode, workers, scheduler)
    arm = select_arm(robot, o.ee_frame, o.held)
    cols = None if arm is None else arm.columns
    lower, upper = resolve_limits(robot, o.joint_limits, cols)
    design = make_design(robot, lower, upper, resolution, o.samples, o.memory_budget, cols)
    spec: str | Spec = mode if arm is None else Spec(mode, "position", arm.ee_frame, arm)
    if not isinstance(scheduler, str):
        return _compute(robot, design, spec, Execution(workers, scheduler, progress), t0, resolution)
    client = connect(scheduler)  # once for all stages; an unreachable address fails here, before any work
    try:
        return _compute(robot, design, spec, Execution(workers, client, progress, scheduler), t0, resolution)
    finally:
        client.close()


def _compute(
    robot: SpaceManipulator, design: Design, spec: str | Spec, run: Execution, t0: float, resolution: int
) -> WorkspaceMap:
    """The map on a checked design (see :func:`workspace_map`), run as ``run`` says; ``t0``: start [s].

    ``spec``: the mode name (every arm joint mapped) or a :class:`Spec` with the mapped arm.
    """
    workers, scheduler, progress = run.workers, run.scheduler, run.progress
    mode, arm = (spec, None) if isinstance(spec, str) else (spec.mode, spec.arm)
    joints = list(robot.arm_joints) if arm is None else [robot.arm_joints[i] for i in arm.columns]
    periodic = np.array(design.periodic)
    lo, hi = np.array(design.lower), np.array(design.upper)
    search = Search(robot, spec, lo, hi, periodic)

    pts = points(design, 0, design.size) if design.kind == "sobol" else None
    bar = Progress(design.size, label=f"{robot.name} map", enabled=progress)
    t1 = time.perf_counter()
    try:
        sig, rad, det = evaluate_samples(
            robot, design, spec, pts=pts, workers=workers, scheduler=scheduler, progress=bar
        )
    finally:
        bar.close()
    note = _Notes(progress, t0)
    note(
        f"locating the singular set ({'grid edges and slices' if design.kind == 'grid' else 'Newton from Sobol seeds'})"
    )
    t_eval = time.perf_counter() - t1

    m = task_dim(robot)
    k = len(joints) + (base_dim(robot) if mode == "attitude-controlled" else 0)
    codim = k - m + 1
    if design.kind == "grid":
        sig_g, det_g = sig.reshape(design.shape), det.reshape(design.shape)
        sing, seeds = singular_on_grid(search, design, sig_g, det_g, codim)
    else:
        sing, seeds = singular_from_samples(search, pts, sig, run)
    sing = canonical(sing, lo, periodic)
    J, rho = evaluate(robot, sing, spec) if len(sing) else (None, np.zeros((0, 3)))
    s_sig = sigma_min(J) if len(sing) else np.zeros(0)
    s_rad = np.linalg.norm(rho, axis=1)
    comp = components(sing, design) if design.kind == "grid" else None  # Sobol: labelled by the traced bands
    note(f"{len(sing)} singular configurations (sigma_min < {SIGMA_TOL:g}); radius intervals")

    # radius ranges of the connected pieces, with polished ends (grids), or traced along the set (Sobol)
    bands, band_cfg = [], []
    if design.kind == "sobol":
        bands, band_cfg = traced_bands(search, sing, s_rad, run)
        # pieces of a sparsely sampled set: label each configuration by the traced interval holding it
        merged = iv.union(bands, gap=1e-9)
        comp = iv.locate(merged, s_rad, 1e-9)  # every configuration is covered (circles included)
    for c in np.unique(comp) if design.kind == "grid" else []:
        idx = np.flatnonzero(comp == c)
        i_lo, i_hi = idx[np.argmin(s_rad[idx])], idx[np.argmax(s_rad[idx])]
        r_lo, r_hi = float(s_rad[i_lo]), float(s_rad[i_hi])
        th_lo, th_hi = sing[i_lo], sing[i_hi]
        if r_hi - r_lo > 1e-7:
            for sign in (-1.0, 1.0):
                start = th_lo if sign < 0 else th_hi
                res = polish_extreme(search, start, sign, singular=True)
                if res is not None:
                    if sign < 0 and res[1] < r_lo:
                        th_lo, r_lo = res
                    elif sign > 0 and res[1] > r_hi:
                        th_hi, r_hi = res
        else:
            r_lo = r_hi = float(np.mean(s_rad[idx]))
        bands.append((r_lo, r_hi))
        band_cfg.append((th_lo, th_hi))

    note("reachable radii")
    # reachable radii over the joint box
    r_min, r_max = float(rad.min()), float(rad.max())
    th_min, th_max = _sample(design, pts, int(np.argmin(rad))), _sample(design, pts, int(np.argmax(rad)))
    for sign, start in ((-1.0, th_min), (1.0, th_max)):
        res = polish_extreme(search, start, sign, singular=False)
        if res is not None:
            if sign < 0:
                r_min = min(r_min, res[1])
            else:
                r_max = max(r_max, res[1])
    if len(s_rad):
        r_min, r_max = (
            min(r_min, float(s_rad.min()), *(b[0] for b in bands)),
            max(r_max, float(s_rad.max()), *(b[1] for b in bands)),
        )
    reachable = [(r_min, r_max)]
    if k < m:  # fewer inputs than task rows: every configuration is singular
        bands, band_cfg = [(r_min, r_max)], [(th_min, th_max)]
    # radii within RADIUS_TOL are the same circle: merge them, and an interval no wider is one circle
    merged = [(a, b) if b - a > RADIUS_TOL else ((a + b) / 2,) * 2 for a, b in iv.union(bands, gap=RADIUS_TOL)]
    pdw = iv.intersect(merged, reachable)
    pdw += [b for b in merged if b[1] == b[0] and not any(a <= b[0] <= c for a, c in pdw)]

    def snap(x: float) -> float:  # ends within RADIUS_TOL of the reachable ends are those ends (no PIW slivers)
        return r_min if abs(x - r_min) <= RADIUS_TOL else r_max if abs(x - r_max) <= RADIUS_TOL else x

    pdw = iv.union((snap(a), snap(b)) for a, b in pdw)
    piw = iv.subtract(reachable, pdw)
    dim = 2 if robot.planar else 3
    frac = iv.fraction([b for b in pdw if b[1] > b[0]], reachable, dim)
    order = np.argsort([b[0] for b in bands]) if bands else np.zeros(0, dtype=int)
    bc = np.array([np.stack(band_cfg[i]) for i in order]) if bands else np.zeros((0, 2, len(joints)))
    info = {
        "resolution": int(resolution),
        "n_samples": int(design.size),
        "workers": workers,
        "scheduler": run.address if run.address is not None else (None if scheduler is None else "client"),
        "jacobian_columns": int(k),
        "singular_set_codimension": int(max(codim, 0)),
        "n_seeds": int(seeds),
        "n_components": len(np.unique(comp)),
        "evaluation_seconds": t_eval,
        "total_seconds": time.perf_counter() - t0,
        "configurations_per_second": design.size / t_eval if t_eval > 0 else None,
        "ee_frame": robot.ee_frame if arm is None else arm.ee_frame,
        "held": {} if arm is None else _held_joints(robot, arm),
    }
    return WorkspaceMap(
        model=robot.name,
        mode=mode,
        planar=bool(robot.planar),
        joint_names=[j.name for j in joints],
        joint_types=[j.type for j in joints],
        lower=lo,
        upper=hi,
        periodic=periodic,
        kind=design.kind,
        axes=design.axes() if design.kind == "grid" else [],
        sobol_samples=pts,
        sigma_min=sig.reshape(design.shape) if design.kind == "grid" else sig,
        radius=rad.reshape(design.shape) if design.kind == "grid" else rad,
        singular=sing,
        singular_sigma=s_sig,
        singular_radius=s_rad,
        singular_component=comp,
        reachable=reachable,
        pdw=pdw,
        piw=piw,
        pdw_fraction=float(frac),
        band_configurations=bc,
        info=info,
    )


class _Notes:
    """Stage messages on stderr for long runs (after ``delay`` seconds), matching the progress bar."""

    def __init__(self, enabled: bool, t0: float, delay: float = 2.0) -> None:
        self.enabled, self.t0, self.delay = enabled, t0, delay

    def __call__(self, text: str) -> None:
        el = time.perf_counter() - self.t0
        if self.enabled and el >= self.delay:
            print(f"  {el:7.1f} s  {text}", file=sys.stderr, flush=True)


def _held_joints(robot: SpaceManipulator, arm: ArmSelection) -> dict[str, float]:
    """``{joint name: held position}`` [rad or m] of the arm joints the map does not sweep."""
    mapped = set(arm.columns)
    return {j.name: arm.held[i] for i, j in enumerate(robot.arm_joints) if i not in mapped}


def _sample(design: Design, pts: np.ndarray | None, i: int) -> np.ndarray:
    """Sample ``i`` of the design, (n,)."""
    return np.array(pts[i]) if pts is not None else points(design, i, i + 1)[0]
