"""Shared fixtures: bundled models (loaded once) and seeded random states."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

import smm_dynamics as smm


@pytest.fixture(scope="session")
def models() -> dict[str, smm.SpaceManipulator]:
    return {name: smm.load(name) for name in smm.models.names()}


def random_quaternion(rng: np.random.Generator) -> np.ndarray:
    x = rng.normal(size=4)
    return x / np.linalg.norm(x)


def random_state(robot, rng: np.random.Generator, scale: float = 1.0):
    """A random configuration (non-identity base pose, arm within limits) and velocity."""
    lo, hi = robot.joint_limits
    lo = np.where(np.isfinite(lo), lo, -np.pi)
    hi = np.where(np.isfinite(hi), hi, np.pi)
    arm = rng.uniform(lo, hi)
    if robot.planar:
        q = robot.configuration(rng.normal(size=2), rng.uniform(-np.pi, np.pi), arm)
    else:
        q = robot.configuration(rng.normal(size=3), random_quaternion(rng), arm)
    v = scale * rng.normal(size=robot.nv)
    return q, v
