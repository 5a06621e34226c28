"""Map the Path Dependent Workspace (PDW) of the planar two-link SMM of Titus 1998 (Table 1, Fig. 6).

A dynamic singularity is a configuration where the Generalized Jacobian loses rank (Papadopoulos
and Dubowsky 1993); the radii (about the system centre of mass) the end effector has at such
configurations form the PDW, the rest of the reachable set is the Path Independent Workspace. For
``titus_rr`` the outer PDW band is exactly [19/14, 29/14] m: the radii of the stretched arm with
``theta_1 = pi`` and ``0`` (docs/workspace.md).

Run: ``python examples/map_pdw.py [OUT_DIR]`` (writes ``map.npz`` and PNG figures into OUT_DIR,
default ``out/pdw``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import smm_dynamics as smm


def main(out: Path) -> None:
    """Map the workspace, print the bands and the PDW fraction, save the map and its figures."""
    wmap = smm.workspace_map("titus_rr", resolution=181, workers=1, progress=False)
    print(f"reachable radii [m]: {', '.join(f'[{a:.4f}, {b:.4f}]' for a, b in wmap.reachable)}")
    print(f"PDW bands [m]: {', '.join(f'[{a:.4f}, {b:.4f}]' for a, b in wmap.pdw_bands)}")
    print(f"closed form of the outer band [m]: [{19 / 14:.4f}, {29 / 14:.4f}]")
    print(f"PDW area fraction: {wmap.pdw_fraction:.4f}")
    print(f"singular configurations found: {len(wmap.singular)}")
    out.mkdir(parents=True, exist_ok=True)
    print(f"wrote {wmap.save(out / 'map.npz')}")
    for path in wmap.plot(out):
        print(f"wrote {path}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out/pdw"))
