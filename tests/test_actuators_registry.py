"""Actuator registry: the kinds, their modules and names agree; the package imports them lazily."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from smm_dynamics import actuators
from smm_dynamics.exceptions import SMMError


def test_registry_lists_thrusters_and_reaction_wheels_with_their_public_names() -> None:
    assert actuators.kinds() == ["thrusters", "reaction_wheels"]
    every = []
    for name in actuators.kinds():
        kind = actuators.get(name)
        assert kind.name == name and kind.summary
        for module, loaded in zip(kind.modules, kind.load(), strict=True):
            assert loaded.__name__ == module
            assert sorted(kind.modules[module]) == sorted(loaded.__all__)  # the registry is the module's API
            for attr in kind.modules[module]:
                assert getattr(actuators, attr) is getattr(loaded, attr)
        every += kind.names
    assert len(every) == len(set(every))  # one module per name
    api = {"REGISTRY", "ActuatorKind", "UnknownActuatorKind", "get", "kinds"}
    assert set(actuators.__all__) == set(every) | api
    assert set(actuators.__all__) <= set(dir(actuators))


def test_unknown_kind_and_attribute() -> None:
    with pytest.raises(actuators.UnknownActuatorKind) as exc:
        actuators.get("cmg")
    assert isinstance(exc.value, SMMError)
    assert exc.value.available == ["thrusters", "reaction_wheels"]
    assert "thrusters, reaction_wheels" in str(exc.value)
    with pytest.raises(AttributeError, match="no_such_model"):
        _ = actuators.no_such_model


def test_kind_modules_load_on_first_use_only() -> None:
    code = (
        "import json, sys\n"
        "import smm_dynamics.actuators as a\n"
        "mods = lambda: sorted(m for m in sys.modules if m.startswith('smm_dynamics.actuators.'))\n"
        "before = mods()\n"
        "a.ReactionWheelArray\n"
        "wheels = mods()\n"
        "from smm_dynamics.actuators import SchmittTrigger\n"
        "print(json.dumps([before, wheels, mods()]))\n"
    )
    root = str(Path(actuators.__file__).resolve().parents[2])  # this checkout, not an installed copy
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120, env=env)
    before, wheels, trigger = json.loads(out.stdout.strip().splitlines()[-1])
    assert before == []
    assert wheels == ["smm_dynamics.actuators.reaction_wheels"]
    assert trigger == ["smm_dynamics.actuators.reaction_wheels", "smm_dynamics.actuators.schmitt_trigger"]
