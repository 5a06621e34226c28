import math

import numpy as np
import pytest

from smm_dynamics.cmg import (
    Cluster,
    classify_singularity,
    delta_sat,
    delta_sda,
    delta_sr,
    delta_uns,
    escape_potential,
    gimbal_potential,
    manipulability,
    momentum_envelope,
    nearest_reference_aligned_singularity,
    orthogonality_index,
    singular_configuration,
    singular_surfaces,
    total_gimbal_potential,
    tracking_index,
)
from smm_dynamics.cmg.envelope import sample_directions
from smm_dynamics.exceptions import InvalidParameter, ShapeError

PYR = Cluster.pyramid()
SAT_X = np.array([-np.pi / 2, np.pi, np.pi / 2, 0.0])  # saturation singularity in x
INT_X = np.array([-np.pi / 2, 0.0, np.pi / 2, 0.0])  # internal singularity, u = x
EX, EY, EZ = np.eye(3)


# ----------------------------------------------------------------------------- Valk et al. 2018, pyramid


def test_tracking_index_at_saturation_singularity():
    assert tracking_index(PYR, SAT_X, EX) == 0.0
    assert tracking_index(PYR, SAT_X, 7.0 * EX) == 0.0  # only the direction matters
    assert abs(tracking_index(PYR, SAT_X, EY) - 1.0) < 1e-9
    # closed form along z: sigma_z^2 = 1.28, 1 - z = kappa / (sigma^2 + kappa)
    kappa = 0.75**2 * math.exp(10 * (0.75**2 - 1.28))
    assert math.isclose(tracking_index(PYR, SAT_X, EZ), 1 - kappa / (1.28 + kappa), rel_tol=1e-12)
    assert math.isnan(tracking_index(PYR, SAT_X, np.zeros(3)))


def test_saturation_singularity_in_x():
    assert total_gimbal_potential(PYR, SAT_X, EX) < 1e-15
    assert np.allclose(gimbal_potential(PYR, SAT_X, EX), 0.0, atol=1e-15)
    assert np.all(escape_potential(PYR, SAT_X, EX) == 0.0)
    assert delta_sat(PYR, SAT_X, EX) < 1e-30
    assert delta_uns(PYR, SAT_X, EX) == 1.0
    assert classify_singularity(PYR, SAT_X) == "external"
    # it is the envelope point in +x: 0.6 + 1 + 0.6 + 1
    g, H = singular_configuration(PYR, EX, np.ones(4))
    assert np.allclose(g, SAT_X) and np.allclose(H, [3.2, 0, 0])
    # ... but it is not a saturation singularity for -x: all gimbal potentials maximal
    assert np.allclose(gimbal_potential(PYR, SAT_X, -EX), [0.6, 1.0, 0.6, 1.0])
    assert delta_sat(PYR, SAT_X, -EX) == 1.0
    assert delta_uns(PYR, SAT_X, -EX) < 1e-30


def test_internal_singularity_in_x():
    assert tracking_index(PYR, INT_X, EX) < 1e-12
    # gimbal 2 is anti-saturated: p_2 = (1 + 1) / 2, d_2 = 1 (the Fig. 3b situation)
    assert np.allclose(gimbal_potential(PYR, INT_X, EX), [0, 1, 0, 0], atol=1e-15)
    assert math.isclose(total_gimbal_potential(PYR, INT_X, EX), 0.25)
    assert np.allclose(escape_potential(PYR, INT_X, EX), [0, 1, 0, 0])
    assert delta_uns(PYR, INT_X, EX) < 1e-30 and delta_sat(PYR, INT_X, EX) == 1.0
    assert classify_singularity(PYR, INT_X) == "internal"
    assert classify_singularity(PYR, np.zeros(4)) == "nonsingular"


def test_gimbal_and_escape_potential_closed_forms():
    rng = np.random.default_rng(1)
    for _ in range(5):
        g = rng.uniform(-np.pi, np.pi, 4)
        tau = rng.normal(size=3)
        that = tau / np.linalg.norm(tau)
        H = PYR.spin_axes(g)
        b = np.array([np.linalg.norm(that - (that @ gi) * gi) for gi in PYR.gimbal_axes.T])  # Eq. 28
        cos_psi = (H.T @ that) / b  # Eq. 29
        assert np.allclose(gimbal_potential(PYR, g, tau), 0.5 * b * (1 - cos_psi))  # Eq. 33 first form
        d = np.where(H.T @ that < 0, b**2 * cos_psi**2, 0.0)  # Eq. 35 first form
        assert np.allclose(escape_potential(PYR, g, tau), d)


def test_manipulability_eq_22():
    # at gamma = 0 the pyramid F F^T = diag(2 cos^2 b, 2 cos^2 b, 4 sin^2 b)... evaluated directly
    F = PYR.torque_axes(np.zeros(4))
    expected = (3 / 4) ** 1.5 * math.sqrt(np.linalg.det(F @ F.T))
    assert math.isclose(manipulability(PYR, np.zeros(4)), expected, rel_tol=1e-12)
    assert math.isclose(expected, (3 / 4) ** 1.5 * math.sqrt(2 * 0.36 * 2 * 0.36 * 4 * 0.64), rel_tol=1e-12)
    assert manipulability(PYR, INT_X) < 1e-12
    # normalised: independent of h
    assert math.isclose(manipulability(Cluster.pyramid(h=10.0), np.zeros(4)), expected, rel_tol=1e-12)


def test_tracking_index_independent_svd():
    rng = np.random.default_rng(2)
    c = Cluster.pyramid(h=10.0)
    for _ in range(5):
        g = rng.uniform(-np.pi, np.pi, 4)
        tau = rng.normal(size=3)
        U, S, _ = np.linalg.svd(c.jacobian(g) / 10.0)
        kappa = 0.75**2 * np.exp(10 * (0.75**2 - S**2))
        z = S**2 / (S**2 + kappa)
        expected = 1 - math.sqrt(np.sum((1 - z) ** 2 * (U.T @ tau / np.linalg.norm(tau)) ** 2))
        assert math.isclose(tracking_index(c, g, tau), expected, rel_tol=1e-12, abs_tol=1e-14)


def test_nearest_reference_aligned_singularity():
    rng = np.random.default_rng(3)
    for _ in range(5):
        g = rng.uniform(-np.pi, np.pi, 4)
        tau = rng.normal(size=3)
        ra = nearest_reference_aligned_singularity(PYR, g, tau)
        assert np.allclose(tau @ ra.torque_axes, 0.0, atol=1e-12)  # Eq. 30
        assert np.allclose(PYR.spin_axes(ra.gamma), ra.spin_axes, atol=1e-12)
        # each rotor at its extreme projection on tau: +/-||b_i||, sign of the current projection
        that = tau / np.linalg.norm(tau)
        b = np.sqrt(1 - (that @ PYR.gimbal_axes) ** 2)
        sign = np.sign(that @ PYR.spin_axes(g))
        assert np.allclose(that @ ra.spin_axes, sign * b)
        assert np.array_equal(ra.saturated, sign > 0)
        assert tracking_index(PYR, ra.gamma, tau) < 1e-9
    # undefined when tau is along a gimbal axis
    ra = nearest_reference_aligned_singularity(PYR, np.zeros(4), PYR.gimbal_axes[:, 0])
    assert np.all(np.isnan(ra.torque_axes[:, 0])) and not np.any(np.isnan(ra.torque_axes[:, 1]))


# ----------------------------------------------------------------------------- Berry et al. 2016, hand values


@pytest.mark.parametrize("h", [1.0, 2.0])
def test_parallel_pair_closed_forms(h):
    c = Cluster.parallel(2, h=h)
    rng = np.random.default_rng(4)
    for g1, g2 in rng.uniform(-np.pi, np.pi, (5, 2)):
        g = np.array([g1, g2])
        assert math.isclose(delta_sr(c, g), h**2 * abs(math.sin(g2 - g1)), rel_tol=1e-9, abs_tol=1e-12)
        assert math.isclose(delta_sda(c, g), h**2 * (1 - abs(math.cos(g1 - g2))), rel_tol=1e-9, abs_tol=1e-12)
        assert math.isclose(manipulability(c, g), abs(math.sin(g2 - g1)), rel_tol=1e-9, abs_tol=1e-12)
        tau = rng.normal(size=3)
        tp = tau[:2]
        t1 = np.array([-math.sin(g1), math.cos(g1)])
        t2 = np.array([-math.sin(g2), math.cos(g2)])
        raw = h**2 * ((t1 @ tp) ** 2 + (t2 @ tp) ** 2) / (tp @ tp + 0.5)
        assert math.isclose(orthogonality_index(c, g, tau, k_o=0.5, normalized=False), raw, rel_tol=1e-12)
        assert math.isclose(orthogonality_index(c, g, tau, k_o=0.5), raw / (2 * h**2), rel_tol=1e-12)
    # Fig. 2 of Berry et al. 2016 with tau along +x: (a) saturation, (b) anti-saturation
    sat, anti = np.zeros(2), np.array([np.pi, np.pi])
    assert delta_sat(c, sat, EX) == 0.0 and delta_uns(c, sat, EX) == 1.0
    assert delta_uns(c, anti, EX) < 1e-30 and delta_sat(c, anti, EX) == 1.0
    assert tracking_index(c, sat, EX) < 1e-12
    kappa = 0.75**2 * math.exp(10 * (0.75**2 - 2.0))  # sigma_y^2 = 2 (both torque axes along y)
    assert math.isclose(tracking_index(c, sat, EY), 1 - kappa / (2 + kappa), rel_tol=1e-12)
    # (c) internal: one rotor each way; singular direction along x, p = 0
    internal = np.array([0.0, np.pi])
    assert delta_uns(c, internal, EX) < 1e-30 and tracking_index(c, internal, EX) < 1e-12
    # unaligned: spins anti-parallel along y, reference along x -> no tracking loss
    unaligned = np.array([np.pi / 2, -np.pi / 2])
    assert delta_sr(c, unaligned) < 1e-12
    assert math.isclose(orthogonality_index(c, unaligned, EX), 1.0) and delta_sat(c, unaligned, EX) == 1.0
    assert classify_singularity(c, sat) == "external" and classify_singularity(c, internal) == "internal"


def test_triad_closed_forms():
    h = 3.0
    c = Cluster.orthogonal_triad(h)
    # gamma = 0: J = h * permutation, all singular values h
    assert math.isclose(delta_sr(c, np.zeros(3)), h**3)
    assert math.isclose(delta_sda(c, np.zeros(3)), h**2)
    assert math.isclose(manipulability(c, np.zeros(3)), 1.0)
    tau = np.array([1.0, -2.0, 0.5])
    assert math.isclose(orthogonality_index(c, np.zeros(3), tau, normalized=False), h**2)
    assert math.isclose(orthogonality_index(c, np.zeros(3), tau), 1.0 / 3.0)
    # Titus's (1998) singular configuration phi = (pi/2, 0, any): no moment along y
    g = np.array([np.pi / 2, 0.0, 0.7])
    assert delta_sr(c, g) < 1e-12 and delta_sda(c, g) < 1e-24
    assert tracking_index(c, g, EY) < 1e-12
    assert np.allclose(gimbal_potential(c, g, EY), 0.0, atol=1e-15)  # saturated in +y
    assert delta_sat(c, g, EY) < 1e-30
    assert np.allclose(escape_potential(c, g, -EY), [1, 1, 0])
    assert classify_singularity(c, g) == "external"


def test_batch_matches_single():
    rng = np.random.default_rng(5)
    g = rng.uniform(-np.pi, np.pi, (6, 4))
    tau = rng.normal(size=(6, 3))
    for f in (tracking_index, orthogonality_index, delta_sat, delta_uns, total_gimbal_potential):
        batch = f(PYR, g, tau)
        assert batch.shape == (6,)
        assert np.allclose(batch, [f(PYR, g[k], tau[k]) for k in range(6)])
    for f in (manipulability, delta_sr, delta_sda):
        assert np.allclose(f(PYR, g), [f(PYR, gk) for gk in g])
    assert gimbal_potential(PYR, g, EX).shape == (6, 4)


def test_measure_input_errors():
    with pytest.raises(ShapeError):
        tracking_index(PYR, np.zeros(3), EX)
    with pytest.raises(ShapeError):
        tracking_index(PYR, np.zeros(4), np.zeros(2))
    with pytest.raises(InvalidParameter):
        tracking_index(PYR, np.zeros(4), None)
    with pytest.raises(InvalidParameter):
        tracking_index(PYR, np.zeros(4), [np.nan, 0, 0])
    with pytest.raises(InvalidParameter):
        tracking_index(PYR, np.zeros(4), EX, sigma_acp=-1.0)
    with pytest.raises(InvalidParameter):
        orthogonality_index(PYR, np.zeros(4), EX, k_o=-1.0)
    with pytest.raises(InvalidParameter):
        manipulability("pyramid", np.zeros(4))
    with pytest.raises(InvalidParameter):
        nearest_reference_aligned_singularity(PYR, np.zeros(4), np.zeros(3))


# ----------------------------------------------------------------------------- envelope


def test_envelope_is_support_function_and_singular():
    for c in (Cluster.pyramid(h=2.0), Cluster.orthogonal_triad(1.5)):
        env = momentum_envelope(c, 300)
        ok = ~np.any(np.isnan(env.momentum), axis=1)
        u = env.directions[ok]
        support = np.abs(u @ c.gimbal_axes) ** 2
        expected = np.sqrt(1 - support) @ c.h  # sum_i h_i ||b_i||
        assert np.allclose(np.einsum("ij,ij->i", env.momentum[ok], u), expected)
        # random configurations never exceed the envelope along u
        g = np.random.default_rng(6).uniform(-np.pi, np.pi, (2000, c.n))
        Hs = c.momentum(g)
        assert np.all(Hs @ u.T <= expected[None, :] + 1e-12)
        # each envelope configuration is singular with singular direction u
        for k in range(0, len(u), 37):
            J = c.jacobian(env.gamma[ok][k])
            assert np.allclose(u[k] @ J, 0.0, atol=1e-12)


def test_singular_surfaces_all_singular():
    surfaces = singular_surfaces(PYR, 50)
    assert len(surfaces) == 8 and sum(s.external for s in surfaces) == 1
    for s in surfaces:
        for gk, uk in zip(s.gamma, s.directions, strict=True):
            if np.any(np.isnan(gk)):
                continue
            assert np.allclose(uk @ PYR.torque_axes(gk), 0.0, atol=1e-12)
            assert classify_singularity(PYR, gk) == ("external" if s.external else "internal")
    # parallel pair: envelope is the circle of radius 2h, internal surface is the origin
    c = Cluster.parallel(2, h=1.5)
    env = momentum_envelope(c, 16)
    assert np.allclose(np.linalg.norm(env.momentum, axis=1), 3.0)
    inner = singular_surfaces(c, 16, include_external=False)
    assert len(inner) == 1 and np.allclose(inner[0].momentum, 0.0)
    assert np.allclose(sample_directions(c, 8)[:, 2], 0.0)


def test_singular_configuration_names_the_bad_direction():
    with pytest.raises(InvalidParameter, match="row 1") as info:
        singular_configuration(PYR, [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]], np.ones(4))
    assert info.value.value == [0.0, 0.0, 0.0]
    with pytest.raises(InvalidParameter, match="epsilon"):
        singular_configuration(PYR, EX, [1.0, 0.5, 1.0, 1.0])


def test_measures_at_extreme_finite_scales():
    """A reference 2^+-900 times larger gives the same tau_hat measures bit for bit (tau . tau once overflowed);
    a cluster of rotor momentum 1e100 gives delta_sr (~1e300) scaled exactly, 1e300 a named overflow."""
    g = np.array([0.1, 0.2, 0.3, 0.4])
    tau = np.array([0.3, -0.2, 0.5])
    for name in ("orthogonality_index", "delta_sat", "delta_uns", "tracking_index"):
        f = globals()[name]
        ref = f(PYR, g, tau)
        for e in (900, -900):
            assert f(PYR, g, np.ldexp(tau, e)) == ref, name
    ras = nearest_reference_aligned_singularity(PYR, g, tau)
    big = nearest_reference_aligned_singularity(PYR, g, np.ldexp(tau, 900))
    assert np.array_equal(ras.gamma, big.gamma) and np.isfinite(big.gamma).all()
    huge = Cluster.pyramid(h=1e100)
    np.testing.assert_allclose(delta_sr(huge, g), 1e300 * delta_sr(PYR, g), rtol=1e-14)
    np.testing.assert_allclose(delta_sda(huge, g), 1e200 * delta_sda(PYR, g), rtol=1e-14)
    np.testing.assert_allclose(
        orthogonality_index(huge, g, tau, normalized=False),
        1e200 * orthogonality_index(PYR, g, tau, normalized=False),
        rtol=1e-14,
    )
    assert orthogonality_index(huge, g, tau) == pytest.approx(orthogonality_index(PYR, g, tau), rel=1e-14)
    with pytest.raises(InvalidParameter, match="delta_sr overflows double precision"):
        delta_sr(Cluster.pyramid(h=1e300), g)
