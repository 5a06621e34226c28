"""The ``smm`` command: ``info``, ``map``, ``scenario``, ``sweep``, ``view``, ``bench``.

Each subcommand prints a short human summary; ``--json`` prints machine-readable
output instead. Errors of the toolkit (``SMMError``) are reported on stderr
with exit status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from smm_dynamics import __version__
from smm_dynamics._io import to_jsonable
from smm_dynamics.exceptions import InvalidParameter, SMMError
from smm_dynamics.workspace_cli import _ascii_float, _ascii_int

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = ["info_dict", "main"]


def info_dict(robot: SpaceManipulator) -> dict[str, Any]:
    """Description of a model as a JSON-ready dict (what ``smm info`` prints)."""
    model = robot.model
    bodies = []
    for jid in range(1, model.njoints):
        bodies.append({"joint": model.names[jid], "mass": model.inertias[jid].mass})
    base = robot.base_inertia
    cmg = robot.cmg
    if cmg is not None and hasattr(cmg, "to_spec"):
        cmg = cmg.to_spec()
    return to_jsonable(  # unlimited joint limits become null
        {
            "name": robot.name,
            "source": robot.source,
            "root_joint": robot.root,
            "nq": robot.nq,
            "nv": robot.nv,
            "n_arm": robot.n_arm,
            "arm_joints": [
                {"name": j.name, "type": j.type, "lower": j.lower, "upper": j.upper} for j in robot.arm_joints
            ],
            "bodies": bodies,
            "total_mass": robot.total_mass,
            "base_frame": robot.base_frame,
            "base_mass": base.mass,
            "base_com": np.asarray(base.lever),
            "base_inertia_about_com": np.asarray(base.inertia),
            "ee_frame": robot.ee_frame,
            "ee_frames": list(robot.ee_frames),
            "cmg": cmg,
        }
    )


def _fmt_limit(x: Any, sign: str) -> str:
    return f"{sign}inf" if x is None else f"{x:.4g}"


def _print_info(d: dict[str, Any]) -> None:
    print(f"model        {d['name']}  ({d['source']})")
    print(f"root joint   {d['root_joint']}   nq = {d['nq']}, nv = {d['nv']}, arm DOFs = {d['n_arm']}")
    print("arm joints")
    for j in d["arm_joints"]:
        print(f"  {j['name']:<24s} {j['type']:<10s} [{_fmt_limit(j['lower'], '-')}, {_fmt_limit(j['upper'], '')}]")
    print("bodies (mass per moving body, fixed children merged)")
    for b in d["bodies"]:
        print(f"  {b['joint']:<24s} {b['mass']:.6g} kg")
    print(f"total mass   {d['total_mass']:.6g} kg")
    I = np.asarray(d["base_inertia_about_com"])
    print(f"base         {d['base_frame']}: {d['base_mass']:.6g} kg, CoM {np.round(d['base_com'], 6).tolist()} m")
    print("             inertia about its CoM, base axes [kg m^2]:")
    for row in I:
        print("               " + "  ".join(f"{x:11.5g}" for x in row))
    if d.get("ee_candidates"):
        print(f"end effector ambiguous: pass ee_frame= one of {', '.join(d['ee_candidates'])} (shown: the first)")
    else:
        print(f"end effector {', '.join(d['ee_frames'])}")
    cmg = d["cmg"]
    if cmg:
        print(f"CMG cluster  {cmg}")
    else:
        print("CMG cluster  none")


def _cmd_info(args: argparse.Namespace) -> int:
    import smm_dynamics as smm
    from smm_dynamics.exceptions import AmbiguousEndEffector

    try:
        robot, candidates = smm.load(args.model), []
    except AmbiguousEndEffector as exc:  # describe the model anyway, and list the candidates
        robot, candidates = smm.load(args.model, ee_frame=exc.candidates[0]), exc.candidates
    d = info_dict(robot)
    if candidates:
        d["ee_candidates"] = candidates
    if args.json:
        print(json.dumps(d, indent=2))
    else:
        _print_info(d)
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from smm_dynamics._io import check_file_path, write_json
    from smm_dynamics.bench import bench_dynamics, format_table

    if args.out is not None:
        check_file_path(args.out)  # before any work
    res = bench_dynamics(args.model, repeat=args.repeat, batch=args.batch, threads=tuple(args.threads))
    if args.maps is not None:
        from smm_dynamics.bench_maps import bench_maps

        res["maps"] = bench_maps(quick=args.maps == "quick", rounds=max(1, min(args.repeat, 7)))
    if args.out is not None:
        write_json(args.out, res)
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        print(format_table(res))
        if "maps" in res:
            from smm_dynamics.bench_maps import format_maps_table

            print(format_maps_table(res["maps"]))
        if args.out is not None:
            print(f"written to {args.out}")
    return 0


def parse_set(items: Sequence[str]) -> dict[str, Any]:
    """Scenario overrides from ``--set KEY=VALUE`` items, for ``scenario``, ``sweep`` and ``view``.

    VALUE is JSON, or a bare word (``ik=offline``) taken as a string that the scenario checks.

    Raises:
        InvalidParameter: An item without ``=`` or a key, or a value that is neither JSON nor a bare word.
    """
    overrides = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise InvalidParameter("--set", item, "expected KEY=VALUE, VALUE in JSON (e.g. duration=2.5)")
        try:
            overrides[key] = json.loads(value)
        except RecursionError:
            raise InvalidParameter(f"--set {key}", value[:40], "value nested too deeply") from None
        except ValueError:  # not JSON, or an integer of more than 4300 digits
            if not value.isidentifier():  # a bare word (ik=offline) is a string; the scenario checks it
                raise InvalidParameter(f"--set {key}", value, "value is not valid JSON") from None
            overrides[key] = value
    return overrides


def _cmd_sweep(args: argparse.Namespace) -> int:
    from smm_dynamics._io import check_folder_path
    from smm_dynamics.sweep import parse_axis, sweep

    if args.out is not None:
        check_folder_path(args.out)  # before any work
    res = sweep(
        args.scenario,
        [parse_axis(p) for p in args.param],
        args.metric,
        fixed=parse_set(args.set),
        threshold=args.threshold,
        workers=args.workers,
        scheduler=args.scheduler,
    )
    written = res.save(args.out) if args.out is not None else []
    if args.json:
        print(json.dumps(res.to_json(), indent=2))
    else:
        print(res.summary())
        for p in written:
            print(f"wrote {p}")
    return 0


def _cmd_scenario(args: argparse.Namespace) -> int:
    from smm_dynamics import scenarios
    from smm_dynamics._io import check_folder_path

    if args.list:
        for n in scenarios.names():
            print(n)
        return 0
    if not args.name:
        raise InvalidParameter("NAME", None, "give a scenario NAME or --list")
    if args.out is not None:
        check_folder_path(args.out)  # before any work
    result = scenarios.run(args.name, **parse_set(args.set))
    written = []
    if args.out is not None:
        written += list(result.save(args.out) or [])
        written += list(result.plot(args.out) or [])
    if args.json:
        print(json.dumps(result.to_json()["metrics"], indent=2))
    else:
        print(result.summary())
        for p in written:
            print(f"wrote {p}")
    return 0


def _build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``smm``."""
    p = argparse.ArgumentParser(prog="smm", description="Satellite-mounted manipulator toolkit")
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    pi = sub.add_parser("info", help="describe a model (bundled name or URDF path)")
    pi.add_argument("model")
    pi.add_argument("--json", action="store_true", help="machine-readable output")
    pi.set_defaults(func=_cmd_info)
    pb = sub.add_parser("bench", help="time the dynamics hot paths against bare Pinocchio")
    pb.add_argument("--model", default="ur5_on_satellite")
    pb.add_argument("--repeat", type=_ascii_int, default=15, help="interleaved rounds")
    pb.add_argument("--batch", type=_ascii_int, default=10_000, help="configurations per batch call (0: no batches)")
    pb.add_argument("--threads", type=_ascii_int, nargs="+", default=[1, 2], help="thread counts of the batch kernels")
    pb.add_argument(
        "--maps",
        nargs="?",
        const="full",
        choices=["full", "quick"],
        help="also the workspace-map goals (titus_rr 720 x 720, ur5 10^6 Sobol: about a minute; quick: small sizes)",
    )
    pb.add_argument("--out", help="write the results as JSON to this file")
    pb.add_argument("--json", action="store_true")
    pb.set_defaults(func=_cmd_bench)
    ps = sub.add_parser("scenario", help="run a named literature scenario")
    ps.add_argument("name", nargs="?")
    ps.add_argument("--out", help="folder for arrays, metrics and plots")
    ps.add_argument("--list", action="store_true", help="list scenario names")
    ps.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario parameter (VALUE in JSON), repeatable; see docs/scenarios.md",
    )
    ps.add_argument("--json", action="store_true")
    ps.set_defaults(func=_cmd_scenario)
    pw = sub.add_parser("sweep", help="run a scenario over a parameter grid (table, plot, thresholds)")
    pw.add_argument("scenario")
    pw.add_argument(
        "--param",
        action="append",
        required=True,
        metavar="NAME=START:STOP:COUNT",
        help="swept axis (or NAME=V1,V2,...), repeatable",
    )
    pw.add_argument("--metric", action="append", required=True, metavar="NAME", help="metric to collect, repeatable")
    pw.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="fixed override (VALUE in JSON)")
    pw.add_argument("--threshold", type=_ascii_float, help="report where numeric metrics cross this value")
    pw.add_argument("--workers", type=_ascii_int, default=1, help="local processes (default 1)")
    pw.add_argument("--scheduler", help="Dask scheduler address (tcp://host:8786); overrides --workers")
    pw.add_argument("--out", help="folder for sweep.csv, sweep.json and sweep_<metric>.png")
    pw.add_argument("--json", action="store_true")
    pw.set_defaults(func=_cmd_sweep)
    from smm_dynamics.viz.view_cli import add_view_parser

    add_view_parser(sub)
    try:
        from smm_dynamics.workspace_cli import add_map_parser
    except ImportError:
        pass
    else:
        add_map_parser(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``smm`` console script; returns the exit status."""
    parser = _build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except SMMError as exc:
        print(f"smm {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `smm info X --json | head`
        sys.stderr.close()
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
