"""Conformance: every URDF of the installed example-robot-data against Pinocchio's own parser (issue 9).

Each URDF that Pinocchio parses either loads here, by default (off-chain joints
locked) and with every joint kept, and then equals Pinocchio's parse with a
free-flyer root to 1e-12 relative in the mass matrix, the nonlinear effects, the
centroidal momentum and every link frame pose (continuous joints converted from
``(cos, sin)``; for the joints we lock, Pinocchio's full model at our lock
values with zero lock velocities, restricted to our coordinates), or is refused with a named error listed in
:data:`REFUSED` with the reason the refusal is right. The tally is printed.
"""

from __future__ import annotations

import re
import time
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import smm_dynamics as smm
from smm_dynamics.exceptions import (
    AmbiguousEndEffector,
    InvalidInertia,
    InvalidModel,
    MalformedURDF,
    NoActuatedJoint,
    SMMError,
)
from smm_dynamics.model.resources import erd_robots_dir

RTOL = 1e-12
BOTH = {"default", "all joints"}

#: URDF file name -> (modes refused, error, message pattern, why refusing is right).
REFUSED: dict[str, tuple[set[str], type[SMMError], str, str]] = {
    "quadrotor_base.urdf": (BOTH, NoActuatedJoint, "no actuated", "a rigid quadrotor: no movable joint"),
    "iris_simple.urdf": (BOTH, NoActuatedJoint, "no actuated", "a rigid drone: no movable joint"),
    "alex_psyonic_hands.urdf": (
        BOTH,
        MalformedURDF,
        "mimics unknown joint 'index_q1'",
        "mimic joints name joints that do not exist (Pinocchio ignores <mimic> by default)",
    ),
    "romeo.urdf": (
        BOTH,
        InvalidModel,
        "the motion of LHand.* moves no mass",
        "the hand joints move massless bodies only: singular mass matrix",
    ),
    "romeo_laas_small.urdf": (
        BOTH,
        InvalidInertia,
        "'LShoulderYaw_link'.*triangle|'base_link'.*negative",
        "moving bodies with a principal moment 0.2 % above the sum of the others / a negative moment",
    ),
    "romeo_small.urdf": (
        {"all joints"},
        InvalidInertia,
        "'RShoulderYawLink'.*triangle",
        "the shoulder-yaw body's largest moment is 4.9 times the sum of the others (off chain, locked by default)",
    ),
}


def _urdfs() -> list[Path]:
    root = erd_robots_dir()
    return sorted(root.rglob("*.urdf")) if root is not None else []


def _reference(path: Path) -> pin.Model:
    """Pinocchio's parse, free-flyer root, zero gravity."""
    ref = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    ref.gravity = pin.Motion.Zero()
    return ref


def _ref_state(robot, ref, q, v):
    """Our (q, v) in the reference's layout, and our v's indices in it.

    Joints are matched by name; continuous joints map to ``(cos, sin)``. Joints we
    locked sit at our lock value (0, or the nearest limit) with zero velocity, so the
    reference restricted to our coordinates is the locked model.
    """
    q_ref, v_ref = pin.neutral(ref), np.zeros(ref.nv)
    for jid in range(2, ref.njoints):
        jm = ref.joints[jid]
        if jm.nq == 1:
            lo, hi = ref.lowerPositionLimit[jm.idx_q], ref.upperPositionLimit[jm.idx_q]
            q_ref[jm.idx_q] = np.clip(0.0, lo, hi) if lo <= hi else 0.0
    q_ref[:7], v_ref[:6] = q[:7], v[:6]
    perm = list(range(6))
    for jid in range(2, robot.model.njoints):
        mine, theirs = robot.model.joints[jid], ref.joints[ref.getJointId(robot.model.names[jid])]
        th = q[mine.idx_q]
        if theirs.nq == 2:
            q_ref[theirs.idx_q : theirs.idx_q + 2] = np.cos(th), np.sin(th)
        else:
            q_ref[theirs.idx_q] = th
        v_ref[theirs.idx_v] = v[mine.idx_v]
        perm.append(theirs.idx_v)
    return q_ref, v_ref, np.array(perm)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def _compare(robot: smm.SpaceManipulator, ref: pin.Model, rng: np.random.Generator) -> list[str]:
    """Mismatches between our model and the reference at two random states (empty: equal)."""
    bad = []
    d, dr = robot.create_data(), ref.createData()
    bodies = [f.name for f in robot.model.frames if f.type == pin.FrameType.BODY]
    for _ in range(2):
        x = rng.normal(size=4)
        lo, hi = robot.joint_limits
        arm = rng.uniform(np.maximum(lo, -np.pi), np.minimum(hi, np.pi))
        q = robot.configuration(rng.normal(size=3), x / np.linalg.norm(x), arm)
        v = rng.normal(size=robot.nv)
        q_ref, v_ref, perm = _ref_state(robot, ref, q, v)
        M, M_ref = pin.crba(robot.model, d, q), pin.crba(ref, dr, q_ref)
        M, M_ref = (np.triu(A) + np.triu(A, 1).T for A in (M, M_ref))
        checks = {
            "mass matrix": (M, M_ref[np.ix_(perm, perm)]),
            "nonlinear effects": (
                pin.nonLinearEffects(robot.model, d, q, v),
                pin.nonLinearEffects(ref, dr, q_ref, v_ref)[perm],
            ),
            "centroidal momentum": (
                pin.computeCentroidalMomentum(robot.model, d, q, v).vector,
                pin.computeCentroidalMomentum(ref, dr, q_ref, v_ref).vector,
            ),
        }
        pin.framesForwardKinematics(robot.model, d, q)
        pin.framesForwardKinematics(ref, dr, q_ref)
        poses = [d.oMf[robot.model.getFrameId(b, pin.FrameType.BODY)].homogeneous for b in bodies]
        poses_ref = [dr.oMf[ref.getFrameId(b, pin.FrameType.BODY)].homogeneous for b in bodies]
        checks["frame poses"] = (np.array(poses), np.array(poses_ref))
        for what, (a, b) in checks.items():
            if _rel(a, b) > RTOL:
                bad.append(f"{what} off by {_rel(a, b):.2e} relative")
    return bad


def _load(path: Path, keep: bool) -> tuple[smm.SpaceManipulator, str]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return smm.load(path, keep_off_chain_joints=keep), ""
        except AmbiguousEndEffector as exc:  # the default is ambiguous: take the first candidate
            note = f"ambiguous default end effector ({len(exc.candidates)} candidates)"
            return smm.load(path, keep_off_chain_joints=keep, ee_frame=exc.candidates[0]), note


def conformance() -> dict[str, list[str]]:
    """Run the conformance check; returns outcome -> list of ``file [mode]: detail``."""
    out: dict[str, list[str]] = {"equal": [], "refused": [], "wrong": [], "not parsed by Pinocchio": []}
    rng = np.random.default_rng(2026)
    for path in _urdfs():
        try:
            pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
        except Exception as exc:  # Pinocchio's own refusal: out of scope
            out["not parsed by Pinocchio"].append(f"{path.name}: {str(exc).splitlines()[0][:80]}")
            continue
        for keep in (False, True):
            mode = "all joints" if keep else "default"
            label = f"{path.parent.parent.name}/{path.name} [{mode}]"
            modes, error, pattern, why = REFUSED.get(path.name, (set(), SMMError, "", ""))
            try:
                robot, note = _load(path, keep)
            except SMMError as exc:
                if mode in modes and isinstance(exc, error) and re.search(pattern, str(exc)):
                    out["refused"].append(f"{label}: {type(exc).__name__} ({why})")
                else:
                    out["wrong"].append(f"{label}: unexpected {type(exc).__name__}: {exc}")
                continue
            if mode in modes:
                out["wrong"].append(f"{label}: loads, but REFUSED lists it")
                continue
            bad = _compare(robot, _reference(path), rng)
            (out["wrong"] if bad else out["equal"]).append(f"{label}: {'; '.join(bad) or note or 'equal'}")
    return out


def test_every_example_robot_loads_and_equals_pinocchio_or_is_refused_with_reason():
    if not _urdfs():
        pytest.skip("example-robot-data not installed")
    t0 = time.perf_counter()
    out = conformance()
    elapsed = time.perf_counter() - t0
    print(
        f"\nconformance over {len(_urdfs())} URDFs x 2 modes: {len(out['equal'])} loaded-and-equal, "
        f"{len(out['refused'])} refused-with-reason, {len(out['wrong'])} wrong; "
        f"{len(out['not parsed by Pinocchio'])} files Pinocchio cannot parse; {elapsed:.1f} s"
    )
    for kind in ("refused", "wrong", "not parsed by Pinocchio"):
        for line in out[kind]:
            print(f"  {kind}: {line}")
    assert out["wrong"] == []
    assert len(out["refused"]) == sum(len(modes) for modes, *_ in REFUSED.values())
    assert elapsed < 60.0
