"""The optional C extensions: one switch (SMM_PURE), one loader, and every extension built in CI."""

from __future__ import annotations

import importlib
import os
import sys
import types

import pytest

from smm_dynamics import _native

#: Every extension setup.py builds (the module names of its EXTENSIONS list).
NAMES = (
    "smm_dynamics._native_checks",
    "smm_dynamics.jacobians._native_gjm",
    "smm_dynamics.sim._native_rk4",
    "smm_dynamics.sim.plants._native_devices",
)


def test_setup_builds_exactly_these_extensions():
    text = open(os.path.join(os.path.dirname(__file__), "..", "setup.py"), encoding="utf-8").read()
    for name in NAMES:
        assert f'"{name}"' in text
    assert text.count("_ext(") == len(NAMES) + 1  # the helper's definition and one call per extension


@pytest.mark.skipif(os.environ.get("CI", "").lower() != "true", reason="asserted in CI only (CI=true)")
@pytest.mark.parametrize("name", NAMES)
def test_every_extension_is_built_in_ci(name):
    assert _native.extension(name) is not None, f"{name} was not built (is a C compiler installed?)"


@pytest.mark.parametrize(
    ("value", "forced"),
    [("1", True), ("true", True), (" YES ", True), ("On", True), ("", False), ("0", False), ("no", False)],
)
def test_pure_forced_reads_smm_pure(monkeypatch, value, forced):
    monkeypatch.setenv("SMM_PURE", value)
    assert _native.pure_forced() is forced


def test_missing_extension_gives_none(monkeypatch):
    monkeypatch.setitem(sys.modules, "smm_dynamics.sim._native_rk4", None)  # import raises ImportError
    assert _native.extension("smm_dynamics.sim._native_rk4") is None
    assert _native.extension("smm_dynamics._no_such_extension") is None


def test_stale_extension_warns_and_gives_none(monkeypatch):
    fake = types.ModuleType("smm_dynamics._fake_native")
    fake.__file__ = "/nowhere/_fake_native.so"
    fake.VERSION = 7
    monkeypatch.setitem(sys.modules, "smm_dynamics._fake_native", fake)
    assert _native.extension("smm_dynamics._fake_native", 7) is fake
    assert _native.extension("smm_dynamics._fake_native") is fake  # no version asked: not checked
    with pytest.warns(RuntimeWarning, match=r"stale build \(interface version 7, not 8\)"):
        assert _native.extension("smm_dynamics._fake_native", 8) is None


def test_loader_imports_the_real_module_when_built():
    for name in NAMES:
        got = _native.extension(name)
        if got is not None:
            assert got is importlib.import_module(name)
