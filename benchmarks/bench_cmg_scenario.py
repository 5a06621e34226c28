"""Wall time of the 6 s ``valk2018-fig5-dsea`` scenario against a straightforward numpy simulator.

Timed in the same process:

- ``scenario``: ``smm_dynamics.scenarios.run("valk2018-fig5-dsea")`` end to end (6,000 RK4 steps,
  600 DSEA calls, measures over time, metrics);
- ``simulate``: the simulator alone (no measures): the engine's RK4 on the loop right-hand side;
- ``baseline_numpy``: what a researcher would write: the same equations (Valk et al. 2018, Eqs. 6-10,
  56-58) with numpy arrays, ``Phi`` assembled with ``np.block`` and solved with
  ``np.linalg.solve`` at every RK4 stage, the same DSEA law at 100 Hz.

The baseline's final gimbal angles are compared with ours (``baseline_max_abs_gamma_diff``) to show
that both integrate the same model.

Also recorded: µs per ``command`` call of the DSR and static-weight allocations (Berry et al. 2016, two
parallel CMGs, Table I parameters) on seeded random states, with the motor bounds of Table I (so the
3^N active-set enumeration of Eq. 19 runs on a share of the calls).

Usage: ``python benchmarks/bench_cmg_scenario.py [--out FILE] [--repeat R] [--baseline-repeat B]``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from smm_dynamics._io import write_json
from smm_dynamics.bench import machine_info, time_call
from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.cmg.satellite import SatelliteParameters, SimulationOptions, simulate
from smm_dynamics.cmg.steering.base import SteeringState
from smm_dynamics.cmg.steering.dsea import DSEA
from smm_dynamics.cmg.steering.dsr import DSR, GimbalInertia, StaticWeight
from smm_dynamics.scenarios import run

M_REF = np.array([10.0, 0.0, 0.0])


def baseline_numpy(duration: float = 6.0) -> np.ndarray:
    """Straightforward numpy simulation of Fig. 5 with DSEA; returns the final gimbal angles."""
    p = SatelliteParameters()
    c = Cluster.pyramid(4, math.acos(0.6), h=p.rotor_momentum)
    n = c.n
    G, H0, F0 = c.gimbal_axes, c.spin_axes0, c.torque_axes0
    Jtf, Jtg, Jth, Jwh, kg, kw, Oc = p.J_Tf, p.J_Tg, p.J_Th, p.J_Wh, p.k_gimbal, p.k_wheel, p.wheel_speed
    m_ext = np.zeros(3)

    def rhs(x: np.ndarray, gdc: np.ndarray) -> np.ndarray:
        rho, w, g, gd, om = x[:3], x[3:6], x[6 : 6 + n], x[6 + n : 6 + 2 * n], x[6 + 2 * n :]
        H = H0 * np.cos(g) + F0 * np.sin(g)
        F = F0 * np.cos(g) - H0 * np.sin(g)
        js = p.body_inertia + Jtf * F @ F.T + Jtg * G @ G.T + Jth * H @ H.T
        wf, wh = F.T @ w, H.T @ w
        m_w = (
            Jwh * F @ np.diag(om) @ gd
            + Jwh * F @ np.diag(om) @ G.T @ w
            - Jwh * G @ np.diag(om) @ F.T @ w
            + (Jth - Jtf + Jtg) * H @ np.diag(wf) @ gd
            + (Jth - Jtf - Jtg) * F @ np.diag(wh) @ gd
        )
        m_g = np.diag(wf) @ ((Jth - Jtf) * wh + Jwh * om)
        m_o = -Jwh * np.diag(wf) @ gd
        b_w = m_ext - m_w - np.cross(w, js @ w)
        wdc = np.linalg.solve(js, b_w) - kg * Jtg * np.linalg.solve(js, G @ (gdc - gd))
        wdc -= kw * Jwh * np.linalg.solve(js, H @ (Oc - om))
        Mg = kg * (gdc - gd) * Jtg + Jtg * G.T @ wdc - m_g
        Mh = kw * (Oc - om) * Jwh + Jwh * H.T @ wdc - m_o
        phi = np.block(
            [
                [js, Jtg * G, Jwh * H],
                [Jtg * G.T, Jtg * np.eye(n), np.zeros((n, n))],
                [Jwh * H.T, np.zeros((n, n)), Jwh * np.eye(n)],
            ]
        )
        acc = np.linalg.solve(phi, np.concatenate([b_w, Mg + m_g, Mh + m_o]))
        s = rho @ rho
        rho_dot = (
            0.25
            * (
                (1 - s) * np.eye(3)
                + 2 * np.array([[0, -rho[2], rho[1]], [rho[2], 0, -rho[0]], [-rho[1], rho[0], 0]])
                + 2 * np.outer(rho, rho)
            )
            @ w
        )
        return np.concatenate([rho_dot, acc[:3], gd, acc[3 : 3 + n], acc[3 + n :]])

    x = np.concatenate([np.zeros(6), np.zeros(n), np.zeros(n), np.full(n, Oc)])
    law = DSEA()
    dt = 1e-3
    for k in range(round(duration / 0.01)):
        g, w, om = x[6 : 6 + n], x[3:6], x[6 + 2 * n :]
        F = F0 * np.cos(g) - H0 * np.sin(g)
        m_d = Jwh * (F @ np.diag(om) @ G.T - G @ np.diag(om) @ F.T) @ w
        gdc = law.command(c, g, M_REF - m_d, k * 0.01)
        for _ in range(10):
            k1 = rhs(x, gdc)
            k2 = rhs(x + 0.5 * dt * k1, gdc)
            k3 = rhs(x + 0.5 * dt * k2, gdc)
            k4 = rhs(x + dt * k3, gdc)
            x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            if x[:3] @ x[:3] > 1:
                x[:3] = -x[:3] / (x[:3] @ x[:3])
    return x[6 : 6 + n]


def allocation_us(repeat: int) -> dict[str, Any]:
    """µs per ``command`` of DSR and StaticWeight on seeded random fall states."""
    inertia = GimbalInertia(3.6e-3, 3.6e-3, 1.8e-3, 1.8e-3)
    cluster = Cluster.parallel(2, h=3.6e-3 * 1650.0, axis=(0.0, 0.0, 1.0))
    rng = np.random.default_rng(0)
    states = [
        (
            rng.uniform(-np.pi, np.pi, 2),
            np.array([*rng.normal(scale=50.0, size=2), 0.0]),
            rng.normal(scale=5.0, size=2),
            rng.normal(scale=0.3, size=3),
            rng.normal(scale=1.0, size=3),
        )
        for _ in range(64)
    ]
    out: dict[str, Any] = {}
    for name, law in (("dsr", DSR(inertia)), ("sw", StaticWeight(inertia))):
        it = iter(range(10**9))
        active = [0]

        def call(law: Any = law, it: Any = it, active: list[int] = active) -> None:
            g, tau, gd, w, wd = states[next(it) % len(states)]
            out = law.step(cluster, g, tau, 0.002, SteeringState(gd, w, wd))
            active[0] += int(any(out.diagnostics["active"]))

        out[name] = time_call(call, repeat=repeat)
        out[name]["share_constrained"] = active[0] / max(1, out[name]["number"] * repeat + 3)
    return out


def wall(fn: Callable[[], Any], repeat: int) -> tuple[dict[str, float], Any]:
    fn()  # warm-up (imports, caches)
    samples, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        samples.append(time.perf_counter() - t0)
    return {"median_s": statistics.median(samples), "min_s": min(samples), "repeat": repeat}, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="benchmarks/results_cmg_scenario.json")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--baseline-repeat", type=int, default=3)
    args = ap.parse_args()

    cluster = Cluster.pyramid(4, math.acos(0.6), h=10.0)
    res: dict[str, Any] = {"scenario": "valk2018-fig5-dsea", "steps": 6000, "steering_calls": 600}
    res["scenario_run"], r = wall(lambda: run("valk2018-fig5-dsea"), args.repeat)
    res["simulate"], _ = wall(
        lambda: simulate(cluster, DSEA(), M_REF, duration=6.0, options=SimulationOptions(with_measures=False)),
        args.repeat,
    )
    res["baseline_numpy"], g_base = wall(baseline_numpy, args.baseline_repeat)
    res["baseline_max_abs_gamma_diff"] = float(np.abs(g_base - r.gamma[-1]).max())
    res["ratio_baseline_over_simulate"] = res["baseline_numpy"]["median_s"] / res["simulate"]["median_s"]
    res["ratio_baseline_over_scenario"] = res["baseline_numpy"]["median_s"] / res["scenario_run"]["median_s"]
    res["goal_s"] = 1.0
    res["allocation_command_us"] = allocation_us(args.repeat)
    res["machine"] = machine_info()
    write_json(args.out, res)
    print("valk2018-fig5-dsea (6 s, 6000 RK4 steps, 600 steering calls), wall time median / min [s]:")
    for key in ("scenario_run", "simulate", "baseline_numpy"):
        print(f"  {key:15s} {res[key]['median_s']:.3f} / {res[key]['min_s']:.3f}")
    for name, v in res["allocation_command_us"].items():
        print(f"  {name} command: {v['median_us']:.1f} / {v['min_us']:.1f} us per call (median / min)")
    print(
        f"  baseline / simulate = {res['ratio_baseline_over_simulate']:.1f}x; "
        f"final gamma agreement {res['baseline_max_abs_gamma_diff']:.1e} rad; written {args.out}"
    )


if __name__ == "__main__":
    main()
