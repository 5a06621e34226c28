"""µs per ``command`` call of every CMG steering law, against a naive numpy pseudoinverse.

The states are seeded random gimbal angles of the Valk et al. 2018 pyramid (mu = 10 N m s), half of them
within 0.3 rad of the internal singularity (-pi/2, 0, pi/2, 0), with references of about 10 N m
along x (the Fig. 5 situation, where DSEA's secondary task is active). The baseline, timed in the
same process, is what a researcher would write: the Jacobian built column by column with a Python
loop and ``np.linalg.pinv``. The stateful DSEA is fed the states in sequence, as in a simulation.

Usage: ``python benchmarks/bench_cmg_steering.py [--out FILE] [--repeat R] [--states K]``.
"""

from __future__ import annotations

import argparse
import itertools
import math

import numpy as np

from smm_dynamics._io import write_json
from smm_dynamics.bench import machine_info, time_call
from smm_dynamics.cmg import Cluster, VSCMGCluster, VSCMGRotors
from smm_dynamics.cmg.steering import (
    DSEA,
    GeneralizedSingularityRobust,
    Pseudoinverse,
    SingularDirectionAvoidance,
    SingularityRobust,
    SteeringState,
    WeightedVSCMG,
)


def naive_pseudoinverse(G: np.ndarray, H0: np.ndarray, h: float, gamma: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Baseline: ``pinv(J) tau`` with ``J`` assembled gimbal by gimbal."""
    n = G.shape[1]
    J = np.zeros((3, n))
    for i in range(n):
        f0 = np.cross(G[:, i], H0[:, i])
        J[:, i] = h * (f0 * math.cos(gamma[i]) - H0[:, i] * math.sin(gamma[i]))
    return np.linalg.pinv(J) @ tau


def states(k: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    out = []
    for j in range(k):
        if j % 2:
            g = np.array([-np.pi / 2, 0.0, np.pi / 2, 0.0]) + rng.normal(size=4) * 0.3
        else:
            g = rng.uniform(-np.pi, np.pi, 4)
        tau = np.array([10.0, 0.0, 0.0]) + rng.normal(size=3)
        out.append((g, tau))
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--out", default="benchmarks/results_cmg_steering.json")
    p.add_argument("--repeat", type=int, default=9)
    p.add_argument("--states", type=int, default=200)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()

    c = Cluster.pyramid(h=10.0)
    vs = VSCMGCluster.from_cluster(
        Cluster.pyramid(skew=math.radians(54)),
        VSCMGRotors(2500 * 2 * math.pi / 60, (0.042, 0.024, 0.024), (0.093, 0.054, 0.054)),
    )
    data = states(args.states, args.seed)

    def timed(fn):
        it = itertools.cycle(data)
        t = [0.0]

        def call():
            g, tau = next(it)
            t[0] += 0.01
            fn(g, tau, t[0])

        return time_call(call, repeat=args.repeat)

    G, H0 = np.array(c.gimbal_axes), np.array(c.spin_axes0)
    baseline = timed(lambda g, tau, t: naive_pseudoinverse(G, H0, 10.0, g, tau))
    laws = {
        "pseudoinverse": Pseudoinverse(),
        "singularity_robust": SingularityRobust(),
        "sda": SingularDirectionAvoidance(),
        "odsr": GeneralizedSingularityRobust(weights=[1e-3, 0.1, 0.1, 0.1]),
        "dsea": DSEA(),
    }
    results = {}
    for name, law in laws.items():
        law.reset()
        r = timed(lambda g, tau, t, law=law: law.command(c, g, tau, t))
        r["speedup_vs_baseline"] = baseline["median_us"] / r["median_us"]
        results[name] = r
    st = SteeringState(omega=np.array([0.01, -0.02, 0.005]), wheel_speed=vs.wheel_speed)
    for mode in ("vscmg", "cmg", "rw"):
        law = WeightedVSCMG(mode)
        r = timed(lambda g, tau, t, law=law: law.command(vs, g, tau, t, st))
        r["speedup_vs_baseline"] = baseline["median_us"] / r["median_us"]
        results[f"weighted_vscmg_{mode}"] = r
    # Pseudoinverse agrees with the baseline on the timed states (sanity check of the comparison)
    err = max(
        float(np.max(np.abs(laws["pseudoinverse"].command(c, g, tau, 0.0) - naive_pseudoinverse(G, H0, 10.0, g, tau))))
        for g, tau in data
    )
    record = {
        "benchmark": "cmg_steering",
        "unit": "microseconds per command() call",
        "cluster": "pyramid n=4, skew=acos(0.6), h=10 N m s (VSCMG: Antonello et al., Table 2, skew 54 deg)",
        "states": args.states,
        "baseline": {"name": "numpy pinv, Jacobian by python loop", **baseline},
        "results": results,
        "pseudoinverse_max_abs_diff_vs_baseline": err,
        "dsea_600_calls_ms": results["dsea"]["median_us"] * 600 / 1000.0,
        "machine": machine_info(),
    }
    write_json(args.out, record)
    print(f"baseline (numpy pinv)       {baseline['median_us']:8.2f} us  (min {baseline['min_us']:.2f})")
    for name, r in results.items():
        print(f"{name:27s} {r['median_us']:8.2f} us  (min {r['min_us']:.2f})  x{r['speedup_vs_baseline']:.1f}")


if __name__ == "__main__":
    main()
