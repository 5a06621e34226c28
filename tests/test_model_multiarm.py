"""Several arms on one satellite: ``mount_arms``, ``ee_frames``, the bundled ``dual_ur5_on_satellite`` (issue 9)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import smm_dynamics as smm
from smm_dynamics.exceptions import AmbiguousEndEffector, InvalidModel, InvalidParameter
from smm_dynamics.model import ArmMount, SatelliteBase, mount_arms
from smm_dynamics.sim import simulate_dynamics

EMPTY = np.zeros(0)


@pytest.fixture(scope="module")
def dual():
    return smm.load("dual_ur5_on_satellite")


def _random_q(robot, rng):
    x = rng.normal(size=4)
    return robot.configuration(rng.normal(size=3), x / np.linalg.norm(x), rng.uniform(-2, 2, robot.n_arm))


def _gjm(robot, q, frame_id):
    """Position GJM of one frame from Pinocchio calls: J_m - J_b M_bb^-1 M_bm (zero momentum)."""
    model, data = robot.model, robot.create_data()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    J = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
    nb = robot.n_base_v
    return J[:, nb:] - J[:, :nb] @ np.linalg.solve(M[:nb, :nb], M[:nb, nb:])


def test_dual_ur5_structure(dual):
    assert dual.ee_frames == ("left_tool0", "right_tool0") and dual.ee_frame == "left_tool0"
    assert dual.ee_frame_ids == tuple(dual.model.getFrameId(f, pin.FrameType.BODY) for f in dual.ee_frames)
    assert dual.n_arm == 12
    assert dual.arm_joint_names[:6] == [f"left_{n}" for n in smm.load("ur5_on_satellite").arm_joint_names]
    # the base body: the cube plus both UR5 base_links (4 kg each, 0.5 m up): base frame at its CoM
    ur5 = smm.load("ur5_on_satellite")
    assert dual.base_inertia.mass == pytest.approx(508.0)
    np.testing.assert_allclose(dual.metadata["mount"]["base_frame_offset"], [0, 0, 8 * 0.5 / 508], atol=1e-15)
    np.testing.assert_allclose(dual.base_inertia.lever, 0.0, atol=1e-15)
    assert dual.total_mass == pytest.approx(2 * ur5.total_mass - 500.0, rel=1e-12)
    # the right arm sits at y = -0.3 turned by pi about z: its tool frame mirrors the left one's through the x-z plane
    # and the y axis, i.e. (x, y, z) -> (-x, -y, z) about the mount point
    q = dual.neutral()
    data = dual.create_data()
    pin.framesForwardKinematics(dual.model, data, q)
    left, right = (data.oMf[i].translation for i in dual.ee_frame_ids)
    c = np.array(dual.metadata["mount"]["base_frame_offset"])
    np.testing.assert_allclose(right + c - [0, -0.3, 0.5], -(left + c - [0, 0.3, 0.5]) * [1, 1, -1], atol=1e-12)


def test_dual_ur5_matches_pinocchio_parse(dual):
    """Our model of the composed URDF equals Pinocchio's own parse of it (mass matrix, momentum, both tools)."""
    ref = pin.buildModelFromXML(dual.urdf, pin.JointModelFreeFlyer())
    assert list(ref.names)[2:] == list(dual.model.names)[2:]  # same depth-first order: left arm, then right arm
    rng = np.random.default_rng(3)
    d, dr = dual.create_data(), ref.createData()
    for _ in range(3):
        q, v = _random_q(dual, rng), rng.normal(size=dual.nv)
        np.testing.assert_allclose(pin.crba(dual.model, d, q), pin.crba(ref, dr, q), rtol=0, atol=1e-10)
        h = pin.computeCentroidalMomentum(dual.model, d, q, v).vector
        np.testing.assert_allclose(h, pin.computeCentroidalMomentum(ref, dr, q, v).vector, rtol=0, atol=1e-10)
        pin.framesForwardKinematics(dual.model, d, q)
        pin.framesForwardKinematics(ref, dr, q)
        for f in dual.ee_frames:
            np.testing.assert_allclose(
                d.oMf[dual.model.getFrameId(f)].homogeneous, dr.oMf[ref.getFrameId(f)].homogeneous, atol=1e-12
            )


def test_dual_ur5_free_floating_conserves_momentum_and_energy(dual):
    rng = np.random.default_rng(5)
    q0, v0 = _random_q(dual, rng), 0.3 * rng.normal(size=dual.nv)
    tau = np.zeros(dual.nv)
    data = dual.create_data()
    rhs = lambda t, q, v, x: (smm.forward_dynamics(dual, q, v, tau, data=data), EMPTY)  # noqa: E731
    tr = simulate_dynamics(dual.model, rhs, q0, v0, duration=0.5, dt=0.002)
    m0, m1 = smm.momentum(dual, q0, v0), smm.momentum(dual, tr.q[-1], tr.v[-1])
    E0, E1 = smm.kinetic_energy(dual, q0, v0), smm.kinetic_energy(dual, tr.q[-1], tr.v[-1])
    # measured: |dp| 2.4e-13 of 121 kg m/s, |dL| 5.7e-14 of 16.7 N m s, |dE| 1.4e-14 of 28.3 J
    assert np.abs(m1.linear - m0.linear).max() < 1e-11 * np.abs(m0.linear).max()
    assert np.abs(m1.angular - m0.angular).max() < 1e-11 * np.abs(m0.angular).max()
    assert abs(E1 - E0) < 1e-11 * E0
    assert np.abs(tr.q[-1][7:] - q0[7:]).max() > 0.05  # the arms moved


def test_dual_ur5_gjm_of_each_arm_against_free_floating_motion(dual):
    """x_dot = J* theta_dot for each tool: central differences along the zero-momentum free-floating motion."""
    rng = np.random.default_rng(11)
    data = dual.create_data()
    for _ in range(3):
        q = _random_q(dual, rng)
        th_dot = rng.normal(size=dual.n_arm)
        v = smm.free_floating_velocity(dual, q, th_dot)
        p = smm.momentum(dual, q, v)
        assert np.abs(p.linear).max() < 1e-10 and np.abs(p.angular).max() < 1e-10
        h = 1e-6
        for fid in dual.ee_frame_ids:
            pos = []
            for s in (h, -h):
                pin.framesForwardKinematics(dual.model, data, pin.integrate(dual.model, q, s * v))
                pos.append(data.oMf[fid].translation.copy())
            fd = (pos[0] - pos[1]) / (2 * h)
            np.testing.assert_allclose(_gjm(dual, q, fid) @ th_dot, fd, rtol=0, atol=1e-8 * (1 + np.abs(fd).max()))
        # the toolkit's GJM is the first arm's
        np.testing.assert_allclose(smm.generalized_jacobian(dual, q), _gjm(dual, q, dual.ee_frame_ids[0]), atol=1e-12)
        # each arm moves the other's tool only through the base: the left tool's GJM columns of the right arm
        # equal minus the base's reaction, which is not zero
        assert np.abs(_gjm(dual, q, dual.ee_frame_ids[0])[:, 6:]).max() > 1e-4


def test_mount_arms_api_matches_sidecar_and_mount_arm(dual):
    base = SatelliteBase(mass=500.0, size=1.0)
    arms = [
        ArmMount("ur5", (0.0, 0.3, 0.5), (0, 0, 0), "tool0", "left_"),
        {"arm": "ur5", "position": (0.0, -0.3, 0.5), "rpy": (0, 0, np.pi), "ee_frame": "tool0", "prefix": "right_"},
    ]
    r = mount_arms(base, arms, name="dual_ur5_on_satellite")
    q = _random_q(dual, np.random.default_rng(2))
    np.testing.assert_array_equal(smm.mass_matrix(r, q), smm.mass_matrix(dual, q))
    # one arm through mount_arms equals mount_arm
    one = mount_arms({"mass": 500.0}, [ArmMount("ur5", ee_frame="tool0")])
    single = smm.mount_arm("ur5", 500.0)
    q1 = _random_q(single, np.random.default_rng(4))
    np.testing.assert_array_equal(smm.mass_matrix(one, q1), smm.mass_matrix(single, q1))
    # the arm and the base as dataclasses or mappings: the same model
    spelled = smm.mount_arm({"arm": "ur5", "position": (0.0, 0.0, 0.5)}, SatelliteBase(500.0, size=1.0))
    np.testing.assert_array_equal(smm.mass_matrix(spelled, q1), smm.mass_matrix(single, q1))
    assert spelled.name == single.name == "ur5_on_500kg_satellite"
    assert one.ee_frames == ("tool0",) and single.ee_frames == ("tool0",)
    # without prefixes, several arms get arm{i}_ prefixes
    auto = mount_arms(base, [ArmMount("ur5", (0, 0.3, 0.5)), ArmMount("ur5", (0, -0.3, 0.5))])
    assert auto.ee_frames == ("arm0_tool0", "arm1_tool0")


def test_mount_arms_errors(tmp_path):
    base = SatelliteBase(mass=500.0)
    with pytest.raises(InvalidParameter, match="arms"):
        mount_arms(base, [])
    with pytest.raises(InvalidParameter, match="arms"):
        mount_arms(base, "ur5")
    with pytest.raises(InvalidParameter, match=r"arms\[0\]"):
        mount_arms(base, [{"robot": "ur5"}])
    with pytest.raises(InvalidParameter, match="also used"):
        mount_arms(base, [ArmMount("ur5", prefix="a_"), ArmMount("ur5", prefix="a_")])
    with pytest.raises(InvalidParameter, match="base"):
        mount_arms({"weight": 3}, [ArmMount("ur5")])
    with pytest.raises(InvalidParameter, match="base_mass"):
        mount_arms(SatelliteBase(mass=-5.0), [ArmMount("ur5")])
    with pytest.raises(AmbiguousEndEffector, match="panda_leftfinger, panda_rightfinger") as info:
        from smm_dynamics.model.resources import erd_robots_dir

        mount_arms(base, [ArmMount(str(erd_robots_dir() / "panda_description/urdf/panda.urdf"))])
    assert info.value.candidates == ["panda_leftfinger", "panda_rightfinger"]


def test_mount_sidecar_needs_arm(tmp_path, monkeypatch):
    from smm_dynamics.model.mount import mount_from_sidecar

    with pytest.raises(InvalidModel, match="exactly one of 'arm'"):
        mount_from_sidecar("x", {"mount": {"base_mass": 5.0}})
    with pytest.raises(InvalidModel, match="base_mass"):
        mount_from_sidecar("x", {"mount": {"arm": "ur5"}})
    with pytest.raises(InvalidParameter, match="base_mass"):
        mount_from_sidecar("x", {"mount": {"arm": "ur5", "base_mass": -5.0}})


# --------------------------------------------------------------------------- end-effector default

_INERT = '<inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1"/></inertial>'


def _branch(name: str, parent: str, n_moving: int, n_fixed: int) -> str:
    s, p = "", parent
    for i in range(n_moving + n_fixed):
        kind = "revolute" if i < n_moving else "fixed"
        lim = '<limit lower="-1" upper="1" effort="1" velocity="1"/>' if kind == "revolute" else ""
        s += (
            f'<joint name="{name}_j{i}" type="{kind}"><parent link="{p}"/><child link="{name}{i}"/>'
            f'<origin xyz="0.1 0 0"/><axis xyz="0 0 1"/>{lim}</joint><link name="{name}{i}">{_INERT}</link>'
        )
        p = f"{name}{i}"
    return s


def test_ee_default_is_the_leaf_of_the_longest_chain():
    from smm_dynamics.model import load_string

    base = f'<link name="b">{_INERT}</link>'
    # both chains have 2 movable joints; "a" has one more fixed joint: the longest chain, unique
    text = f'<robot name="t">{base}{_branch("a", "b", 2, 2)}{_branch("c", "b", 2, 1)}</robot>'
    assert load_string(text).ee_frame == "a3"
    # movable joints count first: 3 movable beat 2 movable + 5 fixed
    text = f'<robot name="t">{base}{_branch("a", "b", 2, 5)}{_branch("c", "b", 3, 0)}</robot>'
    assert load_string(text).ee_frame == "c2"
    # a tie lists the candidates
    text = f'<robot name="t">{base}{_branch("a", "b", 2, 1)}{_branch("c", "b", 2, 1)}</robot>'
    with pytest.raises(AmbiguousEndEffector, match="a2, c2") as info:
        load_string(text)
    assert info.value.candidates == ["a2", "c2"]


def test_smm_info_shows_the_candidates(tmp_path, capsys):
    from smm_dynamics.cli import main

    base = f'<link name="b">{_INERT}</link>'
    (tmp_path / "two.urdf").write_text(
        f'<robot name="t">{base}{_branch("a", "b", 2, 1)}{_branch("c", "b", 2, 1)}</robot>'
    )
    assert main(["info", str(tmp_path / "two.urdf")]) == 0
    assert "end effector ambiguous: pass ee_frame= one of a2, c2" in capsys.readouterr().out
    assert main(["info", "dual_ur5_on_satellite", "--json"]) == 0
    import json

    d = json.loads(capsys.readouterr().out)
    assert d["ee_frames"] == ["left_tool0", "right_tool0"] and d["n_arm"] == 12


def test_ee_frames_start_with_ee_frame(dual):
    import dataclasses

    right = dataclasses.replace(dual, ee_frame="right_tool0")
    assert right.ee_frames == ("right_tool0", "left_tool0")
    assert right.ee_frame_id == dual.ee_frame_ids[1]
    q = _random_q(dual, np.random.default_rng(8))
    np.testing.assert_allclose(smm.generalized_jacobian(right, q), _gjm(dual, q, dual.ee_frame_ids[1]), atol=1e-12)
    with pytest.raises(InvalidParameter, match="distinct"):
        dataclasses.replace(dual, ee_frames=("left_tool0", "right_tool0", "right_tool0"))


def test_unknown_arm_names_suggest_close_ones():
    from smm_dynamics.exceptions import UnknownModel

    with pytest.raises(UnknownModel, match=r"unknown model 'franka' \(did you mean 'panda'") as info:
        smm.mount_arm("franka", 300.0)
    assert info.value.suggestions[0] == "panda" and "panda" in info.value.available
    with pytest.raises(UnknownModel, match=r"did you mean 'ur5'") as info:
        mount_arms({"mass": 300.0}, [ArmMount("ur55")])
    assert info.value.suggestions[0] == "ur5"
    with pytest.raises(UnknownModel) as info:  # nothing close: no hint, the full list
        smm.mount_arm("qqqqqqqq", 300.0)
    assert info.value.suggestions == [] and "did you mean" not in str(info.value)


def test_default_names_differ_from_the_bundled_models():
    bundled = smm.load("panda_on_satellite")
    heavy = smm.mount_arm("panda", 300.0)
    assert heavy.name == "panda_on_300kg_satellite" != bundled.name
    assert smm.mount_arm("panda", 500.0).name == "panda_on_500kg_satellite"
    two = mount_arms({"mass": 800.0}, [ArmMount("ur5", (0, 0.3, 0.5)), ArmMount("ur5", (0, -0.3, 0.5))])
    assert two.name == "ur5_ur5_on_800kg_satellite" != smm.load("dual_ur5_on_satellite").name
    assert smm.mount_arm("ur5", 1e6).name == "ur5_on_1e06kg_satellite"
    assert smm.mount_arm("ur5", 300.0, name="mine").name == "mine"


def test_mount_options_and_ragged_numbers_raise_named_errors():
    base = {"mass": 500.0}
    cases = [
        # each was a raw exception or a silent guess before
        ("base_inertia", lambda: mount_arms({"mass": 5.0, "inertia": [[1, 2], [3]]}, [ArmMount("ur5")])),
        ("name", lambda: mount_arms(base, [ArmMount("ur5")], name=5)),  # was TypeError in serialisation
        ("name", lambda: smm.mount_arm("ur5", 5.0, name="")),
        ("cmg_spec", lambda: mount_arms(base, [ArmMount("ur5")], cmg_spec="x")),  # was ValueError
        ("cmg_spec", lambda: smm.mount_arm("ur5", 5.0, cmg_spec=[1])),  # was TypeError
        ("strict", lambda: mount_arms(base, [ArmMount("ur5")], strict="no")),  # was truthy: strict mode
        ("keep_off_chain_joints", lambda: smm.mount_arm("ur5", 5.0, keep_off_chain_joints="yes")),
        ("mount_position", lambda: smm.mount_arm(smm.model.ArmMount("ur5", position=[[0, 0], [0]]), 5.0)),
    ]
    for name, call in cases:
        with pytest.raises(InvalidParameter, match=name):
            call()
    with pytest.raises(InvalidParameter, match="source") as info:
        smm.load(smm.load("titus_rr").model)
    assert len(str(info.value)) < 400  # the model's repr is cut, not dumped
