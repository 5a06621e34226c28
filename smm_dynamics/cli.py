"""The ``smm`` command: ``info``, ``map``, ``scenario``, ``view``, ``bench``.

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
    print(f"end effector {d['ee_frame']}")
    cmg = d["cmg"]
    if cmg:
        print(f"CMG cluster  {cmg}")
    else:
        print("CMG cluster  none")


def _cmd_info(args: argparse.Namespace) -> int:
    import smm_dynamics as smm

    robot = smm.load(args.model)
    d = info_dict(robot)
    if args.json:
        print(json.dumps(d, indent=2))
    else:
        _print_info(d)
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from smm_dynamics._io import write_json
    from smm_dynamics.bench import bench_dynamics

    res = bench_dynamics(args.model, repeat=args.repeat)
    if args.out:
        write_json(args.out, res)
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        print(f"dynamics benchmark on {res['model']} (µs per call, median / min)")
        for name, r in res["results"].items():
            tw, tb, tf = r["toolkit_with_data"], r["bare_pinocchio"], r["toolkit_fresh_data"]
            print(
                f"  {name:<17s} toolkit {tw['median_us']:7.2f} / {tw['min_us']:7.2f}"
                f"   bare pin {tb['median_us']:7.2f} / {tb['min_us']:7.2f}   ratio {r['overhead_ratio']:.2f}x"
                f"   (fresh data: {tf['median_us']:.2f} µs)"
            )
        if args.out:
            print(f"written to {args.out}")
    return 0


def _cmd_scenario(args: argparse.Namespace) -> int:
    from smm_dynamics import scenarios

    if args.list:
        for n in scenarios.names():
            print(n)
        return 0
    if not args.name:
        raise SystemExit("smm scenario: give a scenario NAME or --list")
    overrides = {}
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise InvalidParameter("--set", item, "expected KEY=VALUE, VALUE in JSON (e.g. duration=2.5)")
        try:
            overrides[key] = json.loads(value)
        except json.JSONDecodeError:
            raise InvalidParameter(f"--set {key}", value, "value is not valid JSON") from None
    result = scenarios.run(args.name, **overrides)
    written = []
    if args.out:
        written += list(result.save(args.out) or [])
        written += list(result.plot(args.out) or [])
    if args.json:
        print(json.dumps(result.to_json()["metrics"], indent=2))
    else:
        print(result.summary())
        for p in written:
            print(f"wrote {p}")
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    import smm_dynamics as smm
    from smm_dynamics.viz import meshcat_view

    robot = smm.load(args.model)
    q = robot.neutral() if args.arm is None else robot.configuration(arm=[float(x) for x in args.arm])
    viz = meshcat_view.create_viewer(robot, zmq_url=args.zmq_url)
    meshcat_view.show(viz, robot, q)
    if args.html:
        print(f"wrote {meshcat_view.save_html(viz, args.html)}")
    print(f"meshcat scene of {robot.name}: {viz.viewer.url()}")
    if args.hold:
        print("press Ctrl-C to stop the viewer")
        try:
            while True:
                import time

                time.sleep(1.0)
        except KeyboardInterrupt:
            pass
    return 0


def build_parser() -> argparse.ArgumentParser:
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
    pb.add_argument("--repeat", type=int, default=7)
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
    pv = sub.add_parser("view", help="show a model in meshcat (browser)")
    pv.add_argument("model")
    pv.add_argument("--arm", nargs="+", metavar="X", help="arm joint positions [rad or m]; default: neutral")
    pv.add_argument("--zmq-url", help="address of a running meshcat server; default: start one on localhost")
    pv.add_argument("--html", help="also save the scene as a self-contained HTML file")
    pv.add_argument("--hold", action="store_true", help="keep the server running until Ctrl-C")
    pv.set_defaults(func=_cmd_view)
    try:
        from smm_dynamics.workspace_cli import add_map_parser
    except ImportError:
        pass
    else:
        add_map_parser(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``smm`` console script; returns the exit status."""
    parser = build_parser()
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
