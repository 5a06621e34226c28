"""Scene, playback and workspace overlay: every pose checked against Pinocchio, the cluster's own
axes and closed forms; playback traces against the recorded end-effector path."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import umsgpack

import smm_dynamics as smm
from smm_dynamics import scenarios
from smm_dynamics.actuators.thrusters import antonello_thrusters
from smm_dynamics.exceptions import InvalidParameter, ShapeError, ViewerInputError
from smm_dynamics.result import Result
from smm_dynamics.viz import overlay, playback, recording, scenegraph
from tests.conftest import random_state

ROOT = scenegraph.ROOT


@pytest.fixture
def rng():
    return np.random.default_rng(12)


def _nodes(vis) -> dict[str, dict]:
    """Recorded meshcat commands by (type, path)."""
    out = {}
    for blob in vis.window.commands():
        cmd = umsgpack.unpackb(blob)
        out[(cmd["type"], cmd["path"].lstrip("/").removeprefix("meshcat/"))] = cmd
    return out


@pytest.mark.parametrize("name", smm.models.names())
def test_every_moving_body_is_drawn(models, name):
    robot = models[name]
    sc = scenegraph.scene(robot)
    drawn = {o.parentJoint for o in sc.geom.geometryObjects} | {j for _, j, _, _ in sc.sticks}
    assert set(range(1, robot.model.njoints)) <= drawn
    objects = {path for (kind, path) in _nodes(sc.vis) if kind == "set_object"}
    assert {f"{ROOT}/frames/base", f"{ROOT}/frames/ee", f"{ROOT}/frames/com"} <= objects
    n = robot.cmg.n if robot.cmg is not None else 0
    assert sum(p.startswith(f"{ROOT}/cmg/rotor_") for p in objects) == n


def test_sticks_join_the_joint_origins(models, rng):
    robot = models["antonello2019_smm"]
    sc = scenegraph.scene(robot)
    q, _ = random_state(robot, rng)
    poses = sc.poses(q)
    data = robot.create_data()
    pin.framesForwardKinematics(robot.model, data, q)
    checked = 0
    for path, j, _, length in sc.sticks:
        if not length:
            continue
        T = poses[path]
        ends = {tuple(np.round(T[:3, 3] + s * T[:3, 1] * length / 2, 9)) for s in (-1, 1)}
        children = [c for c in range(j + 1, robot.model.njoints) if robot.model.parents[c] == j]
        targets = [data.oMi[c].translation for c in children] + [data.oMf[robot.ee_frame_id].translation]
        assert tuple(np.round(data.oMi[j].translation, 9)) in ends
        assert any(np.allclose(np.array(e), t, atol=1e-9) for e in ends for t in targets)
        checked += 1
    model = robot.model
    offsets = [np.linalg.norm(model.jointPlacements[c].translation) for c in range(2, model.njoints)]
    ee = model.frames[robot.ee_frame_id]
    assert checked == sum(o > 1e-9 for o in offsets) + (np.linalg.norm(ee.placement.translation) > 1e-9)


def test_frames_and_com_follow_pinocchio(models, rng):
    robot = models["ur5_on_satellite"]
    sc = scenegraph.scene(robot)
    q, _ = random_state(robot, rng)
    poses = sc.poses(q)
    data = robot.create_data()
    pin.framesForwardKinematics(robot.model, data, q)
    np.testing.assert_allclose(poses[f"{ROOT}/frames/ee"], data.oMf[robot.ee_frame_id].homogeneous, atol=1e-12)
    np.testing.assert_allclose(poses[f"{ROOT}/frames/base"], data.oMf[robot.base_frame_id].homogeneous, atol=1e-12)
    np.testing.assert_allclose(poses[f"{ROOT}/frames/com"][:3, 3], pin.centerOfMass(robot.model, data, q), atol=1e-12)


def test_rotors_and_momentum_arrows(models, rng):
    """Rotor axis = R_base s_i(gamma_i); arrow length = h_scale h_i; total arrow = R_base sum h_i s_i."""
    robot = models["titus_elbow"]
    sc = scenegraph.scene(robot)
    c = robot.cmg
    q, _ = random_state(robot, rng)
    gamma = rng.uniform(-np.pi, np.pi, c.n)
    poses = sc.poses(q, gamma)
    R = robot.base_rotation(q)
    S = c.spin_axes(gamma)
    for i in range(c.n):
        rotor = poses[f"{ROOT}/cmg/rotor_{i}"]
        np.testing.assert_allclose(rotor[:3, 1], R @ S[:, i], atol=1e-12)
        np.testing.assert_allclose(np.linalg.det(rotor[:3, :3]), 1.0, atol=1e-12)
        np.testing.assert_allclose(poses[f"{ROOT}/cmg/gimbal_{i}"][:3, 1], R @ c.gimbal_axes[:, i], atol=1e-12)
        shaft, head = poses[f"{ROOT}/cmg/h_{i}"], poses[f"{ROOT}/cmg/h_{i}_head"]
        tip = head[:3, 3] + head[:3, 1] * 1.25 * sc.cmg.radius
        np.testing.assert_allclose(tip - rotor[:3, 3], sc.cmg.h_scale * c.h[i] * R @ S[:, i], atol=1e-12)
        assert np.linalg.norm(shaft[:3, 1]) == pytest.approx(sc.cmg.h_scale * c.h[i] - 2.5 * sc.cmg.radius)
    head = poses[f"{ROOT}/cmg/h_total_head"]
    base = pin.SE3(R, q[:3])
    tip = head[:3, 3] + head[:3, 1] * 1.25 * sc.cmg.radius - base.act(sc.cmg.point)
    np.testing.assert_allclose(tip, sc.cmg.h_scale * R @ c.momentum(gamma), atol=1e-12)


def test_vscmg_arrows_scale_with_wheel_speed(models):
    robot = models["antonello2019_smm"]
    sc = scenegraph.scene(robot)
    c = robot.cmg
    w = np.array([100.0, 200.0, 300.0, 400.0])
    np.testing.assert_allclose(sc.cmg.momenta(w), np.asarray(c.wheel_spin_inertia) * w)
    poses = sc.poses(robot.neutral(), np.zeros(c.n), w)
    for i in range(c.n):
        L = np.linalg.norm(poses[f"{ROOT}/cmg/h_{i}"][:3, 1]) + 2.5 * sc.cmg.radius
        assert L == pytest.approx(sc.cmg.h_scale * c.wheel_spin_inertia[i] * w[i])


def test_plumes_point_against_the_push_and_scale_with_thrust(models, rng):
    robot = models["antonello2019_smm"]
    jets = antonello_thrusters()
    sc = scenegraph.scene(robot, thrusters=jets)
    q, _ = random_state(robot, rng)
    sigma = np.linspace(0.0, 5.0, jets.n)
    poses = sc.poses(q, thrust=sigma)
    R = robot.base_rotation(q)
    for i in range(jets.n):
        plume = poses[f"{ROOT}/thrusters/plume_{i}"]
        length = np.linalg.norm(plume[:3, 1])
        assert length == pytest.approx(max(sc.plume * sigma[i] / 5.0, 1e-4))
        np.testing.assert_allclose(plume[:3, 1] / length, -R @ jets.directions[i], atol=1e-12)


def test_frame_towards_is_a_rotation(rng):
    for y in [*rng.normal(size=(5, 3)), np.array([0.0, 0.0, -2.0]), np.zeros(3)]:
        R = scenegraph.frame_towards(y)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        if np.any(y):
            np.testing.assert_allclose(R[:, 1], y / np.linalg.norm(y), atol=1e-12)


# ------------------------------------------------------------------ playback


@pytest.fixture(scope="module")
def maneuver():
    return scenarios.run("titus1998-maneuver1-ff")


def test_playback_trace_is_the_recorded_end_effector_path(maneuver):
    sc = playback.result_scene(maneuver)
    pb = playback.play(sc, maneuver, fps=10.0)
    np.testing.assert_allclose(pb.ee[:, :2], maneuver.r, atol=1e-9)  # Titus's r is the EE position (world x, y)
    np.testing.assert_allclose(pb.desired[:, :2], maneuver.r_d)
    duration = maneuver.t[-1] - maneuver.t[0]
    assert len(pb.times) == round(duration * 10) + 1
    np.testing.assert_allclose(maneuver.t[pb.samples] - maneuver.t[0], pb.times, atol=0.05 / 2 + 1e-9)
    anim = _nodes(sc.vis)[("set_animation", "")]
    tracks = {a["path"]: a["clip"] for a in anim["animations"]}
    ee = tracks[f"/meshcat/{ROOT}/frames/ee"]
    pos = next(t for t in ee["tracks"] if t["name"] == ".position")["keys"]
    assert len(pos) == len(pb.times)
    np.testing.assert_allclose([k["value"][:2] for k in pos], maneuver.r[pb.samples], atol=1e-9)


def test_playback_speed_and_frame_cap(maneuver):
    sc = playback.result_scene(maneuver)
    pb = playback.play(sc, maneuver, fps=30.0, speed=2.0, max_frames=50)
    assert len(pb.times) <= 50
    duration = maneuver.t[-1] - maneuver.t[0]
    assert pb.times[-1] == pytest.approx(duration / 2.0, abs=duration / 49)


def test_playback_needs_q(maneuver):
    no_q = Result(maneuver.t, {"r": maneuver.r}, name="x", parameters={"model": "titus_rr"})
    with pytest.raises(ViewerInputError, match="no configuration array 'q'"):
        playback.result_scene(no_q)
    wide = Result(maneuver.t, {"q": np.zeros((len(maneuver.t), 9))}, parameters={"model": "titus_rr"})
    with pytest.raises(ViewerInputError, match=r"expected \(T, 6\)"):
        playback.result_scene(wide)
    with pytest.raises(ViewerInputError, match="no model recorded"):
        playback.robot_for(Result(maneuver.t, {}, kind="cmg_satellite"))
    q = maneuver.q.copy()
    q[7, 4] = np.nan
    with pytest.raises(ViewerInputError, match="non-finite values at sample 7"):
        playback.result_scene(Result(maneuver.t, {"q": q}, parameters={"model": "titus_rr"}))
    empty = Result(np.zeros(0), {"q": np.zeros((0, 6))}, parameters={"model": "titus_rr"})
    with pytest.raises(ViewerInputError, match="no samples"):
        playback.play(playback.result_scene(empty), empty)


def test_save_animation_is_self_contained(maneuver, tmp_path):
    path = playback.save_animation(maneuver, tmp_path / "m.html", fps=5.0)
    html = path.read_text()
    assert html.startswith("<!DOCTYPE html>") and "MeshCat.Viewer" in html
    assert "http://" not in html.split("<script>", 2)[2]  # the commands script loads nothing from outside
    assert "viewer.animator.seek" in html


def test_recording_forwards_and_keeps_the_last_state():
    sent = []

    class Sink:
        def send(self, command):
            sent.append(command.lower()["type"])

    vis = recording.recording_visualizer()
    vis.window.forward = Sink()
    vis["a"].set_transform(np.eye(4))
    vis["a"].set_transform(2 * np.eye(4))
    vis["b"].delete()
    assert sent == ["set_transform", "set_transform", "delete"]
    cmds = [umsgpack.unpackb(c) for c in vis.window.commands()]
    assert [c["matrix"][0] for c in cmds] == [2.0]


# ------------------------------------------------------------------ overlay


@pytest.fixture(scope="module")
def rr_map():
    return smm.workspace_map("titus_rr", resolution=48, workers=1, progress=False)


def test_planar_overlay_rings_have_the_band_radii(models, rr_map, tmp_path):
    robot = models["titus_rr"]
    rr_map.save(tmp_path / "map.npz")
    wmap = overlay.load_map(tmp_path)
    sc = scenegraph.scene(robot)
    centre = overlay.overlay_map(sc, wmap)
    np.testing.assert_allclose(centre, pin.centerOfMass(robot.model, robot.create_data(), robot.neutral()))
    nodes = _nodes(sc.vis)
    for k, (a, b) in enumerate(wmap.pdw):
        obj = nodes[("set_object", f"{ROOT}/workspace/pdw_{k}")]["object"]
        assert obj["materials"][0]["color"] == overlay.PDW_COLOR
        verts = np.frombuffer(obj["geometries"][0]["data"]["attributes"]["position"]["array"].data, np.float32)
        r = np.linalg.norm(verts.reshape(-1, 3)[:, :2], axis=1)
        np.testing.assert_allclose([r.min(), r.max()], [a, b], rtol=1e-6)
        T = np.array(nodes[("set_transform", f"{ROOT}/workspace/pdw_{k}")]["matrix"]).reshape(4, 4).T
        np.testing.assert_allclose(T[:3, 3], centre, atol=1e-12)
    assert ("set_object", f"{ROOT}/workspace/piw_1") in nodes


def test_spatial_overlay_points_fill_the_shells(models):
    robot = models["titus_elbow"]
    wmap = smm.workspace_map("titus_elbow", resolution=12, workers=1, progress=False)
    sc = scenegraph.scene(robot)
    overlay.overlay_map(sc, wmap, points=3000)
    obj = _nodes(sc.vis)[("set_object", f"{ROOT}/workspace/pdw_0")]["object"]
    pts = np.frombuffer(obj["geometries"][0]["data"]["attributes"]["position"]["array"].data, np.float32)
    r = np.linalg.norm(pts.reshape(-1, 3), axis=1)
    a, b = wmap.pdw[0]
    assert a - 1e-6 <= r.min() and r.max() <= b + 1e-5
    assert np.median(r) ** 3 == pytest.approx((a**3 + b**3) / 2, rel=0.1)  # uniform in volume


def test_overlay_refuses_another_model_and_bad_indices(models, rr_map, tmp_path):
    sc = scenegraph.scene(models["titus_rrr"])
    with pytest.raises(ViewerInputError, match="titus_rr"):
        overlay.overlay_map(sc, rr_map)
    with pytest.raises(ViewerInputError, match="out of range"):
        overlay.singular_configuration(rr_map, len(rr_map.singular))
    with pytest.raises(ViewerInputError, match=r"no map\.npz"):
        overlay.load_map(tmp_path)
    np.testing.assert_array_equal(overlay.singular_configuration(rr_map, -1), rr_map.singular[-1])
    for index in (1.5, "0", True):  # raw TypeError (or the wrong row for True) before
        with pytest.raises(ViewerInputError, match="is not an integer"):
            overlay.singular_configuration(rr_map, index)
    rr = scenegraph.scene(models["titus_rr"])
    with pytest.raises(ShapeError, match="q"):  # a raw Boost error from centerOfMass before
        overlay.overlay_map(rr, rr_map, q=np.zeros(3))
    for points in (0, 2.5, 10**9):
        with pytest.raises(InvalidParameter, match="points"):
            overlay.overlay_map(rr, rr_map, points=points)


def test_scene_rejects_a_bad_configuration(models):
    sc = scenegraph.scene(models["titus_rr"])
    with pytest.raises(ShapeError):
        sc.poses(np.zeros(3))


# ------------------------------------------------------------------ CMG-only runs


def test_cmg_satellite_run_turns_the_body_and_rotors():
    """Valk 2018 pyramid: rotor axes = C_NB(rho_k) s_i(gamma_k); arrows h_i = J_Wh Omega_i."""
    from smm_dynamics.cmg.attitude import mrp_to_matrix
    from smm_dynamics.viz import body_playback

    result = scenarios.run("valk2018-fig5-dsea", duration=1.0)
    run = body_playback.body_run(result)
    c, J = run.cmg.cluster, result.parameters["scenario"]["J_Wh"]
    for k in (0, len(result.t) // 2, len(result.t) - 1):
        poses = run.poses(k)
        C = mrp_to_matrix(result.attitude_mrp[k])
        np.testing.assert_allclose(poses[f"{ROOT}/body"][:3, :3], C, atol=1e-12)
        S = c.spin_axes(result.gamma[k])
        for i in range(c.n):
            np.testing.assert_allclose(poses[f"{ROOT}/cmg/rotor_{i}"][:3, 1], C @ S[:, i], atol=1e-12)
            L = np.linalg.norm(poses[f"{ROOT}/cmg/h_{i}"][:3, 1]) + 2.5 * run.cmg.radius
            assert L == pytest.approx(run.cmg.h_scale * J * result.wheel_speed[k, i])
    vis = recording.recording_visualizer()
    pb = playback.play_body(vis, result, fps=10)
    assert pb.ee is None and len(pb.times) == 11
    assert ("set_animation", "") in _nodes(vis)


def test_fall_run_attitude_is_the_recorded_euler_323():
    from smm_dynamics.scenarios.berry2016 import _matrix_from_euler323
    from smm_dynamics.viz import body_playback

    result = scenarios.run("berry2016-fall-dsr", duration=0.2)
    run = body_playback.body_run(result)
    for k in (0, len(result.t) - 1):
        np.testing.assert_allclose(run.attitude[k], _matrix_from_euler323(result.theta[k]), atol=1e-12)
    assert run.cmg.cluster.n == result.parameters["n"]
    with pytest.raises(ViewerInputError, match="not a CMG-only run"):
        body_playback.body_run(Result(result.t, {}, kind="other"))
    broken = Result(result.t, {"theta": result.theta}, kind="cmg_fall", parameters=result.parameters)
    with pytest.raises(ViewerInputError, match="'gamma'"):
        body_playback.body_run(broken)


def test_cli_plays_a_cmg_only_scenario(tmp_path):
    from smm_dynamics.cli import main

    out = tmp_path / "v.html"
    assert main(["view", "valk2018-fig4-dsea", "--set", "duration=0.5", "--html", str(out)]) == 0
    assert "MeshCat.Viewer" in out.read_text()


def test_cli_result_folder_and_map(maneuver, rr_map, tmp_path):
    from smm_dynamics.cli import main

    maneuver.save(tmp_path / "run")
    assert main(["view", "--result", str(tmp_path / "run"), "--html", str(tmp_path / "r.html"), "--fps", "5"]) == 0
    assert (tmp_path / "r.html").stat().st_size > 100_000
    rr_map.save(tmp_path / "map" / "map.npz")
    args = ["view", "titus_rr", "--map", str(tmp_path / "map"), "--singular", "0", "--html", str(tmp_path / "m.html")]
    assert main(args) == 0
    assert main(["view", "--result", str(tmp_path / "nowhere"), "--html", str(tmp_path / "x.html")]) == 2
    assert (
        main(
            [
                "view",
                "titus_rr",
                "--map",
                str(tmp_path / "map"),
                "--singular",
                "99999",
                "--html",
                str(tmp_path / "y.html"),
            ]
        )
        == 2
    )
    assert not (tmp_path / "x.html").exists()


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--fps", "0"], "--fps=0.0: must be a finite number > 0"),
        (["--fps", "nan"], "--fps=nan"),
        (["--speed", "-1"], "--speed=-1.0"),
        (["--timeout", "inf"], "--timeout=inf"),
        (["--singular", "3"], "give --map too"),
        (["--set", "duration=1"], "applies to a scenario; 'titus_rr' is not one"),
        (["--model", "titus_rrr"], "names the model of a run; 'titus_rr' is a model"),
    ],
)
def test_cli_view_refuses_ignored_or_out_of_range_options(tmp_path, capsys, extra, message):
    from smm_dynamics.cli import main

    out = tmp_path / "v.html"
    assert main(["view", "titus_rr", "--html", str(out), *extra]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()  # checked before any work


def test_cli_view_empty_html_name_is_an_error_not_a_live_server(capsys):
    from smm_dynamics.cli import main

    assert main(["view", "titus_rr", "--html", ""]) == 2  # before: '' read as "no --html", served until Ctrl-C
    assert "--html" in capsys.readouterr().err


def test_cli_view_result_refuses_pose_and_scenario_options(maneuver, tmp_path, capsys):
    from smm_dynamics.cli import main

    maneuver.save(tmp_path / "run")
    for extra in (["--arm", "0", "0"], ["--set", "duration=1"]):
        assert main(["view", "--result", str(tmp_path / "run"), "--html", str(tmp_path / "r.html"), *extra]) == 2
        assert "a --result plays its own saved run" in capsys.readouterr().err


def test_play_refuses_nan_and_infinite_rates(maneuver):
    sc = playback.result_scene(maneuver)
    for fps, speed in ((float("nan"), 1.0), (30.0, float("nan")), (float("inf"), 1.0), (0.0, 1.0)):
        with pytest.raises(ViewerInputError, match="need finite fps > 0"):
            playback.play(sc, maneuver, fps=fps, speed=speed)
    assert len(playback.play(sc, maneuver, fps=10.0).times) > 1


def test_python_api_refuses_wrong_types_by_name(models, maneuver, tmp_path):
    from smm_dynamics.viz import save_animation

    robot = models["titus_rr"]
    for path in (None, 5, ""):  # raw TypeError from Path() before
        with pytest.raises(InvalidParameter, match="invalid path="):
            save_animation(maneuver, path)
    for result in ("run", None):  # raw AttributeError / TypeError before
        with pytest.raises(ViewerInputError, match="expected a Result"):
            save_animation(result, tmp_path / "a.html")
        with pytest.raises(ViewerInputError, match="expected a Result"):
            playback.play(scenegraph.scene(robot), result)
    with pytest.raises(ViewerInputError, match="max_frames an integer"):
        save_animation(maneuver, tmp_path / "a.html", max_frames="a")
    for kw in ({"thrusters": "x"}, {"policy": "x"}, {"h_max": -1.0}, {"h_max": float("nan")}):
        with pytest.raises(InvalidParameter, match=next(iter(kw))):
            scenegraph.scene(robot, **kw)
    assert not (tmp_path / "a.html").exists()
    assert save_animation(maneuver, tmp_path / "b.html").stat().st_size > 100_000
