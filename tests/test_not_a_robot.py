"""Passing ``robot.model`` (a ``pin.Model``) or another object where a robot is expected: a named error."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import smm_dynamics as smm
from smm_dynamics import jacobians
from smm_dynamics.dynamics import base_wrench_forces
from smm_dynamics.exceptions import InputError, NotASpaceManipulator
from smm_dynamics.model.space_manipulator import SpaceManipulator, as_robot
from smm_dynamics.momentum import ee_position


@pytest.fixture(scope="module")
def robot():
    return smm.load("titus_rr")


def _calls(r):
    q, v, th = r.neutral(), np.zeros(r.nv), np.zeros(r.n_arm)
    return {
        "smm.mass_matrix": lambda x: smm.mass_matrix(x, q),
        "smm.nonlinear_effects": lambda x: smm.nonlinear_effects(x, q, v),
        "smm.forward_dynamics": lambda x: smm.forward_dynamics(x, q, v, v),
        "smm.inverse_dynamics": lambda x: smm.inverse_dynamics(x, q, v, v),
        "smm.kinetic_energy": lambda x: smm.kinetic_energy(x, q, v),
        "smm_dynamics.dynamics.base_wrench_forces": lambda x: base_wrench_forces(x, np.zeros(6)),
        "smm.momentum": lambda x: smm.momentum(x, q, v),
        "smm.com": lambda x: smm.com(x, q),
        "smm.ee_pose": lambda x: smm.ee_pose(x, q),
        "smm_dynamics.momentum.ee_position": lambda x: ee_position(x, q),
        "smm.free_floating_velocity": lambda x: smm.free_floating_velocity(x, q, th),
        "smm.generalized_jacobian": lambda x: smm.generalized_jacobian(x, q),
        "smm.attitude_controlled_jacobian": lambda x: smm.attitude_controlled_jacobian(x, q),
        "smm.base_controlled_jacobian": lambda x: smm.base_controlled_jacobian(x, q),
        "smm.reduced_dynamics": lambda x: smm.reduced_dynamics(x, q, th),
        "smm.jacobians.attitude_controlled_reduced_dynamics": lambda x: jacobians.attitude_controlled_reduced_dynamics(
            x, q, th
        ),
        "smm.jacobians.task_rows": lambda x: jacobians.task_rows(x, "position"),
        "smm.jacobians.task_priority": lambda x: jacobians.task_priority(x, q),
        "smm.jacobians.task_priority_normaliser": lambda x: jacobians.task_priority_normaliser(x),
    }


@pytest.mark.parametrize("bad", ["model", "name", "none"])
def test_every_entry_point_names_the_missing_robot(robot, bad):
    obj = {"model": robot.model, "name": "titus_rr", "none": None}[bad]
    calls = _calls(robot)
    for where, call in calls.items():
        with pytest.raises(NotASpaceManipulator) as info:
            call(obj)
        msg = str(info.value)
        assert msg.startswith(f"{where}: expected a SpaceManipulator"), msg
        assert "smm.load(" in msg and info.value.where == where
        assert ("not robot.model" in msg) == (bad == "model")
        assert isinstance(info.value, InputError)
    # the same calls with the robot give numbers: the guard costs nothing on the normal path
    np.testing.assert_array_equal(calls["smm.mass_matrix"](robot), smm.mass_matrix(robot, robot.neutral()))


def test_as_robot_accepts_subclasses_and_replaced_copies(robot):
    class Tagged(SpaceManipulator):
        pass

    fields = {f.name: getattr(robot, f.name) for f in dataclasses.fields(robot) if f.init}
    tagged = Tagged(**fields)
    assert as_robot(tagged, "x") is tagged
    q = robot.neutral()
    np.testing.assert_array_equal(smm.mass_matrix(tagged, q), smm.mass_matrix(robot, q))
    copy = dataclasses.replace(robot, name="copy")
    assert as_robot(copy, "x") is copy
    with pytest.raises(NotASpaceManipulator, match=r"^f: expected a SpaceManipulator, got pinocchio\."):
        as_robot(robot.model, "f")


def test_viewer_entry_points_name_the_missing_robot(robot):
    pytest.importorskip("meshcat")
    from smm_dynamics.viz import scene
    from smm_dynamics.viz.meshcat_view import animate, show, visual_model

    for where, call in {
        "smm.viz.scene": lambda x: scene(x),
        "visual_model": lambda x: visual_model(x),
        "show": lambda x: show(None, x, robot.neutral()),
        "animate": lambda x: animate(None, x, [0.0], [robot.neutral()]),
    }.items():
        with pytest.raises(NotASpaceManipulator, match=f"^{where}: .*not robot.model"):
            call(robot.model)
