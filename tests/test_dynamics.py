"""Mass matrix, energy, momenta and forward/inverse dynamics against closed forms and identities."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from chains import random_chain_urdf
from conftest import random_state

import smm_dynamics as smm
from smm_dynamics.exceptions import InvalidParameter, ShapeError
from smm_dynamics.model import load_string

SPATIAL = ["titus_elbow", "ur5_on_satellite", "panda_on_satellite"]
PLANAR = ["titus_rr", "titus_rrr", "titus_rp", "titus_rrp"]


@pytest.fixture(scope="module")
def chains(tmp_path_factory):
    """Random serial chains as free-flyers, and one mounted on a box base at a random pose."""
    rng = np.random.default_rng(42)
    out = [load_string(random_chain_urdf(rng, n), ee_frame="ee") for n in (1, 3, 5, 6)]
    path = tmp_path_factory.mktemp("chains") / "arm.urdf"
    path.write_text(random_chain_urdf(rng, 4))
    out.append(
        smm.mount_arm(
            smm.model.ArmMount(
                path, position=rng.uniform(-0.5, 0.5, 3), rpy=rng.uniform(-np.pi, np.pi, 3), ee_frame="ee"
            ),
            smm.model.SatelliteBase(300.0, size=(1.2, 0.8, 0.6)),
        )
    )
    return out


def all_robots(models, chains):
    return [models[n] for n in SPATIAL + PLANAR] + list(chains)


# --------------------------------------------------------------------------- Appendix C


def appendix_c_mass_matrix(phi: float, t1: float, t2: float) -> np.ndarray:
    """Titus 1998, Appendix C, planar two-link SMM, layout [x_dot, y_dot, omega, theta1_dot, theta2_dot]."""
    m0, m1, m2, a0, a1, a2, I0, I1, I2 = 100, 20, 20, 0.5, 1.0, 1.0, 16.67, 1.733, 1.733
    s0, c0 = np.sin(phi), np.cos(phi)
    s01, c01 = np.sin(phi + t1), np.cos(phi + t1)
    s012, c012 = np.sin(phi + t1 + t2), np.cos(phi + t1 + t2)
    c1, c2, c12 = np.cos(t1), np.cos(t2), np.cos(t1 + t2)
    E = np.zeros((5, 5))
    E[0, 0] = m0 + m1 + m2
    E[0, 2] = -a0 * m1 * s0 - a0 * m2 * s0 - (a1 * m1 * s01) / 2 - a1 * m2 * s01 - (a2 * m2 * s012) / 2
    E[0, 3] = -(a1 * m1 * s01 + 2 * a1 * m2 * s01 + a2 * m2 * s012) / 2
    E[0, 4] = -(a2 * m2 * s012) / 2
    E[1, 1] = m0 + m1 + m2
    E[1, 2] = a0 * m1 * c0 + a0 * m2 * c0 + (a1 * m1 * c01) / 2 + a1 * m2 * c01 + (a2 * m2 * c012) / 2
    E[1, 3] = (a1 * m1 * c01) / 2 + a1 * m2 * c01 + (a2 * m2 * c012) / 2
    E[1, 4] = (a2 * m2 * c012) / 2
    E[2, 2] = (
        I0 + I1 + I2 + (a1**2 * m1) / 4 + a0**2 * m1 + a1**2 * m2 + (a2**2 * m2) / 4 + a0**2 * m2
        + a1 * a0 * m1 * c1 + 2 * a1 * a0 * m2 * c1 + a1 * a2 * m2 * c2 + a2 * a0 * m2 * c12
    )  # fmt: skip
    E[2, 3] = (
        I1 + I2 + (a1**2 * m1) / 4 + a1**2 * m2 + (a2**2 * m2) / 4 + (a1 * a0 * m1 * c1) / 2
        + a1 * a0 * m2 * c1 + a1 * a2 * m2 * c2 + (a2 * a0 * m2 * c12) / 2
    )  # fmt: skip
    E[2, 4] = I2 + (a2**2 * m2) / 4 + (a1 * a2 * m2 * c2) / 2 + (a2 * a0 * m2 * c12) / 2
    E[3, 3] = I1 + I2 + (a1**2 * m1) / 4 + a1**2 * m2 + (a2**2 * m2) / 4 + a1 * a2 * m2 * c2
    E[3, 4] = I2 + (a2**2 * m2) / 4 + (a1 * a2 * m2 * c2) / 2
    E[4, 4] = I2 + (a2**2 * m2) / 4
    return np.triu(E) + np.triu(E, 1).T


def test_titus_rr_mass_matrix_equals_appendix_c(models):
    robot = models["titus_rr"]
    rng = np.random.default_rng(1)
    for _ in range(20):
        phi, t1, t2 = rng.uniform(-np.pi, np.pi, 3)
        q = robot.configuration(rng.normal(size=2) * 3, phi, [t1, t2])
        M_seed = smm.conventions.layout_mass_matrix(robot, q, smm.mass_matrix(robot, q), "seed")
        np.testing.assert_allclose(M_seed, appendix_c_mass_matrix(phi, t1, t2), atol=1e-9, rtol=0)


# --------------------------------------------------------------------------- identities


def test_mass_matrix_symmetric_positive_definite(models, chains):
    rng = np.random.default_rng(2)
    for robot in all_robots(models, chains):
        for _ in range(3):
            q, _ = random_state(robot, rng)
            M = smm.mass_matrix(robot, q)
            assert M.shape == (robot.nv, robot.nv)
            np.testing.assert_allclose(M, M.T, atol=1e-12 * np.abs(M).max())
            assert np.linalg.eigvalsh(M).min() > 0, robot.name


def _link_kinematics(robot, q):
    """World CoM position, rotation and spatial inertia data of every moving body (no Pinocchio dynamics)."""
    data = robot.create_data()
    pin.forwardKinematics(robot.model, data, q)
    out = []
    for jid in range(1, robot.model.njoints):
        inertia = robot.model.inertias[jid]
        oMi = data.oMi[jid]
        out.append((oMi.act(inertia.lever), oMi.rotation.copy(), inertia.mass, inertia.inertia.copy()))
    return out


def kinetic_energy_by_bodies(robot, q, v, h=1e-6):
    """Sum over bodies of 1/2 m |v_c|^2 + 1/2 w' I w, velocities by central differences of poses."""
    qp = pin.integrate(robot.model, q, v * h)
    qm = pin.integrate(robot.model, q, -v * h)
    T = 0.0
    for (cp, Rp, m, Ic), (cm, Rm, _, _), (_, R, _, _) in zip(
        _link_kinematics(robot, qp), _link_kinematics(robot, qm), _link_kinematics(robot, q), strict=True
    ):
        vc = (cp - cm) / (2 * h)
        w = pin.log3(Rp @ Rm.T) / (2 * h)  # world axes
        T += 0.5 * m * vc @ vc + 0.5 * w @ (R @ Ic @ R.T) @ w
    return T


def test_kinetic_energy_equals_sum_over_bodies(models, chains):
    rng = np.random.default_rng(3)
    for robot in all_robots(models, chains):
        q, v = random_state(robot, rng)
        T = smm.kinetic_energy(robot, q, v)
        assert T == pytest.approx(0.5 * v @ smm.mass_matrix(robot, q) @ v, rel=1e-12)
        assert T == pytest.approx(kinetic_energy_by_bodies(robot, q, v), rel=1e-7), robot.name


def _skew(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def momentum_matrices_eq_102_110(robot, q, h=1e-6):
    """P and H of Titus 1998, Eqs. 101-110 by per-link summation, link Jacobians by finite differences.

    Velocity layout of Titus 1998: [v_0 (base CoM, inertial axes), omega_0 (base axes), theta_dot].
    r_0^i: link i CoM relative to the base CoM, base axes; J_pi, J_ai: its linear and angular
    Jacobians with respect to theta relative to the base, base axes.
    """
    nb = robot.n_base_q

    def links_in_base(theta):
        qq = q.copy()
        qq[nb:] = theta
        data = robot.create_data()
        pin.forwardKinematics(robot.model, data, qq)
        oMb = data.oMi[1]
        c0 = robot.model.inertias[1].lever
        out = []
        for jid in range(2, robot.model.njoints):
            bMi = oMb.actInv(data.oMi[jid])
            inertia = robot.model.inertias[jid]
            out.append((bMi.act(inertia.lever) - c0, bMi.rotation.copy(), inertia.mass, inertia.inertia.copy()))
        return out

    theta = q[nb:].copy()
    base_links = links_in_base(theta)
    n = len(theta)
    Jp = [np.zeros((3, n)) for _ in base_links]
    Ja = [np.zeros((3, n)) for _ in base_links]
    for k in range(n):
        e = np.zeros(n)
        e[k] = h
        plus, minus = links_in_base(theta + e), links_in_base(theta - e)
        for i, ((rp, Rp, _, _), (rm, Rm, _, _)) in enumerate(zip(plus, minus, strict=True)):
            Jp[i][:, k] = (rp - rm) / (2 * h)
            Ja[i][:, k] = pin.log3(Rp @ Rm.T) / (2 * h)
    R = robot.base_rotation(q)
    mT = robot.total_mass
    I0 = robot.model.inertias[1].inertia
    Pv = mT * np.eye(3)
    Pw = -R @ sum(m * _skew(r) for r, _, m, _ in base_links)
    Pt = R @ sum(m * Jp[i] for i, (_, _, m, _) in enumerate(base_links))
    Hv = sum(m * _skew(r) for r, _, m, _ in base_links) @ R.T
    Hw = I0 + sum(Ri @ Ii @ Ri.T - m * _skew(r) @ _skew(r) for r, Ri, m, Ii in base_links)
    Ht = sum(Ri @ Ii @ Ri.T @ Ja[i] + m * _skew(r) @ Jp[i] for i, (r, Ri, m, Ii) in enumerate(base_links))
    return np.hstack([Pv, Pw, Pt]), np.hstack([Hv, Hw, Ht])


@pytest.mark.parametrize("name", ["titus_elbow", "ur5_on_satellite"])
def test_momentum_matrices_equal_mass_matrix_blocks_eq_111(models, name):
    robot = models[name]
    rng = np.random.default_rng(4)
    q, _ = random_state(robot, rng)
    P, H = momentum_matrices_eq_102_110(robot, q)
    M_seed = smm.conventions.layout_mass_matrix(robot, q, smm.mass_matrix(robot, q), "seed")
    np.testing.assert_allclose(M_seed[:3], P, atol=1e-6 * np.abs(P).max())
    np.testing.assert_allclose(M_seed[3:6], H, atol=1e-6 * np.abs(H).max())


def test_momentum_matrices_on_random_chain(chains):
    robot = chains[2]
    rng = np.random.default_rng(5)
    q, _ = random_state(robot, rng)
    P, H = momentum_matrices_eq_102_110(robot, q)
    M_seed = smm.conventions.layout_mass_matrix(robot, q, smm.mass_matrix(robot, q), "seed")
    np.testing.assert_allclose(M_seed[:3], P, atol=1e-6 * np.abs(P).max())
    np.testing.assert_allclose(M_seed[3:6], H, atol=1e-6 * np.abs(H).max())


def test_momentum_is_seed_momentum(models):
    """smm.momentum: linear = P u; angular about the system CoM = R h_0 - (r_com - r_0) x p (Eq. 106)."""
    robot = models["titus_elbow"]
    rng = np.random.default_rng(6)
    q, v = random_state(robot, rng)
    M = smm.mass_matrix(robot, q)
    u = smm.conventions.to_layout_velocity(robot, q, v, "seed")
    Ms = smm.conventions.layout_mass_matrix(robot, q, M, "seed")
    p, h0_B = Ms[:3] @ u, Ms[3:6] @ u
    mom = smm.momentum(robot, q, v)
    np.testing.assert_allclose(mom.linear, p, atol=1e-9)
    r0 = q[:3] + robot.base_rotation(q) @ robot.model.inertias[1].lever
    expected = robot.base_rotation(q) @ h0_B - np.cross(smm.com(robot, q) - r0, p)
    np.testing.assert_allclose(mom.angular, expected, atol=1e-9)


def test_inverse_and_forward_dynamics_invert_each_other(models, chains):
    rng = np.random.default_rng(7)
    for robot in all_robots(models, chains):
        q, v = random_state(robot, rng)
        tau = rng.normal(size=robot.nv)
        w = rng.normal(size=6)
        for wrench in (None, w):
            a = smm.forward_dynamics(robot, q, v, tau, wrench)
            np.testing.assert_allclose(smm.inverse_dynamics(robot, q, v, a, wrench), tau, atol=1e-8)
        # M a + c = tau (no wrench)
        a = smm.forward_dynamics(robot, q, v, tau)
        lhs = smm.mass_matrix(robot, q) @ a + smm.nonlinear_effects(robot, q, v)
        np.testing.assert_allclose(lhs, tau, atol=1e-8)


def rk4_step(robot, q, v, tau, wrench, h):
    """One RK4 step of the forward dynamics on the configuration manifold (step h may be negative)."""

    def f(qq, vv):
        return smm.forward_dynamics(robot, qq, vv, tau, wrench)

    k1v, k1a = v, f(q, v)
    q2 = pin.integrate(robot.model, q, 0.5 * h * k1v)
    k2v, k2a = v + 0.5 * h * k1a, None
    k2a = f(q2, k2v)
    q3 = pin.integrate(robot.model, q, 0.5 * h * k2v)
    k3v = v + 0.5 * h * k2a
    k3a = f(q3, k3v)
    q4 = pin.integrate(robot.model, q, h * k3v)
    k4v = v + h * k3a
    k4a = f(q4, k4v)
    q_next = pin.integrate(robot.model, q, h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v))
    return q_next, v + h / 6 * (k1a + 2 * k2a + 2 * k3a + k4a)


def _momentum_rate(robot, q, v, tau, wrench, h=1e-3):
    """d/dt of the momentum along the forward dynamics, central difference of two RK4 steps."""
    (qp, vp), (qm, vm) = (rk4_step(robot, q, v, tau, wrench, s) for s in (h, -h))
    mp, mm = smm.momentum(robot, qp, vp), smm.momentum(robot, qm, vm)
    return (mp.linear - mm.linear) / (2 * h), (mp.angular - mm.angular) / (2 * h)


def test_momentum_conserved_without_external_wrench(models, chains):
    rng = np.random.default_rng(8)
    for robot in all_robots(models, chains):
        q, v = random_state(robot, rng, scale=0.5)
        tau = np.zeros(robot.nv)
        tau[robot.n_base_v :] = rng.normal(size=robot.n_arm) * 10  # internal arm torques only
        dp, dL = _momentum_rate(robot, q, v, tau, None)
        scale = 1 + np.abs(tau).max()
        assert np.abs(dp).max() < 1e-5 * scale, robot.name
        assert np.abs(dL).max() < 1e-5 * scale, robot.name


def test_momentum_rate_equals_base_wrench(models, chains):
    rng = np.random.default_rng(9)
    for robot in [models["titus_elbow"], models["ur5_on_satellite"], *chains]:
        q, v = random_state(robot, rng, scale=0.5)
        tau = np.zeros(robot.nv)
        tau[6:] = rng.normal(size=robot.n_arm)
        w = rng.normal(size=6) * 5
        dp, dL = _momentum_rate(robot, q, v, tau, w)
        R = robot.base_rotation(q)
        f_W, t_W = R @ w[:3], R @ w[3:]
        np.testing.assert_allclose(dp, f_W, atol=1e-5)
        # torque about the system CoM of a wrench applied at the base frame origin
        np.testing.assert_allclose(dL, t_W + np.cross(q[:3] - smm.com(robot, q), f_W), atol=1e-5)


def test_planar_base_wrench_in_plane(models):
    robot = models["titus_rr"]
    rng = np.random.default_rng(10)
    q, v = random_state(robot, rng, scale=0.5)
    w = np.array([3.0, -2.0, 0.0, 0.0, 0.0, 1.5])
    dp, dL = _momentum_rate(robot, q, v, np.zeros(robot.nv), w)
    R = robot.base_rotation(q)
    np.testing.assert_allclose(dp, R @ w[:3], atol=1e-5)
    np.testing.assert_allclose(dL, R @ w[3:] + np.cross(np.r_[q[:2], 0] - smm.com(robot, q), R @ w[:3]), atol=1e-5)


def test_batch_equals_single(models):
    robot = models["ur5_on_satellite"]
    rng = np.random.default_rng(11)
    states = [random_state(robot, rng) for _ in range(4)]
    Q = np.stack([s[0] for s in states])
    V = np.stack([s[1] for s in states])
    tau = rng.normal(size=(4, robot.nv))
    np.testing.assert_allclose(smm.mass_matrix(robot, Q), [smm.mass_matrix(robot, q) for q in Q])
    np.testing.assert_allclose(
        smm.forward_dynamics(robot, Q, V, tau),
        [smm.forward_dynamics(robot, q, v, t) for q, v, t in zip(Q, V, tau, strict=True)],
    )
    mom = smm.momentum(robot, Q, V)
    assert mom.linear.shape == (4, 3)
    np.testing.assert_allclose(mom.angular[2], smm.momentum(robot, Q[2], V[2]).angular)
    np.testing.assert_allclose(
        smm.kinetic_energy(robot, Q, V), [smm.kinetic_energy(robot, q, v) for q, v in zip(Q, V, strict=True)]
    )
    assert smm.ee_pose(robot, Q).shape == (4, 4, 4)
    np.testing.assert_allclose(smm.ee_pose(robot, Q)[1], smm.ee_pose(robot, Q[1]).homogeneous)


def test_bad_state_inputs(models):
    robot = models["titus_elbow"]
    q = robot.neutral()
    with pytest.raises(ShapeError, match="'q'"):
        smm.mass_matrix(robot, q[:-1])
    bad = q.copy()
    bad[6] = 2.0
    with pytest.raises(InvalidParameter, match="quaternion"):
        smm.mass_matrix(robot, bad)
    bad = q.copy()
    bad[8] = np.nan
    with pytest.raises(InvalidParameter, match="finite"):
        smm.mass_matrix(robot, bad)
    with pytest.raises(ShapeError, match="'v'"):
        smm.nonlinear_effects(robot, q, np.zeros(3))
    with pytest.raises(ShapeError, match="base_wrench"):
        smm.forward_dynamics(robot, q, np.zeros(robot.nv), np.zeros(robot.nv), np.zeros(3))
    with pytest.raises(InvalidParameter, match="cos/sin"):
        smm.mass_matrix(models["titus_rr"], np.array([0, 0, 1.0, 1.0, 0, 0]))


def test_non_finite_velocity_or_effort_is_named(models):
    robot = models["ur5_on_satellite"]
    q = robot.neutral()
    v, tau = np.zeros(robot.nv), np.zeros(robot.nv)
    for name, args in (("v", (np.r_[np.nan, v[1:]], tau)), ("tau", (v, np.r_[tau[:-1], np.inf]))):
        with pytest.raises(InvalidParameter, match=f"invalid {name}="):
            smm.forward_dynamics(robot, q, *args)
    with pytest.raises(InvalidParameter, match="invalid a="):
        smm.inverse_dynamics(robot, q, v, np.full(robot.nv, np.nan))
    with pytest.raises(InvalidParameter, match="invalid v="):
        smm.momentum(robot, q, np.full(robot.nv, np.inf))


# --------------------------------------------------------------------------- batches on Pinocchio's parallel kernels


def _batch_states(robot, rng, n):
    states = [random_state(robot, rng) for _ in range(n)]
    Q = np.stack([s[0] for s in states])
    V = np.stack([s[1] for s in states])
    return Q, V, rng.normal(size=(n, robot.nv)), rng.normal(size=(n, 6))


def _close(a, b, what):
    """Equal to 1e-12 relative to the largest entry (the parallel ABA runs Pinocchio's WORLD convention)."""
    scale = max(1.0, float(np.abs(b).max()))
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * scale, err_msg=what)


@pytest.mark.parametrize("name", ["ur5_on_satellite", "panda_on_satellite", "titus_rr", "titus_rrp"])
def test_parallel_batches_equal_the_plain_loop(models, name):
    """forward/inverse dynamics and nonlinear effects of a stack equal the single calls, any thread count."""
    robot = models[name]
    Q, V, T, W = _batch_states(robot, np.random.default_rng(12), 37)
    loop_fd = np.stack([smm.forward_dynamics(robot, *x) for x in zip(Q, V, T, strict=True)])
    loop_fdw = np.stack([smm.forward_dynamics(robot, *x) for x in zip(Q, V, T, W, strict=True)])
    loop_id = np.stack([smm.inverse_dynamics(robot, *x) for x in zip(Q, V, T, W, strict=True)])
    loop_c = np.stack([smm.nonlinear_effects(robot, q, v) for q, v in zip(Q, V, strict=True)])
    loop_M = np.stack([smm.mass_matrix(robot, q) for q in Q])
    for threads in (1, 2, 3):
        _close(smm.forward_dynamics(robot, Q, V, T, threads=threads), loop_fd, f"fd {threads}")
        _close(smm.forward_dynamics(robot, Q, V, T, W, threads=threads), loop_fdw, f"fd wrench {threads}")
        _close(smm.inverse_dynamics(robot, Q, V, T, W, threads=threads), loop_id, f"id {threads}")
        _close(smm.nonlinear_effects(robot, Q, V, threads=threads), loop_c, f"c {threads}")
    np.testing.assert_array_equal(smm.mass_matrix(robot, Q), loop_M)
    # the parallel ABA is Pinocchio's WORLD-convention ABA, bit for bit
    d = robot.create_data()
    world = np.stack([pin.aba(robot.model, d, *x, pin.Convention.WORLD) for x in zip(Q, V, T, strict=True)])
    np.testing.assert_array_equal(smm.forward_dynamics(robot, Q, V, T, threads=2), world)
    # broadcast rows and empty stacks
    _close(
        smm.forward_dynamics(robot, Q, V[0], T[0]),
        np.stack([smm.forward_dynamics(robot, q, V[0], T[0]) for q in Q]),
        "bc",
    )
    assert smm.forward_dynamics(robot, Q[:0], V[:0], T[:0]).shape == (0, robot.nv)
    assert smm.mass_matrix(robot, Q[:0]).shape == (0, robot.nv, robot.nv)


@pytest.mark.parametrize("name", ["ur5_on_satellite", "titus_rr"])
def test_base_wrench_as_generalized_force_equals_fext(models, name):
    """The base wrench enters as J_B^T w_B on the root rows: equal to Pinocchio's fext on the base body."""
    robot = models[name]
    Q, V, T, W = _batch_states(robot, np.random.default_rng(13), 10)
    d = robot.create_data()
    for q, v, t, w in zip(Q, V, T, W, strict=True):
        fext = smm.dynamics.base_wrench_forces(robot, w)
        _close(smm.forward_dynamics(robot, q, v, t, w), pin.aba(robot.model, d, q, v, t, fext), "aba")
        _close(smm.inverse_dynamics(robot, q, v, t, w), pin.rnea(robot.model, d, q, v, t, fext), "rnea")


def test_batch_errors_are_named(models):
    robot = models["ur5_on_satellite"]
    Q, V, T, W = _batch_states(robot, np.random.default_rng(14), 6)
    V[3, 2] = np.nan
    with pytest.raises(InvalidParameter, match=r"invalid v\[3\]="):
        smm.forward_dynamics(robot, Q, V, T)
    Q[4, 4] = 3.0
    with pytest.raises(InvalidParameter, match=r"q\[4\].*quaternion"):
        smm.inverse_dynamics(robot, Q, V, T)
    Q[4], V[3] = Q[0], V[0]
    with pytest.raises(ShapeError, match="tau"):
        smm.forward_dynamics(robot, Q, V, T[:5])
    W[1, 0] = np.inf
    with pytest.raises(InvalidParameter, match=r"base_wrench\[1\]"):
        smm.forward_dynamics(robot, Q, V, T, W)
    for bad in (0, -1, True, 1.5, "2", 10**6, None):
        with pytest.raises(InvalidParameter, match="threads"):
            smm.forward_dynamics(robot, Q, V, T, threads=bad)
        with pytest.raises(InvalidParameter, match="threads"):
            smm.inverse_dynamics(robot, Q[0], V[0], T[0], threads=bad)
        with pytest.raises(InvalidParameter, match="threads"):
            smm.forward_dynamics(robot, Q[0], V[0], T[0], threads=bad)
        with pytest.raises(InvalidParameter, match="threads"):
            smm.nonlinear_effects(robot, Q[0], V[0], threads=bad)
    assert np.array_equal(
        smm.forward_dynamics(robot, Q, V, T, threads=np.int64(2)), smm.forward_dynamics(robot, Q, V, T)
    )
    ragged = [list(Q[0]), list(Q[1][:-1])]
    for fn in (smm.mass_matrix, smm.com):
        with pytest.raises(InvalidParameter, match="not a numeric array"):
            fn(robot, ragged)
    with pytest.raises(InvalidParameter, match="not a numeric array"):
        smm.forward_dynamics(robot, ragged, V[:2], T[:2])
    with pytest.raises(InvalidParameter, match="real numbers"):
        smm.mass_matrix(robot, np.array([str(x) for x in Q[0]]))


def test_memory_budget_refuses_before_work(models, monkeypatch):
    from smm_dynamics.exceptions import BatchTooLarge

    robot = models["ur5_on_satellite"]
    Q, V, T, _ = _batch_states(robot, np.random.default_rng(15), 100)
    nbytes = 100 * robot.nv * robot.nv * 8
    try:
        smm.dynamics.set_memory_budget(nbytes - 1)
        with pytest.raises(BatchTooLarge, match="100 configurations") as info:
            smm.mass_matrix(robot, Q)
        assert info.value.estimate == nbytes and info.value.budget == nbytes - 1
        for call in (
            lambda: smm.forward_dynamics(robot, Q, V, T),
            lambda: smm.generalized_jacobian(robot, Q),
            lambda: smm.free_floating_velocity(robot, Q, V[:, 6:]),
            lambda: smm.kinetic_energy(robot, Q, V),
        ):
            smm.dynamics.set_memory_budget(1000)
            with pytest.raises(BatchTooLarge):
                call()
        smm.dynamics.set_memory_budget(nbytes)
        assert smm.mass_matrix(robot, Q).shape == (100, robot.nv, robot.nv)
    finally:
        smm.dynamics.set_memory_budget(None)
    assert smm.dynamics.memory_budget() == 4 * 2**30
    monkeypatch.setenv("SMM_MEMORY_BUDGET", "5000")
    assert smm.dynamics.memory_budget() == 5000
    with pytest.raises(BatchTooLarge):
        smm.mass_matrix(robot, Q)
    for bad in ("", "-3", "1e9", "١٠٠٠", "0"):
        monkeypatch.setenv("SMM_MEMORY_BUDGET", bad)
        with pytest.raises(InvalidParameter, match="SMM_MEMORY_BUDGET"):
            smm.dynamics.memory_budget()
    for bad in (0, -1, 1.5, True, "1"):
        with pytest.raises(InvalidParameter, match="nbytes"):
            smm.dynamics.set_memory_budget(bad)
    # a 2e7-row batch is refused at once, before allocating anything
    monkeypatch.delenv("SMM_MEMORY_BUDGET")
    huge = np.broadcast_to(robot.neutral(), (20_000_000, robot.nq))
    with pytest.raises(BatchTooLarge, match="20000000 configurations"):
        smm.mass_matrix(robot, huge)


# --------------------------------------------------------------------------- fast paths keep every refusal

#: Single calls whose arm coordinates (and v, tau, a) are checked through the finiteness of the result.
FAST = {
    "forward_dynamics": lambda r, q, v, x, w: smm.forward_dynamics(r, q, v, x),
    "forward_dynamics+w": lambda r, q, v, x, w: smm.forward_dynamics(r, q, v, x, w),
    "inverse_dynamics": lambda r, q, v, x, w: smm.inverse_dynamics(r, q, v, x),
    "inverse_dynamics+w": lambda r, q, v, x, w: smm.inverse_dynamics(r, q, v, x, w),
    "nonlinear_effects": lambda r, q, v, x, w: smm.nonlinear_effects(r, q, v),
    "kinetic_energy": lambda r, q, v, x, w: smm.kinetic_energy(r, q, v),
    "momentum": lambda r, q, v, x, w: smm.momentum(r, q, v),
    "mass_matrix": lambda r, q, v, x, w: smm.mass_matrix(r, q),
}
#: The arguments each call reads, in the order the error names them (the third is tau or a).
READS = {
    "forward_dynamics": ("q", "v", "tau"),
    "forward_dynamics+w": ("q", "v", "tau", "base_wrench"),
    "inverse_dynamics": ("q", "v", "a"),
    "inverse_dynamics+w": ("q", "v", "a", "base_wrench"),
    "nonlinear_effects": ("q", "v"),
    "kinetic_energy": ("q", "v"),
    "momentum": ("q", "v"),
    "mass_matrix": ("q",),
}


def _exact_error(robot, arg, x):
    """The error of the exact checks (check_q / as_vector) for argument ``arg`` = ``x``."""
    from smm_dynamics._checks import as_vector, check_q

    with pytest.raises(InvalidParameter) as exc:
        check_q(robot, x) if arg == "q" else as_vector(x, x.shape[0], arg)
    return str(exc.value)


@pytest.mark.parametrize("call", sorted(FAST))
def test_every_non_finite_entry_is_refused_by_name(models, chains, call):
    """NaN, inf or -inf at any position of any argument: the named error of the exact check, for every model.

    The fast paths leave the arm coordinates of ``q`` (and ``v``, ``tau``, ``a``, the wrench) to the
    finiteness of Pinocchio's result; this is the test that each one propagates there.
    """
    fn = FAST[call]
    for robot in [models[n] for n in smm.models.names()] + list(chains):
        rng = np.random.default_rng(7)
        q, v = random_state(robot, rng)
        good = {"q": q, "v": v, "tau": rng.normal(size=robot.nv), "base_wrench": rng.normal(size=6)}
        good["a"] = good["tau"]
        for arg in READS[call]:
            for i in range(good[arg].shape[0]):
                for bad in (np.nan, np.inf, -np.inf):
                    args = dict(good)
                    args[arg] = good[arg].copy()
                    args[arg][i] = bad
                    third = args["a"] if call.startswith("inverse") else args["tau"]
                    with pytest.raises(InvalidParameter) as exc:
                        fn(robot, args["q"], args["v"], third, args["base_wrench"])
                    assert exc.value.name == arg, (call, robot.name, arg, i, bad)
                    assert str(exc.value) == _exact_error(robot, arg, args[arg]), (call, robot.name, arg, i, bad)


@pytest.mark.parametrize("call", sorted(FAST))
def test_non_unit_attitude_is_refused_after_fast_paths(models, call):
    """A base quaternion (or cos/sin pair) off unit norm by 2e-6 is refused, by 5e-7 accepted, as by check_q."""
    fn = FAST[call]
    for name in ("ur5_on_satellite", "titus_rrp"):
        robot = models[name]
        q, v = random_state(robot, np.random.default_rng(1))
        att = slice(2, 4) if robot.planar else slice(3, 7)
        for scale, refused in ((1 + 2e-6, True), (1 - 2e-6, True), (1 + 5e-7, False), (0.0, True)):
            qs = q.copy()
            qs[att] *= scale
            if refused:
                with pytest.raises(InvalidParameter, match=r"base attitude .* has norm") as exc:
                    fn(robot, qs, v, v, np.zeros(6))
                assert str(exc.value) == _exact_error(robot, "q", qs)
            else:
                fn(robot, qs, v, v, np.zeros(6))


def test_false_alarm_of_the_base_test_is_cleared(models):
    """A finite base position whose sum overflows (3 x 1e308) passes: ABA and RNEA do not read it."""
    robot = models["ur5_on_satellite"]
    q, v = random_state(robot, np.random.default_rng(2))
    far = q.copy()
    far[:3] = 1e308
    tau = np.arange(robot.nv, dtype=float)
    np.testing.assert_array_equal(smm.forward_dynamics(robot, far, v, tau), smm.forward_dynamics(robot, q, v, tau))
    np.testing.assert_array_equal(smm.inverse_dynamics(robot, far, v, tau), smm.inverse_dynamics(robot, q, v, tau))


@pytest.mark.parametrize("name", ["titus_rp", "ur5_on_satellite"])
def test_non_finite_wrench_component_the_model_does_not_read_is_refused(models, name):
    """A planar root carries fz, tau_x, tau_y by its constraint: NaN there is still an error, single and batch."""
    robot = models[name]
    q, v = random_state(robot, np.random.default_rng(4))
    Q, V = np.stack([q, q]), np.stack([v, v])
    for i in range(6):
        w = np.zeros(6)
        w[i] = np.nan
        W = np.zeros((2, 6))
        W[1, i] = np.inf
        for fn in (smm.forward_dynamics, smm.inverse_dynamics):
            with pytest.raises(InvalidParameter, match=r"invalid base_wrench=\["):
                fn(robot, q, v, v, w)
            with pytest.raises(InvalidParameter, match=r"invalid base_wrench\[1\]="):
                fn(robot, Q, V, V, W)


def test_strided_and_read_only_configurations_equal_contiguous(models):
    """A strided view or a read-only q (the fast base test reads the buffer) gives the contiguous result."""
    for name in ("ur5_on_satellite", "titus_rrp"):
        robot = models[name]
        q, v = random_state(robot, np.random.default_rng(5))
        strided = np.repeat(q, 2)[::2]
        assert not strided.flags.c_contiguous
        frozen = q.copy()
        frozen.flags.writeable = False
        for qq in (strided, frozen):
            np.testing.assert_array_equal(smm.forward_dynamics(robot, qq, v, v), smm.forward_dynamics(robot, q, v, v))
            np.testing.assert_array_equal(
                np.concatenate(smm.momentum(robot, qq, v)), np.concatenate(smm.momentum(robot, q, v))
            )
        bad = np.repeat(q, 2)[::2]
        bad[-1] = np.nan
        with pytest.raises(InvalidParameter, match="invalid q="):
            smm.inverse_dynamics(robot, bad, v, v)
        bad = np.repeat(q, 2)[::2]
        bad[2] = np.inf  # base position (planar: the cos of the attitude)
        with pytest.raises(InvalidParameter, match=r"invalid q=.*must be finite"):
            smm.kinetic_energy(robot, bad, v)
