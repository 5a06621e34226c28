import numpy as np
import pytest

from smm_dynamics.cmg import Cluster
from smm_dynamics.cmg.steering.base import normalized_problem, validate_command_inputs
from smm_dynamics.exceptions import InvalidParameter, ShapeError


def test_validate_command_inputs():
    c = Cluster.pyramid()
    g, tau, t = validate_command_inputs(c, [0, 0, 0, 0], [1, 2, 3], 0)
    assert g.shape == (4,) and tau.shape == (3,) and t == 0.0
    with pytest.raises(ShapeError):
        validate_command_inputs(c, np.zeros(3), np.zeros(3), 0.0)
    with pytest.raises(ShapeError):
        validate_command_inputs(c, np.zeros(4), np.zeros(2), 0.0)
    with pytest.raises(InvalidParameter, match="tau_ref"):
        validate_command_inputs(c, np.zeros(4), [np.nan, 0, 0], 0.0)
    with pytest.raises(InvalidParameter, match="gamma"):
        validate_command_inputs(c, [np.inf, 0, 0, 0], np.zeros(3), 0.0)
    with pytest.raises(InvalidParameter, match="t"):
        validate_command_inputs(c, np.zeros(4), np.zeros(3), float("nan"))
    with pytest.raises(InvalidParameter, match="cluster"):
        validate_command_inputs("pyramid", np.zeros(4), np.zeros(3), 0.0)


def test_normalized_problem_is_J_over_mu():
    rng = np.random.default_rng(0)
    c = Cluster.pyramid(h=[1.0, 2.0, 3.0, 4.0])
    g = rng.normal(size=4)
    F, tau, mu = normalized_problem(c, g, np.ones(3))
    assert mu == 2.5
    assert np.allclose(mu * F, c.jacobian(g))
    cp = Cluster.parallel(2, h=2.0)
    F, tau, mu = normalized_problem(cp, np.array([0.1, 0.2]), np.array([1.0, 2.0, 3.0]))
    assert F.shape == (2, 2) and np.allclose(tau, [1.0, 2.0])
    assert np.allclose(cp.output_basis @ (mu * F), cp.jacobian([0.1, 0.2]))
