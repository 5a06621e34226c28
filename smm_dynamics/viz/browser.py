"""Screenshots of saved viewer pages with a headless Chromium (for tests and the README images).

Debian's ``chromium`` (or ``chromium-browser``, ``google-chrome``) renders WebGL without a GPU
through SwiftShader (``--use-gl=swiftshader``). ``--virtual-time-budget`` lets the page run its
scripts and first frames before the capture; a fragment ``#t=SECONDS&gui=0`` (see
:mod:`smm_dynamics.viz.recording`) picks the animation time and hides the control panel.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from smm_dynamics.exceptions import ViewerError

__all__ = ["find_chromium", "screenshot"]

_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def find_chromium() -> str | None:
    """Path of a Chromium executable on ``PATH`` (``$CHROMIUM`` first), or None."""
    env = os.environ.get("CHROMIUM")
    if env and shutil.which(env):
        return shutil.which(env)
    for name in _NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot(
    html: str | os.PathLike[str],
    png: str | os.PathLike[str],
    *,
    fragment: str = "gui=0",
    size: tuple[int, int] = (640, 480),
    budget_ms: int = 3000,
    timeout: float = 60.0,
) -> Path:
    """Render the page ``html`` in headless Chromium and save a PNG of ``size`` (width, height) pixels.

    Args:
        html: A saved viewer page.
        png: Destination PNG.
        fragment: URL fragment, e.g. ``"t=2.5&gui=0"``.
        size: Window size [px].
        budget_ms: Virtual time the page runs before the capture [ms].
        timeout: Wall-clock limit [s].

    Raises:
        ViewerError: No Chromium found, or it failed, timed out or wrote no image.
    """
    exe = find_chromium()
    if exe is None:
        raise ViewerError("no Chromium found (apt-get install chromium, or set $CHROMIUM)")
    out = Path(png).absolute()
    url = Path(html).absolute().as_uri() + (f"#{fragment}" if fragment else "")
    with tempfile.TemporaryDirectory(prefix="smm-chromium-") as profile:
        cmd = [
            exe,
            "--headless",
            "--no-sandbox",
            "--use-gl=swiftshader",
            "--enable-unsafe-swiftshader",
            "--hide-scrollbars",
            "--disable-gpu-sandbox",
            f"--user-data-dir={profile}",
            f"--window-size={size[0]},{size[1]}",
            f"--virtual-time-budget={budget_ms}",
            f"--screenshot={out}",
            url,
        ]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)
        except subprocess.TimeoutExpired:
            raise ViewerError(f"chromium took longer than {timeout:g} s on {html}") from None
    if proc.returncode != 0 or not out.is_file():
        raise ViewerError(f"chromium failed ({proc.returncode}) on {html}: {proc.stderr[-400:]}")
    return out
