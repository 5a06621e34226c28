"""Real-time factors of the coupled simulations: the engine against the code it replaced, same run.

For every ``antonello2019-lemniscate-*`` scenario (12.57 s simulated), ``valk2018-fig5-dsea`` (6 s)
and ``berry2016-fall-dsr`` (0.6 s), each implementation runs in its own subprocess (imports and a
short warm-up run excluded), alternating old and new ``--repeat`` times; the minimum wall and CPU
time of each is kept. The old implementation is the package at commit ``a126717`` (before the
engine: four separate time-stepping loops, the cluster wrench held over each step, Euler device
states, the generated servo right-hand side), extracted with ``git archive`` into a temporary
directory, so only this script holds a copy of the old code path.

Also recorded per Antonello mode: the drift of the total angular momentum (Pinocchio centroidal
momentum + ``R_B @ robot.cmg.device_momentum(...)``) and linear momentum along the saved run,
old and new.

CPU times are the thread CPU clock of the child (``time.thread_time``), with the 1-minute load
average at the end of each timed run. ``--before REV`` compares against another commit (e.g. the
main branch before a performance change) instead of ``a126717``. ``--pure`` adds a third side,
this tree with ``SMM_PURE=1`` (the pure-Python reference paths instead of the optional C kernels of
``smm_dynamics/sim/plants/_native_devices.c``; build those with ``python setup.py build_ext
--inplace``), interleaved with the other two.

Usage: ``python benchmarks/bench_engine.py [--out FILE] [--repeat R] [--before REV] [--pure] [--scenarios NAME ...]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from smm_dynamics._io import write_json
from smm_dynamics.bench import machine_info

BEFORE = "a126717"
ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = [
    *(f"antonello2019-lemniscate-{m}" for m in ("uncontrolled", "vscmg", "cmg", "rw", "thrusters", "vscmg-thrusters")),
    "valk2018-fig5-dsea",
    "berry2016-fall-dsr",
]

#: Runs in the subprocess: warm up, time one scenario, measure the momentum drift, print JSON.
CHILD = r"""
import json, sys, time
import numpy as np, pinocchio as pin
from smm_dynamics import scenarios
name = sys.argv[1]
scenarios.run(name, duration=0.1)
w0, c0 = time.perf_counter(), time.thread_time()
r = scenarios.run(name)
out = {"wall_s": time.perf_counter() - w0, "cpu_s": time.thread_time() - c0, "simulated_s": float(r.t[-1])}
out["loadavg"] = open("/proc/loadavg").read().split()[0] if sys.platform.startswith("linux") else None
if name.startswith("antonello"):
    import smm_dynamics as smm
    robot = smm.load("antonello2019_smm"); data = robot.create_data()
    L, P = [], []
    for k in range(r.t.size):
        q, v = r["q"][k], r["v"][k]
        hg = pin.computeCentroidalMomentum(robot.model, data, q, v)
        hd = robot.cmg.device_momentum(r["gamma"][k], r["gamma_dot"][k], r["wheel_speed"][k])
        L.append(hg.angular + robot.base_rotation(q) @ hd); P.append(hg.linear.copy())
    L, P = np.array(L), np.array(P)
    out["angular_momentum_drift_Nms"] = float(np.linalg.norm(L - L[0], axis=1).max())
    out["linear_momentum_drift_Ns"] = float(np.linalg.norm(P - P[0], axis=1).max())
    out.update({k: r.metrics[k] for k in ("ee_error_max_after_transient_m", "base_attitude_error_max_deg")})
print(json.dumps(out))
"""


def child(path: str, name: str, pure: bool = False) -> dict[str, Any]:
    """One timed run of ``name`` with the package at ``path`` first on ``sys.path`` (``pure``: ``SMM_PURE=1``)."""
    env = {**os.environ, "PYTHONPATH": path, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    env["SMM_PURE"] = "1" if pure else ""
    # cwd = path too: ``python -c`` puts the working directory first on sys.path
    cmd = [sys.executable, "-c", CHILD, name]
    proc = subprocess.run(cmd, env=env, cwd=path, capture_output=True, text=True, check=True)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def old_tree(directory: str, rev: str = BEFORE) -> str:
    """The package (and its models) at commit ``rev`` (default :data:`BEFORE`), extracted into ``directory``."""
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", rev, "smm_dynamics", "urdf"], capture_output=True, check=True
    ).stdout
    subprocess.run(["tar", "-x", "-C", directory], input=archive, check=True)
    return directory


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="benchmarks/results_engine.json")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--scenarios", nargs="*", default=SCENARIOS)
    ap.add_argument("--before", default=BEFORE, help=f"commit of the 'old' side (default {BEFORE}, pre-engine)")
    ap.add_argument("--pure", action="store_true", help="also time this tree with SMM_PURE=1 (no C kernels)")
    args = ap.parse_args()
    res: dict[str, Any] = {"before": args.before, "repeat": args.repeat, "scenarios": {}}
    with tempfile.TemporaryDirectory() as tmp:
        paths = {"old": old_tree(tmp, args.before), "new": str(ROOT), "new_pure": str(ROOT)}
        keys = ("old", "new", "new_pure") if args.pure else ("old", "new")
        for name in args.scenarios:
            runs: dict[str, list[dict[str, Any]]] = {k: [] for k in keys}
            for _ in range(args.repeat):
                for key in keys:
                    runs[key].append(child(paths[key], name, pure=key == "new_pure"))
            entry: dict[str, Any] = {}
            for key, rs in runs.items():
                best = min(rs, key=lambda r: r["wall_s"])
                cpu = min(r["cpu_s"] for r in rs)
                entry[key] = {**best, "cpu_s": cpu, "real_time_factor_cpu": best["simulated_s"] / cpu}
            entry["speedup_cpu"] = entry["old"]["cpu_s"] / entry["new"]["cpu_s"]
            entry["speedup_wall"] = entry["old"]["wall_s"] / entry["new"]["wall_s"]
            res["scenarios"][name] = entry
            pure = f"  pure {entry['new_pure']['real_time_factor_cpu']:6.1f}" if args.pure else ""
            print(
                f"{name:40s} RTF old {entry['old']['real_time_factor_cpu']:6.1f}  new "
                f"{entry['new']['real_time_factor_cpu']:6.1f}{pure}  speed-up {entry['speedup_cpu']:.2f}x  "
                f"(cpu {entry['old']['cpu_s']:.2f} -> {entry['new']['cpu_s']:.2f} s, load {entry['new']['loadavg']})",
                flush=True,
            )
    res["machine"] = machine_info()
    write_json(args.out, res)
    print(f"written {args.out}")


if __name__ == "__main__":
    main()
