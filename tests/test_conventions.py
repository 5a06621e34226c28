"""Layout converters: Titus 1998 and SPART velocities, mass matrices and accelerations."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_state

import smm_dynamics as smm
from smm_dynamics.conventions import (
    from_layout_acceleration,
    from_layout_velocity,
    layout_mass_matrix,
    pinocchio_mass_matrix,
    to_layout_acceleration,
    to_layout_velocity,
)
from smm_dynamics.exceptions import InvalidParameter
from smm_dynamics.model import load_string

OFFSET_COM = """<robot name="off"><link name="b"><inertial><origin xyz="0.2 -0.1 0.05"/><mass value="50"/>
<inertia ixx="5" iyy="6" izz="7" ixy="0" ixz="0" iyz="0"/></inertial></link>
<joint name="j" type="revolute"><parent link="b"/><child link="c"/><origin xyz="0.5 0 0"/><axis xyz="0 0 1"/>
<limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
<link name="c"><inertial><origin xyz="0.5 0 0"/><mass value="5"/>
<inertia ixx="0.1" iyy="0.4" izz="0.4" ixy="0" ixz="0" iyz="0"/></inertial></link></robot>"""


@pytest.fixture(scope="module")
def offset_robots():
    """Models whose base frame is NOT at the base CoM (Titus 1998 layout then differs from a rotation)."""
    with pytest.warns(UserWarning, match="out of the x-y plane"):  # base CoM 5 cm above the plane
        planar = load_string(OFFSET_COM, ee_frame="c", root="planar")
    return [load_string(OFFSET_COM, ee_frame="c"), planar]


def _robots(models, offset_robots):
    return [models["titus_elbow"], models["titus_rr"], models["ur5_on_satellite"], *offset_robots]


@pytest.mark.parametrize("layout", ["seed", "spart"])
def test_velocity_round_trip_and_energy(models, offset_robots, layout):
    rng = np.random.default_rng(0)
    for robot in _robots(models, offset_robots):
        q, v = random_state(robot, rng)
        u = to_layout_velocity(robot, q, v, layout)
        np.testing.assert_allclose(from_layout_velocity(robot, q, u, layout), v, atol=1e-12)
        M = smm.mass_matrix(robot, q)
        Mu = layout_mass_matrix(robot, q, M, layout)
        assert 0.5 * u @ Mu @ u == pytest.approx(smm.kinetic_energy(robot, q, v), rel=1e-12)
        np.testing.assert_allclose(pinocchio_mass_matrix(robot, q, Mu, layout), M, atol=1e-9)


def test_seed_velocity_is_base_com_velocity_in_world(models, offset_robots):
    """u[:3] is the time derivative of the base CoM position in world axes (finite differences)."""
    rng = np.random.default_rng(1)
    for robot in _robots(models, offset_robots):
        q, v = random_state(robot, rng)
        h = 1e-6

        def base_com(qq, robot=robot):
            R = robot.base_rotation(qq)
            p = np.r_[qq[:2], 0.0] if robot.planar else qq[:3]
            return p + R @ robot.base_inertia.lever

        dc = (base_com(pin.integrate(robot.model, q, v * h)) - base_com(pin.integrate(robot.model, q, -v * h))) / (
            2 * h
        )
        u = to_layout_velocity(robot, q, v, "seed")
        if robot.planar:
            np.testing.assert_allclose(u[:2], dc[:2], atol=1e-7)
            assert u[2] == pytest.approx(v[2])
        else:
            np.testing.assert_allclose(u[:3], dc, atol=1e-7)
            np.testing.assert_allclose(u[3:6], v[3:6])  # base axes angular velocity unchanged


def test_spart_layout_order(models, offset_robots):
    rng = np.random.default_rng(2)
    for robot in (models["titus_elbow"], offset_robots[0]):
        q, v = random_state(robot, rng)
        u = to_layout_velocity(robot, q, v, "spart")
        c = robot.base_inertia.lever  # SPART's u0 is the velocity of the base CoM
        np.testing.assert_allclose(u[:3], v[3:6])
        np.testing.assert_allclose(u[3:6], robot.base_rotation(q) @ (v[:3] + np.cross(v[3:6], c)))
        np.testing.assert_allclose(u[6:], v[6:])


@pytest.mark.parametrize("layout", ["seed", "spart"])
def test_acceleration_conversion_by_finite_differences(models, offset_robots, layout):
    rng = np.random.default_rng(3)
    for robot in _robots(models, offset_robots):
        q, v = random_state(robot, rng)
        a = rng.normal(size=robot.nv)
        h = 1e-5

        def u_at(s, robot=robot, q=q, v=v, a=a):
            qs = pin.integrate(robot.model, q, v * s + 0.5 * a * s * s)
            return to_layout_velocity(robot, qs, v + a * s, layout)

        udot_fd = (u_at(h) - u_at(-h)) / (2 * h)
        udot = to_layout_acceleration(robot, q, v, a, layout)
        np.testing.assert_allclose(udot, udot_fd, atol=1e-6)
        np.testing.assert_allclose(from_layout_acceleration(robot, q, v, udot, layout), a, atol=1e-10)


def test_unknown_layout(models):
    robot = models["titus_rr"]
    with pytest.raises(InvalidParameter, match="layout"):
        to_layout_velocity(robot, robot.neutral(), np.zeros(robot.nv), "spacedyn")


def test_converters_take_batches(models):
    robot = models["titus_elbow"]
    rng = np.random.default_rng(5)
    states = [random_state(robot, rng) for _ in range(3)]
    Q = np.stack([s[0] for s in states])
    V = np.stack([s[1] for s in states])
    U = to_layout_velocity(robot, Q, V, "spart")
    np.testing.assert_allclose(U[1], to_layout_velocity(robot, Q[1], V[1], "spart"))
    np.testing.assert_allclose(from_layout_velocity(robot, Q, U, layout="spart"), V, atol=1e-12)
    M = smm.mass_matrix(robot, Q)
    np.testing.assert_allclose(layout_mass_matrix(robot, Q, M)[2], layout_mass_matrix(robot, Q[2], M[2]))


def test_converters_on_empty_batches(models):
    robot = models["titus_elbow"]
    Q, V = np.zeros((0, robot.nq)), np.zeros((0, robot.nv))
    assert to_layout_velocity(robot, Q, V).shape == (0, robot.nv)
    assert layout_mass_matrix(robot, Q, np.zeros((0, robot.nv, robot.nv))).shape == (0, robot.nv, robot.nv)
    assert to_layout_acceleration(robot, Q, V, V, "spart").shape == (0, robot.nv)
