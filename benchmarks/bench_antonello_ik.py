"""Cost of the online inverse kinematics of the Antonello scenarios: ``ik=online`` against ``ik=offline``.

Every ``antonello2019-lemniscate-*`` mode (one loop, 12.57 s simulated) runs with the joint reference
solved offline for the nominal base pose and online for the actual base pose, alternating, in this
process (the imports and a warm-up run excluded); the minimum thread CPU time of ``--repeat`` runs is kept
and reported with the real-time factor and the ratio online / offline (same run, same machine).

Usage: ``python benchmarks/bench_antonello_ik.py [--out FILE] [--repeat R]``.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from smm_dynamics import scenarios
from smm_dynamics._io import write_json
from smm_dynamics.bench import machine_info
from smm_dynamics.scenarios.antonello import MODES


def _cpu(name: str, ik: str) -> tuple[float, float]:
    """CPU time [s] of one run and its simulated duration [s]."""
    t0 = time.thread_time()
    r = scenarios.run(name, ik=ik)
    return time.thread_time() - t0, float(r.t[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="benchmarks/results_antonello_ik.json")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    scenarios.run("antonello2019-lemniscate-vscmg", duration=0.5)  # warm-up
    rows = []
    for mode in MODES:
        name = f"antonello2019-lemniscate-{mode}"
        best = {"offline": float("inf"), "online": float("inf")}
        for _ in range(args.repeat):
            for ik in best:
                cpu, sim = _cpu(name, ik)
                best[ik] = min(best[ik], cpu)
        row = {"scenario": name, "simulated_s": sim, "cpu_offline_s": best["offline"], "cpu_online_s": best["online"]}
        row["realtime_offline"] = sim / best["offline"]
        row["realtime_online"] = sim / best["online"]
        row["ratio_online_offline"] = best["online"] / best["offline"]
        row["loadavg"] = os.getloadavg()[0]
        rows.append(row)
        print(
            f"{name}: offline {best['offline']:.2f} s, online {best['online']:.2f} s",
            f"({row['ratio_online_offline']:.2f}x, load {row['loadavg']:.2f})",
        )
    write_json(Path(args.out), {"machine": machine_info(), "repeat": args.repeat, "runs": rows})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
