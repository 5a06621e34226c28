"""Antonello et al. (Antonello, Valverde, Tsiotras): bundled model vs Tables 1-3 and the lemniscate scenarios."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import smm_dynamics as smm
from smm_dynamics import scenarios
from smm_dynamics.actuators import antonello_thrusters
from smm_dynamics.cmg.steering.base import SteeringState
from smm_dynamics.cmg.vscmg import VSCMGCluster
from smm_dynamics.exceptions import InvalidParameter
from smm_dynamics.scenarios.antonello import MODES

ROBOT = smm.load("antonello2019_smm")
ROBOT_JETS = antonello_thrusters()

# Table 3: mass [kg], principal inertia [kg m^2], centre of mass in the link frame [m]
TABLE3 = [
    (16.89, (5.29, 4.99, 0.32), (0, 0, -0.9)),
    (6.59, (0.03, 1.89, 1.87), (0.394, 0, 0)),
    (2.71, (0.06, 0.78, 0.78), (0.413, 0, 0)),
    (0.59, (11.5e-3, 4.07e-3, 7.54e-3), (0, 0.096, 0.049)),
    (0.29, (1.41e-3, 1.31e-3, 1.67e-4), (0.0045, 0.153, 0.045)),
    (0.17, (1.21e-3, 1.18e-3, 3.51e-5), (0, 0, 0.081)),
]
# Table 3 DH rows (a, d, alpha, theta_0), read as Craig's modified convention (a_{i-1}, d_i, alpha_{i-1})
DH = [
    (0, 0, 0, 0),
    (0, 0, math.pi / 2, 0),
    (0.842, 0, 0, 0),
    (0.849, -0.163, -math.pi / 2, 0),
    (0, 0, -math.pi / 2, -math.pi / 2),
    (0, 0, -math.pi / 2, 0),
]
MOUNT = np.array([0.0, 0.0, 2.2])  # frame {0} above the base CoM: 0.4 m face + 1.8 m column of link 1


def _rx(a: float) -> np.ndarray:
    return pin.rpy.rpyToMatrix(a, 0, 0)


def _rz(a: float) -> np.ndarray:
    return pin.rpy.rpyToMatrix(0, 0, a)


def test_model_matches_tables_1_and_3() -> None:
    m = ROBOT.model
    assert ROBOT.n_arm == 6 and ROBOT.root == "free-flyer"
    base = ROBOT.base_inertia
    assert base.mass == pytest.approx(120.0)
    np.testing.assert_allclose(base.inertia, np.diag([12.2, 13.0, 16.3]), atol=1e-12)
    np.testing.assert_allclose(base.lever, 0.0, atol=1e-15)  # base frame origin at the base CoM
    assert ROBOT.total_mass == pytest.approx(120.0 + sum(r[0] for r in TABLE3))
    for j, (mass, inertia, com) in enumerate(TABLE3, start=2):
        assert m.inertias[j].mass == pytest.approx(mass)
        np.testing.assert_allclose(m.inertias[j].lever, com, atol=1e-12)
        np.testing.assert_allclose(m.inertias[j].inertia, np.diag(inertia), atol=1e-12)


def test_joint_frames_follow_modified_dh() -> None:
    rng = np.random.default_rng(0)
    data = ROBOT.create_data()
    for _ in range(3):
        th = rng.uniform(-np.pi, np.pi, 6)
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        q = ROBOT.configuration(base_position=rng.normal(size=3), base_orientation=quat, arm=th)
        pin.forwardKinematics(ROBOT.model, data, q)
        T = data.oMi[1].homogeneous @ np.block([[np.eye(3), MOUNT[:, None]], [np.zeros((1, 3)), 1]])
        for i, (a, d, alpha, th0) in enumerate(DH):
            A = np.eye(4)
            A[:3, :3] = _rx(alpha) @ _rz(th[i] + th0)
            A[:3, 3] = [a, 0, 0]
            A[:3, 3] += _rx(alpha) @ np.array([0, 0, d])
            T = T @ A
            np.testing.assert_allclose(data.oMi[i + 2].homogeneous, T, atol=1e-12)


def test_vscmg_cluster_of_table_2() -> None:
    c = ROBOT.cmg
    assert isinstance(c, VSCMGCluster) and c.n == 4
    np.testing.assert_allclose(c.wheel_speed, 2500 * math.pi / 30)
    np.testing.assert_allclose(c.wheel_spin_inertia, 0.042)
    np.testing.assert_allclose(c.assembly_inertia[0], 0.042 + 0.093)
    np.testing.assert_allclose(c.assembly_inertia[1], 0.024 + 0.054)
    # spin axes at 54 deg from body z at gamma = 0 (Sec. VII)
    np.testing.assert_allclose(np.degrees(np.arccos(c.spin_axes(np.zeros(4))[2])), 54.0, atol=1e-9)
    assert np.linalg.matrix_rank(c.spin_axes(np.zeros(4))) == 3  # RW mode spans all three axes


@pytest.fixture(scope="module")
def runs() -> dict[str, scenarios.Result]:
    """Three of the six modes over one full loop (12.6 s simulated), online IK (the default)."""
    return {m: scenarios.run(f"antonello2019-lemniscate-{m}") for m in ("uncontrolled", "vscmg", "thrusters")}


@pytest.fixture(scope="module")
def offline() -> dict[str, scenarios.Result]:
    """The same loop with the joint reference solved offline for the nominal base pose (``ik=offline``)."""
    return {m: scenarios.run(f"antonello2019-lemniscate-{m}", ik="offline") for m in ("uncontrolled", "vscmg")}


def test_registry_has_every_mode() -> None:
    names = scenarios.names()
    assert all(f"antonello2019-lemniscate-{m}" in names for m in MODES)
    assert scenarios.parameters("antonello2019-lemniscate-rw")["mode"] == "rw"


def test_joint_error_obeys_the_computed_torque_dynamics(offline: dict[str, scenarios.Result]) -> None:
    """Start on the curve at rest: e(0) = 0, e_dot(0) = theta_d_dot(0): e(t) = e_dot0 t exp(-omega t).

    Offline reference (a fixed function of time). The controls are held over each 5 ms step, a
    perturbation of relative size ~ omega dt = 0.02; we allow twice that of the peak. The base
    actuation does not enter (exact coupled CT)."""
    for mode, r in offline.items():
        p = r.parameters["scenario"]
        t, e, thd = r.t, r["joint_error"], r["theta_d"]
        dt, w = t[1] - t[0], p["arm_bandwidth"]
        ed0 = (-3 * thd[0] + 4 * thd[1] - thd[2]) / (2 * dt)
        exact = ed0 * t[:, None] * np.exp(-w * t[:, None])
        peak = np.abs(ed0) / (w * math.e)
        assert np.all(np.abs(e - exact).max(axis=0) <= 2 * w * dt * peak + 1e-6), mode
        assert r.metrics["joint_error_max_after_transient_rad"] < 1e-3


def test_thrusters_keep_station_and_track(runs: dict[str, scenarios.Result]) -> None:
    r = runs["thrusters"]
    # Antonello et al., Sec. VII: with PWM firing the base centre of mass stays within +-1 cm
    assert r.metrics["base_position_error_max_m"] < 0.01
    assert r.metrics["base_attitude_error_max_deg"] < 0.5
    assert set(np.unique(r["thrust"]).tolist()) <= {0.0, 5.0}  # on/off jets at 5 N
    # online IK (theta_d for the actual base pose): the end-effector error is J_m e to first order,
    # |x_ee - x_d| <= sigma_max(J_p) |e| (5 % for the second-order term)
    data = ROBOT.create_data()
    for k in range(0, r.t.size, 25):
        q = r["q"][k]
        pin.computeJointJacobians(ROBOT.model, data, q)
        pin.framesForwardKinematics(ROBOT.model, data, q)
        J = pin.getFrameJacobian(ROBOT.model, data, ROBOT.ee_frame_id, pin.LOCAL_WORLD_ALIGNED)[:3, 6:]
        err = np.linalg.norm(r["ee_position"][k] - r["ee_desired"][k])
        assert err <= 1.05 * np.linalg.norm(J, 2) * np.linalg.norm(r["joint_error"][k]) + 1e-9
    assert r.metrics["ee_error_max_after_transient_m"] < 0.0015


def test_modes_compare_as_in_the_seed(runs: dict[str, scenarios.Result], offline: dict[str, scenarios.Result]) -> None:
    un, vs, th = runs["uncontrolled"], runs["vscmg"], runs["thrusters"]
    # attitude control by the wheels: more than ten times less base rotation than free floating
    assert vs.metrics["base_attitude_error_max_deg"] < 0.1 * un.metrics["base_attitude_error_max_deg"]
    # offline reference: the uncontrolled base loses the inertial tracking (Fig. 5); thrusters restore it
    assert (
        offline["uncontrolled"].metrics["ee_error_max_after_transient_m"]
        > 5 * th.metrics["ee_error_max_after_transient_m"]
    )
    # wheels give torque only: linear momentum, hence the system centre of mass, is conserved
    com = np.array([smm.com(ROBOT, q) for q in vs["q"][::50]])
    assert np.abs(com - com[0]).max() < 1e-6
    # ... so the base translates (Antonello et al.'s residual motion), unlike with thrusters
    assert vs.metrics["base_position_error_max_m"] > 5 * th.metrics["base_position_error_max_m"]
    # gimbal rates saturate at 25 deg/s at most
    assert vs.metrics["peak_gimbal_rate_rad_s"] <= math.radians(25.0) + 1e-12


def test_plots_and_parameter_checks(runs: dict[str, scenarios.Result], tmp_path) -> None:
    from smm_dynamics.exceptions import InvalidParameter
    from smm_dynamics.viz.plots_antonello import plot_antonello

    th = plot_antonello(runs["thrusters"], tmp_path / "th")
    vs = plot_antonello(runs["vscmg"], tmp_path / "vs")
    assert [p.name for p in th] == ["joints.png", "base.png", "tracking.png", "thrusters.png"]
    assert len(vs) == 3  # no jets fired
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in th + vs)
    with pytest.raises(InvalidParameter):
        scenarios.run("antonello2019-lemniscate-rw", origin=[1.0, 2.0])
    with pytest.raises(InvalidParameter):
        scenarios.run("antonello2019-lemniscate-rw", mode="jets")
    with pytest.raises(InvalidParameter):
        scenarios.run("antonello2019-lemniscate-rw", k_rate=-1.0)
    for bad in ({"ik": "sideways"}, {"curve": "spiral"}, {"alpha": -1.0}, {"alpha": 0.0, "beta": 0.0}, {"r": "abc"}):
        with pytest.raises(InvalidParameter):
            scenarios.run("antonello2019-lemniscate-vscmg", **bad)


def test_cli_takes_bare_words(capsys) -> None:
    """``--set ik=offline curve=lemniscate`` (bare words are strings; a bad word is refused by name)."""
    import json

    from smm_dynamics.cli import main

    argv = ["scenario", "antonello2019-lemniscate-vscmg", "--set", "ik=offline", "--set", "curve=lemniscate"]
    assert main([*argv, "--set", "duration=0.5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["wheel_speed_change_max_rpm"] > 0
    assert main([*argv, "--set", "ik=sideways", "--set", "duration=0.5"]) != 0
    assert "ik" in capsys.readouterr().err


@pytest.mark.parametrize("mode", ["rw", "cmg", "vscmg-thrusters"])
def test_wheel_modes_realise_the_commanded_torque(mode: str) -> None:
    """Eq. 56: unsaturated commands realise exactly tau_c; RW mode never gimbals, CMG mode never spins up.

    The commanded rates realise the command (Eq. 52, ``steering_torque``); the torque the plant
    applies (``base_wrench``) also carries the gimbal-acceleration reaction and uses the servoed
    rates, so it equals the command only without gimballing (RW mode)."""
    r = scenarios.run(f"antonello2019-lemniscate-{mode}", duration=2.0)
    p = r.parameters["scenario"]
    gd, od = r["gamma_dot_c"], r["wheel_acceleration"]
    free = (np.abs(gd).max(axis=1) < p["max_gimbal_rate"] - 1e-9) & (
        np.abs(od).max(axis=1) < p["max_wheel_acceleration"] - 1e-9
    )
    assert free.mean() > 0.5
    np.testing.assert_allclose(r["steering_torque"][free], r["base_command"][free, 3:], atol=1e-9)
    jets = np.array([ROBOT_JETS.wrench(s)[3:] for s in r["thrust"]])
    applied = r["base_wrench"][:, 3:] - jets
    if mode == "rw":
        np.testing.assert_allclose(applied[free], r["base_command"][free, 3:], atol=1e-9)
    else:  # after the first steps the servo lag and reaction are about 1 % of the command
        err = np.linalg.norm(applied - r["steering_torque"], axis=1)[20:]
        assert np.median(err) < 0.03 * np.median(np.linalg.norm(r["steering_torque"][20:], axis=1))
    if mode == "rw":
        assert np.all(gd == 0.0) and np.ptp(r["wheel_speed"]) > 1.0
    if mode == "cmg":
        assert np.all(od == 0.0) and np.ptp(r["wheel_speed"]) == 0.0
    if mode == "vscmg-thrusters":
        assert r.metrics["base_position_error_max_m"] < 0.01 and r.metrics["total_impulse_Ns"] > 0


def _momentum(r: scenarios.Result) -> tuple[np.ndarray, np.ndarray]:
    """Total linear and angular momentum (about the system CoM, world axes) along a saved run."""
    data = ROBOT.create_data()
    P, L = [], []
    for q, v, g, gd, om in zip(r["q"], r["v"], r["gamma"], r["gamma_dot"], r["wheel_speed"], strict=True):
        hg = pin.computeCentroidalMomentum(ROBOT.model, data, q, v)
        P.append(hg.linear.copy())
        L.append(hg.angular + ROBOT.base_rotation(q) @ ROBOT.cmg.device_momentum(g, gd, om))
    return np.array(P), np.array(L)


def _check_conserved(r: scenarios.Result) -> None:
    P, L = _momentum(r)
    stored = np.linalg.norm(ROBOT.cmg.device_momentum(r["gamma"][0], r["gamma_dot"][0], r["wheel_speed"][0]))
    assert stored == pytest.approx(25.85, abs=0.01)  # four wheels at 2500 rpm
    assert np.abs(L - L[0]).max() <= 1e-6 * stored
    assert np.abs(P - P[0]).max() <= 1e-6 * stored


def test_momentum_is_conserved_free_floating_and_with_wheels(
    runs: dict[str, scenarios.Result], offline: dict[str, scenarios.Result]
) -> None:
    """No external force: arm + base + spinning wheels conserve p and L over the whole loop.

    Before the coupled plant the uncontrolled run drifted by 0.99 N m s (idle wheels uncoupled)
    and the VSCMG run by 0.079 N m s (wrench held over the step, Euler device states)."""
    for mode in ("uncontrolled", "vscmg"):
        _check_conserved(runs[mode])
        _check_conserved(offline[mode])
    # the idle wheels' gyroscopic coupling turns the free base more than without it (3.84 deg)
    assert offline["uncontrolled"].metrics["base_attitude_error_max_deg"] == pytest.approx(5.30, abs=0.01)


@pytest.mark.parametrize("mode", ["rw", "cmg"])
def test_momentum_is_conserved_in_rw_and_cmg_modes(mode: str) -> None:
    _check_conserved(scenarios.run(f"antonello2019-lemniscate-{mode}", duration=3.0))


def test_online_ik_tracks_relative_to_the_actual_base(
    runs: dict[str, scenarios.Result], offline: dict[str, scenarios.Result]
) -> None:
    """Eq. 45 read online: offline, the VSCMG-only end-effector error is the base drift (13 mm);
    solved for the actual base pose every step it falls to the arm's own lag (about 1 mm)."""
    off = offline["vscmg"].metrics
    assert off["ee_error_max_after_transient_m"] == pytest.approx(off["base_position_error_max_m"], rel=0.03)
    assert off["ee_error_max_after_transient_m"] > 0.012
    for r in runs.values():
        assert r.metrics["ee_error_max_after_transient_m"] < 0.0015, r.name
        assert r.metrics["ee_velocity_error_max_after_transient_m_s"] < 0.005, r.name
    assert offline["uncontrolled"].metrics["ee_error_max_after_transient_m"] > 0.15  # 173 mm


def test_online_reference_is_ik_and_its_derivatives() -> None:
    """theta_d reaches the target with the base where it is; theta_d' moves the EE at x_d' (FD, O(h^2))."""
    from smm_dynamics.scenarios.antonello import online_reference

    rng = np.random.default_rng(3)
    q = ROBOT.configuration(base_position=[0.5, 0.5, 0.5], arm=[0.1, 0.6, -1.1, 0.2, 0.3, 0.1])
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.05, -0.03, 0.08)).coeffs()
    v = np.concatenate([rng.normal(scale=0.02, size=6), np.zeros(6)])
    data = ROBOT.create_data()
    pin.framesForwardKinematics(ROBOT.model, data, q)
    M = data.oMf[ROBOT.ee_frame_id]
    x_d, R_d = M.translation + np.array([0.01, -0.02, 0.005]), M.rotation.copy()
    xd_d = np.array([0.03, -0.05, 0.02])
    th, thd, _ = online_reference(ROBOT, data, q, v, np.zeros(6), q[7:], (x_d, xd_d, np.zeros(3), R_d))
    qd = q.copy()
    qd[7:] = th
    pin.framesForwardKinematics(ROBOT.model, data, qd)
    np.testing.assert_allclose(data.oMf[ROBOT.ee_frame_id].translation, x_d, atol=1e-10)
    np.testing.assert_allclose(data.oMf[ROBOT.ee_frame_id].rotation, R_d, atol=1e-10)
    for h in (1e-4, -1e-4):
        pin.framesForwardKinematics(ROBOT.model, data, pin.integrate(ROBOT.model, qd, h * np.concatenate([v[:6], thd])))
        np.testing.assert_allclose(data.oMf[ROBOT.ee_frame_id].translation, x_d + h * xd_d, atol=1e-8)


def test_vscmg_weights_are_the_limit_normalised_least_squares() -> None:
    """Default W = diag(gamma_dot_max^2, Omega_dot_max^2): x = G^+ tau minimises the squared commands
    as fractions of their Table 2 limits (a cross-check against lstsq on the scaled problem)."""
    from smm_dynamics.cmg.steering.weighted_vscmg import WeightedVSCMG
    from smm_dynamics.scenarios.antonello import BASE, vscmg_weights

    alpha, beta = vscmg_weights(BASE)
    assert alpha == pytest.approx(math.radians(25.0) ** 2) and beta == pytest.approx((700 * math.pi / 30) ** 2)
    c = ROBOT.cmg
    gamma, om, w = np.array([0.1, -0.2, 0.3, 0.05]), c.wheel_speed, np.array([0.01, -0.02, 0.03])
    tau = np.array([0.8, -0.5, 1.2])
    gd, od, _ = WeightedVSCMG("vscmg", alpha, beta).step(c, gamma, tau, 0.0, SteeringState(omega=w, wheel_speed=om))
    C, D, _ = c.control_matrices(gamma, om, w)
    S = np.concatenate([np.full(4, math.sqrt(alpha)), np.full(4, math.sqrt(beta))])
    y = np.linalg.lstsq(np.hstack([C, D]) * S, tau, rcond=None)[0]  # min |y| s.t. G S y = tau
    np.testing.assert_allclose(np.concatenate([gd, od]), S * y, rtol=1e-9, atol=1e-12)


def test_weighted_vscmg_solve_on_given_matrices_equals_step() -> None:
    """``law.solve(C, D, tau)`` (the scenario's path, ``control_matrices`` computed once) is ``law.step``
    exactly, solves ``G x = tau`` and refuses a bad reference or mismatched matrices by name."""
    from smm_dynamics.cmg.steering.weighted_vscmg import WeightedVSCMG
    from smm_dynamics.exceptions import ShapeError

    c = ROBOT.cmg
    gamma, om, w = np.array([0.1, -0.2, 0.3, 0.05]), c.wheel_speed * 1.1, np.array([0.01, -0.02, 0.03])
    tau = np.array([0.8, -0.5, 1.2])
    law = WeightedVSCMG("vscmg", 2.0, 0.5)
    C, D, _ = c.control_matrices(gamma, om, w)
    a = law.step(c, gamma, tau, 0.0, SteeringState(omega=w, wheel_speed=om))
    b = law.solve(C, D, tau)
    assert np.array_equal(a.rates, b.rates) and np.array_equal(a.wheel_acceleration, b.wheel_acceleration)
    np.testing.assert_allclose(C @ b.rates + D @ b.wheel_acceleration, tau, atol=1e-12)
    with pytest.raises(InvalidParameter, match="tau_ref"):
        law.solve(C, D, np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ShapeError, match="C"):
        law.solve(C[:, :3], D, tau)


def test_solve_square_is_lapack_solve_and_names_a_singular_matrix() -> None:
    """``solve_square`` (dgesv) equals ``np.linalg.solve`` to rounding and raises SingularConfiguration."""
    from smm_dynamics.control.computed_torque import solve_square
    from smm_dynamics.exceptions import SingularConfiguration

    rng = np.random.default_rng(3)
    A, b = rng.normal(size=(6, 6)), rng.normal(size=6)
    x = solve_square(A, b, "A")
    np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(A @ x, b, atol=1e-12)
    with pytest.raises(SingularConfiguration, match="J_m"):
        solve_square(np.ones((3, 3)), np.ones(3), "J_m")


def test_vscmg_mode_uses_the_wheels(runs: dict[str, scenarios.Result]) -> None:
    """With the limit-normalised weights the wheels take part (alpha = beta = 1: < 0.01 rpm, share 1e-5)."""
    m = runs["vscmg"].metrics
    assert m["wheel_speed_change_max_rpm"] > 100.0  # 132 rpm of 4000 max
    assert 0.3 < m["wheel_torque_share"] < 0.5  # 0.40 of |tau| from D Omega_dot
    old = scenarios.run("antonello2019-lemniscate-vscmg", alpha=1.0, beta=1.0, duration=3.0).metrics
    assert old["wheel_speed_change_max_rpm"] < 0.01 and old["wheel_torque_share"] < 1e-3
    cmg = scenarios.run("antonello2019-lemniscate-cmg", duration=3.0).metrics
    rw = scenarios.run("antonello2019-lemniscate-rw", duration=3.0).metrics
    assert cmg["wheel_torque_share"] == 0.0 and rw["wheel_torque_share"] == 1.0


def test_both_curves() -> None:
    """The circle as printed, and the lemniscate of Gerono: implicit equation, derivatives (FD), tracking."""
    from smm_dynamics.scenarios.antonello import BASE, lemniscate

    t = np.linspace(0.0, 4 * math.pi, 401)
    for curve in ("circle", "lemniscate"):
        p = {**BASE, "curve": curve}
        pos, vel, acc = lemniscate(t, p)
        h = 1e-5
        np.testing.assert_allclose((lemniscate(t + h, p)[0] - lemniscate(t - h, p)[0]) / (2 * h), vel, atol=1e-8)
        np.testing.assert_allclose((lemniscate(t + h, p)[1] - lemniscate(t - h, p)[1]) / (2 * h), acc, atol=1e-8)
        X, Y = pos[:, 0] - 1.25 - 0.25, pos[:, 1] - 0.5
        if curve == "circle":
            np.testing.assert_allclose(X**2 + Y**2, 0.25**2, atol=1e-14)
        else:
            np.testing.assert_allclose(X**4, 0.25**2 * (X**2 - Y**2), atol=1e-14)
            assert np.ptp(pos[:, 1]) == pytest.approx(0.25, abs=1e-4)  # y in +-r/2
    r = scenarios.run("antonello2019-lemniscate-vscmg", curve="lemniscate")
    assert r.metrics["ee_error_max_after_transient_m"] < 0.002
    _check_conserved(r)


def test_device_plots(runs: dict[str, scenarios.Result], tmp_path) -> None:
    """Gimbal, wheel, velocity-error and 3-D path figures: non-trivial PNGs; bad input is refused."""
    from smm_dynamics.exceptions import InvalidParameter
    from smm_dynamics.viz.plots_antonello_devices import plot_devices

    paths = plot_devices(runs["vscmg"], tmp_path / "dev")
    assert [p.name for p in paths] == ["gimbals.png", "wheels.png", "velocity_error.png", "path3d.png"]
    for p in paths:
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000, p.name
        assert int.from_bytes(data[16:20], "big") > 500  # width [px]
    with pytest.raises(InvalidParameter):
        plot_devices(scenarios.Result(np.zeros(2), {}, kind="cmg_satellite"), tmp_path / "x")


def test_station_keeping_limit_cycle_appears_with_delays_and_matches_the_closed_form() -> None:
    """Delayed Schmitt trigger on the SMM's principal axes: a limit cycle per axis, as the rigid-axis closed form."""
    from smm_dynamics.actuators import rigid_axis_limit_cycle

    r = scenarios.run("antonello2019-station-keeping")
    m = r.metrics
    p = r.parameters["scenario"]
    for i in range(3):  # the closed form from the measured alpha_i = U_i / J_i
        c = rigid_axis_limit_cycle(m["alpha_rad_s2"][i], p["lead"], p["on_threshold"], p["off_threshold"],
                                   p["on_delay"], p["off_delay"])  # fmt: skip
        assert c is not None and abs(1e3 * c.amplitude - m["closed_amplitude_mrad"][i]) < 1e-9
        assert m["firings_last_10s"][i] >= 2  # still cycling at the end
    # the two slow axes (alpha dt / omega_1 = 6 %, 5 %): amplitude and period within 2 %, centred
    for i in (1, 2):
        assert abs(m["amplitude_mrad"][i] / m["closed_amplitude_mrad"][i] - 1) < 0.02
        assert abs(m["period_s"][i] / m["closed_period_s"][i] - 1) < 0.02
        assert abs(m["offset_mrad"][i]) < 0.2
    # the fast axis (alpha dt / omega_1 = 8 %: each switching moves by up to one 5 ms step): within 10 %,
    # on a cycle shifted by about 1 mrad (the sampled trigger's asymmetric cycle)
    assert abs(m["amplitude_mrad"][0] / m["closed_amplitude_mrad"][0] - 1) < 0.10
    assert abs(m["period_s"][0] / m["closed_period_s"][0] - 1) < 0.10
    # couples are force-free: linear momentum constant, the centre of mass moves uniformly
    assert m["com_deviation_m"] < 1e-9 and m["linear_momentum_drift_Ns"] < 1e-9
    assert m["joint_error_max_rad"] < 1e-5  # the arm is held (one rigid body)


def test_station_keeping_without_delays_or_hysteresis_has_no_cycle() -> None:
    r = scenarios.run("antonello2019-station-keeping", on_delay=0.0, off_delay=0.0, off_threshold=0.01)
    m = r.metrics
    assert m["firings_last_10s"] == [0, 0, 0]
    late = r.t >= r.t[-1] - 10.0
    assert np.abs(r["attitude_error"][late]).max() <= 0.01 + 1e-9  # at rest inside the dead zone
    assert np.all(np.isnan(m["closed_amplitude_mrad"]))


def test_station_keeping_figures(tmp_path: Path) -> None:
    r = scenarios.run("antonello2019-station-keeping", duration=3.0)
    paths = r.plot(tmp_path)
    assert sorted(p.name for p in paths) == ["limit_cycle.png", "thrusters.png"]
    assert all(p.stat().st_size > 1000 for p in paths)


def test_wheel_friction_decays_unpowered_wheels_as_the_closed_form_and_keeps_momentum() -> None:
    """``--set wheel_viscous=... wheel_coulomb=...``: the idle wheels of the uncontrolled run decay as
    ``Omega(t) = (Omega_0 + c/b) exp(-b t / I) - c/b`` (outside the stiction band); friction is internal,
    so the total momentum stays constant; the default (Antonello et al. print no friction) is zero."""
    b, c = 2e-3, 5e-3  # [N m s/rad], [N m]
    r = scenarios.run("antonello2019-lemniscate-uncontrolled", duration=3.0, wheel_viscous=b, wheel_coulomb=c)
    I_ws = ROBOT.cmg.wheel_spin_inertia
    w0 = ROBOT.cmg.wheel_speed
    exact = (w0 + c / b) * np.exp(-b * r.t[:, None] / I_ws) - c / b
    np.testing.assert_allclose(r["wheel_speed"], exact, rtol=1e-10)
    assert r["wheel_speed"][-1, 0] < w0[0] - 30.0  # a real decay (about 45 rad/s in 3 s)
    _check_conserved(r)
    assert scenarios.parameters("antonello2019-lemniscate-rw")["wheel_coulomb"] == 0.0
    for key in ("wheel_viscous", "wheel_coulomb", "wheel_stiction_band"):
        with pytest.raises(InvalidParameter, match=key):
            scenarios.run("antonello2019-lemniscate-rw", duration=0.1, **{key: -1.0})


def test_wheel_motor_limits_come_from_the_wheel_array() -> None:
    """The rw-mode steering delivers at most ``I_ws Omega_dot_max`` per motor and holds a wheel at ``Omega_max``."""
    from smm_dynamics.scenarios.antonello import BASE, wheel_array

    rw = wheel_array(ROBOT.cmg, BASE)
    assert np.allclose(rw.max_torque, ROBOT.cmg.wheel_spin_inertia * BASE["max_wheel_acceleration"])
    top = np.full(4, BASE["max_wheel_speed"])
    assert np.all(rw.motor_torque(np.full(4, 1.0), top) == 0.0)  # no friction: held with zero torque
    assert np.all(rw.motor_torque(np.full(4, -10.0), top) == -rw.max_torque)  # slowing passes, clipped
    r = scenarios.run("antonello2019-lemniscate-rw", duration=2.0, max_wheel_acceleration=1.0)
    assert np.abs(r["wheel_acceleration"]).max() <= 1.0 + 1e-12


def test_native_control_matrices_equal_reference() -> None:
    """The controller's (C, D, tau_gy) of Eqs. 51-53 equal VSCMGCluster.control_matrices bit for bit and in
    layout (C kernel when built, else the Python loop), and the per-sample cores equal the public functions."""
    from smm_dynamics.control.computed_torque import Actuation, BaseController, coordinated_control
    from smm_dynamics.scenarios.antonello import BASE, _Lemniscate, _reference
    from smm_dynamics.sim.plants import SMMPlant

    p = {**BASE, "mode": "vscmg-thrusters", "duration": 0.05}
    q0 = ROBOT.configuration(base_position=p["base_position"], arm=p["theta0"])
    spline, q, R0 = _reference(ROBOT, q0, p)
    ctrl = _Lemniscate(ROBOT, SMMPlant(ROBOT), (spline, R0), q, p)
    rng = np.random.default_rng(5)
    n = ROBOT.cmg.n
    for _ in range(100):
        x = np.r_[rng.uniform(-3, 3, n), rng.normal(size=n), rng.uniform(100, 400, n)]
        v = rng.normal(size=ROBOT.nv)
        C, D, tg = ctrl.control_matrices(x, v)
        C0, D0, tg0 = ROBOT.cmg.control_matrices(x[:n], x[2 * n :], v[3:6])
        for a, b in ((C, C0), (D, D0), (tg, tg0)):
            assert np.array_equal(a, b) and a.strides == b.strides
    # the checked-argument core of coordinated_control, for every actuation pattern: the equations of
    # motion M a + c = [w; tau] hold with the returned wrench and torques (RNEA), and the free rows
    # of the wrench carry the given one
    from smm_dynamics.control.computed_torque import _base_inertia, _coordinated, actuated_rows

    base = BaseController(50.0, 30.0, 240.0, 340.0, orientation=q[3:7], position=q[:3])
    qq = q.copy()
    qq[7:] += rng.normal(size=6) * 0.1
    v, th = rng.normal(size=ROBOT.nv) * 0.2, rng.normal(size=6)
    for force in (False, True):
        for torque in (False, True):
            act = Actuation(force=force, torque=torque, given_wrench=rng.normal(size=6))
            rows = actuated_rows(base, act)
            out = _coordinated(ROBOT, qq, v, th, base, rows, act.given_wrench, ROBOT.create_data(),
                               _base_inertia(ROBOT)[1:])  # fmt: skip
            ref = coordinated_control(ROBOT, qq, v, th, base, actuation=act)
            assert np.array_equal(out.tau_arm, ref.tau_arm) and np.array_equal(out.base_wrench, ref.base_wrench)
            r = pin.rnea(ROBOT.model, ROBOT.create_data(), qq, v, out.acceleration)
            np.testing.assert_allclose(r, np.r_[out.base_wrench, out.tau_arm], atol=1e-10)
            np.testing.assert_array_equal(out.acceleration[6:], th)
            assert np.array_equal(out.base_wrench[rows[1]], act.given_wrench[rows[1]])
