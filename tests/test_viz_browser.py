"""Saved viewer pages rendered by headless Chromium (SwiftShader WebGL), checked on their pixels.

They fail when ``CI=true`` and no Chromium is installed (``.ci/run`` installs Debian's
``chromium``) and skip elsewhere.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from PIL import Image

import smm_dynamics as smm
from smm_dynamics import scenarios
from smm_dynamics.viz import browser, overlay, playback, scenegraph

SIZE = (480, 360)


@pytest.fixture(scope="module")
def chromium():
    exe = browser.find_chromium()
    if exe is None:
        if os.environ.get("CI") == "true":
            pytest.fail("CI=true but no Chromium found: `apt-get install -y chromium` (see .ci/run)")
        pytest.skip("no Chromium found (apt-get install chromium, or set $CHROMIUM); browser tests skipped")
    return exe


def _render(tmp_path, name: str, html: str, fragment: str = "gui=0") -> np.ndarray:
    page = tmp_path / f"{name}.html"
    page.write_text(html)
    png = browser.screenshot(page, tmp_path / f"{name}.png", fragment=fragment, size=SIZE)
    return np.asarray(Image.open(png).convert("RGB")).astype(int)


def _mask(img: np.ndarray, lo: tuple[int, int, int], hi: tuple[int, int, int]) -> np.ndarray:
    return np.all((img >= lo) & (img <= hi), axis=2)


def test_robot_and_cluster_are_in_frame(chromium, tmp_path):
    robot = smm.load("antonello2019_smm")
    sc = scenegraph.scene(robot)
    full = _render(tmp_path, "full", sc.vis.static_html())
    sc.vis[scenegraph.ROOT].set_property("visible", False)
    empty = _render(tmp_path, "empty", sc.vis.static_html())  # same camera, background and grid only
    changed = np.abs(full - empty).sum(axis=2) > 40
    assert changed.mean() > 0.01, "the system covers less than 1% of the image"
    rows, cols = np.nonzero(changed)
    h, w = changed.shape
    # the drawing is inside the frame with a margin, and around its centre
    assert rows.min() > 0.02 * h and rows.max() < 0.98 * h and cols.min() > 0.02 * w and cols.max() < 0.98 * w
    assert 0.25 * w < cols.mean() < 0.75 * w and 0.25 * h < rows.mean() < 0.75 * h
    # cluster: green rotor discs and orange momentum arrows (colours not in the blue background)
    rotor = _mask(full, (20, 90, 40), (110, 200, 140)) & (full[..., 1] > full[..., 2] + 15)
    arrows = _mask(full, (170, 70, 0), (255, 190, 90))
    assert rotor.sum() > 20 and arrows.sum() > 20


def test_pdw_ring_colour_is_present(chromium, tmp_path):
    robot = smm.load("titus_rr")
    wmap = smm.workspace_map("titus_rr", resolution=48, workers=1, progress=False)
    sc = scenegraph.scene(robot)
    overlay.overlay_map(sc, wmap)
    scenegraph.frame_camera(sc.vis, np.array([[-2.1, -2.1, 0.0], [2.1, 2.1, 0.0]]), planar=True)
    img = _render(tmp_path, "pdw", sc.vis.static_html())
    red = (img[..., 0] > 150) & (img[..., 1] < 90) & (img[..., 2] < 110)
    assert red.mean() > 0.05, f"PDW red covers {red.mean():.1%} of the image"


def test_two_animation_times_differ(chromium, tmp_path):
    result = scenarios.run("titus1998-maneuver1-ff")
    sc = playback.result_scene(result)
    pb = playback.play(sc, result, fps=5.0)
    html = sc.vis.static_html()
    early = _render(tmp_path, "t0", html, "t=0&gui=0")
    late = _render(tmp_path, "t1", html, f"t={pb.times[-1] * 0.6:.2f}&gui=0")
    again = _render(tmp_path, "t0b", html, "t=0&gui=0")
    moved = np.abs(early - late).sum(axis=2) > 40
    assert moved.mean() > 0.002, "the robot did not move between the two times"
    assert (np.abs(early - again).sum(axis=2) > 40).mean() < 0.2 * moved.mean()  # the same time renders the same
