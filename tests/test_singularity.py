"""Tests of smm_dynamics.singularity: measures and dynamic singularities."""

from __future__ import annotations

import numpy as np
import pytest

import smm_dynamics as smm
from smm_dynamics.exceptions import InvalidParameter, ShapeError
from smm_dynamics.jacobians import generalized_jacobian
from smm_dynamics.singularity import dynamic_singularity_measure, measures


def test_measures_known_matrix():
    U, _ = np.linalg.qr(np.random.default_rng(0).normal(size=(3, 3)))
    V, _ = np.linalg.qr(np.random.default_rng(1).normal(size=(5, 5)))
    S = np.zeros((3, 5))
    S[[0, 1, 2], [0, 1, 2]] = [4.0, 2.0, 0.5]
    J = U @ S @ V.T
    m = measures(J, normaliser=2.0)
    assert m["sigma_min"] == pytest.approx(0.5)
    assert m["manipulability"] == pytest.approx(4.0)
    assert m["manipulability"] == pytest.approx(np.sqrt(np.linalg.det(J @ J.T)))
    assert m["condition"] == pytest.approx(8.0)
    assert m["normalised_product"] == pytest.approx(2.0)
    mb = measures(np.stack([J, 2 * J]))
    np.testing.assert_allclose(mb["sigma_min"], [0.5, 1.0])
    np.testing.assert_allclose(mb["manipulability"], [4.0, 32.0])
    sing = measures(np.array([[1.0, 2.0], [2.0, 4.0]]))
    assert sing["sigma_min"] < 1e-15 and sing["condition"] > 1e15
    with pytest.raises(ShapeError):
        measures(np.ones(3))
    with pytest.raises(InvalidParameter):
        measures(J, normaliser=0.0)


def test_dynamic_singularity_measure_is_gjm_sigma_min():
    robot = smm.load("titus_rrr")
    rng = np.random.default_rng(5)
    Q = np.stack(
        [robot.configuration(rng.normal(size=2), rng.uniform(-3, 3), rng.uniform(-3, 3, 3)) for _ in range(6)]
    )
    s = dynamic_singularity_measure(robot, Q)
    G = generalized_jacobian(robot, Q)
    expected = [np.sqrt(np.linalg.eigvalsh(g @ g.T)[0]) for g in G]
    np.testing.assert_allclose(s, expected, rtol=1e-10)
    assert dynamic_singularity_measure(robot, Q[0]) == pytest.approx(expected[0], rel=1e-10)
