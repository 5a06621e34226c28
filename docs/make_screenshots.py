"""Rebuild the viewer screenshots of the README (``docs/img/*.png``) with headless Chromium.

Run from the repository root: ``python docs/make_screenshots.py`` (needs Debian's ``chromium``).
It writes the two HTML pages next to the images' folder in a temporary directory, renders them
with :func:`smm_dynamics.viz.browser.screenshot` and writes:

* ``docs/img/playback_antonello2019.png``: ``antonello2019-lemniscate-vscmg-thrusters`` at
  t = 10 s (VSCMG rotors and momentum arrows, thruster plumes, end-effector trace in red against
  the desired lemniscate in green, base CoM trace in yellow);
* ``docs/img/pdw_titus_rr.png``: the PDW (red) and PIW (grey) rings of ``titus_rr`` around the
  system CoM (``smm view titus_rr --map DIR``).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

import smm_dynamics as smm
from smm_dynamics import scenarios
from smm_dynamics.viz import browser, overlay, playback, scenegraph

IMG = Path(__file__).resolve().parent / "img"
SIZE = (960, 640)


def playback_image(tmp: Path) -> Path:
    """The Antonello VSCMG + thrusters lemniscate run, paused at t = 10 s."""
    result = scenarios.run("antonello2019-lemniscate-vscmg-thrusters")
    page = playback.save_animation(result, tmp / "playback.html", fps=10.0)
    return browser.screenshot(page, IMG / "playback_antonello2019.png", fragment="t=10&gui=0", size=SIZE)


def pdw_image(tmp: Path) -> Path:
    """``titus_rr`` with its PDW / PIW map (resolution 96) overlaid, seen from above."""
    robot = smm.load("titus_rr")
    wmap = smm.workspace_map("titus_rr", resolution=96, workers=1, progress=False)
    sc = scenegraph.scene(robot, q=robot.configuration(arm=[0.6, 1.2]))
    centre = overlay.overlay_map(sc, wmap, robot.configuration(arm=[0.6, 1.2]))
    r = max(b for _, b in wmap.reachable)
    scenegraph.frame_camera(sc.vis, centre + np.array([[-r, -r, 0.0], [r, r, 0.0]]), planar=True)
    page = tmp / "pdw.html"
    page.write_text(sc.vis.static_html())
    return browser.screenshot(page, IMG / "pdw_titus_rr.png", size=SIZE)


def main() -> int:
    """Write both images; returns the exit status."""
    IMG.mkdir(exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for make in (playback_image, pdw_image):
            print(f"wrote {make(Path(tmp))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
