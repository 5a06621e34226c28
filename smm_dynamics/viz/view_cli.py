"""The ``smm view`` subcommand: a model, a scenario playback or a saved run, optionally a workspace map.

``smm view TARGET`` where TARGET is a model (bundled name or URDF path) or a scenario name
(``smm scenario --list``; it is run first), or ``smm view --result DIR`` (a folder written by
``smm scenario NAME --out DIR``). ``--map DIR`` overlays a saved workspace map. ``--html FILE``
writes a self-contained page and exits (no server); otherwise a meshcat server is started on
127.0.0.1 and kept until Ctrl-C or SIGTERM, which end it (``--html`` with ``--hold``: both).
"""

from __future__ import annotations

import argparse
import math
import signal
import time
from pathlib import Path
from typing import Any

from smm_dynamics import _io
from smm_dynamics.exceptions import InvalidParameter, ViewerConnectionError, ViewerInputError

__all__ = ["add_view_parser", "run"]


def add_view_parser(sub: Any) -> None:
    """Register ``view`` on the ``smm`` subparsers ``sub``."""
    pv = sub.add_parser("view", help="show a model, play a scenario or a saved run in meshcat (browser)")
    pv.add_argument("target", nargs="?", help="model (name or URDF path) or scenario name")
    pv.add_argument("--result", metavar="DIR", help="play a run saved by `smm scenario NAME --out DIR`")
    pv.add_argument("--model", help="model of a --result that does not record it")
    pv.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="scenario parameter (JSON value)")
    pv.add_argument("--map", metavar="DIR", help="overlay a workspace map saved by `smm map MODEL --out DIR`")
    pv.add_argument("--singular", type=int, metavar="K", help="show singular configuration K of the --map")
    pv.add_argument("--arm", nargs="+", type=float, metavar="X", help="arm joint positions [rad or m]")
    pv.add_argument("--html", metavar="FILE", help="write a self-contained (animated) HTML page")
    pv.add_argument("--hold", action="store_true", help="with --html: also serve live until Ctrl-C")
    pv.add_argument("--zmq-url", help="draw into a running meshcat server instead of starting one")
    pv.add_argument("--timeout", type=float, default=10.0, help="seconds per server request (default 10)")
    pv.add_argument("--fps", type=float, default=30.0, help="animation frames per second (default 30)")
    pv.add_argument("--speed", type=float, default=1.0, help="playback speed factor (default 1)")
    pv.add_argument("--mesh-dir", action="append", default=[], metavar="DIR", help="also read meshes from DIR")
    pv.add_argument("--package", action="append", default=[], metavar="NAME=DIR", help="package:// map")
    pv.add_argument("--allow-any-mesh-path", action="store_true", help="read meshes from anywhere (trusted URDFs)")
    pv.set_defaults(func=run)


def _policy(args: argparse.Namespace) -> Any:
    from smm_dynamics.viz.mesh_paths import MeshPolicy

    packages = {}
    for item in args.package:
        name, sep, folder = item.partition("=")
        if not sep or not name or not folder:
            raise InvalidParameter("--package", item, "expected NAME=DIR")
        packages[name] = Path(folder)
    return MeshPolicy(tuple(Path(d) for d in args.mesh_dir), packages, args.allow_any_mesh_path)


def _load_result(args: argparse.Namespace) -> Any:
    from smm_dynamics import scenarios
    from smm_dynamics.result import Result

    if args.result:
        d = Path(args.result)
        if not (d / "arrays.npz").is_file() or not (d / "metrics.json").is_file():
            raise ViewerInputError(f"result folder {d}", "needs arrays.npz and metrics.json (smm scenario X --out DIR)")
        try:
            return Result.load(d)
        except (OSError, ValueError, KeyError) as exc:
            raise ViewerInputError(f"result folder {d}", f"unreadable: {exc}") from None
    if args.target in scenarios.names():
        from smm_dynamics.cli import parse_set

        overrides = parse_set(args.set)
        print(f"running scenario {args.target} ...")
        return scenarios.run(args.target, **overrides)
    if args.set:
        raise InvalidParameter("--set", args.set, f"applies to a scenario; {args.target!r} is not one")
    return None


def _draw(args: argparse.Namespace, vis: Any) -> str:
    """Draw what ``args`` asks into ``vis``; returns a one-line description."""
    import smm_dynamics as smm
    from smm_dynamics.viz import overlay, playback, scenegraph

    policy = _policy(args)
    result = _load_result(args)
    if result is not None and "q" not in result and result.kind in playback.KINDS and args.model is None:
        if args.map:
            raise InvalidParameter("--map", args.map, f"{result.name} has no manipulator to centre a map on")
        pb = playback.play_body(vis, result, fps=args.fps, speed=args.speed)
        return f"playback of {result.name or args.result} (rigid body and CMG cluster, {len(pb.times)} frames)"
    if result is not None:
        sc = playback.result_scene(result, vis, model=args.model, policy=policy)
        pb = playback.play(sc, result, fps=args.fps, speed=args.speed)
        what = f"playback of {result.name or args.result} on {sc.robot.name} ({len(pb.times)} frames)"
    else:
        if not args.target:
            raise InvalidParameter("target", None, "give a MODEL, a SCENARIO or --result DIR")
        if args.model is not None:
            raise InvalidParameter("--model", args.model, f"names the model of a run; {args.target!r} is a model")
        robot = smm.load(args.target)
        q = None if args.arm is None else robot.configuration(arm=args.arm)
        sc = scenegraph.scene(robot, vis, q=q, policy=policy)
        what = f"scene of {robot.name}"
    if args.map:
        wmap = overlay.load_map(args.map)
        q = None
        if args.singular is not None:
            q = sc.robot.configuration(arm=overlay.singular_configuration(wmap, args.singular))
            sc.show(q)
        overlay.overlay_map(sc, wmap, q)
        what += f" with the workspace map of {wmap.model}"
    return what


def _check_args(args: argparse.Namespace) -> None:
    """Numbers in range and no option that the rest of the command line would ignore, before any work."""
    for name in ("timeout", "fps", "speed"):
        value = getattr(args, name)
        if not (math.isfinite(value) and value > 0):
            raise InvalidParameter(f"--{name}", value, "must be a finite number > 0")
    if args.html == "":
        raise InvalidParameter("--html", "", "needs a file name")
    if args.singular is not None and args.map is None:
        raise InvalidParameter("--singular", args.singular, "picks a configuration of a --map DIR; give --map too")
    if args.result is not None and (args.arm is not None or args.set):
        opt, value = ("--arm", args.arm) if args.arm is not None else ("--set", args.set)
        raise InvalidParameter(opt, value, "would be ignored: a --result plays its own saved run")


def _on_signal(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def run(args: argparse.Namespace) -> int:
    """Run ``smm view`` with parsed ``args``; returns the exit status."""
    from smm_dynamics.viz import recording, server

    _check_args(args)
    if args.html is not None:
        _io.check_file_path(args.html)  # before any work: new or a regular file, in an existing folder
    live = args.html is None or args.hold
    srv = None
    # SIGTERM, and SIGINT even where a launcher set it to "ignore" (background jobs), end the view
    previous = {sig: signal.signal(sig, _on_signal) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        live_vis = None
        if live:
            if args.zmq_url is None:
                srv = server.start_server(args.timeout)
            live_vis = server.connect(args.zmq_url, timeout=args.timeout, server=srv)
        vis = recording.recording_visualizer(live_vis) if args.html is not None else live_vis
        what = _draw(args, vis)
        if args.html is not None:
            print(f"wrote {recording.write_page(args.html, vis.static_html())}")
        if live_vis is not None:
            print(f"meshcat {what}: {live_vis.url()}")
        if srv is not None:
            print("serving on 127.0.0.1; press Ctrl-C to stop")
            while srv.process.poll() is None:
                time.sleep(0.2)
            raise ViewerConnectionError(srv.zmq_url, 0.0, f"the server exited with status {srv.process.returncode}")
    except KeyboardInterrupt:
        pass
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if srv is not None:
            srv.stop()
    return 0
