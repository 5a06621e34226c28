"""Tests of smm_dynamics.singularity: measures and dynamic singularities."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

import smm_dynamics as smm
from smm_dynamics.exceptions import InvalidParameter, ShapeError
from smm_dynamics.jacobians import attitude_controlled_jacobian, generalized_jacobian
from smm_dynamics.model.loader import load_string
from smm_dynamics.singularity import (
    SearchSettings,
    dynamic_singularity_measure,
    find_dynamic_singularities,
    measures,
)


def _load_oracle():
    if "smm_bench_gjm_numpy" in sys.modules:
        return sys.modules["smm_bench_gjm_numpy"].NumpyGJM
    path = Path(__file__).resolve().parents[1] / "benchmarks" / "gjm_numpy.py"
    spec = importlib.util.spec_from_file_location("smm_bench_gjm_numpy", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod.NumpyGJM


NumpyGJM = _load_oracle()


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
    Q = np.stack([robot.configuration(rng.normal(size=2), rng.uniform(-3, 3), rng.uniform(-3, 3, 3)) for _ in range(6)])
    s = dynamic_singularity_measure(robot, Q)
    G = generalized_jacobian(robot, Q)
    expected = [np.sqrt(np.linalg.eigvalsh(g @ g.T)[0]) for g in G]
    np.testing.assert_allclose(s, expected, rtol=1e-10)
    assert dynamic_singularity_measure(robot, Q[0]) == pytest.approx(expected[0], rel=1e-10)


# --------------------------------------------------------------------------- Titus 1998, Fig. 15, Eq. 182

TITUS_RR = Path(__file__).resolve().parents[1] / "urdf" / "titus_rr.urdf"
OFFSET = 0.2  # lateral offset of the link-1 centre of mass from the joint line [m]


def titus_rr_offset():
    """titus_rr with the first link's CoM moved OFFSET off the line joining joints 1 and 2 (Fig. 15)."""
    text = TITUS_RR.read_text()
    head, tail = text.split('<link name="link1">', 1)
    tail = tail.replace('<origin xyz="0.5 0 0" rpy="0 0 0"/>', f'<origin xyz="0.5 {OFFSET} 0" rpy="0 0 0"/>', 1)
    return load_string(head + '<link name="link1">' + tail, root="planar", ee_frame="ee", name="titus_rr_fig15")


def fig15_parameters(robot):
    """m0, m1 [kg] and the planar vectors a1 (joint 1 -> CoM 1), b1 (CoM 1 -> joint 2), link-1 axes [m].

    Read off the Pinocchio model parameters; checks the assumptions of Eqs. 180-182: the base
    CoM at the base frame origin, and the CoM of link 2 on the line from joint 2 to the end effector.
    """
    model = robot.model
    j1, j2 = model.getJointId("joint1"), model.getJointId("joint2")
    np.testing.assert_allclose(model.inertias[1].lever, 0.0, atol=1e-15)
    a1 = np.array(model.inertias[j1].lever)[:2]
    b1 = np.array(model.jointPlacements[j2].translation)[:2] - a1
    c2 = np.array(model.inertias[j2].lever)[:2]
    pe = np.array(model.frames[robot.ee_frame_id].placement.translation)[:2]
    assert abs(c2[0] * pe[1] - c2[1] * pe[0]) < 1e-15 and c2 @ pe > 0  # a2 || a2 + b2 (Eq. 180)
    return model.inertias[1].mass, model.inertias[j1].mass, a1, b1


def eq_182_candidates(m0, m1, a1, b1):
    """The four solutions of Eq. 182 in [0, 2 pi): +-cos(theta_2) = (a1 + b1).w / (|a1 + b1| |w|).

    ``w = m0 a1 + (m0 + m1) b1``. With theta_2 measured counter-clockwise from ``a1 + b1`` (the
    joint axis is +z), ``a2 + b2`` is collinear with ``w`` (Eq. 180) for the pair of solutions on
    the side of ``w``: ``theta_2 = s alpha`` and ``s alpha + pi`` with ``alpha = arccos(rhs)`` and
    ``s`` the sign of ``((a1 + b1) x w)_z``. Returns ``(singular pair, other pair)``.
    """
    w = m0 * a1 + (m0 + m1) * b1
    d = a1 + b1
    rhs = (d @ w) / (np.linalg.norm(d) * np.linalg.norm(w))  # Eq. 182
    alpha = np.arccos(rhs)
    s = np.sign(d[0] * w[1] - d[1] * w[0]) or 1.0
    wrap = lambda t: np.sort(np.mod(t, 2 * np.pi))  # noqa: E731
    return wrap([s * alpha, s * alpha + np.pi]), wrap([-s * alpha, np.pi - s * alpha])


def eq_182_roots(m0, m1, a1, b1):
    """The two singular values of theta_2 of Eq. 182, in [0, 2 pi)."""
    return eq_182_candidates(m0, m1, a1, b1)[0]


def _arm_det(robot, phi, t1, t2):
    q = robot.configuration([0.7, -0.4], phi, [t1, t2])
    return np.linalg.det(attitude_controlled_jacobian(robot, q)[:, 1:])


@pytest.mark.parametrize("offset_model", [True, False])
def test_attitude_controlled_singularities_eq_182(offset_model):
    """Fig. 15: exactly two singular theta_2, those of Eq. 182, for any theta_1 and base angle."""
    robot = titus_rr_offset() if offset_model else smm.load("titus_rr")
    m0, m1, a1, b1 = fig15_parameters(robot)
    np.testing.assert_allclose(a1, [0.5, OFFSET if offset_model else 0.0], atol=1e-15)
    assert (m0, m1) == (100.0, 20.0)
    expected, others = eq_182_candidates(m0, m1, a1, b1)
    if not offset_model:
        np.testing.assert_allclose(expected, [0.0, np.pi], atol=1e-15)  # the kinematic singularities
    else:
        assert np.abs(np.sin(expected)).min() > 0.01  # moved off the kinematic singularities
        assert np.abs((others - expected + np.pi) % (2 * np.pi) - np.pi).min() > 0.1  # four distinct roots
    rng = np.random.default_rng(31)
    grid = np.linspace(0.0, 2 * np.pi, 1441)
    for phi, t1 in rng.uniform(-np.pi, np.pi, (4, 2)):
        d = np.array([_arm_det(robot, phi, t1, t) for t in grid])
        # shift the grid off exact roots so that sign changes are counted once
        if (np.abs(d) < 1e-14).any():
            grid2 = grid + 1e-3
            d = np.array([_arm_det(robot, phi, t1, t) for t in grid2])
        else:
            grid2 = grid
        idx = np.nonzero(np.sign(d[:-1]) != np.sign(d[1:]))[0]
        assert len(idx) == 2  # exactly two singular values of theta_2, for any theta_1 and base angle

        def det(t, phi=phi, t1=t1):
            return _arm_det(robot, phi, t1, t)

        roots = np.sort([np.mod(brentq(det, grid2[i], grid2[i + 1], xtol=1e-14), 2 * np.pi) for i in idx])
        dist = np.abs((roots - expected + np.pi) % (2 * np.pi) - np.pi)
        assert dist.max() < 1e-9
        # det = K sin(theta_2 - theta_2*) (u3 turns with theta_2, u2 does not): the other two
        # solutions of Eq. 182 (wrong side of w) are regular, exactly as far from singular as that says
        scale = abs(det(np.pi / 2 + expected[0]))
        ratios = [abs(det(t)) / scale for t in others]
        np.testing.assert_allclose(ratios, np.abs(np.sin(others - expected[0])), rtol=1e-9, atol=1e-12)
        # and at the roots the arm columns of J_bac lose rank exactly
        for t in expected:
            q = robot.configuration([0.7, -0.4], phi, [t1, t])
            assert measures(attitude_controlled_jacobian(robot, q)[:, 1:])["sigma_min"] < 1e-12


def test_full_bac_jacobian_singularities_are_points():
    """With omega_B as an input, J_bac (2 x 3) is singular only at isolated points (u1 || u2 || u3)."""
    robot = titus_rr_offset()
    a1 = np.array([0.5, OFFSET])
    t2 = eq_182_roots(100.0, 20.0, a1, np.array([1.0, 0.0]) - a1)[0]
    t1_grid = np.linspace(-np.pi, np.pi, 721)
    Q = np.stack([robot.configuration([0.1, 0.2], 0.3, [t1, t2]) for t1 in t1_grid])
    s_full = measures(attitude_controlled_jacobian(robot, Q))["sigma_min"]
    s_arm = measures(attitude_controlled_jacobian(robot, Q)[:, :, 1:])["sigma_min"]
    assert s_arm.max() < 1e-9  # the arm columns are singular along the whole line theta_2 = theta_2*
    assert (s_full < 0.05 * s_full.max()).mean() < 0.05  # ... the full Jacobian only near isolated theta_1
    assert s_full.min() < 1e-2 * s_full.max()


# --------------------------------------------------------------------------- free-floating singularities


def test_titus_rr_free_floating_singularities_near_0_and_pi_on_curves():
    robot = smm.load("titus_rr")
    res = find_dynamic_singularities(robot, SearchSettings(samples=3000, candidates=60, seed=3))
    assert len(res.sigma_min) >= 40
    # the result is the (K, nq) array of configurations
    assert isinstance(res, np.ndarray) and res.shape == (len(res.sigma_min), robot.nq)
    np.testing.assert_array_equal(res, res.configurations)
    assert (res.sigma_min < 1e-9).all()
    arm = robot.arm_angles(res.configurations)
    t2 = (arm[:, 1] + np.pi) % (2 * np.pi) - np.pi
    near0 = np.abs(t2) < 0.5
    nearpi = np.abs(np.abs(t2) - np.pi) < 0.5
    assert (near0 | nearpi).all() and near0.sum() >= 5 and nearpi.sum() >= 5
    # the oracle agrees that each is singular, and the directions are the null directions of J*^T
    oracle = NumpyGJM(robot)
    for q, u in zip(res.configurations, res.directions, strict=True):
        G = oracle.gjm(q)
        assert abs(np.linalg.det(G)) < 1e-8
        assert np.linalg.norm(u) == pytest.approx(1.0) and np.abs(u @ G).max() < 1e-8
    # curves, not points: theta_2 of the singular set changes with theta_1, and every theta_1 has one
    for band in (near0, nearpi):
        assert np.ptp(arm[band, 0] % (2 * np.pi)) > 2.0
        assert np.std(np.where(t2[band] < 0, t2[band] + 2 * np.pi, t2[band]) if band is nearpi else t2[band]) > 0.05

    def det(t1, t2):
        return np.linalg.det(generalized_jacobian(robot, robot.configuration(None, None, [t1, t2])))

    def singular_theta_2(t1, centre):  # the root theta_2(theta_1) of the band around `centre`
        assert np.sign(det(t1, centre - 0.6)) != np.sign(det(t1, centre + 0.6))
        return brentq(lambda t: det(t1, t), centre - 0.6, centre + 0.6, xtol=1e-14)

    t1s = np.linspace(-np.pi, np.pi, 13)
    for centre in (0.0, np.pi):
        roots = np.array([singular_theta_2(t1, centre) for t1 in t1s])  # one for every theta_1: a curve
        assert np.ptp(roots) > 0.3  # ... that bends away from the kinematic line theta_2 = centre
        # the arm is mirror-symmetric (CoMs on the joint lines): theta_2(-theta_1) = -theta_2(theta_1)
        np.testing.assert_allclose(roots + roots[::-1], 2 * centre, atol=1e-10)
        for t1, r in zip(t1s, roots, strict=True):
            assert dynamic_singularity_measure(robot, robot.configuration(None, None, [t1, r])) < 1e-9
    # every configuration found by the search lies on these curves
    for (t1, t2), band0 in zip(arm, near0, strict=True):
        centre = 0.0 if band0 else np.pi
        r = singular_theta_2(t1, centre)
        assert abs((t2 - r + np.pi) % (2 * np.pi) - np.pi) < 1e-7


def test_redundant_arm_singularities_wide_jacobian():
    robot = smm.load("titus_rrr")
    res = find_dynamic_singularities(robot, SearchSettings(samples=1500, candidates=24, seed=1))
    assert len(res.sigma_min) >= 10
    oracle = NumpyGJM(robot)
    for q in res.configurations:
        G = oracle.gjm(q)
        assert G.shape == (2, 3)
        sv = np.linalg.svd(G, compute_uv=False)  # sqrt of the eigenvalues of G G^T, without squaring
        assert sv[-1] < 1e-9 and sv[0] > 1e-2  # rank exactly 1


def test_spatial_arm_singularities():
    robot = smm.load("ur5_on_satellite")
    res = find_dynamic_singularities(robot, SearchSettings(samples=600, candidates=12, seed=2))
    assert len(res.sigma_min) >= 3 and (res.sigma_min < 1e-9).all()
    G = generalized_jacobian(robot, res.configurations)
    assert (np.linalg.svd(G, compute_uv=False)[:, -1] < 1e-9).all()


def test_joint_limits_and_singularity_free_design():
    robot = smm.load("titus_rr")
    limits = (np.array([-np.pi / 2, -np.pi]), np.array([np.pi / 2, np.pi]))  # Sec. 4.4
    res = find_dynamic_singularities(robot, SearchSettings(samples=1000, candidates=20), joint_limits=limits)
    assert len(res.sigma_min) >= 10
    arm = robot.arm_angles(res.configurations)
    assert (arm[:, 0] >= -np.pi / 2).all() and (arm[:, 0] <= np.pi / 2).all()
    # Sec. 4.5: the RRP design is free of dynamic singularities within its prismatic limits
    rrp = smm.load("titus_rrp")
    assert len(find_dynamic_singularities(rrp, SearchSettings(samples=1000, candidates=16)).sigma_min) == 0
    rng = np.random.default_rng(4)
    lo, hi = np.array([-np.pi, -np.pi, 0.6667]), np.array([np.pi, np.pi, 1.3333])
    Q = np.tile(rrp.neutral(), (2000, 1))
    Q[:, rrp.n_base_q :] = rng.uniform(lo, hi, (2000, 3))
    assert dynamic_singularity_measure(rrp, Q).min() > 0.3
    with pytest.raises(InvalidParameter):
        find_dynamic_singularities(robot, joint_limits=(np.array([1.0, 0.0]), np.array([0.0, 1.0])))
    with pytest.raises(InvalidParameter):
        find_dynamic_singularities(robot, mode="thrusters")


def test_attitude_held_mode_singularities_titus_rr():
    """Base attitude held: the arm columns lose rank on the lines sin(theta_2) = 0 (any theta_1)."""
    robot = smm.load("titus_rr")
    res = find_dynamic_singularities(robot, SearchSettings(samples=500, candidates=10), mode="attitude-held")
    assert len(res.sigma_min) >= 5
    arm = robot.arm_angles(res.configurations)
    np.testing.assert_allclose(np.sin(arm[:, 1]), 0.0, atol=1e-9)
    assert np.ptp(np.mod(arm[:, 0], 2 * np.pi)) > 0.5  # spread along theta_1: lines, not points


def test_attitude_controlled_mode_singularities_are_the_four_collinear_points():
    """Titus 1998, Sec. 4.6.2: with omega_B a controlled input the RR SMM is singular only where the
    vectors from the system CoM to joint 1, joint 2 and the end effector are collinear: theta_1 and
    theta_2 in {0, pi} (four points on the torus)."""
    robot = smm.load("titus_rr")
    res = find_dynamic_singularities(robot, SearchSettings(samples=2000, candidates=40), mode="attitude-controlled")
    assert len(res.sigma_min) >= 4
    arm = robot.arm_angles(res.configurations)
    np.testing.assert_allclose(np.sin(arm), 0.0, atol=1e-7)
    corners = {(round(np.cos(a)), round(np.cos(b))) for a, b in arm}
    assert corners <= {(1, 1), (1, -1), (-1, 1), (-1, -1)} and len(corners) >= 3


def test_eq_280_normalised_product_and_bad_input():
    from smm_dynamics.jacobians import task_priority, task_priority_normaliser

    robot = smm.load("ur5_on_satellite")
    nrm = task_priority_normaliser(robot, samples=64, statistic="product")
    rng = np.random.default_rng(41)
    Q = np.tile(robot.neutral(), (8, 1))
    Q[:, robot.n_base_q :] = rng.uniform(-np.pi, np.pi, (8, robot.n_arm))
    J2h = task_priority(robot, Q, normaliser=1.0).J2_hat
    c = measures(J2h, normaliser=nrm)["normalised_product"]
    np.testing.assert_allclose(c, np.prod(np.linalg.svd(J2h, compute_uv=False), axis=1) / nrm, rtol=1e-12)
    assert (c > 0).all() and (c < 1.5).all()
    with pytest.raises(InvalidParameter):
        measures(np.array([[1.0, np.nan]]))
    with pytest.raises(InvalidParameter):
        task_priority_normaliser(robot, statistic="mean")


def test_attitude_measures_use_the_documented_columns():
    robot = smm.load("titus_rrr")
    rng = np.random.default_rng(42)
    Q = np.stack([robot.configuration(rng.normal(size=2), 0.3, rng.uniform(-3, 3, 3)) for _ in range(5)])
    J = attitude_controlled_jacobian(robot, Q)
    s = dynamic_singularity_measure(robot, Q, mode="attitude-controlled")
    np.testing.assert_allclose(s, np.linalg.svd(J, compute_uv=False)[:, -1], rtol=1e-12)
    s = dynamic_singularity_measure(robot, Q, mode="attitude-held")
    np.testing.assert_allclose(s, np.linalg.svd(J[:, :, 1:], compute_uv=False)[:, -1], rtol=1e-12)


def test_bad_input_names_the_argument():
    robot = smm.load("titus_rr")
    n = robot.n_arm
    lo, hi = -np.ones(n), np.ones(n)
    cases = [
        (ShapeError, "joint_limits", (lo,)),  # not a pair
        (ShapeError, "joint_limits", 3.0),
        (ShapeError, "joint_limits", np.zeros((3, n))),
        (ShapeError, "joint_limits", (lo[:1], hi)),
        (InvalidParameter, "real numbers", (["a", "b"], hi)),
        (InvalidParameter, r"NaN limit of joint 1 \('joint2'\)", (lo, np.array([1.0, np.nan]))),
        (InvalidParameter, r"lower < upper \(joint 0, 'joint1'", (np.array([1.0, -1.0]), np.array([0.5, 1.0]))),
    ]
    for exc, match, limits in cases:
        with pytest.raises(exc, match=match) as info:
            find_dynamic_singularities(robot, SearchSettings(samples=10, candidates=2), joint_limits=limits)
        assert info.value.name == "joint_limits"
    rrp = smm.load("titus_rrp")
    inf = (np.array([-1.0, -1.0, -np.inf]), np.array([1.0, 1.0, 2.0]))
    with pytest.raises(InvalidParameter, match=r"prismatic joint 2 \('joint3'\) needs finite limits"):
        find_dynamic_singularities(rrp, SearchSettings(samples=10, candidates=2), joint_limits=inf)
    for kwargs, name in (
        ({"samples": 0}, "samples"),
        ({"samples": 2.5}, "samples"),
        ({"candidates": 0}, "candidates"),
        ({"max_iter": -1}, "max_iter"),
        ({"tol": 0.0}, "tol"),
        ({"tol": np.nan}, "tol"),
        ({"tol": "1e-9"}, "tol"),  # a string is not a number
    ):
        with pytest.raises(InvalidParameter) as info:
            SearchSettings(**{"samples": 10, "candidates": 2, **kwargs})
        assert info.value.name == name
    small = SearchSettings(samples=10, candidates=2)
    for kwargs, name in (({"mode": "thrusters"}, "mode"), ({"task": "orientation"}, "task")):
        with pytest.raises(InvalidParameter) as info:
            find_dynamic_singularities(robot, small, **kwargs)
        assert info.value.name == name
    with pytest.raises(InvalidParameter) as info:
        find_dynamic_singularities(robot, {"samples": 10})
    assert info.value.name == "settings"
    for kwargs, name in (({"mode": "thrusters"}, "mode"), ({"task": "wrench"}, "task")):
        with pytest.raises(InvalidParameter) as info:
            dynamic_singularity_measure(robot, robot.neutral(), **kwargs)
        assert info.value.name == name
    with pytest.raises(ShapeError):
        dynamic_singularity_measure(robot, np.zeros((2, robot.nq + 1)))
    with pytest.raises(ShapeError):
        measures(np.zeros((2, 0)))
    with pytest.raises(ShapeError):
        measures(np.zeros((2, 2, 2, 2)))
    with pytest.raises(InvalidParameter, match=r"real numbers|numeric array"):
        measures([["a", "b"]])


# --------------------------------------------------------------------------- one measure, one singular-set core


def test_one_sigma_min_and_one_modes_for_measure_and_maps():
    """singularity and the workspace maps import the same MODES and sigma_min: equal numbers, both = the SVD's."""
    import smm_dynamics.workspace as ws
    from smm_dynamics import singularity
    from smm_dynamics.workspace import measure
    from smm_dynamics.workspace.kinematics import configurations, evaluate

    assert singularity.MODES is ws.MODES is measure.MODES and len(measure.MODES) == 3
    assert ws.MAP_MODES == measure.MODES[:2]
    assert singularity.sigma_min is measure.sigma_min
    rng = np.random.default_rng(7)
    for name in ("titus_rr", "titus_rrr", "ur5_on_satellite"):
        robot = smm.load(name)
        th = rng.uniform(-np.pi, np.pi, (16, robot.n_arm))
        for mode in measure.MODES:
            s_map = measure.sigma_min(evaluate(robot, th, mode)[0])  # the maps' path
            s_api = dynamic_singularity_measure(robot, configurations(robot, th), mode=mode)
            np.testing.assert_allclose(s_api, s_map, rtol=1e-12, atol=1e-15)
            J = singularity.jacobian_for_mode(robot, configurations(robot, th), mode=mode)
            np.testing.assert_allclose(s_map, np.linalg.svd(J, compute_uv=False)[:, -1], rtol=1e-10)
    tall = rng.normal(size=(5, 3, 2))  # tall stacks: the smaller of the two singular values
    np.testing.assert_allclose(measure.sigma_min(tall), np.linalg.svd(tall, compute_uv=False)[:, -1], rtol=1e-12)
    with pytest.raises(InvalidParameter, match="attitude-controlled") as info:
        ws.workspace_map("titus_rr", mode="attitude-held")
    assert info.value.name == "mode"


def test_core_derivatives_for_any_spec_agree_with_pinocchio_time_variations():
    """The central-difference path (pose tasks, named frames) equals the analytic one where both apply."""
    from smm_dynamics.workspace.kinematics import Spec, linearise

    robot = smm.load("ur5_on_satellite")
    th = np.random.default_rng(8).uniform(-np.pi, np.pi, (4, robot.n_arm))
    for mode in ("free-floating", "attitude-controlled", "attitude-held"):
        J, dJ, rho, drho = linearise(robot, th, mode)
        Jf, dJf, rhof, drhof = linearise(robot, th, Spec(mode, "position", robot.ee_frame))  # by name: FD path
        np.testing.assert_allclose(Jf, J, atol=1e-12)
        np.testing.assert_allclose(dJf, dJ, atol=2e-8)
        np.testing.assert_allclose(rhof, rho, atol=1e-12)
        np.testing.assert_allclose(drhof, drho, atol=2e-8)


def test_pose_task_singularities_through_the_shared_core():
    robot = smm.load("ur5_on_satellite")
    res = find_dynamic_singularities(robot, SearchSettings(samples=300, candidates=6, seed=5), task="pose")
    assert len(res.sigma_min) >= 3 and res.directions.shape == (len(res.sigma_min), 6)
    s = dynamic_singularity_measure(robot, res.configurations, task="pose")
    assert (s < 1e-9).all()
    G = generalized_jacobian(robot, res.configurations, task="pose")
    np.testing.assert_allclose(np.einsum("ki,kij->kj", res.directions, G), 0.0, atol=1e-8)  # null directions of G^T
    # the search returns the arm in [-pi, pi) on unlimited joints, without duplicates
    arm = res.configurations[:, robot.n_base_q :]
    assert (arm >= -np.pi).all() and (arm < np.pi).all() and len(np.unique(np.round(arm, 6), axis=0)) == len(arm)


def test_measures_of_huge_entries_are_finite():
    """J J^T overflows past 1e154 per entry: the measures come from J scaled by a power of two (test_fuzz_api)."""
    J = np.zeros((6, 1))
    J[5, 0] = 1e300
    m = measures(J)
    assert m["sigma_min"] == 1e300 and m["condition"] == 1.0
    m2 = measures(np.array([[3e200, 0.0], [0.0, 4e100]]))
    assert m2["sigma_min"] == pytest.approx(4e100, rel=1e-15) and m2["condition"] == pytest.approx(7.5e99, rel=1e-15)
    assert m2["manipulability"] == pytest.approx(1.2e301, rel=1e-15)
    with pytest.raises(InvalidParameter, match="product of its singular values overflows"):
        measures(np.array([[3e200, 0.0], [0.0, 4e200]]))  # 1.2e401 is beyond the double range
    m3 = measures(np.array([[3e-200, 0.0], [0.0, 4e-200]]))  # J J^T underflows to 0: not a singularity
    assert m3["sigma_min"] == pytest.approx(3e-200, rel=1e-15)
    normal = np.array([[1.0, 2.0, 0.5], [0.3, -1.0, 2.0]])  # ordinary entries: the module measure, unchanged
    assert measures(normal)["sigma_min"] == smm.workspace.measure.sigma_min(normal[None])[0]


def test_measures_scale_exactly_with_a_power_of_two():
    """measures(2^e J): sigma and its values scale by 2^e bit for bit, the product by 2^(3e), cond not at all."""
    J = np.random.default_rng(1).normal(size=(4, 3, 6))
    a = measures(J)
    for e in (90, -90, 300, -300):
        b = measures(np.ldexp(J, e))
        assert np.array_equal(b["sigma_min"], np.ldexp(a["sigma_min"], e))
        assert np.array_equal(b["singular_values"], np.ldexp(a["singular_values"], e))
        assert np.array_equal(b["condition"], a["condition"])
        np.testing.assert_allclose(b["manipulability"], np.ldexp(a["manipulability"], 3 * e), rtol=1e-15, atol=0)
    np.testing.assert_allclose(a["manipulability"], np.sqrt(np.linalg.det(J @ J.transpose(0, 2, 1))), rtol=1e-13)
    big = np.eye(3, 6)
    big[0, 0] = 1e300  # J J^T overflows; the product 1e300 does not
    m = measures(big)
    assert m["sigma_min"] == 1.0 and m["manipulability"] == 1e300 and m["condition"] == 1e300
