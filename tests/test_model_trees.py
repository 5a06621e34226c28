"""Branched kinematic trees: depth-first joint order, mass matrix, energy and momentum (issue 9)."""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest
from chains import _inertia_xml

import smm_dynamics as smm
from smm_dynamics.exceptions import InvalidInertia, InvalidMass
from smm_dynamics.model import load_string
from smm_dynamics.model.build import check_depth_first
from smm_dynamics.model.resources import erd_robots_dir


def random_tree_urdf(rng: np.random.Generator, n: int) -> str:
    """A free-flyer SMM whose ``n`` movable joints form a random tree (each joint hangs off any earlier link).

    Fixed joints with massive and massless links are interleaved, so merged bodies
    and branches at fixed links are exercised too.
    """
    s = '<robot name="random_tree">\n'
    s += f'<link name="base"><inertial><mass value="200"/>{_inertia_xml(rng, 200.0)}</inertial></link>\n'
    links = ["base"]
    for i in range(n):
        parent = links[int(rng.integers(len(links)))]
        kind = rng.uniform()
        jtype = "fixed" if kind < 0.2 else "prismatic" if kind < 0.4 else "revolute"
        xyz = " ".join(repr(float(x)) for x in rng.uniform(-0.5, 0.5, 3))
        rpy = " ".join(repr(float(x)) for x in rng.uniform(-np.pi, np.pi, 3))
        axis = " ".join(repr(float(x)) for x in rng.normal(size=3))
        limit = '<limit lower="-1" upper="1" effort="1" velocity="1"/>' if jtype != "fixed" else ""
        s += (
            f'<joint name="j{i}" type="{jtype}"><parent link="{parent}"/><child link="l{i}"/>'
            f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>{limit}</joint>\n'
        )
        m = float(rng.uniform(0.5, 10))
        com = " ".join(repr(float(x)) for x in rng.uniform(-0.2, 0.2, 3))
        inertial = f'<inertial><origin xyz="{com}"/><mass value="{m!r}"/>{_inertia_xml(rng, m)}</inertial>'
        s += f'<link name="l{i}">{inertial if rng.uniform() < 0.9 or jtype != "fixed" else ""}</link>\n'
        links.append(f"l{i}")
    return s + "</robot>\n"


def _rnea_mass_matrix(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """Mass matrix column by column: M e_i = RNEA(q, 0, e_i) - RNEA(q, 0, 0) (zero gravity)."""
    data = model.createData()
    bias = pin.rnea(model, data, q, np.zeros(model.nv), np.zeros(model.nv)).copy()
    return np.column_stack([pin.rnea(model, data, q, np.zeros(model.nv), e) - bias for e in np.eye(model.nv)])


def _random_state(robot, rng):
    q = pin.randomConfiguration(robot.model, -np.ones(robot.nq), np.ones(robot.nq))
    return q, rng.normal(size=robot.nv)


def _check_tree_dynamics(robot, rng, n_states=3):
    check_depth_first(robot.model)
    for _ in range(n_states):
        q, v = _random_state(robot, rng)
        M = smm.mass_matrix(robot, q)
        M_rnea = _rnea_mass_matrix(robot.model, q)
        np.testing.assert_allclose(M, M_rnea, rtol=0, atol=1e-11 * np.abs(M_rnea).max())
        assert np.all(np.linalg.eigvalsh(M) > 0)
        assert smm.kinetic_energy(robot, q, v) == pytest.approx(0.5 * v @ M_rnea @ v, rel=1e-12)
        # zero-momentum free-floating motion: the base moves so that the total momentum is zero
        v0 = smm.free_floating_velocity(robot, q, v[robot.n_base_v :])
        p = smm.momentum(robot, q, v0)
        scale = robot.total_mass * (1.0 + np.abs(v).max())
        assert np.abs(p.linear).max() < 1e-11 * scale
        assert np.abs(p.angular).max() < 1e-11 * scale


@pytest.mark.parametrize("seed", range(8))
def test_random_trees_mass_matrix_matches_rnea(seed):
    rng = np.random.default_rng(seed)
    text = random_tree_urdf(rng, 12)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = load_string(text, ee_frame="l11", keep_off_chain_joints=True)
    assert robot.n_arm == sum(1 for j in robot.model.names[2:])
    _check_tree_dynamics(robot, rng)


def test_random_tree_matches_pinocchio_parse():
    """Same tree through Pinocchio's own URDF parser (joints matched by name, it orders siblings its own way)."""
    rng = np.random.default_rng(42)
    text = random_tree_urdf(rng, 15)
    robot = load_string(text, ee_frame="l14", keep_off_chain_joints=True)
    ref = pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
    assert ref.nv == robot.nv
    perm = np.concatenate(
        [np.arange(6)]
        + [
            np.arange(ref.joints[ref.getJointId(n)].idx_v, ref.joints[ref.getJointId(n)].idx_v + 1)
            for n in robot.model.names[2:]
        ]
    )
    q, _ = _random_state(robot, rng)
    q_ref = np.zeros(ref.nq)
    q_ref[:7] = q[:7]
    for jid in range(2, robot.model.njoints):
        q_ref[ref.joints[ref.getJointId(robot.model.names[jid])].idx_q] = q[robot.model.joints[jid].idx_q]
    M_ref = pin.crba(ref, ref.createData(), q_ref)
    M_ref = np.triu(M_ref) + np.triu(M_ref, 1).T
    np.testing.assert_allclose(smm.mass_matrix(robot, q), M_ref[np.ix_(perm, perm)], atol=1e-11)


def _erd(rel):
    root = erd_robots_dir()
    if root is None:
        pytest.skip("example-robot-data not installed")
    return str(root / rel)


@pytest.mark.parametrize(
    ("rel", "ee"),
    [
        ("solo_description/robots/solo12.urdf", "FL_FOOT"),
        ("g1_description/urdf/g1_29dof_rev_1_0.urdf", "left_rubber_hand"),
        ("tiago_pro_description/robots/tiago_pro.urdf", "gripper_left_fingertip_left_link"),
    ],
)
def test_branched_example_robots(rel, ee):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = smm.load(_erd(rel), ee_frame=ee, keep_off_chain_joints=True)
    _check_tree_dynamics(robot, np.random.default_rng(1), n_states=2)


def test_dual_arm_model_mass_matrix_matches_rnea():
    """Two arms on one base: a branched tree at the base body."""
    robot = smm.load("dual_ur5_on_satellite")
    assert [list(robot.model.subtrees[j]) for j in (2, 8)] == [list(range(2, 8)), list(range(8, 14))]
    _check_tree_dynamics(robot, np.random.default_rng(3))


def test_solo12_subtrees_are_contiguous():
    robot = smm.load(_erd("solo_description/robots/solo12.urdf"), ee_frame="FL_FOOT", keep_off_chain_joints=True)
    sub = [list(s) for s in robot.model.subtrees]
    assert sub[2] == [2, 3, 4]  # one leg: hip, thigh, knee, before the next leg starts
    assert sub[1] == list(range(1, 14))


# --------------------------------------------------------------------------- merged-body mass checks

_BASE = '<link name="b"><inertial><mass value="10"/><inertia ixx="1" iyy="1" izz="1"/></inertial></link>'
_ARM = (
    '<joint name="j" type="revolute"><parent link="b"/><child link="c"/><axis xyz="0 0 1"/>'
    '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
    '<link name="c"><inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1"/></inertial></link>'
)


def _with_fixed(child_inertial: str, parent: str = "b") -> str:
    return (
        f'<robot name="t">{_BASE}{_ARM}<joint name="f" type="fixed"><parent link="{parent}"/><child link="s"/>'
        f'<origin xyz="0.3 0 0"/></joint><link name="s">{child_inertial}</link></robot>'
    )


@pytest.mark.parametrize(
    "inertial",
    [
        '<inertial><mass value="0.01"/><inertia ixx="0" iyy="0" izz="0"/></inertial>',  # point-mass sensor
        '<inertial><mass value="1e-6"/><inertia ixx="1e-9" iyy="1e-9" izz="1e-5"/></inertial>',  # triangle
        '<inertial><mass value="0"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-4"/></inertial>',  # mass 0, inertia
        '<inertial><mass value="0.1"/><inertia ixx="1e-4" iyy="-1e-5" izz="1e-4"/></inertial>',  # not PD alone
    ],
)
def test_fixed_links_checked_after_merging(inertial):
    """Links that are unphysical alone load when the rigid body they are merged into is physical."""
    for parent in ("b", "c"):
        robot = load_string(_with_fixed(inertial, parent), ee_frame="c")
        body = robot.model.inertias[1 if parent == "b" else 2]
        eig = np.linalg.eigvalsh(body.inertia)
        assert eig.min() > 0 and 2 * eig.max() <= eig.sum() + 1e-12
        # the merged body equals the sum of the spatial inertias, placed by Pinocchio
        assert body.mass == pytest.approx((10.0 if parent == "b" else 1.0) + float(inertial.split('"')[1]))


def test_thin_rod_moving_body_loads():
    text = _ARM.replace('ixx="0.1"', 'ixx="0"')
    robot = load_string(f'<robot name="t">{_BASE}{text}</robot>', ee_frame="c")
    assert np.linalg.eigvalsh(robot.model.inertias[2].inertia)[0] == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize(
    ("inertial", "error", "match"),
    [
        ('<inertial><mass value="0"/><inertia ixx="1" iyy="1" izz="1"/></inertial>', InvalidMass, "'c'"),
        ('<inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="3"/></inertial>', InvalidInertia, "triangle"),
        ('<inertial><mass value="1"/><inertia ixx="1" iyy="-1" izz="1"/></inertial>', InvalidInertia, "negative"),
    ],
)
def test_invalid_moving_body_refused_after_merging(inertial, error, match):
    """A moving body still invalid after merging is refused with the moving link's name and the merged ones."""
    arm = _ARM.replace('<inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1"/></inertial>', inertial)
    text = (
        f'<robot name="t">{_BASE}{arm}<joint name="f" type="fixed"><parent link="c"/><child link="s"/></joint>'
        '<link name="s"/></robot>'
    )
    with pytest.raises(error, match=match) as info:
        load_string(text, ee_frame="c")
    assert "'c'" in str(info.value)


def test_check_depth_first_catches_breadth_first_numbering():
    """The order the old builder produced (children of a link before their descendants) is refused."""
    from smm_dynamics.exceptions import InvalidModel

    m = pin.Model()
    a = m.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "r")
    b = m.addJoint(a, pin.JointModelRX(), pin.SE3.Identity(), "b")
    m.addJoint(a, pin.JointModelRX(), pin.SE3.Identity(), "c")
    m.addJoint(b, pin.JointModelRX(), pin.SE3.Identity(), "d")
    assert list(m.subtrees[2]) == [2, 4]
    with pytest.raises(InvalidModel, match=r"'b' has a non-contiguous subtree \[2, 4\]"):
        check_depth_first(m)


@pytest.mark.parametrize("seed", range(40))
def test_check_depth_first_agrees_with_the_subtree_rule(seed):
    """The one-pass check over ``model.parents`` refuses exactly the numberings with a non-contiguous subtree."""
    from smm_dynamics.exceptions import InvalidModel

    rng = np.random.default_rng(seed)
    m = pin.Model()
    m.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "r")
    for i in range(2, int(rng.integers(2, 12))):
        m.addJoint(int(rng.integers(1, i)), pin.JointModelRX(), pin.SE3.Identity(), f"j{i}")
    broken = [i for i in range(1, m.njoints) if list(m.subtrees[i]) != list(range(i, i + len(m.subtrees[i])))]
    if broken:
        with pytest.raises(InvalidModel, match=f"{m.names[broken[0]]!r} has a non-contiguous subtree"):
            check_depth_first(m)
    else:
        check_depth_first(m)


def test_massless_link_with_slightly_negative_inertia_merges():
    """Mass 0 and a moment of -1e-14 kg m^2 on a fixed link: merged into a valid body (was a raw RuntimeError)."""
    robot = load_string(
        _with_fixed('<inertial><mass value="0"/><inertia ixx="1e-6" iyy="-1e-14" izz="1e-6"/></inertial>', "c"),
        ee_frame="c",
    )
    assert robot.model.inertias[2].inertia[1, 1] == pytest.approx(0.1 - 1e-14, abs=1e-16)


def _old_body_check(mass: float, inertia: np.ndarray) -> bool:
    """The eigenvalue rule of ``check_body_inertias`` for one body (the code before the fast path)."""
    from smm_dynamics.model.urdf import INERTIA_FLOOR_M2, INERTIA_RTOL

    with np.errstate(all="ignore"):
        if not np.all(np.isfinite(inertia)):
            return False
        eig = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
        tol = INERTIA_RTOL * np.abs(eig).max() + mass * INERTIA_FLOOR_M2
        if mass == 0.0 and not inertia.any():
            return True
        return bool(0.0 < mass <= 1e15 and eig.min() >= -tol and 2.0 * eig.max() <= eig.sum() + tol)


def test_plainly_physical_is_sufficient_for_the_eigenvalue_rule():
    """Every body the scalar fast path accepts, the eigenvalue rule accepts (near its boundaries too)."""
    from scipy.spatial.transform import Rotation

    from smm_dynamics.model.build import _plainly_physical

    rng = np.random.default_rng(7)
    accepted = refused_by_both = 0
    for k in range(4000):
        a, b = rng.uniform(0.0, 1.0, 2) * 10.0 ** rng.uniform(-12, 6)
        c = (a + b) * (1.0 + rng.choice([-1e-3, -1e-6, -1e-9, 0.0, 1e-9, 1e-6, 1e-3]))  # on the triangle bound
        lam = rng.permutation([a, b, c] if k % 3 else [a, b, rng.choice([0.0, -1e-9 * a, -1e-3 * a])])
        R = np.eye(3) if k % 5 == 0 else Rotation.random(random_state=int(rng.integers(1 << 31))).as_matrix()
        inertia = R @ np.diag(lam) @ R.T
        inertia = 0.5 * (inertia + inertia.T)
        mass = float(rng.choice([0.0, 1e-12, 1.0, 1e3, 2e15]))
        fast, old = _plainly_physical(mass, inertia.tolist()), _old_body_check(mass, inertia)
        assert old or not fast, (mass, lam, R)
        accepted += fast
        refused_by_both += not old
    assert accepted > 300 and refused_by_both > 500  # both sides of the boundary were sampled
    assert _plainly_physical(0.0, np.zeros((3, 3)).tolist()) and not _plainly_physical(0.0, np.eye(3).tolist())
    assert not _plainly_physical(1.0, np.full((3, 3), np.nan).tolist())
