"""Compare two CMG steering laws through a singularity: DSEA against o-DSR (Valk et al. 2018, Figs. 5-6).

A rigid satellite with a four-CMG pyramid (skew acos(0.6), 10 N m s per rotor) tracks an internal
reference moment that drives the array into a reference-aligned singularity. DSEA escapes by pushing
the gimbal that still has potential towards the reference (Valk et al. 2018, Secs. IV-V); o-DSR
(Wie 2005) dithers the pseudoinverse. The table shows the escape time, the peak gimbal rate and
the integral of the moment error ``int |M_int - M_ref| dt`` and the lowest tracking index inside the
singularity (Valk et al. 2018, Eqs. 24-26) for each law and figure.

Run: ``python examples/cmg_steering_comparison.py``.
"""

from __future__ import annotations

from smm_dynamics import scenarios


def main() -> None:
    """Run the DSEA and o-DSR scenarios of Figs. 5 and 6 and print one row per run."""
    print(f"{'scenario':22s} {'escape [s]':>10s} {'peak rate [rad/s]':>17s} {'error [N m s]':>13s} {'min index':>9s}")
    for fig in ("fig5", "fig6"):
        for law in ("dsea", "odsr"):
            name = f"valk2018-{fig}-{law}"
            r = scenarios.run(name)
            m = r.metrics
            escape = max((s["escape_time_s"] for s in m["ra_singularities"]), default=float("nan"))
            index = min((s["min_tracking_index"] for s in m["ra_singularities"]), default=float("nan"))
            row = f"{name:22s} {escape:10.3f} {m['peak_gimbal_rate_rad_s']:17.3f}"
            print(f"{row} {m['moment_error_integral_Nms']:13.3f} {index:9.4f}")


if __name__ == "__main__":
    main()
