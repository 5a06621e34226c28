"""Simulate the six-DOF SMM of Antonello et al. with its VSCMG cluster and save a meshcat page.

The arm (computed torque) tracks a closed curve while a four-VSCMG pyramid in the 120 kg base holds
the attitude (Antonello et al., Sec. VII, Tables 1-3; scenario ``antonello2019-lemniscate-vscmg``).
The momentum-exchange devices cannot move the system centre of mass, so the base translates while
its attitude stays within a fraction of a degree. The final configuration is written as a
self-contained meshcat HTML page (open it in a browser).

Run: ``python examples/smm_vscmg_meshcat.py [OUT_DIR] [DURATION_S]`` (default ``out/smm`` and one
loop of the curve, 12.6 s).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import meshcat
import numpy as np

import smm_dynamics as smm
from smm_dynamics.viz import meshcat_view


def main(out: Path, duration: float) -> None:
    """Run the scenario, print its metrics, save the figures and the meshcat page."""
    result = smm.scenarios.run("antonello2019-lemniscate-vscmg", duration=duration)
    m = result.metrics
    print(f"simulated {result.t[-1]:.2f} s in {result.t.size} samples")
    print(f"end-effector error: max {m['ee_error_max_m'] * 1e3:.2f} mm, RMS {m['ee_error_rms_m'] * 1e3:.2f} mm")
    print(f"base attitude error max: {m['base_attitude_error_max_deg']:.3f} deg")
    print(f"base translation max: {m['base_position_error_max_m'] * 1e3:.2f} mm")
    print(f"gimbal angle travel max: {np.abs(result['gamma'] - result['gamma'][0]).max():.4f} rad")
    print(f"thruster impulse: {m['total_impulse_Ns']:.3f} N s")
    out.mkdir(parents=True, exist_ok=True)
    for path in result.plot(out):
        print(f"wrote {path}")

    robot = smm.load("antonello2019_smm")
    vis = meshcat.Visualizer()  # starts a meshcat server on 127.0.0.1
    try:
        viz = meshcat_view.create_viewer(robot, viewer=vis)
        meshcat_view.show(viz, robot, result["q"][-1])
        print(f"wrote {meshcat_view.save_html(viz, out / 'smm.html')}")
    finally:
        server = getattr(vis.window, "server_proc", None)  # the server this script started
        if server is not None:
            server.kill()
            server.wait()


if __name__ == "__main__":
    main(
        Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out/smm"),
        float(sys.argv[2]) if len(sys.argv) > 2 else 4 * math.pi,
    )
