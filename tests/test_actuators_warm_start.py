"""WarmAllocator's dual simplex pivots (actuators.warm_start): the LP's optimum without calling the LP solver."""

from __future__ import annotations

import numpy as np
import pytest

from smm_dynamics.actuators import warm_start
from smm_dynamics.actuators.thrusters import allocate, antonello_thrusters
from smm_dynamics.actuators.warm_start import WarmAllocator

TS = antonello_thrusters()


@pytest.fixture
def lp_calls(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Counts the calls of WarmAllocator to the LP solver (allocate's own calls are not counted)."""
    calls: list[int] = []
    real = warm_start.linprog

    def counted(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(warm_start, "linprog", counted)
    return calls


@pytest.mark.parametrize("torque", [True, False])
def test_pivots_reach_the_lp_optimum_of_a_drifting_wrench(torque: bool, lp_calls: list[int]) -> None:
    """Each allocation equals allocate() (HiGHS) to 1e-12 N with the same cost and exactness; after
    the cold start the LP solver is never called (the walk stays within the jets' reach)."""
    warm = WarmAllocator(TS)
    rng = np.random.default_rng(3)
    w = rng.normal(size=6)
    saturated = 0
    for _ in range(600):
        w = w + 0.05 * rng.normal(size=6)
        wt = w if torque else np.r_[w[:3], 0.0, 0.0, 0.0]  # the vscmg-thrusters command: H_t sigma = 0
        a, b = warm(wt), allocate(TS, wt)
        np.testing.assert_allclose(a.sigma, b.sigma, rtol=0, atol=1e-12)
        assert a.exact == b.exact and abs(a.cost - b.cost) < 1e-12
        np.testing.assert_allclose(TS.mapping @ a.sigma, a.wrench, atol=1e-12)
        saturated += not b.exact
    assert saturated == 0 and warm.calls == 600
    assert warm.warm == 599 and len(lp_calls) == 1  # without the pivots: 531 (595 without torque) warm


def test_saturation_is_certified_without_the_lp_and_the_basis_is_kept(lp_calls: list[int]) -> None:
    """Beyond the jets' reach (a 40 N force) the dual ratio test has no entering jet: allocate's
    least-error result, no extra LP; the next reachable wrench is solved from the kept basis."""
    warm = WarmAllocator(TS)
    w = np.array([1.0, -0.5, 0.3, 0.2, 0.1, -0.3])
    warm(w)
    assert len(lp_calls) == 1  # the cold start
    big = np.array([40.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    a, b = warm(big), allocate(TS, big)
    np.testing.assert_allclose(a.sigma, b.sigma, atol=1e-12)
    assert not a.exact and len(lp_calls) == 1
    w2 = np.array([-1.0, 0.5, 0.3, -0.2, 0.1, 0.3])  # a new active set: pivots from the kept basis
    a2, b2 = warm(w2), allocate(TS, w2)
    np.testing.assert_allclose(a2.sigma, b2.sigma, atol=1e-12)
    assert a2.exact and len(lp_calls) == 1 and warm.warm == 1
