"""Workspace maps (Titus 1998, Sec. 4): reachable workspace, PDW and PIW.

Geometry used below (titus_rr, Table 1: base CoM at the origin, joint 1 at
x = 0.5 m, two 1 m links of 20 kg with centred CoMs, base 100 kg). In a
collinear configuration (theta_1, theta_2 in {0, pi}) every joint rate moves
every body perpendicular to the line, so the end effector cannot move along it
whatever the base does: these four configurations are singular for the GJM and
for the attitude-controlled Jacobian alike. Their end-effector distances from
the system CoM are

* stretched, theta_1 = 0:  EE at 2.5, CoM at 60/140   -> r = 29/14 (the farthest reachable point),
* stretched, theta_1 = pi: EE at -1.5, CoM at -1/7    -> r = 19/14,
* folded,    theta_1 = 0:  EE at 0.5, CoM at 2/7      -> r = 3/14,
* folded,    theta_1 = pi: EE at 0.5, CoM at 0        -> r = 1/2.

The stretched (theta_2 = 0) and folded (theta_2 = pi) families are connected
curves through these points, so the outer PDW band contains [19/14, 29/14] and
the inner one [3/14, 1/2].
"""

from __future__ import annotations

import dataclasses
import io
import itertools
import math
import pickle

import numpy as np
import pytest
import workspace_oracle as oracle

import smm_dynamics as smm
from smm_dynamics.exceptions import InvalidParameter, NoActuatedJoint, UnknownJoint, UnknownModel
from smm_dynamics.momentum import ee_position
from smm_dynamics.workspace import WorkspaceMap, workspace_map
from smm_dynamics.workspace import intervals as iv
from smm_dynamics.workspace.kinematics import evaluate
from smm_dynamics.workspace.measure import sigma_min
from smm_dynamics.workspace.parallel import CHUNK, Progress
from smm_dynamics.workspace.sampling import make_design, points, resolve_limits

PI = math.pi
R_STRETCH_0, R_STRETCH_PI = 29 / 14, 19 / 14
R_FOLD_0, R_FOLD_PI = 3 / 14, 1 / 2


@pytest.fixture(scope="module")
def rr_map() -> WorkspaceMap:
    return workspace_map("titus_rr", resolution=120, workers=1, progress=False)


@pytest.fixture(scope="module")
def rrr_map() -> WorkspaceMap:
    return workspace_map("titus_rrr", resolution=36, workers=1, progress=False)


@pytest.fixture(scope="module")
def rp_map() -> WorkspaceMap:
    return workspace_map("titus_rp", resolution=120, workers=1, progress=False)


# --------------------------------------------------------------------------- evaluator


@pytest.mark.parametrize("name", ["titus_rr", "titus_rrr", "titus_rp", "titus_rrp", "titus_elbow", "ur5_on_satellite"])
def test_evaluator_matches_independent_numpy_oracle(models, name):
    """The map's evaluator (toolkit Jacobians on Pinocchio) equals a hand-derived NumPy GJM (tests/workspace_oracle)."""
    robot = models[name]
    chain = oracle.chain_from_robot(robot)
    rng = np.random.default_rng(7)
    lo, hi = resolve_limits(robot, None)
    th = rng.uniform(lo, np.minimum(hi, lo + 2 * PI), size=(6, robot.n_arm))
    for mode in ("free-floating", "attitude-controlled"):
        J, rho = evaluate(robot, th, mode)
        J_ref, rho_ref = oracle.evaluate(chain, th, mode)
        np.testing.assert_allclose(J, J_ref, atol=1e-12)
        np.testing.assert_allclose(rho, rho_ref, atol=1e-12)
    # |rho| is the distance of the end effector from the system CoM, whatever the base pose
    pos = rng.normal(size=(6, 2 if robot.planar else 3))
    Q = np.stack([robot.configuration(base_position=p, arm=t) for p, t in zip(pos, th, strict=True)])
    r_ref = np.linalg.norm(ee_position(robot, Q) - smm.com(robot, Q), axis=1)
    np.testing.assert_allclose(np.linalg.norm(rho, axis=1), r_ref, atol=1e-12)
    # sigma_min (closed form for 2 rows) equals the SVD's, and is invariant under the base attitude
    J, _ = evaluate(robot, th)
    np.testing.assert_allclose(sigma_min(J), np.linalg.svd(J, compute_uv=False)[:, -1], atol=1e-13)
    if robot.planar:
        Qr = np.stack([robot.configuration(base_orientation=1.1, arm=t) for t in th])
    else:
        Qr = np.stack([robot.configuration(base_orientation=[0.2, -0.4, 0.1, math.sqrt(0.79)], arm=t) for t in th])
    s_rot = np.linalg.svd(smm.generalized_jacobian(robot, Qr), compute_uv=False)[:, -1]
    np.testing.assert_allclose(sigma_min(J), s_rot, atol=1e-12)
    # workers receive the robot by pickle: the rebuilt pin.Model gives bit-identical results
    J2, rho2 = evaluate(pickle.loads(pickle.dumps(robot)), th)
    np.testing.assert_array_equal(J2, J)
    np.testing.assert_array_equal(rho2, evaluate(robot, th)[1])


def test_evaluator_one_pass_rho_equals_two_pass_rho():
    """Free-floating ``evaluate`` reads rho off the Jacobians' base-rate columns: equal to two-pass ``ee_offsets``."""
    from smm_dynamics.workspace.kinematics import configurations, ee_offsets

    rng = np.random.default_rng(19)
    for name in smm.models.names():
        robot = smm.load(name)
        lo, hi = resolve_limits(robot, None)
        th = rng.uniform(lo, np.minimum(hi, lo + 2 * PI), size=(40, robot.n_arm))
        Q = configurations(robot, th)
        J, rho = evaluate(robot, th)
        np.testing.assert_array_equal(J, smm.generalized_jacobian(robot, Q), err_msg=name)
        np.testing.assert_allclose(rho, ee_offsets(robot, Q), atol=1e-12, rtol=0, err_msg=name)


@pytest.mark.parametrize("mode", ["free-floating", "attitude-controlled"])
def test_analytic_linearisation_matches_forward_differences(mode):
    """Refinement derivatives (Pinocchio time variations) against the forward-difference reference."""
    from smm_dynamics.workspace import refine

    rng = np.random.default_rng(23)
    for name in ("titus_rr", "titus_rrr", "titus_rp", "titus_elbow", "ur5_on_satellite"):
        robot = smm.load(name)
        lo, hi = resolve_limits(robot, None)
        th = rng.uniform(lo, np.minimum(hi, lo + 2 * PI), size=(30, robot.n_arm))
        F, D, rho, drho, J = refine.linearised(robot, mode, th)
        Ff, Df, rhof, drhof, Jf = refine.fd_stencil(robot, mode, th)
        np.testing.assert_allclose(J, Jf, atol=1e-14, rtol=0, err_msg=name)
        np.testing.assert_allclose(rho, rhof, atol=1e-14, rtol=0, err_msg=name)
        np.testing.assert_allclose(F, Ff, atol=1e-13, rtol=0, err_msg=name)
        # forward differences with a 1e-7 step are accurate to ~1e-7 of the second derivative
        np.testing.assert_allclose(D, Df, atol=2e-6 * max(1.0, np.abs(Df).max()), rtol=0, err_msg=name)
        np.testing.assert_allclose(drho, drhof, atol=2e-6, rtol=0, err_msg=name)


@pytest.mark.parametrize(
    ("name", "kw", "tol"),
    [
        ("titus_rr", {"resolution": 96}, 1e-12),
        ("titus_rr", {"resolution": 96, "mode": "attitude-controlled"}, 1e-12),
        ("titus_rrr", {"resolution": 32}, 1e-12),
        ("titus_elbow", {"resolution": 24}, 1e-12),
        # traced Sobol band ends are inner estimates where a continuation stopped: with the GJM from the C
        # kernels instead of NumPy (equal to 2e-17 relative), the forward differences (step 1e-7) change by
        # 1e-9 relative and one band end of the fd map by 7.1e-5 (the analytic map by 1e-14)
        ("ur5_on_satellite", {"samples": 4096}, 1e-4),
    ],
)
def test_maps_with_analytic_and_finite_difference_refinement_agree(monkeypatch, name, kw, tol):
    from smm_dynamics.workspace import refine

    ana = workspace_map(name, workers=1, progress=False, **kw)
    monkeypatch.setattr(refine, "DERIVATIVES", "fd")
    fd = workspace_map(name, workers=1, progress=False, **kw)
    assert len(ana.pdw) == len(fd.pdw) and len(ana.singular) == len(fd.singular)
    np.testing.assert_allclose(ana.pdw, fd.pdw, atol=tol, rtol=0)
    np.testing.assert_allclose(ana.reachable, fd.reachable, atol=1e-12, rtol=0)
    assert abs(ana.pdw_fraction - fd.pdw_fraction) < 10 * tol
    assert np.all(ana.singular_sigma < 1e-9)


# --------------------------------------------------------------------------- Titus 1998 results


def _collinear_radius(robot, s1: float, s2: float) -> float:
    """End-effector distance from the system CoM of a planar two-link arm lying along x, in closed form.

    ``s1 = cos theta_1``, ``s2 = cos theta_1 cos theta_2`` (each +-1) are the link directions;
    offsets, lengths, masses and CoM levers are read from the model (not from a table).
    """
    m = robot.model
    j1, j2 = (j.joint_id for j in robot.arm_joints)
    a = m.jointPlacements[j1].translation[0]  # joint 1 in the base frame (base CoM at the origin)
    l1 = m.jointPlacements[j2].translation[0]  # link 1 length (joint 1 -> joint 2)
    l2 = m.frames[robot.ee_frame_id].placement.translation[0]  # link 2 length (joint 2 -> end effector)
    masses = [m.inertias[b].mass for b in (1, j1, j2)]
    xs = [m.inertias[1].lever[0], a + s1 * m.inertias[j1].lever[0], a + s1 * l1 + s2 * m.inertias[j2].lever[0]]
    c = sum(mi * xi for mi, xi in zip(masses, xs, strict=True)) / sum(masses)
    return abs(a + s1 * l1 + s2 * l2 - c)


def test_collinear_radii_from_the_model_parameters(models):
    """The radii of the module docstring follow from the model itself (and match Table 1's 29/14, 19/14, 3/14, 1/2)."""
    robot = models["titus_rr"]
    got = {(s1, s2): _collinear_radius(robot, s1, s2) for s1 in (1, -1) for s2 in (1, -1)}
    assert got[(1, 1)] == pytest.approx(R_STRETCH_0, abs=1e-12)  # stretched, theta_1 = 0
    assert got[(-1, -1)] == pytest.approx(R_STRETCH_PI, abs=1e-12)  # stretched, theta_1 = pi
    assert got[(1, -1)] == pytest.approx(R_FOLD_0, abs=1e-12)  # folded, theta_1 = 0
    assert got[(-1, 1)] == pytest.approx(R_FOLD_PI, abs=1e-12)  # folded, theta_1 = pi
    # and the evaluator (Pinocchio) agrees at these four configurations, where both Jacobians are singular
    th = np.array([[0.0, 0.0], [PI, 0.0], [0.0, PI], [PI, PI]])
    for mode in ("free-floating", "attitude-controlled"):
        J, rho = evaluate(robot, th, mode)
        np.testing.assert_allclose(
            np.linalg.norm(rho, axis=1), [got[(1, 1)], got[(-1, -1)], got[(1, -1)], got[(-1, 1)]], atol=1e-12
        )
        assert np.all(sigma_min(J) < 1e-12)


def test_titus_rr_two_bands_stretched_and_folded(rr_map):
    m = rr_map
    assert m.kind == "grid" and m.sigma_min.shape == (120, 120)
    assert len(m.pdw) == 2
    (i0, i1), (o0, o1) = m.pdw
    assert i1 < o0  # two separate bands with PIW between them
    # the bands contain the collinear singular configurations' radii (module docstring)
    assert i0 <= R_FOLD_0 + 1e-9 and i1 >= R_FOLD_PI - 1e-9
    assert o0 <= R_STRETCH_PI + 1e-9 and o1 >= R_STRETCH_0 - 1e-9
    # the outer band reaches the edge of the reachable workspace: the stretched arm at theta_1 = 0
    assert m.reachable[0][1] == pytest.approx(R_STRETCH_0, abs=1e-9)
    assert o1 == pytest.approx(R_STRETCH_0, abs=1e-9)
    # theta -> -theta mirrors the arm about the base axis: it maps the singular set onto itself and keeps
    # the radius, so theta_1 in {0, pi} is stationary along each family; there the stretched family has
    # both its extremes and the folded family its minimum, its maximum lies where its curve bulges
    assert o0 == pytest.approx(R_STRETCH_PI, abs=1e-9)
    assert i0 == pytest.approx(R_FOLD_0, abs=1e-9)
    assert i1 > R_FOLD_PI + 0.05
    # family of each band: outer = stretched arm (theta_2 near 0), inner = folded arm (theta_2 near pi)
    r, th2 = m.singular_radius, m.singular[:, 1]
    assert np.all(np.cos(th2[r >= o0 - 1e-9]) > 0.5)
    assert np.all(np.cos(th2[r <= i1 + 1e-9]) < -0.5)
    # PIW is the complement
    assert m.piw == iv.subtract(m.reachable, m.pdw)
    assert 0 < m.pdw_fraction < 1
    expected = ((i1**2 - i0**2) + (o1**2 - o0**2)) / (m.reachable[0][1] ** 2 - m.reachable[0][0] ** 2)
    assert m.pdw_fraction == pytest.approx(expected, rel=1e-12)


def test_singular_configurations_are_singular_to_1e9(models, rr_map, rrr_map):
    """Refined singular configurations have sigma_min < 1e-9 by the toolkit's own Pinocchio-based measure."""
    from smm_dynamics.singularity import dynamic_singularity_measure

    for name, m in (("titus_rr", rr_map), ("titus_rrr", rrr_map)):
        robot = models[name]
        S = m.singular[:: max(len(m.singular) // 40, 1)]
        Q = np.stack([robot.configuration(arm=t) for t in S])
        assert len(S) > 10
        assert np.all(dynamic_singularity_measure(robot, Q) < 1e-9)
        assert np.all(m.singular_sigma < 1e-9)
    # and they lie on the singular curves, not on a coarse threshold: more than one per grid column
    assert len(rr_map.singular) >= 2 * 120


def test_redundancy_prismatic_and_joint_limits(rr_map, rrr_map, rp_map):
    # Sec. 4.2: the redundant three-link arm has the larger PDW (same reachable workspace size)
    assert rrr_map.pdw_fraction > rr_map.pdw_fraction
    # Sec. 4.3: the RP arm has no stretched-arm singularity family, hence a much smaller PDW
    assert rp_map.pdw_fraction < 0.5 * rr_map.pdw_fraction
    # ... because extending the prismatic joint moves the end effector along the arm, so the outer edge
    # of the workspace is not singular: the one band (the perturbed l = 0 singularity) stays well inside
    assert len(rp_map.pdw) == 1 and rp_map.pdw[0][1] < rp_map.reachable[0][1] - 1.0
    assert rp_map.reachable[0][1] == pytest.approx(R_STRETCH_0, abs=1e-6)  # same 2 m reach, Table 3


def _stretched_radius_at(robot, theta_1: float) -> float:
    """Radius of the stretched-arm singular configuration at ``theta_1``: the root of det GJM near theta_2 = 0."""
    from scipy.optimize import brentq

    def det(t2: float) -> float:
        return float(np.linalg.det(smm.generalized_jacobian(robot, robot.configuration(arm=[theta_1, t2]))))

    t2 = brentq(det, -0.6, 0.6, xtol=1e-15)  # the stretched curve stays within |theta_2| < 0.4 (figure)
    q = robot.configuration(arm=[theta_1, t2])
    return float(np.linalg.norm(ee_position(robot, q) - smm.com(robot, q)))


def test_joint_limit_shrinks_pdw_not_reachable(models, rr_map):
    lim = workspace_map(
        "titus_rr", resolution=120, workers=1, progress=False, joint_limits={"joint1": (-PI / 2, PI / 2)}
    )
    assert lim.pdw_fraction < rr_map.pdw_fraction
    # the base is free to rotate about the CoM: the reachable radii are unchanged (Fig. 11)
    assert lim.reachable[0][0] == pytest.approx(rr_map.reachable[0][0], abs=1e-6)
    assert lim.reachable[0][1] == pytest.approx(rr_map.reachable[0][1], abs=1e-9)
    # the stretched arm with theta_1 = pi (r = 19/14) is excluded: the outer band now starts where the
    # stretched curve meets the limit (its radius grows monotonically from theta_1 = pi to 0)
    assert lim.pdw[-1][0] > R_STRETCH_PI + 0.1
    r_edge = _stretched_radius_at(models["titus_rr"], PI / 2)
    assert lim.pdw[-1][0] == pytest.approx(r_edge, abs=1e-9)
    assert _stretched_radius_at(models["titus_rr"], -PI / 2) == pytest.approx(r_edge, abs=1e-12)  # mirror image
    # the folded family's extremes lie within the limits: the inner band is unchanged
    assert lim.pdw[0] == pytest.approx(rr_map.pdw[0], abs=1e-9)
    assert np.all(np.abs(lim.singular[:, 0]) <= PI / 2 + 1e-12)


def test_titus_rrp_has_empty_pdw_within_its_limits(models):
    m = workspace_map("titus_rrp", resolution=32, workers=1, progress=False)
    lo, hi = models["titus_rrp"].joint_limits
    assert m.lower[2] == pytest.approx(lo[2]) and m.upper[2] == pytest.approx(hi[2])  # URDF prismatic limits
    assert m.pdw == [] and m.pdw_fraction == 0.0 and len(m.singular) == 0
    assert m.piw == m.reachable
    assert m.sigma_min.min() > 1e-3  # not even close to singular anywhere in the box


@pytest.mark.parametrize("name", ["titus_rr", "titus_rrr", "titus_rp", "titus_rrp", "titus_elbow", "ur5_on_satellite"])
def test_attitude_controlled_has_no_two_dimensional_pdw(name):
    size = {"titus_rrr": 24, "titus_rrp": 24, "titus_elbow": 16}.get(name, 48)
    kw = {"samples": 1024} if name == "ur5_on_satellite" else {"resolution": size}
    m = workspace_map(name, workers=1, progress=False, mode="attitude-controlled", **kw)
    assert len(m.singular) > 0 or name in ("titus_rp", "titus_rrp")
    assert m.pdw_fraction == 0.0
    assert all(b == a for a, b in m.pdw)  # circles only
    assert m.pdw_bands == []
    assert m.piw == m.reachable
    if name == "titus_rr":
        # Eqs. 168-171: singular iff all generalized link vectors are collinear: the four collinear configurations
        assert len(m.singular) == 4
        assert sorted(np.round(np.cos(m.singular), 9).tolist()) == [[-1, -1], [-1, 1], [1, -1], [1, 1]]
        np.testing.assert_allclose(
            [a for a, _ in m.pdw], sorted([R_FOLD_0, R_FOLD_PI, R_STRETCH_PI, R_STRETCH_0]), atol=1e-9
        )
        # the toolkit's own measure of the same Jacobian agrees
        from smm_dynamics.singularity import dynamic_singularity_measure

        robot = smm.load(name)
        Q = np.stack([robot.configuration(arm=t) for t in m.singular])
        assert np.all(dynamic_singularity_measure(robot, Q, mode="attitude-controlled") < 1e-9)


def test_titus_elbow_spatial_map(tmp_path):
    m = workspace_map("titus_elbow", resolution=20, workers=1, progress=False)
    assert not m.planar and m.dim == 3 and m.sigma_min.shape == (20, 20, 20)
    assert len(m.singular) > 0 and np.all(m.singular_sigma < 1e-9)
    # the elbow-stretched configurations (theta_3 = 0, theta_2 = 0) are singular, so the outermost radius is in the PDW
    assert m.pdw[-1][1] == pytest.approx(m.reachable[0][1], abs=1e-9)
    vol = iv.measure(m.pdw_bands, 3) / iv.measure(m.reachable, 3)
    assert m.pdw_fraction == pytest.approx(vol, rel=1e-12)
    files = m.plot(tmp_path)
    assert sorted(p.name for p in files) == ["joint_space.png", "radial_profile.png", "workspace.png"]
    assert all(p.stat().st_size > 1000 for p in files)


def test_sobol_tracing_agrees_with_grid(rr_map):
    """Two independent methods: Sobol samples + tracing along the singular set vs grid edges + linked pieces."""
    sob = workspace_map("titus_rr", samples=4096, workers=1, progress=False)
    assert sob.kind == "sobol" and len(sob.pdw) == 2
    np.testing.assert_allclose(np.array(sob.pdw), np.array(rr_map.pdw), atol=1e-6)
    assert sob.pdw_fraction == pytest.approx(rr_map.pdw_fraction, abs=1e-5)


def test_sobol_design_for_more_than_three_joints(models):
    robot = models["ur5_on_satellite"]
    lo, hi = resolve_limits(robot, None)
    d = make_design(robot, lo, hi, 10)
    assert d.kind == "sobol" and d.size == 1000
    assert all(d.periodic)  # +-2 pi joints are sampled over one turn
    # any block of the sequence is the same whatever the chunking
    np.testing.assert_array_equal(points(d, 0, 100)[37:], points(d, 37, 100))
    m = workspace_map(robot, samples=1024, workers=1, progress=False)
    assert m.kind == "sobol" and m.samples.shape == (1024, 6)
    assert np.all(m.singular_sigma < 1e-9)
    assert m.reachable[0][1] >= float(np.max(m.radius)) - 1e-12


def test_one_link_arm_is_always_singular_when_free_floating(models, tmp_path):
    """A 2 x 1 GJM never has full row rank: the whole reachable annulus is PDW; with attitude control only
    the two collinear configurations remain (r = 1.5 - 1/6 and 0.5 for a 0.5 m offset and a 1 m, 20 kg link)."""
    import re

    text = re.sub(
        r'<joint name="joint2".*?</joint>\s*<link name="link2">.*?</link>', "", models["titus_rr"].urdf, flags=re.S
    )
    (tmp_path / "one_link.urdf").write_text(re.sub(r'<parent link="link2"\s*/>', '<parent link="link1"/>', text))
    robot = smm.load(str(tmp_path / "one_link.urdf"), root="planar", ee_frame="ee")
    assert robot.n_arm == 1
    ff = workspace_map(robot, resolution=32, workers=1, progress=False)
    np.testing.assert_allclose(ff.reachable, [(0.5, 1.5 - 1 / 6)], atol=1e-9)
    assert ff.pdw == ff.reachable and ff.pdw_fraction == 1.0 and ff.piw == []
    ac = workspace_map(robot, resolution=32, workers=1, progress=False, mode="attitude-controlled")
    np.testing.assert_allclose(ac.pdw, [(0.5, 0.5), (4 / 3, 4 / 3)], atol=1e-9)
    assert ac.pdw_fraction == 0.0


# --------------------------------------------------------------------------- parallel, persistence


def test_identical_for_any_worker_count():
    from dask.distributed import Client, LocalCluster

    kw = dict(resolution=256, progress=False)  # 65536 samples = 8 tail chunks
    assert 256 * 256 > CHUNK
    one = workspace_map("titus_rr", workers=1, **kw)
    two = workspace_map("titus_rr", workers=2, **kw)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        with Client(cl) as client:
            dsk = workspace_map("titus_rr", scheduler=client, **kw)
        addr = workspace_map("titus_rr", scheduler=cl.scheduler_address, **kw)  # the CLI's --scheduler path
    for other in (two, dsk, addr):
        np.testing.assert_array_equal(one.sigma_min, other.sigma_min)
        np.testing.assert_array_equal(one.radius, other.radius)
        np.testing.assert_array_equal(one.singular, other.singular)
        assert one.pdw == other.pdw and one.reachable == other.reachable and one.piw == other.piw


@pytest.mark.parametrize("size", [1, 4095, 4096, 8193, 4 * CHUNK, 4 * CHUNK + 1, 5 * CHUNK - 1, 518_400, 10**6])
def test_chunks_cover_the_samples_in_blocks_with_a_tail_of_small_chunks(size):
    from smm_dynamics.workspace import parallel as par

    chunks = list(par._chunks(size))
    assert chunks[0][0] == 0 and chunks[-1][1] == size
    assert all(b == c for (_, b), (c, _) in itertools.pairwise(chunks))
    assert all(a % par.BLOCK == 0 for a, _ in chunks)
    sizes = [b - a for a, b in chunks]
    big = [n for n in sizes if n == CHUNK]
    assert sizes[: len(big)] == big and all(0 < n <= par.TAIL_CHUNK for n in sizes[len(big) :])
    assert size - len(big) * CHUNK < (par.TAIL + 1) * CHUNK  # only the tail is in small chunks


def test_tail_chunks_give_the_samples_of_uniform_chunks_bit_for_bit():
    """Chunk boundaries are block boundaries: the new tail changes no sample's value."""
    from smm_dynamics.workspace import parallel as par

    robot = smm.load("titus_rr")
    lo, hi = resolve_limits(robot, None)
    design = make_design(robot, lo, hi, 400)  # 160,000 samples: 4 large chunks' worth of tail, then the rest
    sig, rad, det = par.evaluate_samples(robot, design, "free-floating", workers=1)
    parts = [
        par.evaluate_chunk(robot, design, a, min(a + CHUNK, design.size), "free-floating")
        for a in range(0, design.size, CHUNK)
    ]
    for k, got in enumerate((sig, rad, det), start=1):
        np.testing.assert_array_equal(got, np.concatenate([p[k] for p in parts]))


def test_packed_chunks_unpickle_the_map_once_per_worker_and_give_evaluate_chunk():
    from smm_dynamics.workspace import parallel as par

    rr, rrr = smm.load("titus_rr"), smm.load("titus_rrr")
    d_rr = make_design(rr, *resolve_limits(rr, None), 64)
    d_rrr = make_design(rrr, *resolve_limits(rrr, None), 16)
    key, blob = par._pack(rr, d_rr, "free-floating")
    first = par._evaluate_packed(key, blob, 0, 1000, None)
    cached = par._UNPACKED
    second = par._evaluate_packed(key, blob, 1000, 2000, None)
    assert par._UNPACKED is cached  # the same map: unpickled once
    for got, (a, b) in ((first, (0, 1000)), (second, (1000, 2000))):
        ref = par.evaluate_chunk(rr, d_rr, a, b, "free-floating")
        assert got[0] == ref[0] and all(
            np.array_equal(x, y, equal_nan=True) for x, y in zip(got[1:], ref[1:], strict=True)
        )
    key2, blob2 = par._pack(rrr, d_rrr, "free-floating")
    assert key2 != key and par._pack(rr, d_rr, "attitude-controlled")[0] != key  # another robot, another mode
    other = par._evaluate_packed(key2, blob2, 0, 100, None)
    assert par._UNPACKED is not cached and par._UNPACKED[1][0].name == "titus_rrr"
    assert np.array_equal(other[1], par.evaluate_chunk(rrr, d_rrr, 0, 100, "free-floating")[1])


def _hook_name() -> str:
    import sys

    return getattr(sys.excepthook, "__name__", "")


def test_fork_server_processes_drop_only_the_parent_gone_tracebacks():
    """A worker forked while the main process is interrupted reads EOF: no traceback; other errors print."""
    import subprocess
    import sys

    from smm_dynamics.workspace import parallel as par

    pool = par.start_pool(1)
    assert pool.submit(_hook_name).result() == "quiet_parent_gone"  # preloaded by the fork server
    assert _hook_name() != "quiet_parent_gone"  # never in the main process
    for error, shown in (("EOFError", False), ("BrokenPipeError", False), ("ConnectionResetError", False),
                         ("ValueError", True), ("KeyError", True)):  # fmt: skip
        code = f"import smm_dynamics.workspace._forkserver\nraise {error}('boom')"
        err = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60).stderr
        assert ("Traceback" in err and error in err) is shown, (error, err)


def test_sobol_refinement_identical_for_any_worker_count():
    """The Newton and tracing stages of Sobol maps run as fixed tasks on the workers too."""
    one = workspace_map("titus_rrr", samples=4096, workers=1, progress=False)
    two = workspace_map("titus_rrr", samples=4096, workers=2, progress=False)
    np.testing.assert_array_equal(one.singular, two.singular)
    np.testing.assert_array_equal(one.band_configurations, two.band_configurations)
    assert one.pdw == two.pdw and len(one.pdw) == 2


def test_save_load_round_trip(rr_map, tmp_path):
    p = rr_map.save(tmp_path / "map.npz")
    back = WorkspaceMap.load(p)
    for f in ("sigma_min", "radius", "singular", "singular_radius", "singular_component", "band_configurations"):
        np.testing.assert_array_equal(getattr(back, f), getattr(rr_map, f))
    assert back.pdw == rr_map.pdw and back.piw == rr_map.piw and back.reachable == rr_map.reachable
    assert back.pdw_fraction == rr_map.pdw_fraction and back.joint_names == rr_map.joint_names
    np.testing.assert_array_equal(back.samples, rr_map.samples)
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(InvalidParameter):
        WorkspaceMap.load(tmp_path / "other.npz")
    assert not list(tmp_path.glob(".*.tmp"))  # atomic write left no temporary file


def test_summary_is_text_and_metrics_the_numbers(rr_map, tmp_path):
    """As ``Result``: ``summary()`` a string of lines, ``metrics`` the JSON-ready numbers (also in summary.json)."""
    m = rr_map.metrics
    assert m["n_samples"] == 120**2 and m["n_singular"] == len(rr_map.singular)
    assert m["pdw"] == [list(b) for b in rr_map.pdw] and m["pdw_fraction"] == rr_map.pdw_fraction
    assert m["max_singular_sigma"] == float(rr_map.singular_sigma.max()) < 1e-9
    text = rr_map.summary()
    lines = text.splitlines()
    assert isinstance(text, str) and lines[0] == "titus_rr (free-floating): grid, 14400 samples"
    assert [ln.split(":")[0].strip() for ln in lines[1:]] == list(m)
    assert f"  pdw_fraction: {rr_map.pdw_fraction:.6g}" in lines
    doc = rr_map.to_json()
    assert {k: doc[k] for k in m} == m and doc["model"] == "titus_rr"
    back = WorkspaceMap.load(rr_map.save(tmp_path / "m.npz"))
    assert back.metrics == m and back.summary() == text


def test_progress_bar_plain_text():
    buf = io.StringIO()
    bar = Progress(10, label="x", delay=0.0, stream=buf)
    bar.update(5)
    bar.update(5)
    bar.close()
    assert "100.0%" in buf.getvalue() and buf.getvalue().endswith("\n")
    quiet = io.StringIO()
    Progress(10, delay=100.0, stream=quiet).update(10)
    assert quiet.getvalue() == ""


# --------------------------------------------------------------------------- bad input


def test_bad_inputs_rejected_before_work(models):
    with pytest.raises(UnknownModel):
        workspace_map("no_such_model")
    with pytest.raises(InvalidParameter):
        workspace_map("titus_rr", resolution=1)
    with pytest.raises(InvalidParameter):
        workspace_map("titus_rr", resolution=2.5)
    with pytest.raises(InvalidParameter, match="memory"):
        workspace_map("titus_rrr", resolution=10**6)
    with pytest.raises(InvalidParameter, match="below"):
        workspace_map("titus_rr", joint_limits={"joint1": (1.0, -1.0)})
    with pytest.raises(InvalidParameter, match="outside"):
        workspace_map("titus_rp", joint_limits={"joint2": (0.0, 3.0)})  # URDF limit is [0, 2] m
    with pytest.raises(InvalidParameter):
        workspace_map("titus_rr", joint_limits={"joint1": (-math.inf, 0.0)})
    with pytest.raises(UnknownJoint):
        workspace_map("titus_rr", joint_limits={"joint7": (0.0, 1.0)})
    with pytest.raises(InvalidParameter):
        workspace_map("titus_rr", mode="thrusters")
    with pytest.raises(InvalidParameter):
        workspace_map("titus_rr", workers=0)
    with pytest.raises(InvalidParameter):
        workspace_map("titus_rr", scheduler=42)
    from smm_dynamics.workspace.parallel import connect

    with pytest.raises(InvalidParameter, match="cannot connect"):  # what workspace_map does first with an address
        connect("tcp://127.0.0.1:1", timeout=0.5)
    armless = dataclasses.replace(models["titus_rr"], arm_joints=())
    with pytest.raises(NoActuatedJoint):
        workspace_map(armless)


# --------------------------------------------------------------------------- intervals


def test_interval_algebra():
    assert iv.union([(2, 3), (0, 1), (0.5, 1.5)]) == [(0, 1.5), (2, 3)]
    assert iv.subtract([(0, 3)], [(1, 2)]) == [(0, 1), (2, 3)]
    assert iv.subtract([(0, 3)], [(1, 1)]) == [(0, 3)]  # a circle removes no area
    assert iv.intersect([(0, 2)], [(1, 3)]) == [(1, 2)]
    assert iv.measure([(1, 2)], 2) == pytest.approx(3 * PI)
    assert iv.measure([(0, 1)], 3) == pytest.approx(4 * PI / 3)
    assert iv.fraction([(0, 1)], [(0, 2)], 2) == pytest.approx(0.25)
    assert iv.fraction([(0, 1)], [(0, 2)], 3) == pytest.approx(0.125)


def test_a_worker_that_dies_is_a_named_error_and_the_next_pool_is_fresh():
    import os as _os

    from smm_dynamics.exceptions import WorkerError
    from smm_dynamics.workspace.parallel import run_calls

    with pytest.raises(WorkerError, match="ended unexpectedly"):
        run_calls(_os._exit, [(3,), (3,)], workers=2)
    assert run_calls(abs, [(-1,), (-2,)], workers=2) == [1, 2]  # a new pool after the broken one


def test_the_worker_pool_persists_across_maps():
    """Started once per process: the same worker processes serve consecutive calls and maps."""
    import os as _os

    from smm_dynamics.workspace.parallel import end_workers, run_calls, start_pool

    pool = start_pool(2)
    first = set(run_calls(_os.getpid, [()] * 6, workers=2))
    workspace_map("titus_rr", resolution=256, workers=2, progress=False)  # 2 chunks: on the pool
    second = set(run_calls(_os.getpid, [()] * 6, workers=2))
    assert start_pool(2) is pool and first | second <= {p.pid for p in pool._processes.values()}
    assert _os.getpid() not in first and len(first | second) <= 2
    end_workers(helpers=False)
    assert not set(run_calls(_os.getpid, [()] * 4, workers=2)) & (first | second)  # a fresh pool


def test_map_options_record_equals_keyword_shorthand():
    """``workspace_map(robot, MapOptions(...))``, the keywords and a replaced record give the same map."""
    from smm_dynamics.workspace import MapOptions

    opts = MapOptions(resolution=48, workers=1, progress=False, joint_limits={"joint1": (-1.0, 1.0)})
    a = workspace_map("titus_rr", opts)
    b = workspace_map("titus_rr", resolution=48, workers=1, progress=False, joint_limits={"joint1": (-1.0, 1.0)})
    c = workspace_map("titus_rr", dataclasses.replace(opts, resolution=12), resolution=48)  # keywords win
    d = workspace_map("titus_rr", options=opts)
    for m in (b, c, d):
        assert np.array_equal(a.sigma_min, m.sigma_min) and np.array_equal(a.radius, m.radius)
        assert a.pdw == m.pdw and a.reachable == m.reachable and a.info["resolution"] == 48
    assert MapOptions().resolution == 181 and MapOptions().mode == "free-floating"
    with pytest.raises(dataclasses.FrozenInstanceError):
        opts.resolution = 3  # type: ignore[misc]


def test_map_options_bad_record_or_keyword_is_named():
    from smm_dynamics.workspace import MapOptions

    with pytest.raises(InvalidParameter, match="resolutoin"):
        workspace_map("titus_rr", resolutoin=48)
    with pytest.raises(InvalidParameter, match="options"):
        workspace_map("titus_rr", {"resolution": 48})
    with pytest.raises(InvalidParameter, match="resolution"):
        workspace_map("titus_rr", MapOptions(resolution=1))


def test_interval_locate_equals_a_scan_in_order():
    """intervals.locate (searchsorted) finds the interval a Python scan of the list finds, tolerance included."""
    from smm_dynamics.workspace import intervals as iv

    rng = np.random.default_rng(4)
    for _ in range(50):
        ends = np.sort(rng.uniform(0, 1, 2 * rng.integers(1, 8)))
        ends[1::2] = np.where(rng.random(len(ends) // 2) < 0.3, ends[::2], ends[1::2])  # some circles
        merged = iv.union(zip(ends[::2], ends[1::2], strict=True), gap=1e-9)
        r = np.concatenate((rng.uniform(-0.1, 1.1, 200), [a for a, _ in merged], [b + 1e-9 for _, b in merged]))
        tol = rng.choice([0.0, 1e-9, 0.02])
        scan = [next((i for i, (a, b) in enumerate(merged) if a - tol <= x <= b + tol), -1) for x in r]
        assert iv.locate(merged, r, tol).tolist() == scan
    assert iv.locate([], np.array([0.5]), 1e-9).tolist() == [-1]


def test_sigma_min_of_three_rows_matches_the_svd():
    """The closed-form 3 x 3 eigenvalues (polished) give sigma_min as accurately as eigvalsh did, near zero too."""
    from smm_dynamics.workspace.measure import sigma_min

    rng = np.random.default_rng(9)
    for k in (3, 6, 9):
        J = rng.normal(size=(4000, 3, k))
        U, S, Vt = np.linalg.svd(J, full_matrices=False)
        S[:, -1] *= np.logspace(-14, 0, 4000)  # from nearly singular to well conditioned
        S[:1000, 1] = S[:1000, 2] * (1 + 1e-9)  # a double eigenvalue (the closed form's delicate case)
        S[3000:3500, 1] = S[3000:3500, 2] * 1e-7  # rank <= 1 nearly: two small eigenvalues
        J = np.einsum("nij,nj,njk->nik", U, S, Vt)
        sv = np.linalg.svd(J, compute_uv=False)
        ref = sv[:, -1]
        s = sigma_min(J)
        eig = np.sqrt(np.maximum(np.linalg.eigvalsh(np.einsum("nik,njk->nij", J, J))[:, 0], 0.0))
        big, near = ref > 2e-6 * sv[:, 0], ref < 0.5e-6 * sv[:, 0]  # either side of the SVD switch at 1e-6
        # absolute error on the scale of |J|: no worse than eigvalsh's, and the SVD's near zero
        err, err_eig = np.abs(s - ref)[big], np.abs(eig - ref)[big]
        assert err.max() <= max(err_eig.max(), 1e-14), k
        np.testing.assert_allclose(s[near], ref[near], rtol=1e-12, atol=0)
    assert sigma_min(np.zeros((2, 3, 6))).tolist() == [0.0, 0.0]
    assert sigma_min(np.tile(np.eye(3), (1, 1, 1))).tolist() == [1.0]


# --------------------------------------------------------------------------- fast paths equal the plain ones


def test_gram_by_row_pairs_equals_the_einsum_bit_for_bit():
    """measure.gram (row pairs on large stacks) is the three-index einsum to the last bit, wide and tall stacks."""
    from smm_dynamics.workspace.measure import GRAM_PAIRS_FROM, gram

    rng = np.random.default_rng(3)
    shapes = [(4096, 3, 6), (GRAM_PAIRS_FROM, 2, 2), (1000, 3, 9), (300, 2, 7), (17, 3, 6), (1, 2, 6), (600, 6, 7)]
    for shape in shapes:
        J = rng.standard_normal(shape) * 10.0 ** rng.uniform(-8, 3, (shape[0], 1, shape[2]))
        np.testing.assert_array_equal(gram(J), np.einsum("nik,njk->nij", J, J))
        Jt = np.swapaxes(J, 1, 2)[..., : shape[1]]  # a non-contiguous stack
        np.testing.assert_array_equal(gram(Jt), np.einsum("nik,njk->nij", Jt, Jt))
    # sigma_min of a stack equals sigma_min of each matrix alone (the small-stack branch)
    J = rng.standard_normal((GRAM_PAIRS_FROM + 3, 3, 6))
    whole = sigma_min(J)
    assert all(sigma_min(J[i : i + 1])[0] == whole[i] for i in range(0, len(J), 37))


def test_lowest_equals_the_stable_argsort_prefix():
    """singular.lowest (partition, then a sort of the candidates) is np.argsort(kind='stable')[:k], ties and NaN too."""
    from smm_dynamics.workspace.singular import lowest

    rng = np.random.default_rng(11)
    for t in range(120):
        n = int(rng.integers(1, 2000))
        x = rng.integers(0, 15, n).astype(float) if t % 2 else rng.random(n)  # many ties, or none
        if t % 5 == 0:
            x[rng.integers(0, n)] = np.nan
        for k in (0, 1, 7, n // 3, n - 1, n, n + 2):
            np.testing.assert_array_equal(lowest(x, k), np.argsort(x, kind="stable")[:k])


def test_sobol_points_scaled_in_place_equal_the_plain_scaling():
    """points() scales the unit Sobol samples in place: the same values as lo + (hi - lo) * u."""
    from scipy.stats import qmc

    from smm_dynamics.workspace.sampling import SOBOL_SEED

    robot = smm.load("ur5_on_satellite")
    lo, hi = resolve_limits(robot, None)
    design = make_design(robot, lo, hi, 2, 3000)
    eng = qmc.Sobol(d=design.n, scramble=True, seed=SOBOL_SEED)
    eng.fast_forward(100)
    u = eng.random(2900)
    a, b = np.array(design.lower), np.array(design.upper)
    np.testing.assert_array_equal(points(design, 100, 3000), a + (b - a) * u)


def _minors_derivative_per_border(J, dJ, selection):
    """The plain form of refine.minors_derivative: one bordered block per pass."""
    from smm_dynamics.workspace.refine import _det_and_gradient, _others

    K, m, k = J.shape
    rows, cols = selection
    others, idx = _others(cols, k), np.arange(K)
    pdet, dpdet = _det_and_gradient(J[idx[:, None, None], rows[:, :, None], cols[:, None, :]],
                                    dJ[idx[:, None, None], rows[:, :, None], cols[:, None, :]])  # fmt: skip
    scale = np.where(np.abs(pdet) > 0, pdet, 1.0)
    F, D = np.empty((K, others.shape[1])), np.empty((K, others.shape[1], dJ.shape[-1]))
    for t in range(others.shape[1]):
        cc = np.concatenate((cols, others[:, t : t + 1]), axis=1)[:, None, :]
        at = (idx[:, None, None], np.arange(m)[None, :, None], cc)
        d, dd = _det_and_gradient(J[at], dJ[at])
        F[:, t] = d / scale
        D[:, t] = (dd - (d / scale)[:, None] * dpdet) / scale[:, None]
    return F, D


def test_batched_minors_derivative_equals_one_border_per_pass():
    """All bordered blocks in one pass give the per-border minors and derivatives to the last bit (K = 1 too)."""
    from smm_dynamics.workspace.refine import minors_derivative, pivots

    rng = np.random.default_rng(5)
    for K, m, k, n in ((500, 3, 6, 6), (50, 3, 7, 7), (300, 2, 4, 4), (200, 3, 9, 6), (40, 6, 8, 8), (1, 3, 6, 6)):
        J, dJ = rng.standard_normal((K, m, k)), rng.standard_normal((K, m, k, n))
        sel = pivots(J)
        for got, want in zip(minors_derivative(J, dJ, sel), _minors_derivative_per_border(J, dJ, sel), strict=True):
            np.testing.assert_array_equal(got, want)
    robot = smm.load("ur5_on_satellite")  # real Jacobians and derivatives, one at a time and stacked
    from smm_dynamics.workspace.kinematics import linearise

    lo, hi = resolve_limits(robot, None)
    th = points(make_design(robot, lo, hi, 2, 64), 0, 64)
    J, dJ, _, _ = linearise(robot, th)
    sel = pivots(J)
    whole = minors_derivative(J, dJ, sel)
    for got, want in zip(whole, _minors_derivative_per_border(J, dJ, sel), strict=True):
        np.testing.assert_array_equal(got, want)
    for i in (0, 17, 63):
        one = minors_derivative(J[i : i + 1], dJ[i : i + 1], (sel[0][i : i + 1], sel[1][i : i + 1]))
        np.testing.assert_array_equal(one[0], whole[0][i : i + 1])
        np.testing.assert_array_equal(one[1], whole[1][i : i + 1])


def test_traces_batched_in_process_equal_the_traces_task_by_task():
    """trace_batch (one batch of all tasks, the in-process path) ends every trace where its own task does."""
    from smm_dynamics.workspace.parallel import run_calls
    from smm_dynamics.workspace.refine import Search, newton
    from smm_dynamics.workspace.singular import accept, trace_batch, trace_radius

    robot = smm.load("ur5_on_satellite")
    lo, hi = resolve_limits(robot, None)
    design = make_design(robot, lo, hi, 2, 4096)
    search = Search(robot, "free-floating", np.array(design.lower), np.array(design.upper), np.array(design.periodic))
    pts = points(design, 0, design.size)
    J, _ = evaluate(robot, pts)
    sing = accept(search, newton(search, pts[np.argsort(sigma_min(J))[:40]])[0])
    assert len(sing) >= 12
    calls = [(search, sing[:5], np.ones(5)), (search, sing[5:6], -1.0), (search, sing[6:12], -np.ones(6))]
    plain = [trace_radius(*c) for c in calls]
    for got in (trace_batch(calls), run_calls(trace_radius, calls, workers=1, batch=trace_batch)):
        for (th_g, r_g), (th_p, r_p) in zip(got, plain, strict=True):
            np.testing.assert_array_equal(th_g, th_p)
            np.testing.assert_array_equal(r_g, r_p)
    assert run_calls(trace_radius, calls[:1], workers=1, batch=trace_batch)[0][0].shape == (5, 6)


def _trace_radius_plain(search, theta, sign, step=0.1, max_steps=80):
    """singular.trace_radius as first written: the tangent taken again at every step, moved or not."""
    from smm_dynamics.workspace import singular
    from smm_dynamics.workspace.refine import SIGMA_TOL, newton
    from smm_dynamics.workspace.singular import CORRECTOR

    robot, mode = search.robot, search.mode
    th = np.array(theta, dtype=float)
    P = th.shape[0]
    sgn = np.broadcast_to(np.asarray(sign, dtype=float), (P,))
    lo, hi = search.bounds
    r = np.linalg.norm(evaluate(robot, th, mode)[1], axis=1)
    alpha, active = np.full(P, float(step)), np.ones(P, dtype=bool)
    for _ in range(max_steps):
        a = np.flatnonzero(active)
        if not len(a):
            break
        ta = th[a]
        _, D, rho, drho, _ = singular.linearised(robot, mode, ta)
        g = 2.0 * np.einsum("ki,kin->kn", rho, drho)
        t = g - np.einsum("kij,kj->ki", np.linalg.pinv(D, rcond=1e-10), np.einsum("kij,kj->ki", D, g))
        t *= sgn[a, None]
        t[((ta <= lo + 1e-12) & (t < 0)) | ((ta >= hi - 1e-12) & (t > 0))] = 0.0
        norm = np.linalg.norm(t, axis=1)
        still = norm > 1e-6 * np.maximum(np.linalg.norm(g, axis=1), 1e-12)
        cand = np.clip(ta + (alpha[a] / np.maximum(norm, 1e-300))[:, None] * t, lo, hi)
        cand, s, rc = newton(search, cand, with_offsets=True, **CORRECTOR)
        rn = np.linalg.norm(rc, axis=1)
        ok = still & (s < SIGMA_TOL) & (sgn[a] * (rn - r[a]) > 0) & (np.linalg.norm(cand - ta, axis=1) < 3 * alpha[a])
        th[a[ok]], r[a[ok]] = cand[ok], rn[ok]
        alpha[a] = np.where(ok, np.minimum(1.5 * alpha[a], 3 * step), 0.5 * alpha[a])
        active[a[~still | (alpha[a] < 1e-7)]] = False
    return th, r


def test_trace_keeping_the_tangent_of_rejected_steps_equals_the_plain_trace(monkeypatch):
    """trace_radius reuses a trace's tangent after a rejected step: the same end points, with fewer derivatives."""
    from smm_dynamics.workspace import singular
    from smm_dynamics.workspace.refine import Search, newton

    robot = smm.load("ur5_on_satellite")
    lo, hi = resolve_limits(robot, None)
    design = make_design(robot, lo, hi, 2, 4096)
    search = Search(robot, "free-floating", np.array(design.lower), np.array(design.upper), np.array(design.periodic))
    pts = points(design, 0, design.size)
    sing = singular.accept(search, newton(search, pts[np.argsort(sigma_min(evaluate(robot, pts)[0]))[:24]])[0])
    sign = np.where(np.arange(len(sing)) % 2, 1.0, -1.0)
    rows, real = [], singular.linearised

    def counted(r, m, th, *a, **k):
        rows.append(len(th))
        return real(r, m, th, *a, **k)

    monkeypatch.setattr(singular, "linearised", counted)
    th, rad = singular.trace_radius(search, sing, sign)
    n_fast, rows[:] = sum(rows), []
    th_p, rad_p = _trace_radius_plain(search, sing, sign)
    np.testing.assert_array_equal(th, th_p)
    np.testing.assert_array_equal(rad, rad_p)
    assert np.any(rad != np.linalg.norm(evaluate(robot, sing)[1], axis=1))  # the traces moved
    assert n_fast < 0.7 * sum(rows)  # tangent derivatives (the corrector's are counted in refine, not here)
