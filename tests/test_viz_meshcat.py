"""Meshcat scene building: geometry placement, frame resampling, HTML snapshot through a local server."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from smm_dynamics.viz import meshcat_view


@pytest.mark.parametrize("name", ["titus_rr", "titus_elbow", "ur5_on_satellite"])
def test_visual_model_follows_the_links(models, tmp_path, name):
    """Each geometry sits at its link's pose times its <visual><origin>, both taken from yourdfpy."""
    robot = models[name]
    path = tmp_path / "m.urdf"
    path.write_text(robot.urdf)
    ref = yourdfpy.URDF.load(str(path), load_meshes=False, build_collision_scene_graph=False)
    geom = meshcat_view.visual_model(robot)
    assert geom.ngeoms == sum(len(link.visuals) for link in ref.robot.links)
    arm = np.linspace(0.2, 0.9, robot.n_arm).clip(*robot.joint_limits)
    q = robot.configuration(arm=arm)
    ref.update_cfg(dict(zip(robot.arm_joint_names, arm, strict=True)))
    data, gdata = robot.create_data(), geom.createData()
    pin.forwardKinematics(robot.model, data, q)
    pin.updateGeometryPlacements(robot.model, data, geom, gdata)
    for obj, placement in zip(geom.geometryObjects, gdata.oMg, strict=True):
        link = obj.name.rsplit("_", 1)[0]
        visual = ref.link_map[link].visuals[int(obj.name.rsplit("_", 1)[1])]
        origin = np.eye(4) if visual.origin is None else visual.origin
        expected = ref.get_transform(frame_to=link, frame_from=robot.base_frame) @ origin
        np.testing.assert_allclose(placement.homogeneous, expected, atol=1e-12)


def test_frame_indices_resample_uniformly():
    t = np.linspace(0.0, 2.0, 2001)
    idx = meshcat_view.frame_indices(t, 10.0)
    np.testing.assert_allclose(t[idx], np.arange(0.0, 2.01, 0.1), atol=5e-4)
    assert meshcat_view.frame_indices(np.zeros(0), 10.0).size == 0


def test_html_snapshot_through_local_server(models, tmp_path):
    from smm_dynamics.viz import server

    robot = models["titus_elbow"]
    srv = server.start_server()  # loopback only (meshcat's own launcher binds every interface)
    try:
        viz = meshcat_view.create_viewer(robot, viewer=server.connect(server=srv))
        meshcat_view.show(viz, robot, robot.neutral())
        out = meshcat_view.save_html(viz, tmp_path / "scene.html")
        html = out.read_text()
        assert "<html>" in html and len(html) > 10_000
        assert viz.viewer.url().startswith("http://127.0.0.1")
    finally:
        srv.stop()
