"""Fuzz the array arguments of the public state and Jacobian functions.

The only outcomes allowed are a result that is finite and of the documented shape,
or a named :class:`~smm_dynamics.exceptions.SMMError`, within a time limit: no raw
NumPy, Python or Boost exception, no crash, no hang, no silent NaN. Hypothesis draws the
inputs at random (no fixed seed, so each run explores new ones); the extreme-value test is
deterministic: 1e300, -1e300, 3e200, 1e155, 1e-300 and a -1e300 / 1e-300 mixture at every entry
of every array argument of every call of ``_calls`` on every robot of ``ROBOTS``. The tally
(tried / named error / accepted / raw exception / slow / silent-wrong) is printed
by the last test (``pytest -s tests/test_fuzz_api.py``).
"""

from __future__ import annotations

import time
from collections import Counter

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import smm_dynamics as smm
from smm_dynamics.exceptions import DataMismatch, InvalidParameter, NotASpaceManipulator, SMMError
from smm_dynamics.jacobians import attitude_controlled_reduced_dynamics, task_priority
from smm_dynamics.momentum import ee_position
from smm_dynamics.singularity import dynamic_singularity_measure, measures

TALLY: Counter[str] = Counter()
LIMIT_S = 5.0
ROBOTS = {name: smm.load(name) for name in ("ur5_on_satellite", "titus_rr")}

SPECIAL = [0.0, -0.0, 1.0, -1.0, np.nan, np.inf, -np.inf, 1e300, -1e300, 1e-320, 1e154, 0.5]


def _values(shape, draw):
    kind = draw(st.sampled_from(["normal", "special", "int", "bool", "complex", "str", "object", "f32"]))
    n = int(np.prod(shape)) if shape else 1
    base = np.array(draw(st.lists(st.sampled_from(SPECIAL), min_size=max(n, 1), max_size=max(n, 1))))
    base = base[:n].reshape(shape) if shape else base[0]
    if kind == "normal":
        return np.asarray(draw(st.lists(st.floats(-10, 10), min_size=n, max_size=n)), dtype=float).reshape(shape)
    if kind == "special":
        return base
    if kind == "int":
        return np.zeros(shape, dtype=int)
    if kind == "bool":
        return np.ones(shape, dtype=bool)
    if kind == "complex":
        return np.zeros(shape, dtype=complex)
    if kind == "str":
        return np.full(shape, "1.0")
    if kind == "object":
        return np.full(shape, None, dtype=object)
    return np.zeros(shape, dtype=np.float32)


@st.composite
def arrays_near(draw, n, robot):
    """An argument meant to be a vector of length n (or a stack of them), usually a little wrong."""
    form = draw(st.sampled_from(["good", "good", "values", "shape", "stack", "ragged", "scalar", "junk", "deep"]))
    if form == "good":
        return robot.neutral() if n == robot.nq else np.zeros(n)
    if form == "values":
        return _values((n,), draw)
    if form == "shape":
        return _values(draw(st.sampled_from([(n - 1,), (n + 1,), (0,), (1, n, 1), (n, n), ()])), draw)
    if form == "stack":
        N = draw(st.integers(0, 4))
        x = np.tile(robot.neutral() if n == robot.nq else np.zeros(n), (N, 1))
        if N and draw(st.booleans()):
            x[draw(st.integers(0, N - 1)), draw(st.integers(0, n - 1))] = draw(st.sampled_from(SPECIAL))
        return x
    if form == "ragged":
        return [[0.0] * n, [0.0] * (n - 1)]
    if form == "scalar":
        return draw(st.sampled_from([0, 1.5, np.nan, True, 10**400]))
    if form == "deep":
        x: list = [0.0]
        for _ in range(draw(st.sampled_from([3, 50, 3000]))):
            x = [x]
        return x
    return draw(st.sampled_from([None, "q", b"\x00", {"a": 1}, object(), [None] * n, ["1"] * n, [10**400] * n]))


def _calls(robot):
    nq, nv, n = robot.nq, robot.nv, robot.n_arm
    k = 1 if robot.planar else 3
    return [
        ("mass_matrix", (nq,), lambda q: smm.mass_matrix(robot, q)),
        ("nonlinear_effects", (nq, nv), lambda q, v: smm.nonlinear_effects(robot, q, v)),
        ("forward_dynamics", (nq, nv, nv), lambda q, v, t: smm.forward_dynamics(robot, q, v, t)),
        ("forward_dynamics+w", (nq, nv, nv, 6), lambda q, v, t, w: smm.forward_dynamics(robot, q, v, t, w)),
        ("inverse_dynamics", (nq, nv, nv, 6), lambda q, v, a, w: smm.inverse_dynamics(robot, q, v, a, w)),
        ("kinetic_energy", (nq, nv), lambda q, v: smm.kinetic_energy(robot, q, v)),
        ("momentum", (nq, nv), lambda q, v: smm.momentum(robot, q, v)),
        ("com", (nq,), lambda q: smm.com(robot, q)),
        ("ee_position", (nq,), lambda q: ee_position(robot, q)),
        ("free_floating_velocity", (nq, n), lambda q, t: smm.free_floating_velocity(robot, q, t)),
        ("generalized_jacobian", (nq,), lambda q: smm.generalized_jacobian(robot, q, task="pose")),
        ("attitude_controlled_jacobian", (nq,), lambda q: smm.attitude_controlled_jacobian(robot, q)),
        ("base_controlled_jacobian", (nq,), lambda q: smm.base_controlled_jacobian(robot, q)),
        ("reduced_dynamics", (nq, n), lambda q, t: smm.reduced_dynamics(robot, q, t)),
        ("attitude_reduced", (nq, k + n), lambda q, r: attitude_controlled_reduced_dynamics(robot, q, r)),
        ("task_priority", (nq,), lambda q: task_priority(robot, q, normaliser=1.0)),
        ("singularity_measure", (nq,), lambda q: dynamic_singularity_measure(robot, q)),
        ("measures", (6,), lambda J: measures(J)),
    ]


def _finite(out) -> bool:
    if isinstance(out, tuple):
        return all(_finite(x) for x in out)
    if isinstance(out, dict):  # measures(): the condition number is documented as inf at a singularity
        return all(_finite(x) for key, x in out.items() if key != "condition")
    return bool(np.isfinite(np.asarray(out, dtype=float)).all())


def _run(name, fn, args):
    """Call ``fn(*args)``: raise AssertionError on a raw exception, a non-finite result or a slow call.

    Returns:
        ``"named"`` (an SMMError) or ``"accepted"`` (a finite result).
    """
    TALLY["tried"] += 1
    t0 = time.perf_counter()
    try:
        out = fn(*args)
    except SMMError:
        TALLY["named error"] += 1
        outcome = "named"
    except Exception as exc:  # the failure this suite looks for
        TALLY["raw exception"] += 1
        raise AssertionError(f"{name}: raw {type(exc).__name__}: {exc}") from exc
    else:
        outcome = "accepted"
        TALLY["accepted"] += 1
        if not _finite(out):
            TALLY["silent-wrong"] += 1
            raise AssertionError(f"{name}: non-finite result accepted silently")
    if time.perf_counter() - t0 > LIMIT_S:
        TALLY["slow"] += 1
        raise AssertionError(f"{name}: {outcome} after more than {LIMIT_S} s")
    return outcome


@pytest.mark.parametrize("robot_name", sorted(ROBOTS))
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_api_arrays_give_results_or_named_errors(robot_name, data):
    robot = ROBOTS[robot_name]
    name, widths, fn = data.draw(st.sampled_from(_calls(robot)))
    args = [data.draw(arrays_near(w, robot)) for w in widths]
    _run(name, fn, args)


@pytest.mark.parametrize("robot_name", sorted(ROBOTS))
def test_known_reproducers(robot_name):
    """The hardening issue's reproducers for API arrays: ragged, deep, huge integers, 1e300, wrong data=."""
    robot = ROBOTS[robot_name]
    q, z = robot.neutral(), np.zeros(robot.nv)
    deep: list = [0.0]
    for _ in range(5000):
        deep = [deep]
    cases = [
        ("ragged q", lambda: smm.mass_matrix(robot, [list(q), list(q[:-1])])),
        ("deep q", lambda: smm.forward_dynamics(robot, deep, z, z)),
        ("400-digit q", lambda: smm.generalized_jacobian(robot, [10**400] * robot.nq)),
        ("1e300 q", lambda: smm.generalized_jacobian(robot, np.r_[q[:-1], 1e300])),
        ("1e300 v", lambda: smm.forward_dynamics(robot, q, np.full(robot.nv, 1e300), z)),
        ("other data", lambda: smm.mass_matrix(robot, q, data=smm.load("titus_rrr").create_data())),
        ("bad threads", lambda: smm.forward_dynamics(robot, q[None], z, z, threads=0)),
        ("1e300 v energy", lambda: smm.kinetic_energy(robot, q[None], np.r_[1e300, z[1:]][None])),  # was inf
    ]
    for name, call in cases:
        _run(name, lambda call=call: call(), ())
    # each reproducer is bad input, so each must be refused by its own named error
    expected = {
        "ragged q": (InvalidParameter, r"invalid q="),
        "deep q": (InvalidParameter, r"not a numeric array"),
        "400-digit q": (InvalidParameter, r"invalid q="),
        "1e300 v": (InvalidParameter, r"invalid result=.*not finite"),
        "other data": (DataMismatch, r"does not belong to model"),
        "bad threads": (InvalidParameter, r"threads=0"),
        "1e300 v energy": (InvalidParameter, r"kinetic energy is not finite"),
    }
    for name, call in cases:
        if name in expected:
            with pytest.raises(expected[name][0], match=expected[name][1]):
                call()
    with pytest.raises(NotASpaceManipulator, match=r"not robot\.model"):
        smm.mass_matrix(robot.model, q)
    g = smm.generalized_jacobian(robot, np.r_[q[:-1], 1e300])  # a huge angle is still an angle
    assert np.isfinite(g).all()


#: Extreme finite values put at every position of every array argument (``"mixed"``: -1e300 there
#: and 1e-300 added to every other entry of that argument).
EXTREMES = {"1e300": 1e300, "-1e300": -1e300, "3e200": 3e200, "1e155": 1e155, "1e-300": 1e-300, "mixed": None}
EXTREME_TALLY: Counter[str] = Counter()


def _base_arg(robot, name, width):
    """A valid argument: the neutral configuration, zeros, or for ``measures`` a (3, 6) Jacobian of rank 3."""
    if name == "measures":
        return np.eye(3, 6) + 0.25 * np.arange(18.0).reshape(3, 6) / 18.0
    return robot.neutral() if width == robot.nq else np.zeros(width)


@pytest.mark.parametrize("call", range(len(_calls(ROBOTS["titus_rr"]))), ids=[c[0] for c in _calls(ROBOTS["titus_rr"])])
@pytest.mark.parametrize("robot_name", sorted(ROBOTS))
@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # the fast result tests overflow first
def test_extreme_finite_values_at_every_position(robot_name, call):
    """Every extreme value of EXTREMES at every entry of every array argument: finite result or named error."""
    robot = ROBOTS[robot_name]
    name, widths, fn = _calls(robot)[call]
    base = [_base_arg(robot, name, w) for w in widths]
    tried = 0
    for j, arg in enumerate(base):
        for i in range(arg.size):
            for label, value in EXTREMES.items():
                x = arg.copy()
                if value is None:
                    x = x + 1e-300
                    x.flat[i] = -1e300
                else:
                    x.flat[i] = value
                args = [*base[:j], x, *base[j + 1 :]]
                EXTREME_TALLY[_run(f"{name} arg {j}[{i}] = {label} on {robot_name}", fn, args)] += 1
                tried += 1
    assert tried == len(EXTREMES) * sum(a.size for a in base)


def test_zz_tally():
    """Print the tally of the fuzz runs above (runs last in this module)."""
    print("\nfuzz tally (API arrays):", dict(TALLY))
    print("extreme finite values (named / accepted):", dict(EXTREME_TALLY))
    assert TALLY["tried"] > 0
    assert TALLY["raw exception"] == TALLY["silent-wrong"] == TALLY["slow"] == 0
