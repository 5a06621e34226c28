import numpy as np
import pytest
from test_cmg_cluster import _random_custom  # random unit axes, random rotor momenta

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


# ----------------------------------------------------------------------------- laws

import itertools  # noqa: E402
import math  # noqa: E402

from smm_dynamics.cmg import VSCMGCluster, VSCMGRotors, total_gimbal_potential, tracking_index  # noqa: E402
from smm_dynamics.cmg.steering import (  # noqa: E402
    DSEA,
    DSEAParameters,
    DSRParameters,
    GeneralizedSingularityRobust,
    Pseudoinverse,
    SingularDirectionAvoidance,
    SingularityRobust,
    Steering,
    SteeringLaw,
    SteeringState,
    WeightedVSCMG,
)

INT_X = np.array([-np.pi / 2, 0.0, np.pi / 2, 0.0])


def _clusters(rng):
    return [
        Cluster.pyramid(h=10.0),
        Cluster.pyramid(h=rng.uniform(1, 3, 4)),
        Cluster.orthogonal_triad(2.0),
        _random_custom(rng, 5),
    ]


def _svd_parts(cluster, g):
    mu = cluster.h_nominal
    F = cluster.output_basis.T @ cluster.jacobian(g) / mu
    U, S, Vt = np.linalg.svd(F)
    return F, U, S, Vt.T, mu


def test_pseudoinverse_exact_and_equal_to_pinv():
    rng = np.random.default_rng(10)
    law = Pseudoinverse()
    for c in _clusters(rng):
        for _ in range(5):
            g = rng.uniform(-np.pi, np.pi, c.n)
            tau = rng.normal(size=3) * 5
            gd = law.command(c, g, tau, 0.0)
            assert np.allclose(c.jacobian(g) @ gd, tau, atol=1e-10)
            assert np.allclose(gd, np.linalg.pinv(c.jacobian(g)) @ tau, atol=1e-10)
    # parallel array: exact for in-plane references
    c = Cluster.parallel(3, h=2.0)
    g = rng.uniform(-np.pi, np.pi, 3)
    gd = law.command(c, g, np.array([1.0, -2.0, 0.0]), 0.0)
    assert np.allclose(c.jacobian(g) @ gd, [1.0, -2.0, 0.0])
    # exactly singular: Moore-Penrose least squares (the singular component is dropped)
    c = Cluster.pyramid(h=10.0)
    tau = np.array([3.0, 1.0, -2.0])
    gd = law.command(c, INT_X, tau, 0.0)
    assert np.allclose(gd, np.linalg.pinv(c.jacobian(INT_X), rcond=1e-10) @ tau, atol=1e-12)
    assert np.allclose(c.jacobian(INT_X) @ gd, [0.0, 1.0, -2.0], atol=1e-12)


def test_singularity_robust_formula_and_bound():
    rng = np.random.default_rng(11)
    for k in (0.01, 0.3):
        law = SingularityRobust(damping=k)
        for c in _clusters(rng):
            g = rng.uniform(-np.pi, np.pi, c.n)
            tau = rng.normal(size=3)
            J, mu = c.jacobian(g), c.h_nominal
            expected = J.T @ np.linalg.inv(J @ J.T + k * mu**2 * np.eye(3)) @ tau  # physical units
            assert np.allclose(law.command(c, g, tau, 0.0), expected, atol=1e-12)
            F, U, S, V, _ = _svd_parts(c, g)  # Titus 1998, Eqs. 329-330
            assert np.allclose(law.command(c, g, tau, 0.0), V[:, :3] @ (S / (S**2 + k) * (U.T @ tau)) / mu)
    # bounded at the singularity: ||gd|| <= ||tau|| / (2 mu sqrt(k))
    c = Cluster.pyramid(h=10.0)
    law = SingularityRobust(0.01)
    for eps in (0.0, 1e-6, 1e-3):
        tau = np.array([10.0, 0.0, 0.0])
        gd = law.command(c, INT_X + eps, tau, 0.0)
        assert np.linalg.norm(gd) <= 10.0 / (2 * 10.0 * 0.1) + 1e-12
    # Titus 1998, App. D.1 example is a planar arm; the same trap: reference along the singular
    # direction gives zero rates
    assert np.allclose(law.command(c, INT_X, np.array([1.0, 0, 0]), 0.0), 0.0, atol=1e-15)
    # Nakamura-Hanafusa schedule: exact above the threshold, damped below
    sched = SingularityRobust(0.05, manipulability_threshold=0.2)
    g = np.zeros(4)
    assert np.allclose(c.jacobian(g) @ sched.command(c, g, tau, 0.0), tau)
    F = c.jacobian(INT_X + 1e-3) / 10.0
    w = math.sqrt(np.linalg.det(F @ F.T))
    lam = 0.05 * (1 - w / 0.2) ** 2
    expected = F.T @ np.linalg.solve(F @ F.T + lam * np.eye(3), tau) / 10.0
    assert np.allclose(sched.command(c, INT_X + 1e-3, tau, 0.0), expected)


def _sda_expected(c, g, tau, sigma_min=0.25, eta=10.0):
    F, U, S, V, mu = _svd_parts(c, g)
    a = sigma_min**2 * math.exp(eta * (sigma_min**2 - S[-1] ** 2))  # Eq. 40
    m = len(S)
    coef = U.T @ (c.output_basis.T @ tau)
    out = sum(V[:, j] * coef[j] / S[j] for j in range(m - 1))
    out = out + V[:, m - 1] * S[-1] / (S[-1] ** 2 + a) * coef[-1]  # Eq. 43
    return out / mu, F, U, S, V, a, mu


def test_sda_formula_error_along_um_and_bound():
    rng = np.random.default_rng(12)
    law = SingularDirectionAvoidance()
    for c in _clusters(rng):
        for _ in range(3):
            g = rng.uniform(-np.pi, np.pi, c.n)
            tau = rng.normal(size=3) * 3
            gd = law.command(c, g, tau, 0.0)
            expected, _F, U, S, _V, a, _mu = _sda_expected(c, g, tau)
            assert np.allclose(gd, expected, atol=1e-10)
            e = tau - c.jacobian(g) @ gd
            assert np.allclose(e, (a / (S[-1] ** 2 + a)) * (U[:, -1] @ tau) * U[:, -1], atol=1e-10)
    c = Cluster.pyramid(h=10.0)
    tau = np.array([10.0, 3.0, -2.0])
    gd = law.command(c, INT_X, tau, 0.0)
    assert np.all(np.isfinite(gd)) and np.linalg.norm(gd) < 10.0
    # exactly at the singularity only the u_m = x component is lost
    assert np.allclose(c.jacobian(INT_X) @ gd, [0.0, 3.0, -2.0], atol=1e-10)
    # constant-damping variant
    law = SingularDirectionAvoidance(damping=0.1)
    g = rng.uniform(-np.pi, np.pi, 4)
    F, U, S, _V, mu = _svd_parts(c, g)
    expected = F.T @ np.linalg.inv(F @ F.T + 0.1 * np.outer(U[:, -1], U[:, -1])) @ tau / mu  # Eq. 39
    assert np.allclose(law.command(c, g, tau, 0.0), expected)


def test_odsr_formula():
    rng = np.random.default_rng(13)
    W = np.array([1e-3, 0.1, 0.1, 0.1])
    law = GeneralizedSingularityRobust(weights=W)
    c = Cluster.pyramid(h=10.0)
    for _ in range(5):
        g = rng.uniform(-np.pi, np.pi, 4)
        g[0] = INT_X[0] + rng.normal() * 0.05  # include near-singular states
        tau = rng.normal(size=3) * 5
        t = rng.uniform(0, 10)
        F = c.jacobian(g) / 10.0
        lam = 0.01 * math.exp(-10 * np.linalg.det(F @ F.T))  # Eq. 62
        e1, e2, e3 = (0.01 * math.sin(math.pi / 2 * t + p) for p in (0.0, math.pi / 2, math.pi))  # Eq. 63
        Pinv = lam * np.array([[1, e3, e2], [e3, 1, e1], [e2, e1, 1]])  # Eq. 61
        Qinv = np.full((4, 4), lam) + np.diag(W - lam)
        expected = Qinv @ F.T @ np.linalg.inv(F @ Qinv @ F.T + Pinv) @ tau / 10.0  # Eq. 60
        assert np.allclose(law.command(c, g, tau, t), expected, rtol=1e-9, atol=1e-12)
    # time-varying off-diagonal terms: different outputs at the singularity for different t
    tau = np.array([10.0, 0.0, 0.0])
    out = [law.command(c, INT_X, tau, t) for t in (0.0, 1.0, 2.0)]
    assert np.linalg.norm(out[0] - out[1]) > 1e-6 and np.linalg.norm(out[1] - out[2]) > 1e-6
    # no damping and no dither: the plain pseudoinverse
    plain = GeneralizedSingularityRobust(lambda1=0.0)
    g = rng.uniform(-np.pi, np.pi, 4)
    assert np.allclose(plain.command(c, g, tau, 3.0), Pseudoinverse().command(c, g, tau, 0.0))


def _dsea_secondary_expected(c, g, tau, p):
    """Independent transcription of Valk et al. 2018, Eqs. 31, 45-47, 51-53 (Algorithm 1, fresh state)."""
    _F, U, S, _V, mu = _svd_parts(c, g)
    H = c.spin_axes(g)
    tn = np.linalg.norm(tau)
    anti = [i for i in range(c.n) if H[:, i] @ tau < 0]
    if not anti or tn < p["tau_min"]:
        return np.zeros(c.n)
    kappa = p["sigma_acp"] ** 2 * np.exp(p["eta"] * (p["sigma_acp"] ** 2 - S**2))
    z = S**2 / (S**2 + kappa)
    delta_track = 1 - math.sqrt(np.sum((1 - z) ** 2 * (U.T @ (tau / tn)) ** 2))
    assert math.isclose(delta_track, tracking_index(c, g, tau), abs_tol=1e-12)
    reg = tn**3 / (tn**3 + p["tau_min"] ** 3)
    base = p["d0"] * (tn / p["tau_max"]) ** p["zeta"]
    mag = np.zeros(c.n)
    ra = {}
    for i in anti:
        d_i = min(H[:, i] @ (tau / tn), 0.0) ** 2
        mag[i] = base * reg * d_i * (1 - delta_track)  # Eq. 46, first form
        gi = c.gimbal_axes[:, i]
        ra_f = -np.cross(gi, tau) / np.linalg.norm(np.cross(gi, tau))  # Eq. 31
        ra_mag = base * tn / (tn**3 + p["tau_min"] ** 3) * (tau @ tau - (gi @ tau) ** 2)  # Eq. 47
        ra[i] = mu * ra_f * ra_mag
    best = None
    for signs in itertools.product((1.0, -1.0), repeat=len(anti)):
        if signs[0] != 1.0:
            continue  # theta and -theta tie; the law keeps the +1 representative
        v = sum(s * ra[i] for s, i in zip(signs, anti, strict=True))
        nrm = np.linalg.norm(v)
        if best is None or nrm < best[0] - 1e-15:
            best = (nrm, signs)
    theta = np.zeros(c.n)
    theta[anti] = best[1]
    # Algorithm 2 on a fresh state: previous rates are zero, ||gs - 0|| < ||gs + 0|| is false -> -theta~
    return -theta * mag


DSEA_P = {"sigma_acp": 0.75, "sigma_min": 0.25, "eta": 10.0, "d0": 3.0, "tau_min": 1e-3, "tau_max": 10.0, "zeta": 0.5}


def test_dsea_with_zero_secondary_rates_is_sda():
    rng = np.random.default_rng(14)
    dsea, sda = DSEA(DSEAParameters(d0=0.0)), SingularDirectionAvoidance()
    for c in _clusters(rng):
        for _ in range(4):
            g = rng.uniform(-np.pi, np.pi, c.n)
            tau = rng.normal(size=3) * 5
            assert np.array_equal(dsea.command(c, g, tau, 0.0), sda.command(c, g, tau, 0.0))
    # far from any reference-aligned singularity the secondary rates vanish and DSEA ~ SDA too
    c = Cluster.pyramid(h=10.0)
    law = DSEA()
    g = np.zeros(4)
    tau = np.array([0.0, 0.0, 1.0])  # all h_i orthogonal to z: no anti-saturated gimbal
    out = law.step(c, g, tau, 0.0)
    assert np.array_equal(out.rates, sda.command(c, g, tau, 0.0))
    assert np.all(out.diagnostics["secondary_rates"] == 0.0)


def test_dsea_matches_independent_transcription_and_eq_41():
    rng = np.random.default_rng(15)
    c = Cluster.pyramid(h=10.0)
    checked = 0
    for _ in range(30):
        g = INT_X + rng.normal(size=4) * 0.3  # near the Fig. 3b singularity: secondary task active
        tau = np.array([10.0, 0.0, 0.0]) + rng.normal(size=3)
        law = DSEA()
        gd, _, diag = law.step(c, g, tau, 0.0)
        gs = _dsea_secondary_expected(c, g, tau, DSEA_P)
        assert np.allclose(diag["secondary_rates"], gs, atol=1e-12)
        F, U, S, V, mu = _svd_parts(c, g)
        a = 0.25**2 * math.exp(10 * (0.25**2 - S[-1] ** 2))
        Fo = F.T @ np.linalg.inv(F @ F.T + a * np.outer(U[:, -1], U[:, -1]))  # Eq. 39
        assert np.allclose(gd, Fo @ tau / mu + (np.eye(4) - Fo @ F) @ gs, atol=1e-10)  # Eq. 38
        e = tau - c.jacobian(g) @ gd
        v_m = V[:, 2]
        e41 = a / (S[-1] ** 2 + a) * (U[:, -1] @ tau - mu * S[-1] * (v_m @ gs)) * U[:, -1]  # Eq. 41
        assert np.allclose(e, e41, atol=1e-10)
        assert np.linalg.norm(np.cross(e, U[:, -1])) < 1e-10  # along u_m only
        checked += bool(np.any(gs != 0))
    assert checked >= 20


def test_dsea_no_escape_at_saturation_or_small_reference():
    c = Cluster.pyramid(h=10.0)
    law = DSEA()
    sat = np.array([-np.pi / 2, np.pi, np.pi / 2, 0.0])
    gs = law.step(c, sat, np.array([10.0, 0, 0]), 0.0).diagnostics["secondary_rates"]
    assert np.all(gs == 0.0)  # all h_i^T tau >= 0: I is empty
    gs = law.step(c, INT_X, np.array([5e-4, 0, 0]), 0.0).diagnostics["secondary_rates"]
    assert np.all(gs == 0.0)  # ||tau|| < tau_min
    gs = law.step(c, INT_X, np.array([10.0, 0, 0]), 0.0).diagnostics["secondary_rates"]
    assert gs[1] != 0.0 and np.count_nonzero(gs) == 1


def test_dsea_chattering_prevention_and_reset():
    c = Cluster.pyramid(h=10.0)
    g = np.array([np.pi / 2 + 0.1, 0.2, np.pi / 2 - 0.1, 0.1])  # gimbals 1, 2 anti-saturated along x
    tau = np.array([10.0, 0.0, 0.0])
    law = DSEA()
    diag = law.step(c, g, tau, 0.0).diagnostics
    assert np.count_nonzero(diag["theta"]) == 2
    first = diag["secondary_rates"].copy()
    # same anti-saturated set, negligible change of ||RA tau_s||: the previous theta* is kept
    law._prev_theta = [-x for x in law._prev_theta]
    assert np.allclose(law.step(c, g, tau, 0.01).diagnostics["secondary_rates"], -first)
    # a new set forces a fresh choice; the sign closest to the previous rates wins (Alg. 2)
    law._prev_set = None
    law._prev_rates = list(-first)
    assert np.allclose(law.step(c, g, tau, 0.02).diagnostics["secondary_rates"], -first)
    law.reset()  # back to the fresh choice of the first call
    assert np.allclose(law.step(c, g, tau, 0.0).diagnostics["secondary_rates"], first)
    # without chattering prevention theta~ (leading +1) is always used; a fresh Algorithm 2 takes -theta~
    raw = DSEA(DSEAParameters(prevent_chattering=False)).step(c, g, tau, 0.0).diagnostics
    assert np.allclose(raw["secondary_rates"], -first)
    assert raw["theta"][np.flatnonzero(raw["theta"])[0]] == 1.0


def _kinematic_run(law, c, g0, tau, steps=600, dt=0.01):
    g = np.array(g0, dtype=float)
    peak, err = 0.0, 0.0
    for k in range(steps):
        gd = law.command(c, g, tau, k * dt)
        peak = max(peak, float(np.max(np.abs(gd))))
        err += float(np.linalg.norm(c.jacobian(g) @ gd - tau)) * dt
        g = g + gd * dt
    return g, peak, err


def test_dsea_escapes_where_sda_locks():
    # kinematic Fig. 5 setting: tau = 10 N m along x from zero gimbal angles
    c = Cluster.pyramid(h=10.0)
    tau = np.array([10.0, 0.0, 0.0])
    g_sda, _, err_sda = _kinematic_run(SingularDirectionAvoidance(), c, np.zeros(4), tau)
    g_dsea, _, err_dsea = _kinematic_run(DSEA(), c, np.zeros(4), tau)
    assert np.allclose(c.momentum(g_sda), [12.0, 0, 0], atol=1e-3)  # locked at 1.2 h: internal
    assert total_gimbal_potential(c, g_sda, tau) > 0.24
    assert c.momentum(g_dsea)[0] > 31.9  # reached the saturation singularity, 3.2 h
    assert total_gimbal_potential(c, g_dsea, tau) < 1e-3
    assert err_dsea < err_sda


def test_weighted_vscmg_modes():
    rng = np.random.default_rng(16)
    base = Cluster.pyramid(skew=math.radians(54))
    c = VSCMGCluster.from_cluster(
        base, VSCMGRotors(2500 * 2 * math.pi / 60, (0.042, 0.024, 0.024), (0.093, 0.054, 0.054))
    )
    for _ in range(4):
        g = rng.uniform(-np.pi, np.pi, 4)
        Om = c.wheel_speed * rng.uniform(0.8, 1.2, 4)
        w = rng.normal(size=3) * 0.05
        tau = rng.normal(size=3)
        C, D, _tau_gy = c.control_matrices(g, Om, w)
        G = np.hstack([C, D])
        for law, Wd in (
            (WeightedVSCMG("vscmg", alpha=2.0, beta=0.5), np.r_[np.full(4, 2.0), np.full(4, 0.5)]),
            (WeightedVSCMG("cmg"), np.r_[np.ones(4), np.zeros(4)]),
            (WeightedVSCMG("rw"), np.r_[np.zeros(4), np.ones(4)]),
        ):
            st = SteeringState(omega=w, wheel_speed=Om)
            gd, od, _ = law.step(c, g, tau, 0.0, st)
            W = np.diag(Wd)
            x = W @ G.T @ np.linalg.inv(G @ W @ G.T) @ tau  # Eqs. 58-59
            assert np.allclose(np.r_[gd, od], x, atol=1e-9)
            assert np.allclose(G @ np.r_[gd, od], tau, atol=1e-9)
            assert np.array_equal(law.command(c, g, tau, 0.0, st), gd)
            # the torque on the spacecraft realises the requested Antonello et al. tau_c
            tau_c = rng.normal(size=3)
            ref = c.reference_from_base_torque(g, tau_c, w, Om)
            gd, od, _ = law.step(c, g, ref, 0.0, st)
            assert np.allclose(c.torque_on_base(g, gd, Om, od, w), tau_c, atol=1e-9)
        assert np.all(WeightedVSCMG("rw").command(c, g, tau, 0.0, SteeringState(wheel_speed=Om)) == 0.0)
        assert np.all(WeightedVSCMG("cmg").step(c, g, tau, 0.0).wheel_acceleration == 0.0)
    # CMG mode at nominal speed and zero body rate is the pseudoinverse of J = I_ws Omega_0 T
    g = rng.uniform(-np.pi, np.pi, 4)
    assert np.allclose(
        WeightedVSCMG("cmg").command(c, g, tau, 0.0), Pseudoinverse().command(c, g, tau, 0.0), atol=1e-10
    )


@pytest.mark.parametrize(
    "law",
    [
        Pseudoinverse(),
        SingularityRobust(),
        SingularDirectionAvoidance(),
        GeneralizedSingularityRobust(),
        DSEA(),
    ],
)
def test_laws_validate_inputs(law):
    c = Cluster.pyramid()
    assert isinstance(law, SteeringLaw)
    with pytest.raises(ShapeError):
        law.command(c, np.zeros(3), np.zeros(3), 0.0)
    with pytest.raises(ShapeError):
        law.command(c, np.zeros(4), np.zeros(4), 0.0)
    with pytest.raises(InvalidParameter):
        law.command(c, np.zeros(4), [np.nan, 0, 0], 0.0)
    with pytest.raises(InvalidParameter):
        law.command(c, np.zeros(4), np.zeros(3), "soon")
    with pytest.raises(InvalidParameter):
        law.command(None, np.zeros(4), np.zeros(3), 0.0)
    out = law.command(c, np.zeros(4), np.zeros(3), 0.0)
    assert out.shape == (4,) and np.all(out == 0.0)
    law.reset()


def test_law_parameter_errors():
    for make in (
        lambda: Pseudoinverse(rcond=0.0),
        lambda: Pseudoinverse(rcond="1e-10"),  # a string is not a number (float() read it before)
        lambda: SingularityRobust(damping=True),
        lambda: SingularityRobust(damping=-1.0),
        lambda: SingularityRobust(manipulability_threshold=float("nan")),
        lambda: SingularDirectionAvoidance(sigma_min=0.0),
        lambda: GeneralizedSingularityRobust(weights=[-1.0, 1, 1, 1]),
        lambda: GeneralizedSingularityRobust(lambda1=float("inf")),
        lambda: DSEAParameters(tau_min=0.0),
        lambda: DSEAParameters(d0=-1.0),
        lambda: DSEAParameters(prevent_chattering="yes"),
        lambda: DSEA(DSRParameters()),
        lambda: WeightedVSCMG("wheels"),
        lambda: WeightedVSCMG("vscmg", alpha=0.0, beta=0.0),
    ):
        with pytest.raises(InvalidParameter):
            make()
    with pytest.raises(ShapeError):
        GeneralizedSingularityRobust(phases=(0.0, 1.0))
    with pytest.raises(ShapeError):
        GeneralizedSingularityRobust(weights=[1.0, 1.0]).command(Cluster.pyramid(), np.zeros(4), np.ones(3), 0.0)
    with pytest.raises(InvalidParameter):
        WeightedVSCMG().command(Cluster.pyramid(), np.zeros(4), np.ones(3), 0.0)  # not a VSCMG cluster
    c = VSCMGCluster.from_cluster(Cluster.pyramid(), VSCMGRotors(100.0, (0.01, 0.005, 0.005)))
    with pytest.raises(ShapeError):
        WeightedVSCMG().command(c, np.zeros(4), np.ones(3), 0.0, SteeringState(wheel_speed=np.ones(3)))
    with pytest.raises(ShapeError):
        SteeringState(omega=np.ones(2))
    with pytest.raises(ShapeError):
        SteeringState(gamma_dot=np.ones((2, 2)))
    with pytest.raises(InvalidParameter):
        SteeringState(wheel_speed=[1.0, np.nan, 1.0, 1.0])
    with pytest.raises(InvalidParameter):
        SteeringState(omega_dot=["a", 0.0, 0.0])
    with pytest.raises(InvalidParameter):  # every law rejects a state that is not a SteeringState
        Pseudoinverse().command(c, np.zeros(4), np.ones(3), 0.0, {"omega": np.zeros(3)})


def test_dsea_escapes_antisaturation_of_parallel_pair():
    # Berry et al. 2016, Fig. 2b: both rotors anti-aligned with the reference; Valk et al. 2018, Sec. V.E (m = 2)
    c = Cluster.parallel(2, h=10.0)
    tau = np.array([10.0, 0.0, 0.0])
    g0 = np.array([np.pi, np.pi])
    g_sda, _, _ = _kinematic_run(SingularDirectionAvoidance(), c, g0, tau, steps=400)
    assert np.allclose(c.momentum(g_sda), [-20.0, 0, 0])  # SDA never leaves the unstable equilibrium
    law = DSEA()
    theta = law.step(c, g0, tau, 0.0).diagnostics["theta"]
    assert np.allclose(np.abs(theta), 1.0) and theta[0] == -theta[1]  # opposite pushes
    g, _, _ = _kinematic_run(DSEA(), c, g0, tau, steps=400)
    assert c.momentum(g)[0] > 19.5 and total_gimbal_potential(c, g, tau) < 0.01  # reached saturation


def test_sda_and_dsea_finite_when_rank_drops_by_two():
    # custom array outside Valk et al.'s (2018) assumptions: two gimbals with the same axis and momentum
    G = np.array([[0.0, 0, 1], [0, 0, 1], [1, 0, 0]]).T
    S = np.array([[1.0, 0, 0], [1, 0, 0], [0, 1, 0]]).T
    c = Cluster(G, S, 1.0)
    g = np.array([0.0, 0.0, np.pi / 2])  # t = (y, y, -y): rank 1
    assert np.linalg.matrix_rank(c.jacobian(g)) == 1
    for law in (SingularDirectionAvoidance(), DSEA()):
        out = law.command(c, g, np.array([1.0, 2.0, 3.0]), 0.0)
        assert np.all(np.isfinite(out)) and np.linalg.norm(out) < 1e3


def test_dsea_state_survives_a_change_of_cluster():
    law = DSEA()
    pyr = Cluster.pyramid(h=10.0)
    law.command(pyr, np.array([np.pi / 2 + 0.1, 0.2, np.pi / 2 - 0.1, 0.1]), np.array([10.0, 0, 0]), 0.0)
    pair = Cluster.parallel(2, h=10.0)
    out = law.command(pair, np.array([np.pi, np.pi]), np.array([10.0, 0, 0]), 0.01)
    fresh = DSEA().command(pair, np.array([np.pi, np.pi]), np.array([10.0, 0, 0]), 0.0)
    assert np.allclose(out, fresh)


def test_planar_array_laws_match_formulas():
    """m = 2 (common gimbal axis): laws act in the output plane; out-of-plane tau is ignored."""
    rng = np.random.default_rng(17)
    c = Cluster.parallel(3, h=2.0, axis=(0.0, 0.6, 0.8))
    B = c.output_basis
    for _ in range(4):
        g = rng.uniform(-np.pi, np.pi, 3)
        tau = rng.normal(size=3)
        t = rng.uniform(0, 5)
        F = B.T @ c.jacobian(g) / 2.0
        tm = B.T @ tau
        # SR
        expected = F.T @ np.linalg.solve(F @ F.T + 0.01 * np.eye(2), tm) / 2.0
        assert np.allclose(SingularityRobust().command(c, g, tau, t), expected)
        # SDA
        expected_sda, *_ = _sda_expected(c, g, tau)
        assert np.allclose(SingularDirectionAvoidance().command(c, g, tau, t), expected_sda)
        # o-DSR with the 2x2 P^-1 = lambda [[1, e1], [e1, 1]]
        lam = 0.01 * math.exp(-10 * np.linalg.det(F @ F.T))
        e1 = 0.01 * math.sin(math.pi / 2 * t)
        Pinv = lam * np.array([[1, e1], [e1, 1]])
        Qinv = np.full((3, 3), lam) + np.diag(np.ones(3) - lam)
        expected = Qinv @ F.T @ np.linalg.solve(F @ Qinv @ F.T + Pinv, tm) / 2.0
        assert np.allclose(GeneralizedSingularityRobust().command(c, g, tau, t), expected)
        # adding an out-of-plane component changes nothing
        tau_n = tau + 5.0 * c.gimbal_axes[:, 0]
        assert np.allclose(Pseudoinverse().command(c, g, tau_n, t), Pseudoinverse().command(c, g, tau, t))


def test_api_names_are_exported_and_laws_share_the_interface():
    """The documented names under smm.cmg and smm.cmg.steering; every law tracks a moment."""
    import smm_dynamics as smm
    from smm_dynamics.cmg.steering import SteeringLaw

    for name in ("Cluster", "manipulability", "tracking_index", "gimbal_potential", "escape_potential"):
        assert name in smm.cmg.__all__ and callable(getattr(smm.cmg, name))
    assert "orthogonality_index" in smm.cmg.__all__
    c = smm.cmg.Cluster.pyramid(h=10.0)
    g = np.array([0.3, -0.2, 0.5, 0.1])
    tau = np.array([1.0, -2.0, 0.5])
    vs = VSCMGCluster.from_cluster(c, VSCMGRotors(500.0, (0.02, 0.01, 0.01)))
    for name in (
        "Pseudoinverse",
        "SingularityRobust",
        "SingularDirectionAvoidance",
        "GeneralizedSingularityRobust",
        "DSEA",
        "DSR",
        "WeightedVSCMG",
    ):
        assert name in smm.cmg.steering.__all__
        cls = getattr(smm.cmg.steering, name)
        assert issubclass(cls, SteeringLaw)
        if name == "DSR":  # escape directions alpha_i (Eq. 22) for each of the 4 gimbals
            law = cls(smm.cmg.steering.GimbalInertia(0.02, 0.02, 0.01, 0.01), DSRParameters(alpha=(-1, 1, -1, 1)))
        else:
            law = cls()
        law.reset()
        cluster = vs if name == "WeightedVSCMG" else c
        out = law.step(cluster, g, tau, 0.0)
        gd = law.command(cluster, g, tau, 0.0)
        assert isinstance(out, Steering) and np.array_equal(out.rates, gd)  # command == step(...).rates
        assert gd.shape == (4,) and np.all(np.isfinite(gd))
        assert (out.wheel_acceleration is None) == (name != "WeightedVSCMG")
        with pytest.raises(TypeError):  # diagnostics are read-only
            out.diagnostics["x"] = 1.0
        produced = cluster.jacobian(g) @ gd
        if name == "WeightedVSCMG":  # the wheels contribute D Omega_dot (Antonello et al., Eq. 54)
            C, D, _ = vs.control_matrices(g, vs.wheel_speed)
            produced = C @ gd + D @ out.wheel_acceleration
        if name in ("Pseudoinverse", "GeneralizedSingularityRobust", "WeightedVSCMG"):
            # far from singularities these reproduce tau_ref (o-DSR up to its small damping and dither)
            tol = 0.05 if name == "GeneralizedSingularityRobust" else 1e-6
            np.testing.assert_allclose(produced, tau, atol=tol * np.linalg.norm(tau))


def test_dsea_refuses_an_overflowing_reference():
    """|tau_ref| 1e155 .. 1e300 overflows DSEA's escape term (was a raw OverflowError or NaN rates): a named error;
    a 1e-300 component gives finite rates."""
    law, c, g = DSEA(), Cluster.pyramid(), np.array([0.1, 0.2, 0.3, 0.4])
    for v in (1e300, -1e300, 3e200, 1e155):
        with pytest.raises(InvalidParameter, match=r"invalid tau_ref=.*DSEA rates beyond the double range"):
            law.command(c, g, np.array([v, -0.2, 0.5]), 0.0)
    assert np.isfinite(law.command(c, g, np.array([1e-300, -0.2, 0.5]), 0.0)).all()
