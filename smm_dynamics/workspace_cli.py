"""The ``smm map`` subcommand: workspace / PDW / PIW map of a model, written to a folder.

``smm map MODEL [--resolution N] [--mode free-floating|attitude-controlled]
[--limit JOINT=LO:HI ...] [--workers K] [--scheduler ADDRESS] [--out DIR] [--json]``

Writes into ``DIR`` (default ``map-MODEL``): ``map.npz`` (reload with
``smm.WorkspaceMap.load``), the PNG figures, and ``summary.json`` last; each
file atomically, and nothing at all before the computation has finished, so an
interrupted run leaves no half-written output. Limits are in radians (metres for
prismatic joints) and accept ``pi`` expressions: ``--limit joint1=-pi/2:pi/2``.
"""

from __future__ import annotations

import argparse
import ast
import json
import math
import operator
import sys
from pathlib import Path
from typing import Any

from smm_dynamics.exceptions import InvalidParameter

__all__ = ["add_map_parser", "parse_limit", "run_map"]

_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv}


def _number(text: str) -> float:
    """Evaluate a number such as ``1.5``, ``-pi/2`` or ``3*pi/4`` (no other names or calls)."""

    def ev(node: ast.AST) -> float:
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
            return float(node.value)
        if isinstance(node, ast.Name) and node.id == "pi":
            return math.pi
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.left), ev(node.right))
        raise ValueError(text)

    try:
        return ev(ast.parse(text.strip(), mode="eval"))
    except (SyntaxError, ValueError, ZeroDivisionError):
        raise InvalidParameter("--limit", text, "not a number (use e.g. 1.2, -pi/2, 3*pi/4)") from None


def parse_limit(text: str) -> tuple[str, tuple[float, float]]:
    """Parse ``JOINT=LO:HI`` into ``(joint, (lo, hi))``.

    Raises:
        InvalidParameter: Malformed text.
    """
    if "=" not in text or ":" not in text.split("=", 1)[1]:
        raise InvalidParameter("--limit", text, "expected JOINT=LO:HI, e.g. joint1=-pi/2:pi/2")
    name, rng = text.split("=", 1)
    lo, hi = rng.split(":", 1)
    return name.strip(), (_number(lo), _number(hi))


def add_map_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``map`` subcommand to an argparse subparsers object; returns its parser."""
    p = subparsers.add_parser(
        "map",
        help="reachable workspace, PDW and PIW map of a model",
        description="Map the reachable workspace, Path Dependent and Path Independent Workspace of an SMM.",
    )
    p.add_argument("model", help="bundled model name or URDF path")
    p.add_argument("--resolution", type=int, default=None, help="grid points per arm joint (default 181)")
    p.add_argument("--samples", type=int, default=None, help="use this many scrambled Sobol samples instead")
    p.add_argument("--mode", choices=("free-floating", "attitude-controlled"), default="free-floating")
    p.add_argument(
        "--limit", action="append", default=[], metavar="JOINT=LO:HI", help="joint limit [rad or m]; repeatable"
    )
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler address (tcp://host:8786)")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder (default map-MODEL)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run_map)
    return p


def _fmt(iv: list[tuple[float, float]]) -> str:
    if not iv:
        return "none"
    return ", ".join(f"[{a:.4f}, {b:.4f}]" if b > a else f"{{{a:.4f}}}" for a, b in iv)


def _write_outputs(wmap: Any, out: Path, *, plots: bool) -> tuple[list[Path], dict[str, Any]]:
    """Write ``map.npz``, the figures and ``summary.json`` into ``out``, all or nothing.

    The files are first written into a staging folder next to ``out`` and only
    moved into ``out`` (``os.replace``, each atomic) once all of them exist, with
    ``summary.json`` last; on any error or interruption the staging folder is removed.
    """
    import os
    import shutil
    import tempfile

    from smm_dynamics._io import write_json

    out.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    try:
        staged = [wmap.save(stage / "map.npz")]
        if plots:
            staged += wmap.plot(stage)
        summary = wmap.summary()
        summary["files"] = [str(out / p.name) for p in staged] + [str(out / "summary.json")]
        staged.append(write_json(stage / "summary.json", summary))
        out.mkdir(parents=True, exist_ok=True)
        written = []
        for p in staged:  # summary.json last: its presence marks a complete output folder
            os.replace(p, out / p.name)
            written.append(out / p.name)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return written, summary


def run_map(args: argparse.Namespace) -> int:
    """Run ``smm map``; returns the exit status (0 ok, 130 interrupted). SMMErrors propagate."""
    from smm_dynamics.model import load
    from smm_dynamics.workspace import workspace_map
    from smm_dynamics.workspace.core import DEFAULT_RESOLUTION

    limits: dict[str, tuple[float, float]] = {}
    for text in args.limit or []:
        name, rng = parse_limit(text)
        limits[name] = rng
    robot = load(args.model)
    out = Path(args.out) if args.out else Path(f"map-{Path(str(args.model)).stem}")
    try:
        wmap = workspace_map(
            robot,
            resolution=args.resolution if args.resolution is not None else DEFAULT_RESOLUTION,
            samples=args.samples,
            mode=args.mode,
            joint_limits=limits or None,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=not args.json or sys.stderr.isatty(),
        )
    except KeyboardInterrupt:
        print("smm map: interrupted; nothing was written", file=sys.stderr)
        return 130
    try:
        written, summary = _write_outputs(wmap, out, plots=not args.no_plots)
    except KeyboardInterrupt:
        print(f"smm map: interrupted while writing; nothing was written to {out}", file=sys.stderr)
        return 130
    if args.json:
        print(json.dumps(summary, indent=2, default=str))
        return 0
    kind = "area" if wmap.planar else "volume"
    print(f"model        {wmap.model}   ({wmap.mode})")
    print(
        f"samples      {summary['n_samples']} ({wmap.kind}) in {wmap.info['evaluation_seconds']:.2f} s "
        f"({wmap.info['configurations_per_second']:.3g} configurations/s), total {wmap.info['total_seconds']:.2f} s"
    )
    print(f"singular     {len(wmap.singular)} configurations (sigma_min < 1e-9), {wmap.info['n_components']} pieces")
    print(f"reachable    {_fmt(wmap.reachable)} m from the system CoM")
    print(f"PDW          {_fmt(wmap.pdw)} m")
    print(f"PIW          {_fmt(wmap.piw)} m")
    print(f"PDW fraction {wmap.pdw_fraction:.4f} of the reachable {kind}")
    for p in written:
        print(f"wrote {p}")
    return 0
