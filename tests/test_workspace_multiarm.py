"""Workspace maps of one arm of a multi-arm SMM, the other arms held (``workspace_map(ee_frame=, held=)``).

Cross-checks: the mapped arm's columns of the full-system GJM against the GJM
of a model in which the other arm is locked into the base body
(``pin.buildReducedModel``), at the Jacobian level and for whole maps; the
mirror-symmetric mount of ``dual_ur5_on_satellite`` (the right arm is the left
one turned by pi about the base z axis) gives equal left and right maps.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import pinocchio as pin
import pytest

from smm_dynamics.exceptions import InvalidParameter, UnknownFrame, UnknownJoint
from smm_dynamics.jacobians import generalized_jacobian
from smm_dynamics.model import load
from smm_dynamics.model.space_manipulator import ArmJoint, SpaceManipulator
from smm_dynamics.workspace import workspace_map
from smm_dynamics.workspace.arms import ArmSelection, chain_columns, select_arm
from smm_dynamics.workspace.kinematics import Spec, configurations, ee_offsets, evaluate

#: Sobol samples of the 6-joint UR5 maps (small: each map takes ~2-4 s).
N = 256
#: Band ends of traced Sobol maps agree to the tracing's stop tolerance (as in test_workspace.py) [m].
BAND_TOL = 5e-5
#: A held pose of the right arm away from neutral [rad].
HELD = {"right_shoulder_lift_joint": -1.0, "right_elbow_joint": 1.2, "right_wrist_1_joint": 0.4}


def _locked(robot: SpaceManipulator, prefix: str, q: np.ndarray) -> SpaceManipulator:
    """``robot`` with the arm joints named ``prefix*`` locked at ``q`` (merged into the base body)."""
    lock = [j.joint_id for j in robot.arm_joints if j.name.startswith(prefix)]
    red = pin.buildReducedModel(robot.model, lock, q)
    joints = []
    for j in robot.arm_joints:
        if not j.name.startswith(prefix):
            jid = red.getJointId(j.name)
            joints.append(ArmJoint(j.name, j.type, jid, red.idx_qs[jid], red.idx_vs[jid], j.lower, j.upper))
    keep = next(f for f in robot.ee_frames if not f.startswith(prefix))
    return SpaceManipulator(
        name=f"{robot.name}_locked",
        model=red,
        planar=robot.planar,
        root=robot.root,
        base_frame=robot.base_frame,
        ee_frame=keep,
        arm_joints=tuple(joints),
    )


def _q_held(robot: SpaceManipulator, held: dict[str, float]) -> np.ndarray:
    q = robot.neutral()
    for j in robot.arm_joints:
        if j.name in held:
            q[j.idx_q] = held[j.name]
    return q


def _map(robot, **kw):
    return workspace_map(robot, samples=N, workers=1, progress=False, **kw)


@pytest.fixture(scope="module")
def dual():
    return load("dual_ur5_on_satellite")


@pytest.fixture(scope="module")
def left_map(dual):
    return _map(dual)


def _same_map(a, b, tol=BAND_TOL):
    """Sample arrays to rounding, radius intervals to the refinement tolerance."""
    np.testing.assert_allclose(a.sigma_min, b.sigma_min, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.radius, b.radius, rtol=0, atol=1e-12)
    for x, y in ((a.reachable, b.reachable), (a.pdw, b.pdw), (a.piw, b.piw)):
        assert len(x) == len(y)
        np.testing.assert_allclose(np.array(x), np.array(y), rtol=0, atol=tol)


def test_arm_of_each_end_effector_is_its_supporting_chain(dual):
    names = [j.name for j in dual.arm_joints]
    left, right = chain_columns(dual, "left_tool0"), chain_columns(dual, "right_tool0")
    assert [names[i] for i in left] == [n for n in names if n.startswith("left_")]
    assert [names[i] for i in right] == [n for n in names if n.startswith("right_")]
    ur5 = load("ur5_on_satellite")
    assert select_arm(ur5, None, None) is None  # whole arm: the single-arm map as before
    assert select_arm(ur5, ur5.ee_frame, None) is None


def test_arm_columns_of_the_full_gjm_equal_the_gjm_with_the_other_arm_locked(dual):
    """Titus 1998, Eq. 121 with the other arm's rates zero vs the same arm on a base that carries the other rigidly."""
    rng = np.random.default_rng(7)
    for frame, prefix in (("left_tool0", "right_"), ("right_tool0", "left_")):
        q_held = _q_held(dual, HELD)
        arm = select_arm(dual, frame, q_held)
        ref = _locked(dual, prefix, q_held)
        assert ref.total_mass == pytest.approx(dual.total_mass, rel=1e-14)
        th = rng.uniform(-np.pi, np.pi, size=(5, len(arm.columns)))
        for mode in ("free-floating", "attitude-controlled"):
            J, rho = evaluate(dual, th, Spec(mode, "position", frame, arm))
            J_ref, rho_ref = evaluate(ref, th, mode)
            np.testing.assert_allclose(J, J_ref, rtol=0, atol=1e-12)
            np.testing.assert_allclose(rho, rho_ref, rtol=0, atol=1e-12)
        # and through the public GJM and the two-pass CoM / frame placement of the locked model
        Q = configurations(ref, th)
        J_ff, rho_ff = evaluate(dual, th, Spec("free-floating", "position", frame, arm))
        np.testing.assert_allclose(J_ff, generalized_jacobian(ref, Q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(rho_ff, ee_offsets(ref, Q), rtol=0, atol=1e-12)


def test_single_arm_map_with_its_own_end_effector_is_identical():
    a = workspace_map("titus_rr", resolution=41, workers=1, progress=False)
    robot = load("titus_rr")
    b = workspace_map(robot, resolution=41, workers=1, progress=False, ee_frame=robot.ee_frame)
    for name in ("sigma_min", "radius", "singular", "singular_radius", "band_configurations"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert (a.reachable, a.pdw, a.piw) == (b.reachable, b.pdw, b.piw)


def test_column_path_on_a_single_arm_agrees_with_the_analytic_map(monkeypatch):
    """The multi-arm route (full-system GJM columns, analytic refinement derivatives) forced on titus_rr."""
    from smm_dynamics.workspace import core

    robot = load("titus_rr")
    plain = workspace_map(robot, resolution=41, workers=1, progress=False)
    every = ArmSelection(robot.ee_frame, tuple(range(robot.n_arm)), (0.0,) * robot.n_arm)
    monkeypatch.setattr(core, "select_arm", lambda *_: every)
    cols = workspace_map(robot, resolution=41, workers=1, progress=False)
    _same_map(plain, cols, tol=1e-7)


def test_left_and_right_maps_of_the_symmetric_mount_agree(dual, left_map):
    right = _map(dual, ee_frame="right_tool0")
    assert right.joint_names == [j.name for j in dual.arm_joints if j.name.startswith("right_")]
    assert left_map.info["ee_frame"] == "left_tool0" and right.info["ee_frame"] == "right_tool0"
    assert set(right.info["held"]) == {n for n in dual.arm_joint_names if n.startswith("left_")}
    _same_map(left_map, right)
    assert left_map.pdw and left_map.pdw_fraction > 0.5


@pytest.mark.parametrize("held", [None, HELD], ids=["neutral", "posed"])
def test_map_equals_the_map_with_the_other_arm_a_rigid_body(dual, left_map, held):
    m = left_map if held is None else _map(dual, held=held)
    ref = _map(_locked(dual, "right_", _q_held(dual, held or {})))
    _same_map(m, ref)
    assert m.joint_names == ref.joint_names
    if held is not None:  # the held pose moves the system CoM: the radii change
        assert np.abs(m.radius - left_map.radius).max() > 1e-3
        as_q = _map(dual, held=_q_held(dual, held))  # a full q holds the same joints
        np.testing.assert_array_equal(as_q.radius, m.radius)


def test_bad_held_and_frame_are_named_errors(dual):
    with pytest.raises(UnknownFrame):
        workspace_map(dual, ee_frame="no_such_frame")
    with pytest.raises(InvalidParameter, match="no arm joint"):
        workspace_map(dual, ee_frame=dual.base_frame)
    with pytest.raises(UnknownJoint):
        workspace_map(dual, held={"middle_elbow_joint": 0.0})
    with pytest.raises(InvalidParameter, match="coordinate of the map"):
        workspace_map(dual, held={"left_elbow_joint": 0.0})
    with pytest.raises(InvalidParameter, match="within"):
        workspace_map(dual, held={"right_elbow_joint": 4.0})  # limit +-pi
    with pytest.raises(InvalidParameter, match="must be a number"):
        workspace_map(dual, held={"right_elbow_joint": "a"})
    with pytest.raises(InvalidParameter, match="finite q"):
        workspace_map(dual, held=np.zeros(3))
    with pytest.raises(UnknownJoint):  # limits name the mapped arm's joints only
        workspace_map(dual, joint_limits={"right_elbow_joint": (-1.0, 1.0)})


def test_cli_maps_the_chosen_arm_with_held_joints(dual, tmp_path, capsys):
    from smm_dynamics.workspace_cli import add_map_parser, run_map

    p = argparse.ArgumentParser()
    add_map_parser(p.add_subparsers(dest="command"))
    argv = ["map", "dual_ur5_on_satellite", "--ee-frame", "right_tool0", "--samples", str(N), "--workers", "1"]
    argv += ["--hold", "left_shoulder_lift_joint=-pi/3", "--no-plots", "--json", "--out", str(tmp_path / "m")]
    assert run_map(p.parse_args(argv)) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["info"]["ee_frame"] == "right_tool0"
    assert summary["info"]["held"]["left_shoulder_lift_joint"] == pytest.approx(-np.pi / 3, abs=1e-15)
    ref = _map(dual, ee_frame="right_tool0", held={"left_shoulder_lift_joint": -np.pi / 3})
    np.testing.assert_allclose(np.array(summary["pdw"]), np.array(ref.pdw), rtol=0, atol=1e-12)
    with pytest.raises(InvalidParameter, match="--hold"):
        run_map(p.parse_args(["map", "dual_ur5_on_satellite", "--hold", "left_elbow_joint"]))


def test_mapped_gjm_is_the_free_floating_motion_with_the_other_arm_held(dual):
    """Central differences of the zero-momentum motion (other arm's rates zero) against the mapped GJM."""
    from smm_dynamics.model.space_manipulator import frame_id
    from smm_dynamics.momentum import free_floating_velocity

    rng = np.random.default_rng(3)
    arm = select_arm(dual, "right_tool0", _q_held(dual, HELD))
    model, data, fid = dual.model, dual.create_data(), frame_id(dual.model, "right_tool0")
    th = rng.uniform(-np.pi, np.pi, size=(3, len(arm.columns)))
    G, _ = evaluate(dual, th, Spec("free-floating", "position", "right_tool0", arm))
    h = 1e-6
    for k in range(3):
        q = configurations(dual, arm.expand(th[k : k + 1]))[0]
        rate = np.zeros(dual.n_arm)
        rate[list(arm.columns)] = rng.standard_normal(len(arm.columns))
        v = free_floating_velocity(dual, q, rate, data=data)
        pin.computeCentroidalMomentum(model, data, q, v)
        assert np.linalg.norm(data.hg.vector) < 1e-10 * dual.total_mass  # bodies' momentum zero
        ends = []
        for s in (1.0, -1.0):
            qs = pin.integrate(model, q, s * h * v)
            pin.framesForwardKinematics(model, data, qs)
            ends.append((data.oMf[fid].translation.copy(), pin.centerOfMass(model, data, qs).copy()))
        x_dot = (ends[0][0] - ends[1][0]) / (2 * h)
        np.testing.assert_allclose(x_dot, G[k] @ rate[list(arm.columns)], rtol=0, atol=1e-7)
        np.testing.assert_allclose((ends[0][1] - ends[1][1]) / (2 * h), 0.0, atol=1e-8)  # CoM at rest


@pytest.mark.parametrize("mode", ["free-floating", "attitude-controlled", "attitude-held"])
@pytest.mark.parametrize(("frame", "held"), [("left_tool0", HELD), ("right_tool0", {"left_elbow_joint": 0.7})])
def test_analytic_arm_derivatives_match_central_differences(dual, mode, frame, held):
    """One arm of several, the other held: Pinocchio time variations against central differences of evaluate."""
    from smm_dynamics.workspace.kinematics import FD_JACOBIAN_STEP, _central_differences, linearise

    arm = select_arm(dual, frame, held)
    spec = Spec(mode, "position", frame, arm)
    th = np.random.default_rng(5).uniform(-np.pi, np.pi, size=(12, len(arm.columns)))
    J, dJ, rho, drho = linearise(dual, th, spec)
    Jf, dJf, rhof, drhof = _central_differences(dual, th, spec)  # Jf, rhof: evaluate's at th
    Je, rhoe = evaluate(dual, th, spec)
    np.testing.assert_allclose(J, Je, rtol=0, atol=1e-14)
    np.testing.assert_allclose(rho, rhoe, rtol=0, atol=1e-13)  # off the base-rate columns vs positions
    assert np.array_equal(Jf, Je) and np.array_equal(rhof, rhoe)
    assert dJ.shape == (12, 3, J.shape[2], 6) and drho.shape == (12, 3, 6)
    # central differences (step 1e-6) are accurate to ~h^2 |d3J| + eps |J| / h ~ 1e-10
    err = 1e-9 * max(1.0, np.abs(dJf).max())
    assert FD_JACOBIAN_STEP == 1e-6
    np.testing.assert_allclose(dJ, dJf, rtol=0, atol=err)
    np.testing.assert_allclose(drho, drhof, rtol=0, atol=1e-9)
    # the held arm matters through the system inertia (free-floating) and the CoM (rho, every mode)
    _, dJ0, rho0, _ = linearise(dual, th, Spec(mode, "position", frame, select_arm(dual, frame, None)))
    assert np.abs(rho0 - rho).max() > 1e-3
    if mode == "free-floating":
        assert np.abs(dJ0 - dJ).max() > 1e-4
