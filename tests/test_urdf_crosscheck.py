"""Cross-check of our URDF parser and model builder against yourdfpy (an independent parser)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from smm_dynamics.model.resources import bundled_dir


def _relative_ee(robot, q):
    data = robot.create_data()
    pin.framesForwardKinematics(robot.model, data, q)
    return (data.oMf[robot.base_frame_id].inverse() * data.oMf[robot.ee_frame_id]).homogeneous


@pytest.mark.parametrize("name", ["titus_rr", "titus_rrr", "titus_rp", "titus_rrp", "titus_elbow", "ur5_on_satellite"])
def test_forward_kinematics_and_masses_match_yourdfpy(models, tmp_path, name):
    robot = models[name]
    path = bundled_dir() / f"{name}.urdf"
    if not path.exists():  # mounted model: its composed URDF text
        path = tmp_path / f"{name}.urdf"
        path.write_text(robot.urdf)
    ref = yourdfpy.URDF.load(
        str(path), load_meshes=False, build_collision_scene_graph=False, load_collision_meshes=False
    )
    assert sum(link.inertial.mass for link in ref.robot.links if link.inertial is not None) == pytest.approx(
        robot.total_mass, rel=1e-12
    )
    rng = np.random.default_rng(0)
    lo, hi = robot.joint_limits
    for _ in range(5):
        arm = rng.uniform(np.maximum(lo, -np.pi), np.minimum(hi, np.pi))
        ref.update_cfg(dict(zip(robot.arm_joint_names, arm, strict=True)))
        expected = ref.get_transform(frame_to=robot.ee_frame, frame_from=robot.base_frame)
        q = robot.configuration(arm=arm)
        np.testing.assert_allclose(_relative_ee(robot, q), expected, atol=1e-12)


def _pinocchio_reference(urdf_text: str) -> pin.Model:
    """Pinocchio's own URDF parser (urdfdom) on the same text, free-flyer root."""
    return pin.buildModelFromXML(urdf_text, pin.JointModelFreeFlyer())


@pytest.mark.parametrize("name", ["ur5_on_satellite", "panda_on_satellite", "random"])
def test_own_builder_matches_pinocchio_urdf_parser(models, name):
    """Mass matrix, centroidal momentum and end-effector pose agree with pin.buildModelFromXML."""
    from chains import random_chain_urdf

    from smm_dynamics.model import load_string

    rng = np.random.default_rng(7)
    if name == "random":
        text = random_chain_urdf(rng, 6)  # random joint rpy, unaligned axes, prismatic joints
        robot = load_string(text, ee_frame="ee")
    else:
        robot = models[name]
        text = robot.urdf
    ref = _pinocchio_reference(text)
    if name == "panda_on_satellite":  # lock the fingers as we do
        ids = [ref.getJointId(n) for n in ("panda_finger_joint1", "panda_finger_joint2")]
        ref = pin.buildReducedModel(ref, ids, pin.neutral(ref))
    assert ref.nv == robot.nv
    d_ref, d = ref.createData(), robot.create_data()
    for _ in range(3):
        q = robot.configuration(
            rng.normal(size=3), (lambda x: x / np.linalg.norm(x))(rng.normal(size=4)), rng.uniform(-1, 1, robot.n_arm)
        )
        v = rng.normal(size=robot.nv)
        np.testing.assert_allclose(pin.crba(robot.model, d, q), pin.crba(ref, d_ref, q), atol=1e-10)
        h = pin.computeCentroidalMomentum(robot.model, d, q, v).vector
        np.testing.assert_allclose(h, pin.computeCentroidalMomentum(ref, d_ref, q, v).vector, atol=1e-10)
        pin.framesForwardKinematics(robot.model, d, q)
        pin.framesForwardKinematics(ref, d_ref, q)
        np.testing.assert_allclose(
            d.oMf[robot.ee_frame_id].homogeneous,
            d_ref.oMf[ref.getFrameId(robot.ee_frame, pin.FrameType.BODY)].homogeneous,
            atol=1e-12,
        )
