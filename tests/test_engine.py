"""The simulation engine (sim.engine) and the coupled SMM plant (sim.plants): conservation, order, ZOH."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import simpson

import smm_dynamics as smm
from smm_dynamics.exceptions import InvalidParameter, ShapeError
from smm_dynamics.sim.engine import RunOptions, check_period, rk4_step, run
from smm_dynamics.sim.plants import SMMPlant

ROBOT = smm.load("antonello2019_smm")
PLANT = SMMPlant(ROBOT)
N = PLANT.n
Q0 = ROBOT.configuration(base_position=[0.5, 0.5, 0.5], arm=[0.0, 0.5, -1.0, 0.2, 0.1, 0.0])
V0 = np.r_[0.0, 0.0, 0.0, 0.01, -0.02, 0.015, 0.1 * np.ones(6)]
X0 = np.concatenate([np.zeros(N), 0.05 * np.ones(N), ROBOT.cmg.wheel_speed])
TAU_SCALE = np.array([2.0, 2.0, 1.0, 0.01, 0.01, 0.001])  # [N m], sized to the link inertias


def _controller(t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray):
    """Arm torques, gimbal and wheel accelerations varying with time; no external wrench."""
    k = np.arange(N)
    return PLANT.input(
        tau=TAU_SCALE * np.sin(np.arange(6) + t),
        gimbal_acceleration=0.2 * np.cos(k + 2 * t),
        wheel_acceleration=3.0 * np.sin(k + t),
    )


class _Integrator:
    """x_dot = u on a vector state (no manifold part), with an MRP-like post-step fold."""

    model = None
    nx = 1

    def __init__(self, fold: float = np.inf) -> None:
        self.fold = fold

    def rhs(self, t, q, v, x, u):
        return q, np.array([float(u)])

    def post_step(self, q, v, x):
        return q, v, (x - 2 * self.fold) if x[0] > self.fold else x


def test_controller_is_sampled_and_held() -> None:
    """ZOH: the controller runs at t = k T_c only, and x_dot = u integrates the held values exactly."""
    calls: list[float] = []

    def ctrl(t, q, v, x):
        calls.append(t)
        return t

    tr = run(_Integrator(), x0=[0.0], duration=1.0, dt=0.01, controller=ctrl, control_period=0.1)
    np.testing.assert_allclose(calls, np.arange(11) * 0.1, atol=1e-12)
    # x(1) = sum_k (0.1 k) * 0.1 for k = 0..9 = 0.45 (a continuous u = t would give 0.5)
    assert tr.x[-1, 0] == pytest.approx(0.45, abs=1e-12)
    assert tr.t.size == 101
    with pytest.raises(InvalidParameter):
        run(_Integrator(), x0=[0.0], duration=1.0, dt=0.03, controller=ctrl, control_period=0.1)
    assert check_period(0.05, 0.005) == 10


def test_post_step_hook_and_bad_input() -> None:
    tr = run(_Integrator(fold=1.0), x0=[0.0], duration=1.5, dt=0.1, options=RunOptions(u0=1.0))
    assert tr.x[-1, 0] == pytest.approx(1.5 - 2.0)  # folded once at 1.1
    with pytest.raises(ShapeError):
        run(PLANT, Q0, V0, X0[:3], duration=0.1, dt=0.01, options=RunOptions(u0=PLANT.input()))
    with pytest.raises(InvalidParameter):
        run(PLANT, Q0, V0, X0, duration=-1.0, dt=0.01, options=RunOptions(u0=PLANT.input()))
    with pytest.raises(ShapeError):
        PLANT.input(tau=np.zeros(5))
    with pytest.raises(InvalidParameter):
        PLANT.input(gimbal_acceleration=[np.nan, 0, 0, 0])


def test_plant_matches_forward_dynamics_with_the_device_couple() -> None:
    """rhs = ABA with -(dh/dt|_B + omega x h) on the base; h_dot by finite differences of h(gamma, ...)."""
    u = _controller(0.3, Q0, V0, X0)
    a, xd = PLANT.rhs(0.0, Q0, V0, X0, u)
    eps = 1e-6
    dh = (
        ROBOT.cmg.device_momentum(*np.split(X0 + eps * xd, 3)) - ROBOT.cmg.device_momentum(*np.split(X0 - eps * xd, 3))
    ) / (2 * eps)
    h = ROBOT.cmg.device_momentum(*np.split(X0, 3))
    couple = -(dh + np.cross(V0[3:6], h))
    tau = np.r_[np.zeros(6), u.tau]
    np.testing.assert_allclose(
        a, smm.forward_dynamics(ROBOT, Q0, V0, tau, np.r_[0, 0, 0, couple]), rtol=1e-7, atol=1e-9
    )


def _momentum_drift(dt: float) -> tuple[float, float, float]:
    def obs(t, q, v, x, u):
        p, L = PLANT.total_momentum(q, v, x)
        return {"p": p, "L": L}

    tr = run(
        PLANT, Q0, V0, X0, duration=4.0, dt=dt, controller=_controller, control_period=0.02,
        options=RunOptions(observe=obs),
    )  # fmt: skip
    L, p = tr.outputs["L"], tr.outputs["p"]
    return float(np.abs(L - L[0]).max()), float(np.abs(p - p[0]).max()), float(np.linalg.norm(L[0]))


def test_total_momentum_is_conserved_with_gimbal_and_wheel_accelerations() -> None:
    """No external wrench: L_SMM + R_B h and p conserved, the drift falls as dt^4 (25.85 N m s stored).

    Measured: 1.9e-6 / 1.2e-7 N m s at 10 / 5 ms."""
    dL1, _, _ = _momentum_drift(0.01)
    dL2, dp2, _ = _momentum_drift(0.005)
    h_stored = float(np.linalg.norm(ROBOT.cmg.device_momentum(*np.split(X0, 3))))
    assert dL2 <= 1e-6 * h_stored and dp2 <= 1e-6 * h_stored
    assert 10 < dL1 / dL2 < 24  # fourth order (16)


def test_energy_balance() -> None:
    """d/dt KE = power of arm, gimbal and wheel motor torques and of the base wrench, to RK4 order."""
    u0 = PLANT.input(
        tau=TAU_SCALE,
        gimbal_acceleration=0.2 * np.cos(np.arange(N)),
        wheel_acceleration=3.0 * np.sin(np.arange(N)),
        base_wrench=[1.0, 2.0, 3.0, 0.4, 0.5, 0.6],
    )

    def obs(t, q, v, x, u):
        return {"E": PLANT.kinetic_energy(q, v, x), "P": PLANT.internal_power(t, q, v, x, u)}

    err = []
    for dt in (0.02, 0.01):
        tr = run(PLANT, Q0, V0, X0, duration=2.0, dt=dt, options=RunOptions(u0=u0, observe=obs))
        E, P = tr.outputs["E"], tr.outputs["P"]
        err.append(abs(E[-1] - E[0] - simpson(P, x=tr.t)))
        assert abs(E[-1] - E[0]) > 100.0  # the balance is about a large energy change (133 J)
    assert err[1] < 1e-7
    assert err[0] / err[1] > 12  # fourth order in dt (Simpson is too)


def test_fourth_order_convergence_on_the_smm_plant() -> None:
    """Self-convergence of the final state, ZOH controller at 20 ms fixed: error ratio 16 per halving."""
    finals = []
    for dt in (0.02, 0.01, 0.005):
        tr = run(PLANT, Q0, V0, X0, duration=1.0, dt=dt, controller=_controller, control_period=0.02)
        finals.append((tr.q[-1], tr.v[-1], tr.x[-1]))

    def dist(a, b) -> float:
        return float(np.linalg.norm(np.r_[pin.difference(ROBOT.model, a[0], b[0]), a[1] - b[1], a[2] - b[2]]))

    e1, e2 = dist(finals[0], finals[1]), dist(finals[1], finals[2])
    assert 12 < e1 / e2 < 20


def test_rk4_step_stays_on_the_manifold() -> None:
    u = _controller(0, Q0, V0, X0)
    q, v, x = rk4_step(PLANT, 0.0, Q0, V0 * 50, X0, u, 0.05)
    assert np.linalg.norm(q[3:7]) == pytest.approx(1.0, abs=1e-14)
    tr = run(PLANT, Q0, V0 * 50, X0, duration=0.05, dt=0.05, options=RunOptions(u0=u))  # the driver takes the same step
    np.testing.assert_array_equal(tr.q[-1], q)
    np.testing.assert_array_equal(np.r_[tr.v[-1], tr.x[-1]], np.r_[v, x])


@pytest.mark.parametrize("gamma0", [[-np.pi / 4] * 3, [0.0, 0.3, -0.2]])
def test_titus_elbow_with_its_cmg_triad_conserves_momentum(gamma0: list[float]) -> None:
    """20 s of arm motion (Titus 1998, Ch. 6 step, basic law) through the engine: L_SMM + R_B h constant.

    The cluster's couple (Eq. 254) is evaluated at every RK4 stage; the rotors' momentum is
    27 N m s for the second start (zero for the first, the scenario's)."""
    from smm_dynamics.control.cmg_smm import CMGController, CMGSettings, total_angular_momentum
    from smm_dynamics.control.references import Step
    from smm_dynamics.sim import closed_loop, simulate_dynamics

    robot = smm.load("titus_elbow")
    ctl = CMGController(robot, Step([1.0, 0.0, 1.5]), CMGSettings(law="basic", K1=0.12, K2=1000.0))
    q0 = robot.configuration(arm=[0.0, -np.pi / 4, np.pi / 2])

    def observe(t, q, v, x, _u):
        return {"L": total_angular_momentum(robot, q, v, x), "p": smm.momentum(robot, q, v).linear}

    f = closed_loop(robot, ctl)
    tr = simulate_dynamics(
        robot.model, f, q0, np.zeros(robot.nv), x0=gamma0, duration=20.0, dt=0.01,
        options=RunOptions(record_every=10, observe=observe),
    )  # fmt: skip
    assert tr.stop_reason is None and tr.t[-1] == pytest.approx(20.0)
    assert np.ptp(tr.q[:, 7:], axis=0).max() > 0.1  # the arm moves (0.12 rad at the shoulder)
    L, p = tr.outputs["L"], tr.outputs["p"]
    h_r = float(robot.cmg.h[0])  # 15.71 N m s per rotor
    assert np.abs(L - L[0]).max() <= 1e-6 * h_r
    assert np.abs(p - p[0]).max() <= 1e-6 * h_r


def test_pluggable_wheel_friction_decays_an_unpowered_wheel_and_conserves_momentum() -> None:
    """Viscous + Coulomb friction on idle wheels: Omega(t) = (Omega0 + f/c) exp(-c t / I) - f/c.

    The friction torque acts between wheel and base, so the total momentum stays constant while the
    wheels' momentum goes into the base."""
    c, f = 2e-3, 5e-3  # [N m s/rad], [N m]

    def friction(speed: np.ndarray) -> np.ndarray:
        return -c * speed - f * np.sign(speed)

    plant = SMMPlant(ROBOT, wheel_torque=friction)
    x0 = np.concatenate([np.zeros(2 * N), ROBOT.cmg.wheel_speed])

    def obs(t, q, v, x, u):
        return {"L": plant.total_momentum(q, v, x)[1]}

    tr = run(
        plant, Q0, np.zeros(ROBOT.nv), x0, duration=5.0, dt=0.01, options=RunOptions(u0=plant.input(), observe=obs)
    )
    I_ws = ROBOT.cmg.wheel_spin_inertia
    exact = (ROBOT.cmg.wheel_speed + f / c) * np.exp(-c * tr.t[:, None] / I_ws) - f / c
    np.testing.assert_allclose(tr.x[:, 2 * N :], exact, rtol=1e-9)
    assert tr.x[-1, 2 * N] < 0.8 * tr.x[0, 2 * N]  # a real decay (21 % in 5 s)
    L = tr.outputs["L"]
    assert np.abs(L - L[0]).max() <= 1e-6 * np.linalg.norm(L[0])
    assert np.linalg.norm(tr.v[-1, 3:6]) > 0.05  # the base took the momentum
    with pytest.raises(ShapeError):
        SMMPlant(ROBOT, wheel_torque=lambda speed: np.zeros(3))
    with pytest.raises(InvalidParameter):
        SMMPlant(smm.load("titus_elbow"), wheel_torque=friction)


def test_rk4_converges_to_the_adaptive_reference_at_fourth_order() -> None:
    """The engine against scipy DOP853 on the same plant and the same held inputs (20 ms ZOH)."""
    from smm_dynamics.sim.reference import reference_run

    ref = reference_run(PLANT, Q0, V0, X0, duration=1.0, controller=_controller, control_period=0.02)
    errors = []
    for dt in (0.02, 0.01):
        tr = run(PLANT, Q0, V0, X0, duration=1.0, dt=dt, controller=_controller, control_period=0.02)
        dq = pin.difference(ROBOT.model, ref.q[-1], tr.q[-1])
        errors.append(float(np.linalg.norm(np.r_[dq, tr.v[-1] - ref.v[-1], tr.x[-1] - ref.x[-1]])))
    assert errors[1] < 1e-6
    assert 12 < errors[0] / errors[1] < 20
    with pytest.raises(InvalidParameter):
        reference_run(PLANT, Q0, V0, X0, duration=1.01, controller=_controller, control_period=0.02)


def test_plant_outputs_of_the_wrong_shape_are_named() -> None:
    class Bad(_Integrator):
        def rhs(self, t, q, v, x, u):
            return q, np.zeros(2)

    with pytest.raises(ShapeError, match="x_dot"):
        run(Bad(), x0=[0.0], duration=0.1, dt=0.01, options=RunOptions(u0=0.0))


def test_simulate_front_end_equals_run_and_returns_a_result() -> None:
    """``sim.simulate(plant, [q, v, x], ...)`` is ``run`` from the split state, as a Result; momentum conserved."""
    from smm_dynamics.result import Result

    y0 = np.concatenate([Q0, V0, X0])
    res = smm.sim.simulate(PLANT, y0, duration=0.5, dt=0.005, controller=_controller, control_period=0.02, name="x")
    tr = run(PLANT, Q0, V0, X0, duration=0.5, dt=0.005, controller=_controller, control_period=0.02)
    assert isinstance(res, Result) and res.name == "x"
    assert res.q.shape == (101, ROBOT.model.nq) and res.v.shape == (101, ROBOT.nv) and res.x.shape == (101, 3 * N)
    assert np.array_equal(res.q, tr.q) and np.array_equal(res.v, tr.v) and np.array_equal(res.x, tr.x)
    L = np.array([PLANT.total_momentum(q, v, x)[1] for q, v, x in zip(res.q, res.v, res.x, strict=True)])
    assert np.abs(L - L[0]).max() <= 1e-6 * np.linalg.norm(L[0])
    with pytest.raises(ShapeError, match="x0"):
        smm.sim.simulate(PLANT, y0[:-1], duration=0.1, dt=0.01)
    with pytest.raises(InvalidParameter, match="x0"):
        smm.sim.simulate(PLANT, object(), duration=0.1, dt=0.01)


def test_run_options_tolerance_and_actuation_are_checked_once() -> None:
    """The frozen option records reject bad values at construction with named errors."""
    from smm_dynamics.control.computed_torque import Actuation
    from smm_dynamics.sim.reference import Tolerance, reference_run

    for bad in (0, 2.5, True):
        with pytest.raises(InvalidParameter, match="record_every"):
            RunOptions(record_every=bad)
    with pytest.raises(InvalidParameter, match="stop_on"):
        RunOptions(stop_on=(ValueError, "x"))
    with pytest.raises(InvalidParameter, match="options"):
        run(_Integrator(), x0=[0.0], duration=0.1, dt=0.01, options={"u0": 1.0})
    with pytest.raises(InvalidParameter, match="rtol"):
        Tolerance(rtol=0.0)
    with pytest.raises(InvalidParameter, match="tolerance"):
        reference_run(PLANT, Q0, V0, X0, duration=0.02, controller=_controller, control_period=0.02, tolerance=1e-9)
    with pytest.raises(InvalidParameter, match="given_wrench"):
        Actuation(given_wrench=[np.nan] * 6)
    with pytest.raises(ShapeError):
        Actuation(given_wrench=np.zeros(5))
    assert Actuation(given_wrench=np.ones(6)).given_wrench.flags.writeable is False
    # the same run with default and explicit default options: identical trajectories
    a = run(_Integrator(fold=1.0), x0=[0.0], duration=0.5, dt=0.1, options=RunOptions(u0=1.0))
    b = run(_Integrator(fold=1.0), x0=[0.0], duration=0.5, dt=0.1, options=RunOptions(u0=1.0, record_every=1))
    np.testing.assert_array_equal(a.x, b.x)


def _couple_cases():
    """(DeviceModel, x, v, gdd, odw) for the VSCMG cluster and a constant-speed pyramid, random states."""
    from smm_dynamics.cmg import Cluster
    from smm_dynamics.sim.plants.devices import DeviceModel

    rng = np.random.default_rng(7)
    for cluster in (ROBOT.cmg, Cluster.pyramid(4, h=2.5)):
        dev = DeviceModel(cluster)
        for _ in range(200):
            x = rng.normal(size=dev.nx) * np.r_[10.0 * np.ones(N), np.ones(N), 300.0 * np.ones(dev.nx - 2 * N)]
            yield dev, x, rng.normal(size=12), rng.normal(size=N), rng.normal(size=N)


def test_native_devices_equals_reference() -> None:
    """The C kernel adds the same couple, bit for bit, and returns the same x_dot as DeviceModel.couple."""
    from smm_dynamics.sim.plants.devices import native_kernel

    if native_kernel() is None:
        pytest.skip("the optional C extension _native_devices is not built")
    for dev, x, v, gdd, odw in _couple_cases():
        assert dev._kernel is not None
        w = np.arange(6.0)
        xd = dev.add_couple(x, v, gdd, odw, w)
        c, xd_ref = dev.couple(x, v[3:6], gdd, odw)
        w_ref = np.arange(6.0)
        w_ref[3:] += c
        assert np.array_equal(w, w_ref) and np.array_equal(xd, xd_ref)
        # a strided argument is not taken by the kernel: the reference path, the same numbers
        w2, x2 = np.arange(6.0), np.repeat(x, 2)[::2]
        assert np.array_equal(dev.add_couple(x2, v, gdd, odw, w2), xd_ref) and np.array_equal(w2, w_ref)


def test_smm_pure_forces_the_reference_couple(monkeypatch: pytest.MonkeyPatch) -> None:
    """SMM_PURE=1 gives a DeviceModel without kernel; its couple conserves the same momentum (reference path)."""
    from smm_dynamics.sim.plants.devices import DeviceModel, native_kernel

    monkeypatch.setenv("SMM_PURE", "yes")
    assert native_kernel() is None and DeviceModel(ROBOT.cmg)._kernel is None
    dev, x, v, gdd, odw = next(_couple_cases())
    c, xd = dev.couple(x, v[3:6], gdd, odw)
    pure = DeviceModel(ROBOT.cmg)
    w = np.zeros(6)
    assert np.array_equal(pure.add_couple(x, v, gdd, odw, w), xd) and np.array_equal(w[3:], c)
    # the couple is -(dh/dt + omega x h): finite differences of h along the device motion
    eps = 1e-6
    xp = x + eps * xd
    dh = (dev.momentum(xp) - dev.momentum(x - eps * xd)) / (2 * eps)
    assert np.allclose(-(dh + np.cross(v[3:6], dev.momentum(x))), c, rtol=1e-6, atol=1e-6)


def test_native_rk4_equals_numpy(monkeypatch: pytest.MonkeyPatch) -> None:
    """The C kernel of the RK4 vector arithmetic gives NumPy's bits and finite test, and a coupled run
    with it equals the NumPy reference run array for array; a non-finite stage still ends the step."""
    from smm_dynamics.sim import engine

    kern = engine.native_kernel()
    if kern is None:
        pytest.skip("the optional C extension _native_rk4 is not built")
    rng = np.random.default_rng(11)
    for _ in range(200):
        y0, k1, k2, k3, k4 = rng.normal(size=(5, 36)) * rng.uniform(1e-3, 1e3, size=(5, 1))
        h = float(rng.uniform(1e-4, 1e-1))
        out = np.empty(36)
        assert kern.stage(y0, h, k1, out) is True and np.array_equal(out, y0 + h * k1)
        kern.combine(y0, k1, k2, k3, k4, h / 6.0, out)
        assert np.array_equal(out, y0 + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4))
    for bad in (np.nan, np.inf, -np.inf):
        k = np.zeros(36)
        k[7] = bad
        assert kern.stage(np.zeros(36), 0.1, k, np.empty(36)) is False
    with pytest.raises(ValueError, match="k has length"):
        kern.stage(np.zeros(3), 0.1, np.zeros(4), np.empty(3))

    def go() -> engine.Trajectory:
        return run(PLANT, Q0, V0, X0, duration=0.2, dt=0.005, controller=_controller)

    fast = go()
    monkeypatch.setattr(engine, "_RK4", None)
    ref = go()
    for name in ("t", "q", "v", "x"):
        assert np.array_equal(getattr(fast, name), getattr(ref, name))
    monkeypatch.setattr(engine, "_RK4", kern)
    from smm_dynamics.sim.plants import SMMInput

    z = np.zeros(N)  # an input the plant's checks would refuse, built directly: the stage test catches it
    nan = SMMInput(np.full(6, np.nan), z, z, np.zeros(6))
    with pytest.raises(FloatingPointError, match="non-finite state"):
        rk4_step(PLANT, 0.0, Q0, V0, X0, nan, 0.005)
