import math
from pathlib import Path

import numpy as np
import pytest

from smm_dynamics.cmg import Cluster
from smm_dynamics.exceptions import InvalidCluster, InvalidParameter, ShapeError

BETA = math.acos(0.6)


def test_pyramid_matches_eqs_54_55_exactly():
    c = Cluster.pyramid()
    sb, cb = math.sin(BETA), math.cos(BETA)
    G = np.array([[sb, 0, -sb, 0], [0, sb, 0, -sb], [cb, cb, cb, cb]])
    H0 = np.array([[0, -1, 0, 1], [1, 0, -1, 0], [0, 0, 0, 0]], dtype=float)
    assert np.array_equal(c.gimbal_axes, G)
    assert np.array_equal(c.spin_axes0, H0)
    assert np.allclose(c.torque_axes0, np.cross(G.T, H0.T).T)
    assert c.n == 4 and c.m == 3


@pytest.mark.parametrize("h", [1.0, 10.0])
def test_pyramid_singular_along_x_with_momentum_1p2h(h):
    c = Cluster.pyramid(h=h)
    gamma = np.array([-np.pi / 2, 0.0, np.pi / 2, 0.0])
    assert np.allclose(c.momentum(gamma), [1.2 * h, 0.0, 0.0], atol=1e-12)
    J = c.jacobian(gamma)
    U, S, _ = np.linalg.svd(J)
    assert S[-1] < 1e-12
    assert abs(abs(U[0, -1]) - 1.0) < 1e-12
    assert np.allclose(J[0], 0.0, atol=1e-15)  # no gimbal produces a moment along x


def test_pyramid_saturation_in_x():
    c = Cluster.pyramid()
    gamma = np.array([-np.pi / 2, np.pi, np.pi / 2, 0.0])
    # every rotor maximally projected on x: 0.6 + 1 + 0.6 + 1
    assert np.allclose(c.momentum(gamma), [3.2, 0, 0], atol=1e-12)
    assert np.allclose(c.jacobian(gamma)[0], 0.0, atol=1e-15)


def test_orthogonal_triad_is_eq_271_272():
    h = 2.5
    c = Cluster.orthogonal_triad(h)
    rng = np.random.default_rng(0)
    for p in rng.uniform(-np.pi, np.pi, (5, 3)):
        p1, p2, p3 = p
        hc = h * np.array([math.cos(p1) + math.sin(p3), math.sin(p1) + math.cos(p2), math.cos(p3) + math.sin(p2)])
        D = h * np.array(
            [
                [-math.sin(p1), 0, math.cos(p3)],
                [math.cos(p1), -math.sin(p2), 0],
                [0, math.cos(p2), -math.sin(p3)],
            ]
        )
        assert np.allclose(c.momentum(p), hc, atol=1e-14)
        assert np.allclose(c.jacobian(p), D, atol=1e-14)
    # Titus 1998: phi1 = pi/2, phi2 = 0, phi3 arbitrary is singular
    assert abs(np.linalg.det(c.jacobian([np.pi / 2, 0.0, 0.7]))) < 1e-14


def test_parallel_planar_moments():
    c = Cluster.parallel(2, h=3.0)
    assert c.m == 2
    g = np.array([0.3, 1.9])
    assert np.allclose(c.momentum(g), 3.0 * np.array([np.cos(0.3) + np.cos(1.9), np.sin(0.3) + np.sin(1.9), 0]))
    assert np.allclose(c.jacobian(g)[2], 0.0)
    assert np.allclose(c.output_basis, [[1, 0], [0, 1], [0, 0]])
    # custom axis: momenta stay in the plane normal to it
    a = np.array([1.0, 2.0, 2.0]) / 3.0
    c2 = Cluster.parallel(3, axis=a)
    hm = c2.momentum(np.array([0.1, 2.0, -1.0]))
    assert abs(hm @ a) < 1e-14
    assert c2.m == 2 and np.allclose(c2.output_basis.T @ a, 0.0)


def _random_custom(rng, n):
    G = rng.normal(size=(3, n))
    G /= np.linalg.norm(G, axis=0)
    S = np.cross(G.T, rng.normal(size=(n, 3))).T
    S /= np.linalg.norm(S, axis=0)
    return Cluster(G, S, rng.uniform(0.5, 2.0, n))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_jacobian_matches_finite_differences(seed):
    rng = np.random.default_rng(seed)
    for c in (
        Cluster.pyramid(h=rng.uniform(0.5, 3.0, 4)),
        _random_custom(rng, 5),
        Cluster.orthogonal_triad(1.3),
    ):
        g = rng.uniform(-np.pi, np.pi, c.n)
        eps = 1e-6
        Jfd = np.column_stack([(c.momentum(g + eps * e) - c.momentum(g - eps * e)) / (2 * eps) for e in np.eye(c.n)])
        assert np.allclose(c.jacobian(g), Jfd, atol=1e-9)
        # d s_i / d gamma_i = t_i = g_i x s_i
        assert np.allclose(c.torque_axes(g), np.cross(c.gimbal_axes.T, c.spin_axes(g).T).T, atol=1e-14)


def test_batch_shapes():
    c = Cluster.pyramid()
    g = np.random.default_rng(3).uniform(-3, 3, (7, 4))
    assert c.spin_axes(g).shape == (7, 3, 4)
    assert c.jacobian(g).shape == (7, 3, 4)
    assert c.momentum(g).shape == (7, 3)
    assert np.allclose(c.momentum(g)[4], c.momentum(g[4]))
    gd = np.ones((7, 4))
    w = np.ones((7, 3))
    assert np.allclose(c.wrench_on_base(g, gd, w)[2], c.wrench_on_base(g[2], gd[2], w[2]))


def test_wrench_on_base_eq_254():
    rng = np.random.default_rng(4)
    c = Cluster.pyramid(h=10.0)
    g, gd, w = rng.normal(size=4), rng.normal(size=4), rng.normal(size=3)
    # -d/dt(h_cmg) by finite differences along gamma + gd t, minus omega x h_cmg
    dt = 1e-6
    hdot = (c.momentum(g + gd * dt) - c.momentum(g - gd * dt)) / (2 * dt)
    expected = -hdot - np.cross(w, c.momentum(g))
    assert np.allclose(c.wrench_on_base(g, gd, w), expected, atol=1e-7)
    # reference_from_base_torque inverts it
    tau_ref = c.reference_from_base_torque(g, expected, w)
    assert np.allclose(tau_ref, hdot, atol=1e-7)


def test_spec_round_trip():
    for c in (
        Cluster.pyramid(4, 0.9, 2.0),
        Cluster.pyramid(6, h=[1, 2, 3, 4, 5, 6]),
        Cluster.orthogonal_triad(3.0),
        Cluster.parallel(2, 1.5, axis=(0, 1, 0)),
    ):
        spec = c.to_spec()
        c2 = Cluster.from_spec(spec)
        assert c2 == c and c2.kind == c.kind
    custom = Cluster.from_spec(
        {
            "type": "custom",
            "gimbal_axes": [[0, 0, 1], [1, 0, 0]],
            "spin_axes0": [[1, 0, 0], [0, 1, 0]],
            "h": [1, 2],
            "position": [0.1, 0.2, 0.3],
        }
    )
    assert custom.n == 2 and np.allclose(custom.position, [0.1, 0.2, 0.3])
    assert Cluster.from_spec(custom.to_spec()) == custom
    assert Cluster.from_spec({"type": "pyramid"}) == Cluster.pyramid()


@pytest.mark.parametrize(
    ("spec", "key"),
    [
        ({}, "type"),
        ({"type": "hexagon"}, "type"),
        ({"type": "pyramid", "n": 2}, "n"),
        ({"type": "pyramid", "n": 4.5}, "n"),
        ({"type": "pyramid", "skew": "big"}, "skew"),
        ({"type": "pyramid", "h": -1.0}, "h"),
        ({"type": "pyramid", "h": [1, 2]}, "h"),
        ({"type": "pyramid", "axis": [0, 0, 1]}, "axis"),
        ({"type": "parallel", "axis": [0, 0, 0]}, "axis"),
        ({"type": "custom", "gimbal_axes": [[0, 0, 1]]}, "spin_axes0"),
        ({"type": "custom", "gimbal_axes": [[0, 0, 2]], "spin_axes0": [[1, 0, 0]]}, "gimbal_axes"),
        ({"type": "custom", "gimbal_axes": [[0, 0, 1]], "spin_axes0": [[0.6, 0, 0.8]]}, "spin_axes0"),
        ({"type": "pyramid", "position": [0, 0]}, "position"),
        ({"type": "pyramid", "h": float("nan")}, "h"),
    ],
)
def test_bad_specs_name_the_key(spec, key):
    with pytest.raises(InvalidCluster, match=key):
        Cluster.from_spec(spec)


def test_bad_inputs():
    c = Cluster.pyramid()
    with pytest.raises(ShapeError):
        c.momentum(np.zeros(3))
    with pytest.raises(ShapeError):
        c.wrench_on_base(np.zeros(4), np.zeros(4), np.zeros(2))
    with pytest.raises(InvalidCluster):
        Cluster(np.eye(3), np.eye(3), 1.0)  # spin axis parallel to gimbal axis
    assert not c.gimbal_axes.flags.writeable


# ----------------------------------------------------------------------------- VSCMG (Antonello et al.)

from smm_dynamics.cmg import DeviceMotion, VSCMGCluster, VSCMGRotors  # noqa: E402


def _vscmg():
    base = Cluster.pyramid(skew=math.radians(54))
    return VSCMGCluster.from_cluster(base, VSCMGRotors(261.8, (0.042, 0.024, 0.024), (0.093, 0.054, 0.054)))


def test_vscmg_properties():
    c = _vscmg()
    assert np.allclose(c.h, 0.042 * 261.8)
    Ics, Ict, Icg = c.assembly_inertia
    assert np.allclose(Ics, 0.135) and np.allclose(Ict, 0.078) and np.allclose(Icg, 0.078)
    g = np.array([0.3, -0.2, 1.0, 2.0])
    As, At, Ag = c.spin_axes(g), c.torque_axes(g), c.gimbal_axes
    J = As @ np.diag(Ics) @ As.T + At @ np.diag(Ict) @ At.T + Ag @ np.diag(Icg) @ Ag.T  # Eq. 41 - I_B
    assert np.allclose(c.inertia(g), J)
    with pytest.raises(InvalidCluster, match="wheel_inertia"):
        VSCMGCluster.from_cluster(Cluster.pyramid(), VSCMGRotors(100.0, (0.0, 0.1, 0.1)))
    with pytest.raises(InvalidCluster, match="wheel_speed"):
        VSCMGCluster.from_cluster(Cluster.pyramid(), VSCMGRotors([1.0, 2.0], (0.1, 0.1, 0.1)))
    with pytest.raises(InvalidCluster, match="triple"):
        VSCMGRotors(100.0, (0.1, 0.1))
    with pytest.raises(InvalidCluster, match="VSCMGRotors"):
        VSCMGCluster(c.gimbal_axes, c.spin_axes0, 100.0)
    with pytest.raises(InvalidParameter, match="motion"):
        c.angular_acceleration(np.eye(3), (g, g, g), np.zeros(3))


def test_vscmg_eq_40_is_momentum_balance():
    """Eq. 40 == d/dt|_B H + w x H = M_ext, checked by finite differences along a trajectory."""
    c = _vscmg()
    rng = np.random.default_rng(7)
    IB = np.diag([12.2, 13.0, 16.3])
    a = rng.normal(size=(3, 4))  # gamma(t) = a0 + a1 t + a2 t^2
    o = rng.normal(size=(3, 4)) * [[250.0], [20.0], [5.0]]  # Omega(t)
    w = rng.normal(size=(3, 3)) * 0.1  # omega(t)

    def state(t):
        tt = np.array([1.0, t, t * t])
        dt_ = np.array([0.0, 1.0, 2 * t])
        ddt = np.array([0.0, 0.0, 2.0])
        return tt @ a, dt_ @ a, ddt @ a, tt @ o, dt_ @ o, tt @ w, dt_ @ w

    for t0 in (0.0, 0.37):
        h = 1e-5
        Hp = c.total_momentum(IB, *[state(t0 + h)[k] for k in (0, 1, 3, 5)])
        Hm = c.total_momentum(IB, *[state(t0 - h)[k] for k in (0, 1, 3, 5)])
        g, gd, gdd, Om, Od, om, omd = state(t0)
        H = c.total_momentum(IB, g, gd, Om, om)
        M_ext = (Hp - Hm) / (2 * h) + np.cross(om, H)
        wdot = c.angular_acceleration(IB, DeviceMotion(g, gd, Om, gdd, Od), om, M_ext)
        assert np.allclose(wdot, omd, atol=1e-6)
        # Eq. 51: J_dot w = W gamma_dot
        Jdot = (c.inertia(state(t0 + h)[0]) - c.inertia(state(t0 - h)[0])) / (2 * h)
        C0, _, _ = c.control_matrices(g, Om, None)
        Cw, D, tau_gy = c.control_matrices(g, Om, om)
        Ag_term = np.cross(om, c.gimbal_axes.T * (c.assembly_inertia[2])[:, None]).T
        assert np.allclose((Cw - C0 - Ag_term) @ gd, Jdot @ om, atol=1e-6)
        assert np.allclose(D, c.spin_axes(g) * 0.042)
        assert np.allclose(tau_gy, np.cross(om, c.spin_axes(g) @ (0.042 * Om)))
        # Eq. 52: with gdd = 0 the body equation is J w_dot + w x J w = M_ext + tau_wh
        wdot0 = c.angular_acceleration(IB, DeviceMotion(g, gd, Om, None, Od), om, M_ext)
        assert np.array_equal(wdot0, c.angular_acceleration(IB, DeviceMotion(g, gd, Om, np.zeros(4), Od), om, M_ext))
        J = IB + c.inertia(g)
        tau_wh = c.torque_on_base(g, gd, Om, Od, om)
        assert np.allclose(J @ wdot0 + np.cross(om, J @ om), M_ext + tau_wh, atol=1e-9)
        # CMG mode (Eq. 42) and RW mode (Eq. 43) are special cases; RW: gd = gdd = 0
        z = np.zeros(4)
        rw = c.angular_acceleration(IB, DeviceMotion(g, z, Om, z, Od), om, M_ext)
        Hrw = J @ om + c.spin_axes(g) @ (0.042 * Om)
        assert np.allclose(J @ rw + c.spin_axes(g) @ (0.042 * Od) + np.cross(om, Hrw), M_ext)


# ----------------------------------------------------------------------------- sidecar declaration

import smm_dynamics as smm  # noqa: E402
from smm_dynamics.cmg.spec import cluster_from_spec  # noqa: E402

URDF_DIR = Path(__file__).resolve().parents[1] / "urdf"


def test_bundled_titus_elbow_declares_the_orthogonal_triad():
    cmg = smm.load("titus_elbow").cmg
    assert type(cmg) is Cluster and cmg.kind == "orthogonal_triad"
    assert cmg == Cluster.orthogonal_triad(15.71)
    assert np.array_equal(cmg.h, [15.71, 15.71, 15.71])
    assert cmg.to_spec() == {"type": "orthogonal_triad", "h": 15.71}


def test_vscmg_spec_round_trip_keeps_wheel_and_gimbal_inertias():
    c = _vscmg()
    spec = c.to_spec()
    assert spec == {
        "type": "pyramid",
        "n": 4,
        "skew": math.radians(54),
        "wheel_speed": 261.8,
        "wheel_inertia": [0.042, 0.024, 0.024],
        "gimbal_inertia": [0.093, 0.054, 0.054],
    }
    back = Cluster.from_spec(spec)
    assert isinstance(back, VSCMGCluster) and back == c and back.kind == "pyramid"
    assert np.array_equal(back.h, np.full(4, 0.042 * 261.8))
    assert np.array_equal(back.assembly_inertia[0], np.full(4, 0.042 + 0.093))
    # per-wheel values, a custom geometry and a position survive too
    custom = VSCMGCluster(
        np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]).T,
        np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]).T,
        VSCMGRotors([100.0, 200.0], ([0.01, 0.02], 0.005, 0.005)),
        position=[0.0, 0.1, 0.2],
    )
    spec2 = custom.to_spec()
    assert spec2["wheel_speed"] == [100.0, 200.0] and spec2["wheel_inertia"][0] == [0.01, 0.02]
    assert spec2["gimbal_inertia"] == [0.0, 0.0, 0.0]
    assert cluster_from_spec(spec2) == custom
    # a constant-speed cluster of the same geometry and momentum is a different thing
    assert Cluster.pyramid(skew=math.radians(54), h=0.042 * 261.8) != c


@pytest.mark.parametrize(
    ("extra", "key"),
    [
        ({"wheel_speed": 100.0}, "wheel_inertia"),
        ({"wheel_inertia": [0.1, 0.1, 0.1]}, "wheel_speed"),
        ({"wheel_speed": 100.0, "wheel_inertia": [0.1, 0.1, 0.1], "h": 10.0}, "h"),
        ({"wheel_speed": 100.0, "wheel_inertia": [0.1, 0.1]}, "wheel_inertia"),
        ({"wheel_speed": -1.0, "wheel_inertia": [0.1, 0.1, 0.1]}, "wheel_speed"),
        ({"wheel_speed": 100.0, "wheel_inertia": [0.0, 0.1, 0.1]}, "wheel_inertia"),
        ({"wheel_speed": 100.0, "wheel_inertia": [0.1, 0.1, 0.1], "gimbal_inertia": 1.0}, "gimbal_inertia"),
        ({"wheel_speed": [1.0, 2.0], "wheel_inertia": [0.1, 0.1, 0.1]}, "wheel_speed"),
    ],
)
def test_bad_vscmg_specs_name_the_key(extra, key):
    with pytest.raises(InvalidCluster, match=key):
        Cluster.from_spec({"type": "pyramid", **extra})


def test_vscmg_declared_in_a_sidecar_is_loaded_into_robot_cmg(tmp_path):
    urdf = tmp_path / "sat.urdf"
    urdf.write_text((URDF_DIR / "titus_elbow.urdf").read_text())
    (tmp_path / "sat.smm.toml").write_text(
        (URDF_DIR / "titus_elbow.smm.toml").read_text().split("[cmg]")[0]
        + "[cmg]\n"
        + 'type = "pyramid"\n'
        + "skew = 0.9424777960769379\n"
        + "wheel_speed = 261.8\n"
        + "wheel_inertia = [0.042, 0.024, 0.024]\n"
        + "gimbal_inertia = [0.093, 0.054, 0.054]\n"
        + "position = [0.0, 0.0, 0.25]\n"
    )
    cmg = smm.load(str(urdf)).cmg
    assert isinstance(cmg, VSCMGCluster)
    expected = VSCMGCluster.from_cluster(
        Cluster.pyramid(skew=0.9424777960769379), VSCMGRotors(261.8, (0.042, 0.024, 0.024), (0.093, 0.054, 0.054))
    )
    assert cmg == expected and cmg.kind == "pyramid"
    assert np.allclose(cmg.h, 0.042 * 261.8) and np.array_equal(cmg.position, [0.0, 0.0, 0.25])
    np.testing.assert_array_equal(cmg.assembly_inertia[1], np.full(4, 0.078))
    # the bad-key messages reach the user through smm.load
    (tmp_path / "sat.smm.toml").write_text('[cmg]\ntype = "pyramid"\nwheel_speed = 261.8\n')
    with pytest.raises(InvalidCluster, match="wheel_inertia"):
        smm.load(str(urdf))


def test_parallel_axis_normalisation_is_announced():
    with pytest.warns(UserWarning, match="axis"):
        c = Cluster.parallel(2, axis=(0.0, 0.0, 2.0))
    assert np.array_equal(c.gimbal_axes[:, 0], [0.0, 0.0, 1.0])


def test_non_finite_rates_and_torques_are_rejected():
    c = Cluster.pyramid()
    with pytest.raises(InvalidParameter, match="omega_B"):
        c.wrench_on_base(np.zeros(4), np.zeros(4), [0.0, np.nan, 0.0])
    with pytest.raises(InvalidParameter, match="gamma_dot"):
        c.wrench_on_base(np.zeros(4), [0.0, np.inf, 0.0, 0.0], np.zeros(3))
    with pytest.raises(InvalidParameter, match="torque_on_base"):
        c.reference_from_base_torque(np.zeros(4), [np.nan, 0.0, 0.0], np.zeros(3))
