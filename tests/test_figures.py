"""Figures at the top, results at the bottom: ``Result.plot`` dispatches on the kind through ``viz.figures``."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

import smm_dynamics as smm
from smm_dynamics import scenarios
from smm_dynamics.exceptions import InvalidParameter, SMMError
from smm_dynamics.result import Result
from smm_dynamics.viz import figures

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def short_runs() -> dict[str, Result]:
    """Every registered scenario over 20 of its steps, keyed by name."""
    return {n: scenarios.run(n, duration=20 * scenarios.parameters(n)["dt"]) for n in scenarios.names()}


def _assert_real_png(path: Path) -> np.ndarray:
    """A PNG of at least 300 x 300 pixels, over 5 kB, with many distinct colours; returns its pixels."""
    assert path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", path
    assert path.stat().st_size > 5000, path
    img = mpimg.imread(path)
    assert img.shape[0] >= 300 and img.shape[1] >= 300, (path, img.shape)
    rgb = np.round(255 * img[..., :3]).astype(np.uint32)
    colours = np.unique((rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2])
    assert len(colours) > 20, (path, len(colours))  # lines, text, axes: not a blank or one-tone canvas
    assert float(img[..., :3].std()) > 0.01, path
    return img


EXPECTED = {
    "antonello2019": {
        "joints.png", "base.png", "tracking.png", "gimbals.png", "wheels.png", "velocity_error.png", "path3d.png",
    },
    "antonello2019_station": {"limit_cycle.png", "thrusters.png"},
    "cmg_fall": {"moments.png", "gimbals.png", "motors.png", "measures.png"},
    "cmg_satellite": {"moments.png", "gimbals.png", "measures.png", "attitude.png"},
    "titus_cmg": {"det_D.png", "end_effector.png", "scale_factors.png"},
    "titus_rmrc": {"path.png", "error.png", "torque.png"},
}  # fmt: skip


def test_every_scenario_kind_has_figures(short_runs: dict[str, Result], tmp_path: Path) -> None:
    """One run of each kind the registry produces: ``Result.plot`` writes its family's PNGs, all real images."""
    first: dict[str, Result] = {}
    for r in short_runs.values():
        first.setdefault(r.kind, r)
    assert set(first) == set(EXPECTED)  # the six kinds of the 36 scenarios
    assert set(first) <= set(figures.kinds())
    for kind, r in first.items():
        paths = r.plot(tmp_path / kind)
        assert {p.name for p in paths} == EXPECTED[kind], kind
        assert all(p.parent == tmp_path / kind for p in paths)
        for p in paths:
            _assert_real_png(p)


def test_each_writer_reads_only_the_arrays_it_declares(short_runs: dict[str, Result], tmp_path: Path) -> None:
    """A result cut down to ``ARRAYS[kind]`` still draws; without any one of them, a named error and no file."""
    first: dict[str, Result] = {}
    for r in short_runs.values():
        first.setdefault(r.kind, r)
    for kind, r in first.items():
        needed = figures.ARRAYS[kind]
        cut = Result(r.t, {k: r[k] for k in needed}, kind=kind, name=r.name)
        assert {p.name for p in cut.plot(tmp_path / kind)} == EXPECTED[kind], kind
        for drop in needed:
            bad = Result(r.t, {k: r[k] for k in needed if k != drop}, kind=kind, name=r.name)
            with pytest.raises(InvalidParameter, match=f"needs the arrays {drop};"):
                bad.plot(tmp_path / f"{kind}-{drop}")
            assert not (tmp_path / f"{kind}-{drop}").exists()
    empty = Result(np.zeros(0), {k: r[k][:0] for k in r.names}, kind=r.kind)
    with pytest.raises(InvalidParameter, match="has no samples"):
        empty.plot(tmp_path / "empty")


def test_antonello_jets_add_the_firing_figure(tmp_path: Path) -> None:
    """With thrusters firing (0.2 s is four PWM periods), ``thrusters.png`` is written as well."""
    r = scenarios.run("antonello2019-lemniscate-thrusters", duration=0.2)
    assert np.any(r["thrust"] > 0)
    paths = r.plot(tmp_path)
    assert {p.name for p in paths} == EXPECTED["antonello2019"] | {"thrusters.png"}
    _assert_real_png(tmp_path / "thrusters.png")


def test_the_figures_draw_the_data(short_runs: dict[str, Result], tmp_path: Path) -> None:
    """Two runs of one kind that differ give different pixels (the figure is drawn from the arrays)."""
    a, b = short_runs["valk2018-fig5-dsea"], short_runs["valk2018-fig7-odsr"]
    assert not np.allclose(a["M_ref"], b["M_ref"])
    img = {k: _assert_real_png(r.plot(tmp_path / k)[0]) for k, r in (("a", a), ("b", b))}
    assert img["a"].shape == img["b"].shape
    assert np.abs(img["a"] - img["b"]).max() > 0.1


def test_a_saved_result_plots_by_its_stored_kind(short_runs: dict[str, Result], tmp_path: Path) -> None:
    r = short_runs["titus1998-cmg-step"]
    back = Result.load(r.save(tmp_path / "run")[0].parent)
    assert back.kind == "titus_cmg"
    assert {p.name for p in back.plot(tmp_path / "png")} == EXPECTED["titus_cmg"]


def test_engine_results_have_a_state_figure(tmp_path: Path) -> None:
    """``sim.simulate`` (kind ``simulation``) and ``Trajectory.to_result`` (``smm_control``) plot ``states.png``."""
    from smm_dynamics.sim.plants.smm import SMMPlant

    robot = smm.load("antonello2019_smm")
    plant = SMMPlant(robot)
    q0 = robot.configuration(arm=[0.0, 0.5, -1.0, 0.2, 0.1, 0.0])
    v0 = np.r_[0.0, 0.0, 0.0, 0.01, -0.02, 0.015, 0.1 * np.ones(6)]
    x0 = np.concatenate([np.zeros(plant.n), np.zeros(plant.n), robot.cmg.wheel_speed])
    res = smm.sim.simulate(
        plant, np.concatenate([q0, v0, x0]), duration=0.05, dt=0.005, options=smm.sim.RunOptions(u0=plant.input())
    )
    assert res.kind == "simulation"
    (path,) = res.plot(tmp_path / "sim")
    assert path.name == "states.png"
    _assert_real_png(path)
    ctl = Result(res.t, {"q": res.q, "v": res.v}, kind="smm_control")
    assert [p.name for p in ctl.plot(tmp_path / "ctl")] == ["states.png"]
    with pytest.raises(InvalidParameter, match="no non-empty q, v or x"):
        Result(res.t, {"other": res.q}, kind="simulation").plot(tmp_path / "none")


def test_unknown_kind_is_a_named_error_listing_the_kinds(tmp_path: Path) -> None:
    r = Result(np.zeros(3), {"a": np.zeros(3)}, kind="no_such_kind")
    with pytest.raises(figures.UnknownFigureKind) as info:
        r.plot(tmp_path)
    err = info.value
    assert isinstance(err, InvalidParameter) and isinstance(err, SMMError)
    assert err.kind == "no_such_kind" and err.available == figures.kinds()
    assert all(k in str(err) for k in figures.kinds())
    with pytest.raises(figures.UnknownFigureKind, match="has no kind; known kinds: antonello2019"):
        Result(np.zeros(3), {}).plot(tmp_path)
    assert not any(tmp_path.iterdir())  # nothing written


def test_every_table_entry_names_a_writer() -> None:
    """Each ``"module:function"`` of the table imports and is callable; its module lives in ``viz/``."""
    for kind, target in figures.FIGURES.items():
        module, function = target.split(":")
        assert module.startswith("smm_dynamics.viz.plots_"), kind
        assert callable(figures.writer(kind)) and figures.writer(kind).__name__ == function


def _modules_after(code: str) -> list[str]:
    out = subprocess.run(
        [sys.executable, "-c", code + "\nimport sys; print('\\n'.join(sorted(sys.modules)))"],
        capture_output=True,
        text=True,
        check=True,
        cwd=ROOT,
    )
    return out.stdout.split()


def test_result_imports_nothing_above_it() -> None:
    """``result.py`` loaded on a bare package imports only ``_io`` and ``exceptions`` of the package."""
    bare = (
        "import importlib.util, sys, types\n"
        f"pkg = types.ModuleType('smm_dynamics'); pkg.__path__ = [{str(ROOT / 'smm_dynamics')!r}]\n"
        "sys.modules['smm_dynamics'] = pkg\n"
        "import smm_dynamics.result\n"
    )
    ours = [m for m in _modules_after(bare) if m.startswith("smm_dynamics")]
    assert ours == ["smm_dynamics", "smm_dynamics._io", "smm_dynamics.exceptions", "smm_dynamics.result"]
    full = _modules_after("import smm_dynamics.result")
    assert not [m for m in full if m.startswith(("smm_dynamics.viz", "smm_dynamics.scenarios.", "matplotlib"))]


def test_scenario_modules_hold_no_plots() -> None:
    """Importing every scenario module loads no figure module nor matplotlib; their source draws nothing."""
    mods = _modules_after("import smm_dynamics as smm\nsmm.scenarios.names()")
    assert "smm_dynamics.scenarios.antonello" in mods and "smm_dynamics.scenarios.titus1998" in mods
    assert not [m for m in mods if m.startswith(("smm_dynamics.viz", "matplotlib"))]
    for path in (ROOT / "smm_dynamics" / "scenarios").glob("*.py"):
        src = path.read_text(encoding="utf-8")
        assert "matplotlib" not in src and "register_plotter" not in src, path.name
