"""Loading, validation and the bundled models' parameters (issue 2, Titus 1998, Tables 1-3, 10)."""

from __future__ import annotations

import time
import warnings

import numpy as np
import pinocchio as pin
import pytest

import smm_dynamics as smm
from smm_dynamics.exceptions import (
    InvalidInertia,
    InvalidMass,
    InvalidModel,
    InvalidParameter,
    InvalidTree,
    MalformedURDF,
    NoActuatedJoint,
    NonFiniteValue,
    SMMError,
    StrictModeViolation,
    UnknownFrame,
    UnknownModel,
)
from smm_dynamics.model import URDFDeviationWarning, load_string, parse_urdf
from smm_dynamics.model.resources import erd_robots_dir

INERTIAL = '<inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>'


def urdf(joint_extra: str = "", link_c: str = INERTIAL, jtype: str = "revolute", extra: str = "") -> str:
    limit = '<limit lower="-1" upper="1" effort="1" velocity="1"/>' if jtype in ("revolute", "prismatic") else ""
    return (
        f'<robot name="t"><link name="b">{INERTIAL}</link>'
        f'<joint name="j" type="{jtype}"><parent link="b"/><child link="c"/><axis xyz="0 0 1"/>'
        f'{joint_extra or limit}</joint><link name="c">{link_c}</link>{extra}</robot>'
    )


def test_registry_names():
    assert smm.models.names() == sorted(
        [
            "titus_rr",
            "titus_rrr",
            "titus_rp",
            "titus_rrp",
            "titus_elbow",
            "ur5_on_satellite",
            "dual_ur5_on_satellite",
            "panda_on_satellite",
            "antonello2019_smm",
        ]
    )


def _body(robot, joint_name):
    return robot.model.inertias[robot.model.getJointId(joint_name)]


def test_titus_rr_parameters(models):
    r = models["titus_rr"]
    assert r.planar and r.n_arm == 2 and r.nq == 6 and r.nv == 5
    assert r.total_mass == pytest.approx(140.0)
    base = r.base_inertia
    assert base.mass == 100.0 and base.inertia[2, 2] == pytest.approx(16.67)
    np.testing.assert_allclose(base.lever, 0.0)
    for j in ("joint1", "joint2"):
        b = _body(r, j)
        assert b.mass == 20.0 and b.inertia[2, 2] == pytest.approx(1.733)
        np.testing.assert_allclose(b.lever, [0.5, 0, 0])
    np.testing.assert_allclose(r.model.jointPlacements[2].translation, [0.5, 0, 0])
    np.testing.assert_allclose(r.model.jointPlacements[3].translation, [1.0, 0, 0])
    np.testing.assert_allclose(smm.ee_pose(r, r.neutral()).translation, [2.5, 0, 0], atol=1e-12)


def test_titus_rrr_parameters(models):
    r = models["titus_rrr"]
    assert r.n_arm == 3 and r.total_mass == pytest.approx(100 + 3 * 13.33)
    for j in ("joint1", "joint2", "joint3"):
        b = _body(r, j)
        assert b.mass == 13.33 and b.inertia[2, 2] == pytest.approx(0.5383)
    np.testing.assert_allclose(smm.ee_pose(r, r.neutral()).translation, [0.5 + 3 * 0.6667, 0, 0], atol=1e-12)


def test_titus_rp_geometry(models):
    r = models["titus_rp"]
    assert [j.type for j in r.arm_joints] == ["revolute", "prismatic"]
    assert (r.arm_joints[1].lower, r.arm_joints[1].upper) == (0.0, 2.0)
    rod = _body(r, "joint2")
    assert rod.mass == 40.0 and rod.inertia[2, 2] == pytest.approx(13.467)
    for th1, ell in [(0.0, 0.5), (0.7, 1.8), (-2.0, 1.2)]:
        q = r.configuration(arm=[th1, ell])
        d = np.array([np.cos(th1), np.sin(th1), 0])
        np.testing.assert_allclose(smm.ee_pose(r, q).translation, [0.5, 0, 0] + ell * d, atol=1e-12)
        # rod CoM at l - 1.0 m from joint 1 along the link
        data = r.create_data()
        pin.forwardKinematics(r.model, data, q)
        com = data.oMi[r.model.getJointId("joint2")].act(rod.lever)
        np.testing.assert_allclose(com, [0.5, 0, 0] + (ell - 1.0) * d, atol=1e-12)


def test_titus_rrp_geometry(models):
    r = models["titus_rrp"]
    assert [j.type for j in r.arm_joints] == ["revolute", "revolute", "prismatic"]
    assert (r.arm_joints[2].lower, r.arm_joints[2].upper) == (0.6667, 1.3333)
    q = r.neutral()
    assert q[-1] == pytest.approx(0.6667)  # neutral clipped into the prismatic limits
    q = r.configuration(arm=[0.3, -0.4, 1.1])
    p1 = np.array([0.5, 0, 0]) + 0.6667 * np.array([np.cos(0.3), np.sin(0.3), 0])
    p2 = p1 + 1.1 * np.array([np.cos(-0.1), np.sin(-0.1), 0])
    np.testing.assert_allclose(smm.ee_pose(r, q).translation, p2, atol=1e-12)
    assert r.total_mass == pytest.approx(100 + 3 * 13.33)


def test_titus_elbow_parameters(models):
    r = models["titus_elbow"]
    assert not r.planar and r.n_arm == 3 and r.nq == 10
    np.testing.assert_allclose(np.diag(r.base_inertia.inertia), [166.67] * 3)
    assert r.base_inertia.mass == 1000.0
    b1, b2, b3 = (_body(r, j) for j in ("joint1", "joint2", "joint3"))
    assert b1.mass == 15.71 and b2.mass == b3.mass == 31.42
    np.testing.assert_allclose(np.diag(b1.inertia), [0.3665, 0.3665, 0.0785])
    np.testing.assert_allclose(np.diag(b2.inertia), [0.1571, 2.6965, 2.6965])
    np.testing.assert_allclose(smm.ee_pose(r, r.neutral()).translation, [2.0, 0, 1.0], atol=1e-12)
    # joint 1 about base z, joints 2 and 3 about y
    q = r.configuration(arm=[np.pi / 2, 0, 0])
    np.testing.assert_allclose(smm.ee_pose(r, q).translation, [0, 2.0, 1.0], atol=1e-12)
    q = r.configuration(arm=[0, 0, -np.pi / 2])  # rotation about y by -90 deg lifts link 3
    np.testing.assert_allclose(smm.ee_pose(r, q).translation, [1.0, 0, 2.0], atol=1e-12)
    assert r.cmg is not None
    spec = r.cmg.to_spec() if hasattr(r.cmg, "to_spec") else r.cmg
    assert spec["type"] == "orthogonal_triad" and np.allclose(spec["h"], 15.71)


@pytest.mark.skipif(erd_robots_dir() is None, reason="example-robot-data not installed")
def test_mounted_models(models):
    ur5, panda = models["ur5_on_satellite"], models["panda_on_satellite"]
    for r, arm_base_mass in ((ur5, 4.0), (panda, 0.629769)):
        sat = parse_urdf(r.urdf).links["satellite_base"].inertial
        assert sat.mass == 500.0
        np.testing.assert_allclose(np.diag(sat.inertia), [500 / 6] * 3)
        # the arm's root link is rigidly attached: it is part of the base body
        assert r.base_inertia.mass == pytest.approx(500.0 + arm_base_mass)
        # base frame at the CoM of the base body (docs/conventions.md); the box centre is offset by -c
        np.testing.assert_allclose(r.base_inertia.lever, 0.0, atol=1e-15)
        c = np.asarray(r.metadata["mount"]["base_frame_offset"])
        np.testing.assert_allclose(sat.com, -c)
        placement = r.model.frames[r.model.getFrameId("satellite_mount")].placement
        np.testing.assert_allclose(placement.translation, np.array([0, 0, 0.5]) - c)
    # UR5: box (500 kg at the centre) and base_link (4 kg, CoM at its origin, 0.5 m up)
    np.testing.assert_allclose(ur5.metadata["mount"]["base_frame_offset"], [0, 0, 4 * 0.5 / 504], atol=1e-15)
    assert ur5.n_arm == 6 and ur5.ee_frame == "tool0"
    assert panda.n_arm == 7 and panda.ee_frame == "panda_hand_tcp"
    assert "panda_finger_joint1" not in panda.arm_joint_names
    assert panda.total_mass == pytest.approx(500 + 17.5, abs=0.1)
    with pytest.warns(UserWarning, match="mimic joints panda_finger_joint2"):
        kept = smm.mount_arm(
            smm.model.ArmMount("panda", position=(0, 0, 0.5), ee_frame="panda_hand_tcp"),
            smm.model.SatelliteBase(500, size=1.0),
            keep_off_chain_joints=True,
        )
    assert kept.n_arm == 9 and "panda_finger_joint1" in kept.arm_joint_names
    # the locked fingers' mass stays in the model
    assert kept.total_mass == pytest.approx(panda.total_mass)
    # meshes resolved to absolute paths
    assert "package://" not in ur5.urdf
    assert ".dae" in ur5.urdf


def test_mount_arm_bad_inertia_and_types():
    with pytest.raises(InvalidParameter, match="symmetric"):
        smm.mount_arm("ur5", smm.model.SatelliteBase(10.0, inertia=[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]))
    with pytest.raises(InvalidInertia, match="triangle"):
        smm.mount_arm("ur5", smm.model.SatelliteBase(10.0, inertia=[1, 1, 5]))
    with pytest.raises(InvalidParameter, match="base_mass"):
        smm.mount_arm("ur5", smm.model.SatelliteBase("heavy"))
    with pytest.raises(InvalidParameter, match="invalid base="):
        smm.mount_arm("ur5", "heavy")
    with pytest.raises(InvalidParameter, match="invalid base="):
        smm.mount_arm("ur5", True)  # a bool is not a mass
    with pytest.raises(InvalidParameter, match="invalid arm="):
        smm.mount_arm(5, 1.0)
    with pytest.raises(InvalidParameter, match="base_size"):
        smm.mount_arm("ur5", smm.model.SatelliteBase(1.0, size="big"))


def test_mount_arm_parameters_and_errors():
    r = smm.mount_arm(
        smm.model.ArmMount("ur5", position=(0.1, 0.2, 0.25), rpy=(0, 0, np.pi / 2)),
        smm.model.SatelliteBase(200.0, size=(2.0, 1.0, 0.5)),
    )
    sat = parse_urdf(r.urdf).links["satellite_base"].inertial
    np.testing.assert_allclose(np.diag(sat.inertia), 200 / 12 * np.array([1.25, 4.25, 5.0]))
    with pytest.raises(InvalidParameter, match="base_mass"):
        smm.mount_arm("ur5", -1.0)
    with pytest.raises(InvalidParameter, match="base_size"):
        smm.mount_arm("ur5", smm.model.SatelliteBase(1.0, size=0.0))
    with pytest.raises(UnknownModel, match="no_such_robot"):
        smm.mount_arm("no_such_robot", 1.0)
    with pytest.raises(UnknownFrame, match="nope"):
        smm.mount_arm(smm.model.ArmMount("ur5", ee_frame="nope"), 1.0)


def test_load_from_path_reads_sidecar(tmp_path, models):
    src = smm.model.loader.bundled_dir()
    (tmp_path / "x.urdf").write_text((src / "titus_rr.urdf").read_text())
    (tmp_path / "x.smm.toml").write_text('[model]\nroot = "planar"\nee_frame = "link2"\n')
    r = smm.load(tmp_path / "x.urdf")
    assert r.planar and r.ee_frame == "link2"
    r = smm.load(tmp_path / "x.urdf", root="free-flyer", ee_frame="ee")
    assert not r.planar and r.nq == 9
    (tmp_path / "x.smm.toml").write_text('[model]\nroot = "sideways"\n')
    with pytest.raises(InvalidModel, match="sideways"):
        smm.load(tmp_path / "x.urdf")
    (tmp_path / "x.smm.toml").write_text("[model]\ncolour = 3\n")
    with pytest.raises(InvalidModel, match="colour"):
        smm.load(tmp_path / "x.urdf")


def test_unknown_model():
    with pytest.raises(UnknownModel, match="titus_rr"):
        smm.load("no_such_model")


# --------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("text", "error", "match"),
    [
        (
            urdf(link_c='<inertial><mass value="-2"/><inertia ixx="1" iyy="1" izz="1"/></inertial>'),
            InvalidMass,
            "'c'",
        ),
        (
            urdf(link_c='<inertial><mass value="0"/><inertia ixx="1" iyy="1" izz="1"/></inertial>'),
            InvalidMass,
            "'c'",
        ),
        (
            urdf(link_c='<inertial><mass value="1"/><inertia ixx="1" iyy="-1" izz="1"/></inertial>'),
            InvalidInertia,
            "positive definite",
        ),
        (
            urdf(link_c='<inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="3"/></inertial>'),
            InvalidInertia,
            "triangle",
        ),
        (
            urdf(link_c='<inertial><mass value="nan"/><inertia ixx="1" iyy="1" izz="1"/></inertial>'),
            NonFiniteValue,
            "mass",
        ),
        (
            urdf(link_c='<inertial><mass value="1"/><inertia ixx="inf" iyy="1" izz="1"/></inertial>'),
            NonFiniteValue,
            "ixx",
        ),
        (
            urdf(joint_extra='<origin xyz="0 nan 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>'),
            NonFiniteValue,
            "'j'",
        ),
        (
            urdf(joint_extra='<origin xyz="0 zero 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>'),
            NonFiniteValue,
            "zero",
        ),
        ("<robot name='t'><link name='b'>", MalformedURDF, "XML"),
        ("<robut/>", MalformedURDF, "robot"),
        (
            urdf(extra='<joint name="k" type="fixed"><parent link="c"/><child link="b"/></joint>'),
            InvalidTree,
            "cycle|two joints",
        ),
        (urdf(extra=f'<link name="lonely">{INERTIAL}</link>'), InvalidTree, "lonely"),
        (
            urdf(extra='<joint name="k" type="fixed"><parent link="c"/><child link="ghost"/></joint>'),
            InvalidTree,
            "ghost",
        ),
        (urdf(jtype="spherical"), MalformedURDF, "spherical"),
        (
            urdf(joint_extra='<limit lower="1" upper="-1" effort="1" velocity="1"/>'),
            MalformedURDF,
            "lower limit",
        ),
        (urdf(jtype="fixed"), NoActuatedJoint, "no actuated"),
    ],
)
def test_bad_urdf_raises(text, error, match):
    with pytest.raises(error, match=match):
        load_string(text, ee_frame="c")


def test_error_hierarchy():
    for err in (
        InvalidMass,
        InvalidInertia,
        NonFiniteValue,
        MalformedURDF,
        InvalidTree,
        UnknownFrame,
        NoActuatedJoint,
    ):
        assert issubclass(err, SMMError)


def test_invalid_inertia_carries_data():
    with pytest.raises(InvalidInertia) as info:
        load_string(
            urdf(link_c='<inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="3"/></inertial>'),
            ee_frame="c",
        )
    assert info.value.link == "c"
    np.testing.assert_allclose(sorted(info.value.eigenvalues), [1, 1, 3])


def test_unknown_ee_frame():
    with pytest.raises(UnknownFrame, match=r"'hand'.*available"):
        load_string(urdf(), ee_frame="hand")


def test_revolute_without_limit_warns_and_strict_raises():
    text = urdf(joint_extra=" ")
    with pytest.warns(URDFDeviationWarning, match="joint 'j'.*no <limit>"):
        r = load_string(text, ee_frame="c")
    assert r.arm_joints[0].lower == -np.inf and r.arm_joints[0].upper == np.inf
    with pytest.raises(StrictModeViolation, match="joint 'j'"):
        load_string(text, ee_frame="c", strict=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_string(urdf(), ee_frame="c", strict=True)  # a conforming file loads silently


def test_billion_laughs_fails_fast():
    lol = "<?xml version='1.0'?><!DOCTYPE lolz [<!ENTITY lol 'lol'>"
    for i in range(1, 10):
        lol += f"<!ENTITY lol{i} '" + f"&lol{i - 1};" * 10 + "'>"
    lol = lol.replace("&lol0;", "&lol;") + f"]><robot name='&lol9;'><link name='b'>{INERTIAL}</link></robot>"
    t0 = time.perf_counter()
    with pytest.raises(MalformedURDF, match=r"entity|document type"):
        load_string(lol, ee_frame="b")
    assert time.perf_counter() - t0 < 1.0


def test_external_entity_refused(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("top secret")
    text = f"<?xml version='1.0'?><!DOCTYPE r [<!ENTITY x SYSTEM 'file://{secret}'>]><robot name='&x;'/>"
    with pytest.raises(MalformedURDF, match="document type"):
        load_string(text)


def test_planar_root_rejects_out_of_plane_joint():
    text = urdf().replace('<axis xyz="0 0 1"/>', '<axis xyz="1 0 0"/>')
    with pytest.raises(InvalidModel, match="x-y plane"):
        load_string(text, root="planar", ee_frame="c")


def test_continuous_joint_is_one_coordinate():
    r = load_string(urdf(jtype="continuous"), ee_frame="c")
    assert r.nq == 8 and r.nv == 7 and r.arm_joints[0].upper == np.inf


def test_configuration_helpers(models):
    r = models["titus_elbow"]
    R = pin.rpy.rpyToMatrix(0.1, -0.2, 0.3)
    q = r.configuration([1, 2, 3], R, [0.1, 0.2, 0.3])
    np.testing.assert_allclose(r.base_rotation(q), R, atol=1e-12)
    np.testing.assert_allclose(r.arm_angles(q), [0.1, 0.2, 0.3])
    np.testing.assert_allclose(r.arm_angles(np.stack([q, q])), [[0.1, 0.2, 0.3]] * 2)
    with pytest.raises(InvalidParameter, match="norm"):
        r.configuration(base_orientation=[0, 0, 0, 2.0])
    with pytest.raises(InvalidParameter, match="rotation"):
        r.configuration(base_orientation=2 * np.eye(3))
    p = models["titus_rr"].configuration([1.0, 2.0], 0.5, [0.1, 0.2])
    np.testing.assert_allclose(p, [1, 2, np.cos(0.5), np.sin(0.5), 0.1, 0.2])


# --------------------------------------------------------------------------- review findings


def _two_links(body: str = INERTIAL, extra: str = "", jname: str = "j", cname: str = "c") -> str:
    return (
        f'<robot name="t"><link name="b">{INERTIAL}</link><joint name="{jname}" type="continuous">'
        f'<parent link="b"/><child link="{cname}"/>{extra}</joint><link name="{cname}">{body}</link></robot>'
    )


def test_dtd_refused_in_any_encoding():
    body = _two_links().replace('name="t"', "name='&x;'")
    for enc in ("utf-16", "utf-8", "utf-32"):
        text = f"<?xml version='1.0' encoding='{enc.upper()}'?><!DOCTYPE r [<!ENTITY x 'EXPANDED'>]>{body}"
        with pytest.raises(MalformedURDF, match=r"document type|decode|XML error"):  # utf-32: expat cannot read it
            load_string(text.encode(enc), ee_frame="c")
    utf16 = ("<?xml version='1.0' encoding='UTF-16'?>" + _two_links()).encode("utf-16")
    assert load_string(utf16, ee_frame="c").urdf.startswith("<robot")


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (_two_links().replace('value="1"', 'value="1_0"', 1), "1_0"),
        (_two_links(extra='<limit effort="-1" velocity="1"/>').replace("continuous", "revolute"), "negative"),
        (_two_links(extra='<mimic joint="j"/>'), "mimics itself"),
        (_two_links(extra="<mimic/>"), "without a joint"),
        (_two_links(extra='<axis xyz="0 0 1"/><axis xyz="1 0 0"/>'), "2 <axis>"),
        (_two_links(body=INERTIAL + INERTIAL), "2 <inertial>"),
    ],
)
def test_more_malformed_urdfs(text, match):
    with pytest.raises(SMMError, match=match):
        load_string(text, ee_frame="c")


def test_mimic_cycle():
    text = (
        f'<robot name="t"><link name="b">{INERTIAL}</link>'
        f'<joint name="j1" type="continuous"><parent link="b"/><child link="c1"/><mimic joint="j2"/></joint>'
        f'<link name="c1">{INERTIAL}</link>'
        f'<joint name="j2" type="continuous"><parent link="c1"/><child link="c2"/><mimic joint="j1"/></joint>'
        f'<link name="c2">{INERTIAL}</link></robot>'
    )
    with pytest.raises(MalformedURDF, match="mimic cycle"):
        load_string(text, ee_frame="c2")


def test_too_many_joints_fail_fast():
    from smm_dynamics.model.urdf import MAX_JOINTS

    n = MAX_JOINTS + 1
    links = "".join(f'<link name="l{i}"/>' for i in range(n + 1))
    joints = "".join(
        f'<joint name="j{i}" type="fixed"><parent link="l{i}"/><child link="l{i + 1}"/></joint>' for i in range(n)
    )
    t0 = time.perf_counter()
    with pytest.raises(MalformedURDF, match="joints, more than"):
        load_string(f'<robot name="big">{links}{joints}</robot>')
    assert time.perf_counter() - t0 < 2.0


def test_link_and_joint_sharing_a_name(models):
    robot = load_string(_two_links(jname="c"), ee_frame="c")
    assert robot.model.frames[robot.ee_frame_id].type == pin.FrameType.BODY
    np.testing.assert_allclose(smm.ee_pose(robot, robot.neutral()).translation, 0.0)
    with pytest.raises(InvalidModel, match="reserved"):
        load_string(_two_links(cname="root_joint"), ee_frame="root_joint")


def test_singular_mass_matrix_is_rejected():
    text = _two_links().replace(f'<link name="b">{INERTIAL}</link>', '<link name="b"/>')
    with pytest.raises(InvalidModel, match=r"singular.*moves no mass"):
        load_string(text, ee_frame="c")


def test_world_floating_joint_becomes_the_root():
    text = _two_links().replace(
        f'<link name="b">{INERTIAL}</link>',
        f'<link name="world"/><joint name="float" type="floating"><parent link="world"/><child link="b"/></joint>'
        f'<link name="b">{INERTIAL}</link>',
    )
    robot = load_string(text, root=None, ee_frame="c")
    assert robot.root == "free-flyer" and robot.base_frame == "b" and robot.n_arm == 1


def test_mounted_model_options_pass_through():
    with pytest.warns(UserWarning, match="mimic"):
        assert smm.load("panda_on_satellite", keep_off_chain_joints=True).n_arm == 9
    with pytest.raises(InvalidModel, match="free-flyer"):
        smm.load("ur5_on_satellite", root="planar")


def test_sidecar_types_are_checked(tmp_path):
    (tmp_path / "x.urdf").write_text(_two_links())
    (tmp_path / "x.smm.toml").write_text('[model]\nee_frame = "c"\nkeep_off_chain_joints = "false"\n')
    with pytest.raises(InvalidModel, match=r"keep_off_chain_joints.*bool"):
        smm.load(tmp_path / "x.urdf")


def test_robot_names_are_not_patterns():
    with pytest.raises(UnknownModel, match=r"'\*'"):
        smm.mount_arm("*", 1.0)


def test_planar_out_of_plane_mass_warns():
    text = _two_links(extra='<axis xyz="0 0 1"/>').replace(
        '<link name="c"><inertial>', '<link name="c"><inertial><origin xyz="0 0 0.3"/>'
    )
    with pytest.warns(UserWarning, match="out of the x-y plane"):
        load_string(text, root="planar", ee_frame="c")


def test_non_numeric_states(models):
    robot = models["titus_elbow"]
    for bad in ("abc", robot.neutral() + 0j, None):
        with pytest.raises(InvalidParameter):
            smm.mass_matrix(robot, bad)
    with pytest.raises(InvalidParameter, match="arm"):
        robot.configuration(arm="abc")


def test_empty_batches_keep_their_types(models):
    robot = models["titus_elbow"]
    Q, V = np.zeros((0, robot.nq)), np.zeros((0, robot.nv))
    mom = smm.momentum(robot, Q, V)
    assert isinstance(mom, smm.Momentum) and mom.linear.shape == (0, 3)
    assert smm.mass_matrix(robot, Q).shape == (0, robot.nv, robot.nv)
    assert smm.ee_pose(robot, Q).shape == (0, 4, 4)


def test_lock_value_is_zero_clipped_to_the_limits_as_np_clip():
    """Off-chain joints are locked at 0 or the nearest limit; the plain-float clip equals np.clip."""
    import itertools
    import math

    from smm_dynamics.model.loader import _lock_value

    vals = [-math.inf, -2.0, -0.0, 0.0, 1e-300, 3.0, math.inf]
    for lo, hi in itertools.product(vals, vals):
        if lo <= hi:
            assert _lock_value(lo, hi) == float(np.clip(0.0, lo, hi))
    assert _lock_value(0.5, 2.0) == 0.5 and _lock_value(-3.0, -1.0) == -1.0 and _lock_value(-1.0, 1.0) == 0.0


def _erd_models() -> list[smm.SpaceManipulator]:
    """Every example-robot-data URDF we load (first candidate for an ambiguous end effector)."""
    from smm_dynamics.exceptions import AmbiguousEndEffector

    root = erd_robots_dir()
    out = []
    for path in sorted(root.rglob("*.urdf")) if root is not None else []:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                try:
                    out.append(smm.load(path))
                except AmbiguousEndEffector as exc:
                    out.append(smm.load(path, ee_frame=exc.candidates[0]))
            except SMMError:
                continue
    return out


def test_mass_matrix_pivots_decide_as_numpy_cholesky(models):
    """The U D U^T pivot rule accepts only matrices numpy's Cholesky accepts; D is the factorisation of M."""
    from smm_dynamics.model.loader import _PIVOT_RTOL, _check_mass_matrix

    robots = [*models.values(), *_erd_models()]
    assert len(robots) > 20
    for robot in robots:
        model = robot.model
        data = pin.Data(model)
        M = pin.crba(model, data, pin.neutral(model)).copy()
        pin.cholesky.decompose(model, data)
        U, D = data.U, data.D
        np.testing.assert_allclose(U @ np.diag(D) @ U.T, M, rtol=0, atol=1e-12 * np.abs(M).max())
        assert D.min() > _PIVOT_RTOL * D.max()  # the fast path decides every accepted model
        np.linalg.cholesky(M)  # and numpy's Cholesky agrees
        _check_mass_matrix(model, robot.name)


def test_mass_matrix_check_falls_back_to_numpy_for_small_pivots(monkeypatch):
    """With the fast path disabled, the same models are accepted and the singular one refused."""
    import smm_dynamics.model.loader as loader

    monkeypatch.setattr(loader, "_PIVOT_RTOL", np.inf)
    robot = load_string(_two_links(), ee_frame="c")
    assert robot.n_arm == 1
    text = _two_links().replace(f'<link name="b">{INERTIAL}</link>', '<link name="b"/>')
    with pytest.raises(InvalidModel, match=r"singular.*moves no mass"):
        load_string(text, ee_frame="c")


def test_total_mass_equals_the_python_sum(models):
    """``computeTotalMass`` makes the additions of the plain loop (bit for bit); a massive universe is counted."""
    from smm_dynamics.model.space_manipulator import _total_mass

    for robot in [*models.values(), *_erd_models()]:
        m = robot.model
        assert robot.total_mass == float(sum(m.inertias[i].mass for i in range(m.njoints)))
    m = pin.buildSampleModelHumanoid()
    Y = m.inertias[0]
    Y.mass = 5.0
    m.inertias[0] = Y
    assert _total_mass(m) == sum(m.inertias[i].mass for i in range(m.njoints))
    assert _total_mass(m) == pytest.approx(pin.computeTotalMass(m) + 5.0, rel=1e-15)


def test_file_check_is_pathlib_is_file(tmp_path):
    """The one-stat file check answers as ``Path.is_file`` (file, folder, missing, NUL byte, symlink)."""
    from pathlib import Path

    from smm_dynamics.model.loader import _is_file

    f = tmp_path / "a.urdf"
    f.write_text("<robot/>")
    (tmp_path / "link").symlink_to(f)
    (tmp_path / "dangling").symlink_to(tmp_path / "missing")
    for p in (f, tmp_path, tmp_path / "missing", tmp_path / "link", tmp_path / "dangling", tmp_path / "a\0b"):
        assert _is_file(str(p)) == Path(p).is_file()
    with pytest.raises(InvalidParameter, match="not a regular file"):
        smm.load(tmp_path)
    with pytest.raises(UnknownModel):
        smm.load(tmp_path / "missing")


def test_sidecar_name_is_pathlibs():
    """The sidecar path string equals ``str(sidecar_path(Path(p)))`` for every kind of name."""
    from pathlib import Path

    from smm_dynamics.model.loader import _sidecar_text
    from smm_dynamics.model.sidecar import sidecar_path

    names = ["r.urdf", "/a/r.urdf", "a/b/r.x.urdf", ".urdf", "r.", "r", "/r.urdf", "a/.hidden", "a..b", "./r.urdf"]
    names += ["a//b/r.urdf", "a/./r.urdf", "../r.urdf", "r .urdf", "é/ü.URDF", "..", "a/..b"]
    for name in names:
        p = str(Path(name))
        assert _sidecar_text(p) == str(sidecar_path(Path(p))), name


def test_normalised_source_is_pathlibs():
    """The source string equals ``str(Path(text))`` (fuzzed over path-like strings)."""
    import random
    from pathlib import Path

    from smm_dynamics.model.loader import _normalised

    rng = random.Random(0)
    pieces = ["a", "b.urdf", ".", "..", "", "/", "//", "///", ".hidden", "x.", " ", "é"]
    cases = ["", ".", "..", "/", "//", "///", "./a", "a/.", "a/./b", "a//b", "//a", "/a/", "a/b/", ".a", "a."]
    cases += ["".join(rng.choice(pieces) for _ in range(rng.randint(1, 6))) for _ in range(5000)]
    for text in cases:
        assert _normalised(text) == str(Path(text)), repr(text)
