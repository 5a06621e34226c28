"""Schmitt trigger: hysteresis and delay logic, and the attitude-hold limit cycle against its closed form."""

from __future__ import annotations

import itertools

import numpy as np
import pinocchio as pin
import pytest

from smm_dynamics.actuators.schmitt_trigger import SchmittTrigger, rigid_axis_limit_cycle
from smm_dynamics.actuators.thrusters import allocate, antonello_thrusters
from smm_dynamics.exceptions import InvalidParameter, ShapeError
from smm_dynamics.sim import RunOptions, Trajectory, simulate_dynamics

# rigid axis: J = 10 kg m^2, a jet pair giving 0.5 N m, lead 1 s, dead zone 10 mrad
J, U, LEAD, E_ON = 10.0, 0.5, 1.0, 0.01
ALPHA = U / J
DT = 0.002  # controller period = integration step [s]


def test_hysteresis_thresholds() -> None:
    tr = SchmittTrigger(1.0, 0.4, period=0.1, n=1)
    signal = [0.5, 1.01, 0.8, 0.41, 0.39, 0.9, -0.9, -1.2, -0.5, -0.3, 1.5, -1.5]
    want = [0, 1, 1, 1, 0, 0, 0, -1, -1, 0, 1, -1]
    got = [tr.update([s], 0.1 * k)[0] for k, s in enumerate(signal)]
    assert got == want
    # dead-zone relay when the thresholds are equal
    relay = SchmittTrigger([1.0, 2.0], [1.0, 2.0], period=0.1)
    assert relay.update([1.5, 1.5], 0.0).tolist() == [1.0, 0.0]
    assert relay.update([0.99, -2.01], 0.1).tolist() == [0.0, -1.0]


def test_valve_delays_and_swallowed_pulse() -> None:
    tr = SchmittTrigger(1.0, 1.0, on_delay=0.3, off_delay=0.2, period=0.1, n=1)
    out = {}
    signal = {0.0: 2.0, 0.1: 2.0, 0.2: 0.0, 0.3: 0.0, 0.4: 0.0, 0.5: 0.0, 0.6: 0.0, 0.7: 0.0}
    for t, s in signal.items():
        tr.update([s], t)
        for dt in (0.0, 0.05):
            out[round(t + dt, 2)] = tr.output(t + dt)[0]
    # requested on at 0 s, off at 0.2 s: open from 0.3 s to 0.4 s (the 0.2 s request, delayed by 0.2 s)
    on = sorted(t for t, y in out.items() if y == 1.0)
    assert on == [0.3, 0.35]
    # a request shorter than the delay difference: on at 0, off at 0.1 -> the off (due 0.3) supersedes the on
    tr = SchmittTrigger(1.0, 1.0, on_delay=0.3, off_delay=0.2, period=0.1, n=1)
    tr.update([2.0], 0.0)
    tr.update([0.0], 0.1)
    assert all(tr.output(t)[0] == 0.0 for t in np.arange(0.1, 0.6, 0.01))
    # direct reversal: the + jet closes after 0.2 s, the - jet opens after 0.3 s
    tr = SchmittTrigger(1.0, 0.5, on_delay=0.3, off_delay=0.2, period=0.1, n=1)
    tr.update([2.0], 0.0)
    tr.update([-2.0], 0.3)
    assert [tr.output(t)[0] for t in (0.3, 0.45, 0.55, 0.65)] == [1.0, 1.0, 0.0, -1.0]


def test_bad_arguments_raise() -> None:
    with pytest.raises(InvalidParameter, match="off_threshold"):
        SchmittTrigger(1.0, 1.5, period=0.1, n=1)
    with pytest.raises(InvalidParameter, match="on_threshold"):
        SchmittTrigger(0.0, 0.0, period=0.1, n=1)
    with pytest.raises(InvalidParameter, match="on_delay"):
        SchmittTrigger(1.0, 0.5, on_delay=-0.1, period=0.1)
    with pytest.raises(InvalidParameter, match="period"):
        SchmittTrigger(1.0, 0.5, period=0.0)
    with pytest.raises(InvalidParameter, match="must be a scalar or"):
        SchmittTrigger([1.0, 1.0], [0.5, 0.5, 0.5], period=0.1)
    with pytest.raises(InvalidParameter, match="must be a scalar"):
        SchmittTrigger(1.0, 0.5, on_delay=[0.1, 0.2], period=0.1)
    with pytest.raises(InvalidParameter, match="finite"):
        SchmittTrigger(np.nan, 0.5, period=0.1)
    tr = SchmittTrigger(1.0, 0.5, period=0.1, n=2)
    with pytest.raises(ShapeError):
        tr.update([1.0], 0.0)
    tr.update([0.0, 0.0], 0.0)
    with pytest.raises(InvalidParameter, match="one period"):
        tr.update([0.0, 0.0], 0.05)
    tr.update([0.0, 0.0], 0.1)
    with pytest.raises(InvalidParameter, match="precede"):
        tr.output(0.05)
    with pytest.raises(InvalidParameter, match="lead"):
        rigid_axis_limit_cycle(ALPHA, 0.1, E_ON, E_ON, 0.2, 0.2)
    with pytest.raises(InvalidParameter, match="off_threshold"):
        rigid_axis_limit_cycle(ALPHA, LEAD, E_ON, 2 * E_ON, 0.2, 0.2)


def _attitude_hold(off: float, on_delay: float, off_delay: float, duration: float, w0: float = 0.0) -> Trajectory:
    """Single rigid axis (a Pinocchio revolute joint) held by a jet pair through the trigger on
    ``s = theta + LEAD omega``. The trigger is sampled at the controller period with the state accepted
    by the project's RK4 (``simulate_dynamics``'s post-step hook) and its output held over the next step (ZOH)."""
    model = pin.Model()
    model.gravity = pin.Motion.Zero()
    joint = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "axis")
    model.appendBodyToJoint(joint, pin.Inertia(1.0, np.zeros(3), np.diag([1.0, 1.0, J])), pin.SE3.Identity())
    data = model.createData()
    trigger = SchmittTrigger(E_ON, off, on_delay=on_delay, off_delay=off_delay, period=DT, n=1)
    held = {"torque": -U * trigger.update([0.05 + LEAD * w0], 0.0)[0]}

    def sample(t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> None:
        held["torque"] = -U * trigger.update([q[0] + LEAD * v[0]], t)[0]

    def f(t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return pin.aba(model, data, q, v, np.array([held["torque"]])), np.array([abs(held["torque"])])

    return simulate_dynamics(
        model, f, [0.05], [w0], x0=[0.0], duration=duration, dt=DT,
        options=RunOptions(stop=sample, observe=lambda *_: dict(held)),
    )  # fmt: skip


def _late_cycle(traj: Trajectory, cycles: int = 3) -> dict[str, float]:
    """Amplitude, period, firing rate and pulse length over the last ``cycles`` periods."""
    return _cycle_of(traj.t, traj.q[:, 0], traj.v[:, 0], traj.outputs["torque"], cycles)


def _cycle_of(t: np.ndarray, th: np.ndarray, w: np.ndarray, u: np.ndarray, cycles: int) -> dict[str, float]:
    starts = np.flatnonzero((u[1:] < 0) & (u[:-1] == 0)) + 1  # negative firings start (held from t)
    ends = np.flatnonzero((u[1:] == 0) & (u[:-1] < 0)) + 1
    starts = starts[-cycles - 1 :]
    ends = ends[ends > starts[0]][: len(starts) - 1]
    window = t >= t[starts[0]]
    return {
        "amplitude": float(np.abs(th[window]).max()),
        "period": float(np.diff(t[starts]).mean()),
        "rate": float(w[starts].mean()),
        "pulse": float((t[ends] - t[starts[:-1]]).mean()),
    }


@pytest.mark.parametrize(("off", "on_delay", "off_delay"), [(0.008, 0.2, 0.2), (0.008, 0.1, 0.3)])
def test_delayed_trigger_limit_cycle_matches_closed_form(off: float, on_delay: float, off_delay: float) -> None:
    cycle = rigid_axis_limit_cycle(ALPHA, LEAD, E_ON, off, on_delay, off_delay)
    traj = _attitude_hold(off, on_delay, off_delay, duration=40.0)
    got = _late_cycle(traj)
    # the sampling (2 ms) moves the switching instants by up to one period: errors of a few percent
    assert got["rate"] == pytest.approx(cycle.rate, rel=0.05)
    assert got["amplitude"] == pytest.approx(cycle.amplitude, rel=0.06)
    assert got["period"] == pytest.approx(cycle.period, rel=0.02)
    assert got["pulse"] == pytest.approx(cycle.pulse, abs=2 * DT)
    assert cycle.amplitude < E_ON  # a sustained cycle inside the dead zone, from a 50 mrad start


def test_trigger_without_delays_settles_without_a_cycle() -> None:
    assert rigid_axis_limit_cycle(ALPHA, LEAD, E_ON, E_ON, 0.0, 0.0) is None
    traj = _attitude_hold(E_ON, 0.0, 0.0, duration=40.0, w0=0.012345)
    late = traj.t >= 15.0
    u, th, w = traj.outputs["torque"][late], traj.q[late, 0], traj.v[late, 0]
    assert np.count_nonzero(u) == 0  # the jets stay closed
    assert np.abs(th).max() < E_ON  # inside the dead zone
    # at rest up to the rate quantum of one sampled pulse, alpha * T
    assert np.abs(w).max() < ALPHA * DT
    with_delay = _late_cycle(_attitude_hold(E_ON, 0.2, 0.2, duration=40.0))
    assert with_delay["rate"] > 50 * ALPHA * DT  # versus the sustained cycle with the delays


def test_equal_delays_are_a_pure_transport_delay_of_the_requests() -> None:
    rng = np.random.default_rng(4)
    T, k = 0.01, 7  # delay = 7 periods
    plain = SchmittTrigger([1.0, 0.5, 2.0], [0.3, 0.5, 0.0], period=T)
    late = SchmittTrigger([1.0, 0.5, 2.0], [0.3, 0.5, 0.0], on_delay=k * T, off_delay=k * T, period=T)
    signal = np.cumsum(rng.normal(scale=0.4, size=(400, 3)), axis=0) % 6.0 - 3.0  # wanders across the thresholds
    ref = np.array([plain.update(s, i * T) for i, s in enumerate(signal)])
    out = np.array([late.update(s, i * T) for i, s in enumerate(signal)])
    assert np.count_nonzero(np.diff(ref, axis=0)) > 50  # many switchings on every channel
    np.testing.assert_array_equal(out[k:], ref[:-k])
    np.testing.assert_array_equal(out[:k], 0.0)


def test_three_axis_hold_with_the_jet_layout_cycles_per_axis_as_the_closed_form() -> None:
    """Free rigid base (Table 1 inertia), the twelve-jet layout at 1 N, one trigger channel per body
    axis driving that axis's force-free couple; small rates, so the axes decouple."""
    jets = antonello_thrusters(max_thrust=1.0)
    inertia = np.array([12.2, 13.0, 16.3])
    model = pin.Model()
    model.gravity = pin.Motion.Zero()
    joint = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    model.appendBodyToJoint(joint, pin.Inertia(120.0, np.zeros(3), np.diag(inertia)), pin.SE3.Identity())
    data = model.createData()
    # the minimum-thrust pure torque +-t_l at full thrust: a couple of two jets of one quadruple
    couple = {}
    for axis, sign in itertools.product(range(3), (1, -1)):
        w = np.zeros(6)
        w[3 + axis] = sign * 2 * 0.3 * 1.0
        couple[axis, sign] = allocate(jets, w, on_infeasible="raise").sigma
    assert all(np.isin(np.round(c, 9), (0.0, 1.0)).all() and c.sum() == pytest.approx(2.0) for c in couple.values())
    trigger = SchmittTrigger(E_ON, 0.008, on_delay=0.2, off_delay=0.2, period=DT, n=3)
    held = {"wrench": np.zeros(6), "y": np.zeros(3)}

    def sample(t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> None:
        quat = q[3:7] * np.sign(q[6])
        y = trigger.update(2 * quat[:3] + LEAD * v[3:6], t)  # small-angle attitude error + lead rate
        sigma = sum((couple[a, -int(y[a])] for a in range(3) if y[a]), np.zeros(jets.n))
        held["wrench"], held["y"] = jets.wrench(sigma), y

    def f(t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return pin.aba(model, data, q, v, held["wrench"]), np.zeros(0)

    q0 = np.concatenate([np.zeros(3), pin.Quaternion(pin.exp3(np.array([0.03, -0.02, 0.04]))).coeffs()])
    sample(0.0, q0, np.zeros(6), np.zeros(0))
    traj = simulate_dynamics(
        model, f, q0, np.zeros(6), duration=40.0, dt=DT,
        options=RunOptions(stop=sample, observe=lambda *_: {"y": held["y"]}),
    )  # fmt: skip
    attitude = 2 * traj.q[:, 3:6] * np.sign(traj.q[:, 6:7])
    for axis in range(3):
        alpha = 2 * 0.3 * 1.0 / inertia[axis]
        cycle = rigid_axis_limit_cycle(alpha, LEAD, E_ON, 0.008, 0.2, 0.2)
        got = _cycle_of(traj.t, attitude[:, axis], traj.v[:, 3 + axis], -traj.outputs["y"][:, axis], 3)
        assert got["amplitude"] == pytest.approx(cycle.amplitude, rel=0.06)
        assert got["period"] == pytest.approx(cycle.period, rel=0.03)
    assert np.abs(traj.v[:, :3]).max() < 1e-12  # the couples are force-free: the base does not translate


def test_times_and_hostile_numbers_raise_named_errors() -> None:
    with pytest.raises(InvalidParameter, match="on_threshold"):
        SchmittTrigger(10**400, 0.5, period=0.1, n=1)  # an int past the float range
    with pytest.raises(InvalidParameter, match="on_delay"):
        SchmittTrigger(1.0, 0.5, on_delay=None, period=0.1)
    st = SchmittTrigger(1.0, 0.5, period=0.1, n=1)
    for t in ("x", None, float("nan"), float("inf"), [0.0]):
        with pytest.raises(InvalidParameter, match="invalid t="):
            st.update([2.0], t)
    assert st._last is None  # a rejected sample leaves the trigger untouched
    np.testing.assert_array_equal(st.update([2.0], np.float64(0.0)), [1.0])
    for t in ("x", float("nan")):
        with pytest.raises(InvalidParameter, match="invalid t="):
            st.output(t)
    np.testing.assert_array_equal(st.output(0.05), [1.0])
