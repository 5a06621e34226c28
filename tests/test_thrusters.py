"""Thrusters: mapping by hand (r x f), LP allocation (exactness, bounds, optimality), PWM."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from smm_dynamics.actuators import (
    AllocationInfeasible,
    PulseWidthModulator,
    ThrusterSet,
    allocate,
    antonello_thrusters,
    pwm_on_times,
    thruster_mapping,
)
from smm_dynamics.exceptions import InvalidParameter, ShapeError

RNG = np.random.default_rng(3)


def _random_set(m: int, rng: np.random.Generator, smax: float = 5.0) -> ThrusterSet:
    d = rng.normal(size=(m, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return ThrusterSet(rng.uniform(-0.5, 0.5, (m, 3)), d, np.full(m, smax))


def test_mapping_columns_are_force_and_moment_by_hand() -> None:
    T = _random_set(7, RNG)
    H = thruster_mapping(T.positions, T.directions)
    for i in range(7):
        r, d = T.positions[i], T.directions[i]
        moment = np.array([r[1] * d[2] - r[2] * d[1], r[2] * d[0] - r[0] * d[2], r[0] * d[1] - r[1] * d[0]])
        np.testing.assert_allclose(H[:3, i], d, atol=1e-15)
        np.testing.assert_allclose(H[3:, i], moment, atol=1e-15)
    sigma = RNG.uniform(0, 5, 7)
    f = sum(sigma[i] * T.directions[i] for i in range(7))
    t = sum(np.cross(T.positions[i], sigma[i] * T.directions[i]) for i in range(7))
    np.testing.assert_allclose(T.wrench(sigma), np.concatenate([f, t]), atol=1e-13)


def test_antonello_layout_geometry_and_full_actuation() -> None:
    T = antonello_thrusters()
    assert T.n == 12
    np.testing.assert_array_equal(T.max_thrust, np.full(12, 5.0))
    # jets sit on the cube faces (|coordinate along the push| = 0.4 m) with a 0.3 m lever arm
    for r, d in zip(T.positions, T.directions, strict=True):
        k = int(np.argmax(np.abs(d)))
        assert r[k] == pytest.approx(-0.4 * np.sign(d[k]))
        assert np.sort(np.abs(r))[1:].tolist() == pytest.approx([0.3, 0.4])
    H = T.mapping
    assert np.linalg.matrix_rank(H) == 6
    # positive spanning: +-e_k of R^6 each reachable with 0 <= sigma (no upper bound)
    for k in range(6):
        for s in (1.0, -1.0):
            w = np.zeros(6)
            w[k] = s
            a = allocate(ThrusterSet(T.positions, T.directions, np.full(12, 1e3)), w, on_infeasible="raise")
            np.testing.assert_allclose(a.wrench, w, atol=1e-9)


def test_allocation_is_exact_when_feasible_and_respects_bounds() -> None:
    T = antonello_thrusters()
    for _ in range(20):
        w = RNG.uniform(-1, 1, 6) * np.array([4, 4, 4, 1, 1, 1])
        a = allocate(T, w, on_infeasible="raise")
        assert a.exact
        np.testing.assert_allclose(T.mapping @ a.sigma, w, atol=1e-8)
        assert np.all(a.sigma >= -1e-12) and np.all(a.sigma <= 5.0 + 1e-12)
        assert a.cost == pytest.approx(a.sigma.sum())
    # decoupled layout: the minimum total thrust of a pure force f_x is |f_x| (two jets)
    a = allocate(T, [3.0, 0, 0, 0, 0, 0])
    assert a.cost == pytest.approx(3.0)
    # torque-free force with rows selected: H_t sigma = 0 enforced (Antonello et al., Sec. VI, thrusters + wheels)
    a = allocate(T, [1.0, -2.0, 0.5, 0, 0, 0], rows=range(6))
    np.testing.assert_allclose(a.wrench, [1.0, -2.0, 0.5, 0, 0, 0], atol=1e-9)
    # only forces enforced: torques free, cost can only drop
    b = allocate(T, [1.0, -2.0, 0.5, 0, 0, 0], rows=[0, 1, 2])
    np.testing.assert_allclose(b.wrench[:3], [1.0, -2.0, 0.5], atol=1e-9)
    assert b.cost <= a.cost + 1e-9


def test_saturation_least_error_and_raise() -> None:
    T = antonello_thrusters()
    w = np.array([12.0, 0, 0, 0, 0, 0])  # two +x jets at 5 N give at most 10 N
    a = allocate(T, w)
    assert not a.exact
    assert a.wrench[0] == pytest.approx(10.0, abs=1e-7)
    assert np.abs(a.error).sum() == pytest.approx(2.0, abs=1e-6)
    assert np.all(a.sigma <= 5.0 + 1e-12)
    with pytest.raises(AllocationInfeasible) as exc:
        allocate(T, w, on_infeasible="raise")
    assert exc.value.residual == pytest.approx(2.0, abs=1e-6)


def _brute_force(T: ThrusterSet, A: np.ndarray, b: np.ndarray) -> float:
    """Minimum cost over all basic solutions (k basic thrusts, the others at a bound)."""
    m, k = T.n, A.shape[0]
    best = np.inf
    for basis in itertools.combinations(range(m), k):
        B = A[:, basis]
        if abs(np.linalg.det(B)) < 1e-12:
            continue
        rest = [i for i in range(m) if i not in basis]
        for at in itertools.product((0, 1), repeat=len(rest)):
            x = np.zeros(m)
            for i, up in zip(rest, at, strict=True):
                x[i] = T.max_thrust[i] if up else T.min_thrust[i]
            x[list(basis)] = np.linalg.solve(B, b - A[:, rest] @ x[rest])
            if np.all(x >= T.min_thrust - 1e-9) and np.all(x <= T.max_thrust + 1e-9):
                best = min(best, float(T.cost @ x))
    return best


def test_lp_optimum_equals_brute_force_vertex_enumeration() -> None:
    rng = np.random.default_rng(11)
    checked = 0
    infeasible = 0
    for _ in range(20):
        m = 6
        d = np.zeros((m, 3))
        ang = rng.uniform(0, 2 * np.pi, m)
        d[:, 0], d[:, 1] = np.cos(ang), np.sin(ang)
        pos = np.column_stack([rng.uniform(-0.4, 0.4, (m, 2)), np.zeros(m)])
        T = ThrusterSet(pos, d, np.full(m, 2.0), np.full(m, 0.1), rng.uniform(0.5, 2.0, m))
        rows = [0, 1, 5]  # planar problem: f_x, f_y, t_z
        w = np.zeros(6)
        w[rows] = rng.uniform(-1, 1, 3)
        brute = _brute_force(T, T.mapping[rows], w[rows])
        if not np.isfinite(brute):
            with pytest.raises(AllocationInfeasible):
                allocate(T, w, rows=rows, on_infeasible="raise")
            infeasible += 1
            continue
        a = allocate(T, w, rows=rows, on_infeasible="raise")
        assert a.cost == pytest.approx(brute, rel=1e-7, abs=1e-9)
        assert np.all(a.sigma >= 0.1 - 1e-12)
        checked += 1
    assert checked >= 5 and infeasible >= 1


def test_pwm_mean_thrust_within_minimum_impulse_bit() -> None:
    smax, T, tmin, res = 5.0, 0.05, 0.015, 0.005
    sigma = np.linspace(0, 5, 101)
    on = pwm_on_times(sigma, smax, T, tmin, res)
    mean = smax * on / T
    # per period: rounding error <= res/2, dead zone below the minimum pulse <= tmin
    assert np.all(np.abs(mean - sigma) <= smax * max(tmin, res / 2) / T + 1e-12)
    above = sigma * T / smax >= tmin + res / 2
    assert np.all(np.abs(mean - sigma)[above] <= smax * (res / 2) / T + 1e-12)
    assert np.all(np.isclose(on / res, np.round(on / res)))
    assert np.all((on == 0) | (on >= tmin - 1e-12))
    assert on[-1] == pytest.approx(T) and on[0] == 0.0


def test_pwm_error_feedback_keeps_accumulated_impulse_within_one_bit() -> None:
    rng = np.random.default_rng(5)
    pwm = PulseWidthModulator(np.full(3, 5.0), 0.05, 0.015, 0.005)
    commanded = np.zeros(3)
    delivered = np.zeros(3)
    dt = 0.005
    for k in range(400):
        s = rng.uniform(0.0, 1.0, 3)  # small commands: mostly below the minimum pulse
        pwm.update(s, k * 0.05)
        commanded += s * 0.05
        for j in range(10):  # integrate the on/off profile on the 5 ms grid
            delivered += pwm.thrust(k * 0.05 + j * dt) * dt
    assert np.all(np.abs(commanded - delivered) <= pwm.impulse_bit + 1e-9)
    assert pwm.impulse_bit[0] == pytest.approx(0.075)
    # without error feedback the dead zone loses impulse without bound
    raw = PulseWidthModulator(np.full(1, 5.0), error_feedback=False)
    lost = sum(0.05 * 1.0 - raw.update([1.0], 0.0)[0] * 5.0 for _ in range(100))
    assert lost == pytest.approx(100 * 0.05)  # 1 N needs a 10 ms pulse < 15 ms: never fires


def test_bad_inputs_raise() -> None:
    with pytest.raises(ShapeError):
        thruster_mapping(np.zeros((3, 3)), np.zeros((2, 3)))
    with pytest.raises(InvalidParameter):
        thruster_mapping(np.zeros((1, 3)), [[1.0, 1.0, 0.0]])
    with pytest.raises(InvalidParameter):
        ThrusterSet(np.zeros((1, 3)), [[1.0, 0.0, 0.0]], [-1.0])
    with pytest.raises(InvalidParameter):
        allocate(antonello_thrusters(), np.zeros(6), rows=[7])
    with pytest.raises(InvalidParameter):
        pwm_on_times([1.0], 5.0, 0.05, 0.1)


def test_hostile_numbers_and_types_are_named_errors():
    from smm_dynamics.actuators.thrusters import PulseWidthModulator, allocate, antonello_thrusters, pwm_on_times
    from smm_dynamics.exceptions import InvalidParameter, ShapeError

    jets = antonello_thrusters()
    cases = [  # each raised a raw OverflowError, ValueError, TypeError or UFuncTypeError before
        ("sigma", lambda: pwm_on_times([10**400], 1.0, 0.05)),
        ("period", lambda: pwm_on_times([1.0], 1.0, "x")),
        ("t0", lambda: PulseWidthModulator([1.0]).update([0.5], "x")),
        ("invalid t=", lambda: PulseWidthModulator([1.0]).thrust("x")),
        ("rows", lambda: allocate(jets, np.zeros(6), rows="ab")),
        ("rows", lambda: allocate(jets, np.zeros(6), rows=[1.5])),
        ("tol", lambda: allocate(jets, np.zeros(6), tol="x")),
        ("max_thrust", lambda: antonello_thrusters(max_thrust="a")),
    ]
    for name, call in cases:
        with pytest.raises(InvalidParameter, match=name):
            call()
    with pytest.raises(ShapeError, match="max_thrust"):
        pwm_on_times([1.0, 2.0], [1.0, 2.0, 3.0], 0.05)
    np.testing.assert_array_equal(pwm_on_times([2.5], 5.0, np.float64(0.05)), [0.025])  # numpy scalars pass


def test_warm_allocator_equals_the_lp_and_mostly_skips_it() -> None:
    """WarmAllocator: the same optimal thrusts as allocate() on a slowly varying wrench, including
    saturated (least-error) commands, with most calls solved from the previous optimal dual."""
    from smm_dynamics.actuators.thrusters import allocate, antonello_thrusters
    from smm_dynamics.actuators.warm_start import WarmAllocator

    ts = antonello_thrusters()
    warm = WarmAllocator(ts)
    rng = np.random.default_rng(3)
    w = rng.normal(size=6)
    for _ in range(200):
        w = w + 0.05 * rng.normal(size=6)
        a, b = warm(w), allocate(ts, w)
        np.testing.assert_allclose(a.sigma, b.sigma, atol=1e-12)
        assert a.exact == b.exact and abs(a.cost - b.cost) < 1e-12
    assert warm.calls == 200 and warm.warm > 150  # measured 190
    big = np.array([40.0, 0, 0, 0, 0, 0])  # beyond the jets: least-error fallback, as allocate
    a, b = warm(big), allocate(ts, big)
    np.testing.assert_allclose(a.sigma, b.sigma, atol=1e-12)
    assert not a.exact
    with pytest.raises(InvalidParameter):
        WarmAllocator(ts, rows=[7])
    with pytest.raises(ShapeError):
        warm(np.zeros(5))
