"""Dynamics hot paths vs bare Pinocchio (the same benchmark as ``smm bench``).

Usage: ``python benchmarks/bench_dynamics.py [--model NAME] [--out FILE]``.
"""

from __future__ import annotations

import argparse
import json

from smm_dynamics._io import write_json
from smm_dynamics.bench import bench_dynamics


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--model", default="ur5_on_satellite")
    p.add_argument("--repeat", type=int, default=7)
    p.add_argument("--out", default="benchmarks/results_dynamics.json")
    args = p.parse_args()
    res = bench_dynamics(args.model, repeat=args.repeat)
    write_json(args.out, res)
    print(json.dumps({k: round(v["overhead_ratio"], 2) for k, v in res["results"].items()}))


if __name__ == "__main__":
    main()
