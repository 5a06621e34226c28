"""docs/fidelity.md is the table smm_dynamics.fidelity generates from the scenario metrics (it cannot go stale)."""

from __future__ import annotations

from pathlib import Path

import pytest

from smm_dynamics import fidelity
from smm_dynamics.exceptions import InvalidParameter

DOC = Path(__file__).resolve().parents[1] / "docs" / "fidelity.md"


@pytest.fixture(scope="module")
def metrics():
    """Metrics of every run the claims read (about a minute on two processes)."""
    return fidelity.measure_all(workers=2)


def test_committed_table_is_the_generated_one(metrics):
    assert DOC.read_text() == fidelity.generate(metrics), "regenerate: python -m smm_dynamics.fidelity docs/fidelity.md"


def test_every_match_is_within_its_tolerance(metrics):
    """Recompute each status from the numbers: a 'match' is within tolerance, anything else has a reason."""
    n_match = 0
    for c in fidelity.CLAIMS:
        ours = c.measure(metrics)
        st = fidelity.status(c, ours)
        if st == "match":
            n_match += 1
            if c.kind == "rel":
                assert abs(ours - c.value) <= c.tol * abs(c.value), c.what
            elif c.kind == "abs":
                assert abs(ours - c.value) <= c.tol, c.what
            elif c.kind == "holds":
                assert ours is True or bool(ours), c.what
        else:
            assert c.reason, c.what
    assert f"{n_match} match" in DOC.read_text()


def test_status_rules():
    c = fidelity.Claim("x", "y", "1", 1.0, lambda M: 1.1, "rel", 0.2)
    assert fidelity.status(c, 1.1) == "match" and fidelity.status(c, 1.3) == "mismatch"
    assert fidelity.status(c, None) == "not reproduced"
    below = fidelity.Claim("x", "y", "< 1", 1.0, lambda M: 0.5, "below")
    assert fidelity.status(below, 0.5) == "match" and fidelity.status(below, 1.5) == "mismatch"
    unexplained = fidelity.Claim("x", "y", "1", 1.0, lambda M: 5.0, "rel", 0.1)
    old = fidelity.CLAIMS[:]
    fidelity.CLAIMS[:] = [unexplained]
    try:
        with pytest.raises(InvalidParameter, match="needs a reason"):
            fidelity.generate({})
    finally:
        fidelity.CLAIMS[:] = old


def test_antonello_drift_arithmetic():
    """+-40 cm of base drift with VSCMGs needs 0.40 x 147.24 / 27.24 = 2.16 m of arm-CoM excursion."""
    import smm_dynamics as smm

    robot = smm.load("antonello2019_smm")
    arm = robot.total_mass - robot.base_inertia.mass
    assert arm == pytest.approx(27.24, abs=1e-9)
    assert 0.40 * robot.total_mass / arm == pytest.approx(2.16, abs=0.01)
