"""Tests of smm_dynamics.jacobians: GJM, attitude- and base-controlled Jacobians, free-floating velocity."""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

import chains
import numpy as np
import pinocchio as pin
import pytest

import smm_dynamics as smm
from smm_dynamics.exceptions import InvalidParameter, ShapeError, SMMError
from smm_dynamics.jacobians import (
    attitude_controlled_jacobian,
    base_controlled_jacobian,
    free_floating_velocity,
    generalized_jacobian,
    sr_inverse,
    task_priority_normaliser,
)
from smm_dynamics.model.loader import load_string
from smm_dynamics.momentum import Momentum

ROOT = Path(__file__).resolve().parents[1]


def _load_oracle():
    if "smm_bench_gjm_numpy" in sys.modules:
        return sys.modules["smm_bench_gjm_numpy"].NumpyGJM
    spec = importlib.util.spec_from_file_location("smm_bench_gjm_numpy", ROOT / "benchmarks" / "gjm_numpy.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod.NumpyGJM


NumpyGJM = _load_oracle()

SPATIAL = ["ur5_on_satellite", "panda_on_satellite", "titus_elbow"]
PLANAR = ["titus_rr", "titus_rrr", "titus_rp", "titus_rrp"]


@pytest.fixture(scope="module")
def robots():
    return {name: smm.load(name) for name in SPATIAL + PLANAR}


def random_q(robot, rng, n=None):
    """Random configurations with non-identity base poses, (nq,) or (n, nq)."""
    if n is not None:
        return np.stack([random_q(robot, rng) for _ in range(n)])
    arm = rng.uniform(-2.5, 2.5, robot.n_arm)
    lo, hi = robot.joint_limits
    arm = np.clip(arm, np.maximum(lo, -2.5), np.minimum(hi, 2.5))
    if robot.planar:
        return robot.configuration(rng.normal(size=2), rng.uniform(-np.pi, np.pi), arm)
    quat = rng.normal(size=4)
    return robot.configuration(rng.normal(size=3), quat / np.linalg.norm(quat), arm)


def zero_momentum_velocity(robot, q, theta_dot):
    M = pin.crba(robot.model, robot.create_data(), q)
    nb = robot.n_base_v
    vb = -np.linalg.solve(M[:nb, :nb], M[:nb, nb:] @ theta_dot)
    return np.concatenate([vb, theta_dot])


def ee_velocity(robot, q, v, task):
    data = robot.create_data()
    pin.forwardKinematics(robot.model, data, q, v)
    tw = pin.getFrameVelocity(robot.model, data, robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED)
    x = np.concatenate([tw.linear, tw.angular])
    if robot.planar:
        return x[[0, 1]] if task == "position" else x[[0, 1, 5]]
    return x[:3] if task == "position" else x


@pytest.mark.parametrize("name", SPATIAL + PLANAR)
@pytest.mark.parametrize("task", ["position", "pose"])
def test_gjm_gives_zero_momentum_ee_velocity(robots, name, task):
    robot = robots[name]
    rng = np.random.default_rng(1)
    for _ in range(3):
        q = random_q(robot, rng)
        th = rng.normal(size=robot.n_arm)
        v = zero_momentum_velocity(robot, q, th)
        h = smm.momentum(robot, q, v)
        assert np.abs(h.linear).max() < 1e-10 and np.abs(h.angular).max() < 1e-10
        G = generalized_jacobian(robot, q, task=task)
        m = (2 if task == "position" else 3) if robot.planar else (3 if task == "position" else 6)
        assert G.shape == (m, robot.n_arm)
        np.testing.assert_allclose(G @ th, ee_velocity(robot, q, v, task), atol=1e-11)


@pytest.mark.parametrize("name", ["ur5_on_satellite", "titus_rrp", "titus_rr"])
def test_gjm_invariant_to_base_position_and_rotates_with_attitude(robots, name):
    """Eq. 125: J*(q) = blockdiag(R, R) J*_B(theta), independent of the base position."""
    robot = robots[name]
    rng = np.random.default_rng(2)
    arm = random_q(robot, rng)[robot.n_base_q :]
    q0 = robot.configuration(arm=arm)
    G0 = generalized_jacobian(robot, q0, task="pose")
    for _ in range(4):
        q = random_q(robot, rng)
        q[robot.n_base_q :] = arm
        R = robot.base_rotation(q)
        G = generalized_jacobian(robot, q, task="pose")
        if robot.planar:
            expected = G0.copy()
            expected[:2] = R[:2, :2] @ G0[:2]
        else:
            expected = np.vstack([R @ G0[:3], R @ G0[3:]])
        np.testing.assert_allclose(G, expected, atol=1e-12)
        # and pure base translation changes nothing
        q2 = q.copy()
        q2[:2] += rng.normal(size=2)
        np.testing.assert_allclose(generalized_jacobian(robot, q2, task="pose"), G, atol=1e-12)


@pytest.mark.parametrize("name", SPATIAL + PLANAR)
def test_batch_equals_single(robots, name):
    robot = robots[name]
    rng = np.random.default_rng(3)
    Q = random_q(robot, rng, 5)
    for fn in (generalized_jacobian, attitude_controlled_jacobian, base_controlled_jacobian):
        for task in ("position", "pose"):
            B = fn(robot, Q, task=task)
            data = robot.create_data()
            S = np.stack([fn(robot, qi, task=task, data=data) for qi in Q])
            np.testing.assert_allclose(B, S, rtol=0, atol=1e-13)


def test_large_batch_chunks_equal_single(robots):
    """Stacks longer than one chunk of the batch path (CHUNK configurations) give the per-configuration results."""
    from smm_dynamics.jacobians._core import CHUNK

    robot = robots["titus_rrr"]
    rng = np.random.default_rng(30)
    Q = random_q(robot, rng, CHUNK + 37)
    data = robot.create_data()
    for fn in (generalized_jacobian, attitude_controlled_jacobian):
        B = fn(robot, Q, task="pose", data=data)
        assert B.shape[0] == Q.shape[0]
        S = np.stack([fn(robot, qi, task="pose", data=data) for qi in Q[CHUNK - 3 :]])
        np.testing.assert_allclose(B[CHUNK - 3 :], S, atol=1e-13)
    assert generalized_jacobian(robot, Q[:0]).shape == (0, 2, 3)


def test_bad_input_raises(robots):
    robot = robots["ur5_on_satellite"]
    q = robot.neutral()
    with pytest.raises(ShapeError):
        generalized_jacobian(robot, q[:-1])
    with pytest.raises(ShapeError):
        generalized_jacobian(robot, np.zeros((2, 3, robot.nq)))
    with pytest.raises(InvalidParameter):
        generalized_jacobian(robot, q, task="orientation")
    bad = q.copy()
    bad[3:7] = [0.1, 0.0, 0.0, 0.5]
    with pytest.raises(InvalidParameter):
        generalized_jacobian(robot, bad)
    Q = np.stack([q, bad])
    with pytest.raises(SMMError):
        attitude_controlled_jacobian(robot, Q)
    nan = q.copy()
    nan[8] = np.nan
    with pytest.raises(InvalidParameter):
        base_controlled_jacobian(robot, nan)
    planar = robots["titus_rr"]
    qp = planar.neutral()
    qp[2:4] = [2.0, 0.0]
    with pytest.raises(InvalidParameter, match=r"cos/sin pair q\[2:4\] has norm 2"):
        generalized_jacobian(planar, qp)
    # errors in a stack name the offending row, and every error is an SMMError
    with pytest.raises(InvalidParameter, match=r"invalid q\[1\]=.*quaternion q\[3:7\] has norm"):
        generalized_jacobian(robot, Q)
    with pytest.raises(InvalidParameter, match=r"invalid q\[2\]=.*must be finite"):
        generalized_jacobian(robot, np.stack([q, q, nan]))
    for fn in (generalized_jacobian, attitude_controlled_jacobian, base_controlled_jacobian):
        with pytest.raises(InvalidParameter, match="task='wrench'") as info:
            fn(robot, q, task="wrench")
        assert isinstance(info.value, SMMError) and info.value.name == "task"
        with pytest.raises(ShapeError, match=r"must have shape \(13,\)") as info:
            fn(robot, np.zeros(5))
        assert info.value.name == "q" and info.value.got == (5,)
        with pytest.raises(InvalidParameter, match=r"real numbers|numeric array"):
            fn(robot, ["x"] * robot.nq)
        with pytest.raises(InvalidParameter, match=r"real numbers|numeric array"):
            fn(robot, [["x"] * robot.nq] * 2)
    with pytest.raises(InvalidParameter, match=r"real numbers|numeric array"):
        free_floating_velocity(robot, q, ["a"] * robot.n_arm)
    with pytest.raises(InvalidParameter, match="samples"):
        task_priority_normaliser(robot, samples=0)
    with pytest.raises(ShapeError):
        sr_inverse(np.ones(3))


def test_singular_inverse_raises_singular_configuration():
    """Where an inverse is needed, a singular matrix raises SingularConfiguration with q and sigma_min."""
    from smm_dynamics.exceptions import SingularConfiguration
    from smm_dynamics.jacobians._batch import inverse_one, inverse_small, solve_batched

    rng = np.random.default_rng(44)
    Q = rng.normal(size=(3, 5))
    good = np.stack([np.eye(3) * 2.0] * 3)
    bad = good.copy()
    bad[1] = [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]]  # rank 2
    np.testing.assert_allclose(inverse_small(good, Q, "A"), np.stack([np.eye(3) / 2] * 3), atol=1e-15)
    for fn, args in ((inverse_small, (bad, Q)), (solve_batched, (bad, good, Q)), (inverse_one, (bad[1], Q[1]))):
        with pytest.raises(SingularConfiguration, match="locked inertia is singular") as info:
            fn(*args, "locked inertia")
        np.testing.assert_array_equal(info.value.q, Q[1])
        assert info.value.sigma_min < 1e-12 and info.value.what == "locked inertia"
    for k in (1, 2):
        sing = np.zeros((2, k, k))
        sing[0] = np.eye(k)
        with pytest.raises(SingularConfiguration):
            inverse_small(sing, Q[:2], "A")


# --------------------------------------------------------------------------- closed forms


def two_link_urdf(b0, a1, b1, a2, b2, m0, m1, m2):
    """A planar two-link SMM of Fig. 14 with its centres of mass on the joint lines."""

    def link(name, m, a, length):
        izz = m * length**2 / 12
        return (
            f'<link name="{name}"><inertial><origin xyz="{a} 0 0"/><mass value="{m}"/>'
            f'<inertia ixx="{izz / 100}" ixy="0" ixz="0" iyy="{izz}" iyz="0" izz="{izz}"/></inertial></link>'
        )

    def joint(name, parent, child, x, kind="continuous"):
        axis = '<axis xyz="0 0 1"/>' if kind != "fixed" else ""
        return (
            f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{x} 0 0"/>{axis}</joint>'
        )

    return (
        '<robot name="two_link"><link name="base"><inertial><origin xyz="0 0 0"/>'
        f'<mass value="{m0}"/><inertia ixx="8" ixy="0" ixz="0" iyy="8" iyz="0" izz="16"/></inertial></link>'
        + joint("joint1", "base", "link1", b0)
        + link("link1", m1, a1, a1 + b1)
        + joint("joint2", "link1", "link2", a1 + b1)
        + link("link2", m2, a2, a2 + b2)
        + joint("ee_joint", "link2", "ee", a2 + b2, "fixed")
        + '<link name="ee"/></robot>'
    )


def fig14_parameters(robot):
    """b0, a1, b1, a2, b2 [m] and m0, m1, m2 [kg] of Fig. 14, read off the Pinocchio model parameters."""
    model = robot.model
    base, j1, j2 = 1, model.getJointId("joint1"), model.getJointId("joint2")
    ee = model.frames[robot.ee_frame_id]
    assert ee.parentJoint == j2
    c0 = model.inertias[base].lever
    p1 = model.jointPlacements[j1].translation
    c1, p2 = model.inertias[j1].lever, model.jointPlacements[j2].translation
    c2, pe = model.inertias[j2].lever, ee.placement.translation
    # Eq. 168 assumes every centre of mass on the line of its joints (Fig. 14): check, then read lengths
    for vec in (c0, p1 - c0, c1, p2, c2, pe):
        np.testing.assert_allclose(vec[1:], 0.0, atol=1e-15)
    b0 = p1[0] - c0[0]
    a1, b1 = c1[0], p2[0] - c1[0]
    a2, b2 = c2[0], pe[0] - c2[0]
    masses = [model.inertias[i].mass for i in (base, j1, j2)]
    return (b0, a1, b1, a2, b2), masses


def eq_168(lengths, masses, phi, t2, t3):
    """J_bac of Eqs. 168-169 (theta_1 = base angle, theta_2, theta_3 = arm joints, Eqs. 153-155)."""
    b0, a1, b1, a2, b2 = lengths
    m0, m1, m2 = masses
    mT = m0 + m1 + m2
    k1 = m0 * b0 / mT
    k2 = (m0 * a1 + (m0 + m1) * b1) / mT
    k3 = (mT * (a2 + b2) - m2 * a2) / mT
    s1, s12, s123 = np.sin(phi), np.sin(phi + t2), np.sin(phi + t2 + t3)
    c1, c12, c123 = np.cos(phi), np.cos(phi + t2), np.cos(phi + t2 + t3)
    return np.array(
        [
            [-k1 * s1 - k2 * s12 - k3 * s123, -k2 * s12 - k3 * s123, -k3 * s123],
            [k1 * c1 + k2 * c12 + k3 * c123, k2 * c12 + k3 * c123, k3 * c123],
        ]
    )


@pytest.mark.parametrize("variant", ["titus_rr", "asymmetric"])
def test_attitude_controlled_jacobian_matches_eqs_168_169(robots, variant):
    """Eqs. 168-169 with the generalized link lengths k1, k2, k3 from the model's own parameters.

    ``titus_rr`` is Table 1 (links of 1 m with mid-link centres of mass, 100/20/20 kg), where
    a1 = b1 and a2 = b2; the asymmetric variant (different masses, centres of mass off mid-link,
    base CoM-to-joint distance not half a link) tells apart the roles of a_i, b_i and m_i in Eq. 169.
    """
    if variant == "titus_rr":
        robot = robots["titus_rr"]
    else:
        text = two_link_urdf(b0=0.35, a1=0.3, b1=0.9, a2=0.65, b2=0.15, m0=80.0, m1=12.0, m2=7.0)
        robot = load_string(text, root="planar", ee_frame="ee", name="two_link_asymmetric")
    lengths, masses = fig14_parameters(robot)
    if variant == "titus_rr":
        np.testing.assert_allclose(lengths, [0.5] * 5, atol=1e-15)  # Table 1: l_i = 1 m, base 1 m wide
        np.testing.assert_allclose(masses, [100.0, 20.0, 20.0])
    else:
        np.testing.assert_allclose(lengths, [0.35, 0.3, 0.9, 0.65, 0.15], atol=1e-15)
    rng = np.random.default_rng(11)
    for _ in range(10):
        phi, t2, t3 = rng.uniform(-np.pi, np.pi, 3)
        q = robot.configuration(rng.normal(size=2) * 3, phi, [t2, t3])
        expected = eq_168(lengths, masses, phi, t2, t3)
        np.testing.assert_allclose(attitude_controlled_jacobian(robot, q), expected, rtol=0, atol=1e-13)
        # Eqs. 170-171: with the base pinned (no translation) the link lengths replace k1, k2, k3
        J3lk = eq_168(lengths, [1.0, 0.0, 0.0], phi, t2, t3)
        J = base_controlled_jacobian(robot, q)
        np.testing.assert_allclose(J[:, 2:], J3lk, rtol=0, atol=1e-13)


def test_base_controlled_jacobian_is_the_kinematic_jacobian(robots):
    """Eqs. 134-138: J_B v gives the end-effector velocity for any v; planar [J_v J_omega] of Eq. 138."""
    rng = np.random.default_rng(12)
    for name in ("ur5_on_satellite", "titus_rrr"):
        robot = robots[name]
        q = random_q(robot, rng)
        v = rng.normal(size=robot.nv)
        for task in ("position", "pose"):
            J = base_controlled_jacobian(robot, q, task=task)
            np.testing.assert_allclose(J @ v, ee_velocity(robot, q, v, task), atol=1e-12)
    robot = robots["titus_rrr"]
    q = random_q(robot, rng)
    J = base_controlled_jacobian(robot, q, task="pose")
    R2 = robot.base_rotation(q)[:2, :2]
    r_e = smm.ee_pose(robot, q).translation[:2] - q[:2]  # base origin = base CoM
    Jb = J[:, :3].copy()
    Jb[:2, :2] = Jb[:2, :2] @ R2.T  # base velocity in world axes, as in Eq. 138
    np.testing.assert_allclose(Jb, [[1, 0, -r_e[1]], [0, 1, r_e[0]], [0, 0, 1]], atol=1e-12)
    assert np.linalg.matrix_rank(J) == 3


# --------------------------------------------------------------------------- oracle


@pytest.mark.parametrize("name", ["ur5_on_satellite", "panda_on_satellite", "titus_elbow", "titus_rrp", "titus_rp"])
def test_gjm_matches_numpy_per_link_oracle(robots, name):
    robot = robots[name]
    oracle = NumpyGJM(robot)
    rng = np.random.default_rng(13)
    Q = random_q(robot, rng, 6)
    for task in ("position", "pose"):
        G = generalized_jacobian(robot, Q, task=task)
        ref = oracle.gjm_batch(Q, task)
        np.testing.assert_allclose(G, ref, atol=1e-12 * max(1.0, np.abs(ref).max()))
        Jac = attitude_controlled_jacobian(robot, Q, task=task)
        ref = np.stack([oracle.attitude_controlled(q, task) for q in Q])
        np.testing.assert_allclose(Jac, ref, atol=1e-12 * max(1.0, np.abs(ref).max()))


@pytest.mark.parametrize("seed", range(4))
def test_gjm_matches_oracle_on_random_serial_chains(seed):
    rng = np.random.default_rng(100 + seed)
    # random revolute / prismatic joints, axes, mounts and inertias; base CoM off the base frame origin
    robot = load_string(chains.random_chain_urdf(rng, int(rng.integers(2, 8))), ee_frame="ee", name=f"chain{seed}")
    assert {j.type for j in robot.arm_joints} <= {"revolute", "prismatic"}
    oracle = NumpyGJM(robot)
    Q = random_q(robot, rng, 4)
    for task in ("position", "pose"):
        np.testing.assert_allclose(generalized_jacobian(robot, Q, task=task), oracle.gjm_batch(Q, task), atol=1e-11)
        ref = np.stack([oracle.attitude_controlled(q, task) for q in Q])
        np.testing.assert_allclose(attitude_controlled_jacobian(robot, Q, task=task), ref, atol=1e-11)
    # and the defining property: zero momentum motion reproduces it
    th = rng.normal(size=robot.n_arm)
    v = free_floating_velocity(robot, Q[0], th)
    np.testing.assert_allclose(
        generalized_jacobian(robot, Q[0], task="pose") @ th, ee_velocity(robot, Q[0], v, "pose"), atol=1e-11
    )


# --------------------------------------------------------------------------- heavy-base limit


def _scaled_titus_rr(factor: float):
    text = (ROOT / "urdf" / "titus_rr.urdf").read_text()
    base, rest = text.split('<joint name="joint1"', 1)
    base = re.sub(r'mass value="([0-9.]+)"', lambda m: f'mass value="{float(m.group(1)) * factor!r}"', base)
    for key in ("ixx", "iyy", "izz"):
        base = re.sub(rf'{key}="([0-9.]+)"', lambda m, k=key: f'{k}="{float(m.group(1)) * factor!r}"', base)
    return load_string(base + '<joint name="joint1"' + rest, root="planar", ee_frame="ee", name=f"titus_rr_x{factor:g}")


def test_gjm_tends_to_fixed_base_jacobian_as_base_grows():
    rng = np.random.default_rng(14)
    arm = rng.uniform(-np.pi, np.pi, 2)
    errs = []
    for factor in (1.0, 1e2, 1e4, 1e6):
        robot = _scaled_titus_rr(factor)
        q = robot.configuration([0.3, -0.2], 0.4, arm)
        J_fixed = base_controlled_jacobian(robot, q)[:, 3:]
        errs.append(np.abs(generalized_jacobian(robot, q) - J_fixed).max())
    errs = np.array(errs)
    assert errs[0] > 0.05  # the free-floating base matters for the nominal 100 kg base
    # O(1/m0): once the base dominates, each factor 100 on the base shrinks the difference by 100
    assert errs[1] < 0.1 * errs[0]
    np.testing.assert_allclose(errs[2:] / errs[1:-1], 0.01, rtol=0.05)
    assert errs[-1] < 1e-5


def test_gjm_tends_to_fixed_base_jacobian_spatial():
    """Base mass and inertia (a box of fixed size) scaled together: J* - J_theta = O(1/m0), first order."""
    rng = np.random.default_rng(15)
    arm = rng.uniform(-2, 2, 6)
    quat = random_quaternion(rng)
    errs = []
    for mass in (500.0, 5e3, 5e4, 5e5, 5e6):
        robot = smm.mount_arm(smm.model.ArmMount("ur5", position=(0, 0, 0.5)), smm.model.SatelliteBase(mass, size=1.0))
        q = robot.configuration([1.0, 2.0, -1.0], quat, arm)
        J_fixed = base_controlled_jacobian(robot, q, task="pose")[:, 6:]
        errs.append(np.abs(generalized_jacobian(robot, q, task="pose") - J_fixed).max())
    errs = np.array(errs)
    assert errs[0] > 1e-2
    # each factor 10 on the base divides the difference by 10 (order exactly one), ever more precisely
    np.testing.assert_allclose(errs[1:] / errs[:-1], 0.1, rtol=0.03)
    np.testing.assert_allclose(errs[-1] / errs[-2], 0.1, rtol=1e-3)
    assert errs[-1] < 2e-6


# --------------------------------------------------------------------------- free-floating velocity


def random_quaternion(rng):
    x = rng.normal(size=4)
    return x / np.linalg.norm(x)


@pytest.mark.parametrize("name", ["ur5_on_satellite", "panda_on_satellite", "titus_rr", "titus_rrp"])
def test_free_floating_velocity_momentum_and_ee_velocity(robots, name):
    robot = robots[name]
    rng = np.random.default_rng(16)
    Q = random_q(robot, rng, 4)
    TH = rng.normal(size=(4, robot.n_arm))
    V = free_floating_velocity(robot, Q, TH)
    np.testing.assert_array_equal(V[:, robot.n_base_v :], TH)
    for q, th, v in zip(Q, TH, V, strict=True):
        h = smm.momentum(robot, q, v)
        assert np.abs(h.linear).max() < 1e-11 and np.abs(h.angular).max() < 1e-11
        np.testing.assert_allclose(
            ee_velocity(robot, q, v, "pose"), generalized_jacobian(robot, q, task="pose") @ th, atol=1e-11
        )
        np.testing.assert_allclose(free_floating_velocity(robot, q, th), v, atol=1e-14)
    # requested non-zero momentum
    for q, th in zip(Q, TH, strict=True):
        lin = rng.normal(size=3) * 10
        ang = rng.normal(size=3) * 10
        if robot.planar:
            lin[2] = 0.0
            ang[:2] = 0.0
        v = free_floating_velocity(robot, q, th, momentum=Momentum(lin, ang))
        h = smm.momentum(robot, q, v)
        np.testing.assert_allclose(h.linear, lin, atol=1e-10)
        np.testing.assert_allclose(h.angular, ang, atol=1e-10)
        np.testing.assert_array_equal(v[robot.n_base_v :], th)


def test_free_floating_velocity_planar_warns_on_unimposable_components(robots):
    robot = robots["titus_rr"]
    with pytest.warns(UserWarning, match="cannot be imposed"):
        free_floating_velocity(
            robot, robot.neutral(), [0.1, 0.2], momentum=Momentum(np.array([0, 0, 1.0]), np.zeros(3))
        )


def _rk4_step(robot, q, v, tau, dt):
    model = robot.model

    def f(qq, vv):
        return smm.forward_dynamics(robot, qq, vv, tau)

    k1v, k1a = v, f(q, v)
    q2 = pin.integrate(model, q, 0.5 * dt * k1v)
    k2v, k2a = v + 0.5 * dt * k1a, None
    k2a = f(q2, k2v)
    q3 = pin.integrate(model, q, 0.5 * dt * k2v)
    k3v = v + 0.5 * dt * k2a
    k3a = f(q3, k3v)
    q4 = pin.integrate(model, q, dt * k3v)
    k4v = v + dt * k3a
    k4a = f(q4, k4v)
    q_next = pin.integrate(model, q, dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v))
    return q_next, v + dt / 6 * (k1a + 2 * k2a + 2 * k3a + k4a)


@pytest.mark.parametrize("name", ["titus_rr", "ur5_on_satellite"])
def test_simulated_free_floating_motion_matches_gjm_to_first_order(robots, name):
    """Zero momentum, constant joint torques, no base actuation: x(T) - x(0) = J*(q0) (theta(T) - theta(0)) + O(T^2)."""
    robot = robots[name]
    rng = np.random.default_rng(17)
    q0 = random_q(robot, rng)
    th0 = rng.normal(size=robot.n_arm) * 0.5
    tau = np.zeros(robot.nv)
    tau[robot.n_base_v :] = rng.normal(size=robot.n_arm) * 5
    v0 = free_floating_velocity(robot, q0, th0)
    G = generalized_jacobian(robot, q0)
    x0 = smm.ee_pose(robot, q0).translation
    errs, disps = [], []
    for T in (0.04, 0.02, 0.01):
        q, v = q0.copy(), v0.copy()
        steps = 8
        for _ in range(steps):
            q, v = _rk4_step(robot, q, v, tau, T / steps)
        h = smm.momentum(robot, q, v)
        assert np.abs(h.linear).max() < 1e-7 and np.abs(h.angular).max() < 1e-7  # conserved (integrator error)
        dx = (smm.ee_pose(robot, q).translation - x0)[: 2 if robot.planar else 3]
        dth = q[robot.n_base_q :] - q0[robot.n_base_q :]
        errs.append(np.linalg.norm(dx - G @ dth))
        disps.append(np.linalg.norm(dx))
    errs, disps = np.array(errs), np.array(disps)
    assert (errs / disps < 0.05).all()
    # the error is second order: halving T divides it by about 4
    np.testing.assert_allclose(errs[1:] / errs[:-1], 0.25, rtol=0.15)


def test_free_floating_velocity_bad_input(robots):
    robot = robots["titus_rr"]
    with pytest.raises(ShapeError):
        free_floating_velocity(robot, robot.neutral(), [1.0, 2.0, 3.0])
    with pytest.raises(InvalidParameter):
        free_floating_velocity(robot, robot.neutral(), [1.0, np.inf])
    with pytest.raises(ShapeError):
        free_floating_velocity(robot, np.zeros((3, robot.nq + 1)), [1.0, 2.0])
    with pytest.raises(ShapeError):
        free_floating_velocity(robot, robot.neutral(), [1.0, 2.0], momentum=Momentum(np.zeros(2), np.zeros(3)))
    with pytest.raises(ShapeError, match="momentum"):
        free_floating_velocity(robot, robot.neutral(), [1.0, 2.0], momentum=(np.zeros(3), np.zeros(3)))
    with pytest.raises(InvalidParameter, match="momentum"):
        free_floating_velocity(robot, robot.neutral(), [1.0, 2.0], momentum=Momentum(np.zeros(3), [0, 0, np.nan]))
    for bad_lin in ([0, 0, 10**400], ["a", 0, 0], None):  # a raw OverflowError / TypeError before
        with pytest.raises(InvalidParameter, match=r"momentum\.linear"):
            free_floating_velocity(robot, robot.neutral(), [1.0, 2.0], momentum=Momentum(bad_lin, np.zeros(3)))
    # batch size mismatch: theta_dot, momenta
    Q3 = np.tile(robot.neutral(), (3, 1))
    with pytest.raises(ShapeError, match=r"theta_dot.*\(2,\) or \(3, 2\) to go with q of shape \(3, 6\)"):
        free_floating_velocity(robot, Q3, np.zeros((2, 2)))
    with pytest.raises(ShapeError, match="momentum"):
        free_floating_velocity(robot, Q3, np.zeros((3, 2)), momentum=Momentum(np.zeros((2, 3)), np.zeros((2, 3))))
    with pytest.raises(InvalidParameter, match=r"theta_dot\[1\]"):
        free_floating_velocity(robot, Q3, [[0.0, 0.0], [0.0, np.nan], [0.0, 0.0]])
    bad = robot.neutral()
    bad[2:4] = [0.6, 0.6]
    with pytest.raises(InvalidParameter, match="cos/sin pair"):
        free_floating_velocity(robot, np.stack([robot.neutral(), bad]), [1.0, 2.0])
    # per-configuration momenta in a batch
    Q = np.stack([robot.configuration(None, a, [0.3, 0.4]) for a in (0.1, 0.7)])
    lin = np.array([[1.0, 2.0, 0.0], [-1.0, 0.5, 0.0]])
    ang = np.array([[0.0, 0.0, 3.0], [0.0, 0.0, -2.0]])
    V = free_floating_velocity(robot, Q, [[0.1, 0.2], [0.3, -0.1]], momentum=Momentum(lin, ang))
    h = smm.momentum(robot, Q, V)
    np.testing.assert_allclose(h.linear, lin, atol=1e-11)
    np.testing.assert_allclose(h.angular, ang, atol=1e-11)


def test_base_rotations_vectorised(robots):
    from smm_dynamics.momentum import base_rotations

    rng = np.random.default_rng(43)
    for name in ("ur5_on_satellite", "titus_rr"):
        robot = robots[name]
        Q = random_q(robot, rng, 5)
        np.testing.assert_allclose(base_rotations(robot, Q), [robot.base_rotation(q) for q in Q], atol=1e-15)


def _one_pass_cases():
    rng = np.random.default_rng(2026)
    for name in smm.models.names():
        yield name, smm.load(name)
    for seed in range(4):
        urdf = chains.random_chain_urdf(rng, int(rng.integers(2, 8)))
        yield f"chain{seed}", load_string(urdf, ee_frame="ee", name=f"chain{seed}")


def test_centroidal_pass_leaves_com_and_ee_placement_in_data():
    # what the one-pass rho relies on: after computeCentroidalMap + getFrameJacobian, data holds the
    # system CoM and the end-effector placement that centerOfMass / updateFramePlacement compute
    rng = np.random.default_rng(7)
    for name, robot in _one_pass_cases():
        model, fid = robot.model, robot.ee_frame_id
        frame = model.frames[fid]
        d1, d2 = robot.create_data(), robot.create_data()
        for q in random_q(robot, rng, 20):
            pin.computeCentroidalMap(model, d1, q)
            pin.getFrameJacobian(model, d1, fid, pin.LOCAL_WORLD_ALIGNED)
            c = pin.centerOfMass(model, d2, q, False)
            p = pin.updateFramePlacement(model, d2, fid).translation
            np.testing.assert_allclose(d1.com[0], c, atol=1e-13, rtol=0, err_msg=name)
            np.testing.assert_allclose(d1.oMf[fid].translation, p, atol=1e-13, rtol=0, err_msg=name)
            np.testing.assert_allclose((d1.oMi[frame.parentJoint] * frame.placement).translation, p, atol=1e-13)


def test_one_pass_rho_equals_two_pass_rho():
    from smm_dynamics.jacobians._core import CHUNK, generalized_jacobian_with_offsets
    from smm_dynamics.workspace.kinematics import ee_offsets

    rng = np.random.default_rng(11)
    for name, robot in _one_pass_cases():
        Q = random_q(robot, rng, 50)
        for task in ("position", "pose"):
            J, rho = generalized_jacobian_with_offsets(robot, Q, task=task)
            np.testing.assert_array_equal(J, generalized_jacobian(robot, Q, task=task), err_msg=name)
            np.testing.assert_allclose(rho, ee_offsets(robot, Q), atol=1e-12, rtol=0, err_msg=name)
        # a single configuration is a stack of one; a shared work buffer changes nothing
        J1, rho1 = generalized_jacobian_with_offsets(robot, Q[3], data=robot.create_data())
        np.testing.assert_array_equal(J1, generalized_jacobian(robot, Q[3:4]))
        np.testing.assert_allclose(rho1, ee_offsets(robot, Q[3:4]), atol=1e-12, rtol=0)
    robot = smm.load("titus_rr")
    Q = random_q(robot, rng, CHUNK + 7)  # crosses a chunk boundary
    J, rho = generalized_jacobian_with_offsets(robot, Q)
    np.testing.assert_array_equal(J, generalized_jacobian(robot, Q))
    np.testing.assert_allclose(rho, ee_offsets(robot, Q), atol=1e-12, rtol=0)
    J0, rho0 = generalized_jacobian_with_offsets(robot, Q[:0])
    assert J0.shape == (0, 2, robot.n_arm) and rho0.shape == (0, 3)
    with pytest.raises(ShapeError):
        generalized_jacobian_with_offsets(robot, Q[:, :-1])


def test_positions_without_live_views_read_per_configuration(monkeypatch):
    # the fallback when the bindings return copies of data.com[0] / data.oMf[fid].translation
    from smm_dynamics.jacobians import _batch

    robot = smm.load("ur5_on_satellite")
    Q = random_q(robot, np.random.default_rng(5), 30)
    ref = _batch.collect_centroidal(robot, Q, with_positions=True)
    monkeypatch.setattr(_batch, "_live_views", lambda data, fid: (None, None))
    for a, b in zip(_batch.collect_centroidal(robot, Q, with_positions=True), ref, strict=True):
        np.testing.assert_array_equal(a, b)
    A, J = _batch.collect_centroidal(robot, Q)
    np.testing.assert_array_equal(A, ref[0])
    np.testing.assert_array_equal(J, ref[1])


# --------------------------------------------------------------------------- ee_frame= and the multi-task form


def _body_frames(robot):
    """Names of the BODY frames on moving arm links (any frame the model has may be an end effector)."""
    return [f.name for f in robot.model.frames if f.type == pin.FrameType.BODY and f.parentJoint >= 2]


def _frame_velocity_fd(robot, q, v, name, h=1e-6):
    """World-axes linear and angular velocity of frame ``name`` by central differences of its placement."""
    fid = robot.model.getFrameId(name)
    d = robot.create_data()

    def pose(x):
        pin.framesForwardKinematics(robot.model, d, x)
        return d.oMf[fid].copy()

    qp, qm = pin.integrate(robot.model, q, h * v), pin.integrate(robot.model, q, -h * v)
    Mp, Mm = pose(qp), pose(qm)
    lin = (Mp.translation - Mm.translation) / (2 * h)
    ang = pin.log3(Mp.rotation @ Mm.rotation.T) / (2 * h)
    return np.r_[lin, ang]


@pytest.mark.parametrize("name", ["ur5_on_satellite", "panda_on_satellite", "titus_rrr"])
def test_any_frame_gjm_against_finite_differences(robots, name):
    """GJM of an intermediate link frame: J* theta_dot is the velocity of that frame under the zero-momentum motion."""
    robot = robots[name]
    rng = np.random.default_rng(50)
    frames = _body_frames(robot)
    assert len(frames) >= 2
    for frame in (frames[1], frames[len(frames) // 2], robot.ee_frame):
        q = random_q(robot, rng)
        th = rng.normal(size=robot.n_arm)
        v = free_floating_velocity(robot, q, th)
        np.testing.assert_allclose(np.concatenate(smm.momentum(robot, q, v)), 0, atol=1e-10)
        x = _frame_velocity_fd(robot, q, v, frame)
        rows = [0, 1, 5] if robot.planar else list(range(6))
        np.testing.assert_allclose(
            generalized_jacobian(robot, q, task="pose", ee_frame=frame) @ th, x[rows], atol=1e-7, err_msg=frame
        )
        np.testing.assert_allclose(
            base_controlled_jacobian(robot, q, task="pose", ee_frame=frame) @ v, x[rows], atol=1e-7, err_msg=frame
        )
        k = 1 if robot.planar else 3
        rates = np.r_[v[robot.n_base_v - k : robot.n_base_v], th]
        va = smm.jacobians.reduced._attitude_controlled_velocity(robot, q[None], rates[None])[0]
        np.testing.assert_allclose(smm.momentum(robot, q, va).linear[: 2 if robot.planar else 3], 0, atol=1e-10)
        np.testing.assert_allclose(
            attitude_controlled_jacobian(robot, q, task="pose", ee_frame=frame) @ rates,
            _frame_velocity_fd(robot, q, va, frame)[rows],
            atol=1e-7,
            err_msg=frame,
        )


@pytest.mark.parametrize("name", ["ur5_on_satellite", "titus_rr"])
def test_multi_frame_rows_stack_the_single_frame_forms(robots, name):
    robot = robots[name]
    rng = np.random.default_rng(51)
    frames = [robot.ee_frame, *_body_frames(robot)[:2]]
    Q = random_q(robot, rng, 7)
    for fn in (generalized_jacobian, attitude_controlled_jacobian, base_controlled_jacobian):
        for task in ("position", "pose"):
            one = [fn(robot, Q, task=task, ee_frame=f) for f in frames]
            stacked = fn(robot, Q, task=task, ee_frame=frames)
            np.testing.assert_allclose(stacked, np.concatenate(one, axis=1), rtol=0, atol=1e-13)
            single = fn(robot, Q[2], task=task, ee_frame=tuple(frames))
            np.testing.assert_allclose(single, stacked[2], rtol=0, atol=1e-13)
            # the default is the model's end effector, by name or as a one-element list
            np.testing.assert_array_equal(fn(robot, Q, task=task), one[0])
            np.testing.assert_array_equal(fn(robot, Q, task=task, ee_frame=[robot.ee_frame]), one[0])
            np.testing.assert_array_equal(
                fn(robot, Q[1], task=task, ee_frame=robot.ee_frame), fn(robot, Q[1], task=task)
            )
    tp = smm.jacobians.task_priority(robot, Q, ee_frame=frames, normaliser=1.0)
    np.testing.assert_allclose(tp.J1, attitude_controlled_jacobian(robot, Q, ee_frame=frames), atol=1e-13)
    s = smm.singularity.dynamic_singularity_measure(robot, Q, ee_frame=frames[1])
    np.testing.assert_allclose(
        s, np.linalg.svd(generalized_jacobian(robot, Q, ee_frame=frames[1]), compute_uv=False)[:, -1]
    )


def test_bad_ee_frame_is_named(robots):
    from smm_dynamics.exceptions import UnknownFrame

    robot = robots["ur5_on_satellite"]
    q = robot.neutral()
    for fn in (generalized_jacobian, attitude_controlled_jacobian, base_controlled_jacobian):
        with pytest.raises(UnknownFrame, match="no_such_frame"):
            fn(robot, q, ee_frame="no_such_frame")
        with pytest.raises(UnknownFrame):
            fn(robot, np.stack([q, q]), ee_frame=[robot.ee_frame, "no_such_frame"])
        for bad in (5, [], [3], {"a": 1}, b"ee"):
            with pytest.raises(InvalidParameter, match="ee_frame"):
                fn(robot, q, ee_frame=bad)


def test_small_inverses_never_overflow():
    """Entries of 1e300 or 1e-200 (the OverflowError of the hardening issue): exact inverses or named errors."""
    from smm_dynamics.exceptions import NonFiniteValue, SingularConfiguration
    from smm_dynamics.jacobians._batch import inverse_one, inverse_small

    rng = np.random.default_rng(45)
    R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    base = R @ np.diag([1.0, 2.0, 3.0])
    q = np.zeros(5)
    for scale in (1e300, 1e-200, 1e100, 1.0, 1e-95):
        for k in (1, 2, 3):
            A = base[:k, :k] + np.eye(k) * 4.0 if k < 3 else base
            A = A * scale
            ref = np.linalg.inv(A / scale) / scale
            got = inverse_one(A, q, "A")
            np.testing.assert_allclose(got, ref, rtol=1e-12, atol=0)
            np.testing.assert_allclose(
                inverse_small(np.stack([A, A]), np.stack([q, q]), "A")[1], ref, rtol=1e-12, atol=0
            )
    for bad in (np.inf, np.nan):
        A = base.copy()
        A[1, 2] = bad
        with pytest.raises(NonFiniteValue):
            inverse_one(A, q, "A")
        with pytest.raises(NonFiniteValue):
            inverse_small(np.stack([base, A]), np.stack([q, q]), "A")
    with pytest.raises(SingularConfiguration):
        inverse_one(np.zeros((3, 3)), q, "A")
    with pytest.raises(SingularConfiguration):
        inverse_one(np.diag([1e300, 1e300, 1e-300]), q, "A")  # relative rank loss at any scale
