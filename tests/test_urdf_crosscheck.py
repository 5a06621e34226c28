"""Cross-check of our URDF parser and model builder against yourdfpy (an independent parser)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

import smm_dynamics as smm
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
    ref = yourdfpy.URDF.load(str(path), load_meshes=False, build_collision_scene_graph=False, load_collision_meshes=False)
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
