"""Random serial chains as URDF text, for identity tests on models we did not write by hand."""

from __future__ import annotations

import numpy as np


def _inertia_xml(rng: np.random.Generator, mass: float) -> str:
    # principal moments (b+c, a+c, a+b) with a, b, c > 0 satisfy the triangle inequality
    a, b, c = rng.uniform(0.05, 1.0, 3) * mass * 0.1
    moments = np.array([b + c, a + c, a + b])
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    Q *= np.sign(np.linalg.det(Q))
    I = (Q @ np.diag(moments) @ Q.T).tolist()
    return (
        f'<inertia ixx="{I[0][0]!r}" ixy="{I[0][1]!r}" ixz="{I[0][2]!r}" '
        f'iyy="{I[1][1]!r}" iyz="{I[1][2]!r}" izz="{I[2][2]!r}"/>'
    )


def random_chain_urdf(rng: np.random.Generator, n: int, *, base_mass: float | None = None) -> str:
    """A free-flyer SMM: a random base and ``n`` random revolute/prismatic joints with random mounts."""
    base_mass = float(rng.uniform(50, 500)) if base_mass is None else base_mass
    s = '<robot name="random_chain">\n'
    com = rng.uniform(-0.1, 0.1, 3).tolist()
    s += (
        f'<link name="base"><inertial><origin xyz="{com[0]!r} {com[1]!r} {com[2]!r}" rpy="0.1 -0.2 0.3"/>'
        f'<mass value="{base_mass!r}"/>{_inertia_xml(rng, base_mass)}</inertial></link>\n'
    )
    parent = "base"
    for i in range(n):
        jtype = "prismatic" if rng.uniform() < 0.3 else "revolute"
        xyz = rng.uniform(-0.5, 0.5, 3).tolist()
        rpy = rng.uniform(-np.pi, np.pi, 3).tolist()
        axis = rng.normal(size=3)
        if rng.uniform() < 0.5:
            axis = np.eye(3)[rng.integers(3)]
        axis = (axis / np.linalg.norm(axis)).tolist()
        m = float(rng.uniform(1, 20))
        c = rng.uniform(-0.3, 0.3, 3).tolist()
        s += (
            f'<joint name="j{i}" type="{jtype}"><parent link="{parent}"/><child link="l{i}"/>'
            f'<origin xyz="{xyz[0]!r} {xyz[1]!r} {xyz[2]!r}" rpy="{rpy[0]!r} {rpy[1]!r} {rpy[2]!r}"/>'
            f'<axis xyz="{axis[0]!r} {axis[1]!r} {axis[2]!r}"/>'
            f'<limit lower="-1.5" upper="1.5" effort="10" velocity="1"/></joint>\n'
            f'<link name="l{i}"><inertial><origin xyz="{c[0]!r} {c[1]!r} {c[2]!r}" '
            f'rpy="{rpy[2]!r} {rpy[0]!r} {rpy[1]!r}"/><mass value="{m!r}"/>{_inertia_xml(rng, m)}</inertial></link>\n'
        )
        parent = f"l{i}"
    s += f'<joint name="tool" type="fixed"><parent link="{parent}"/><child link="ee"/>'
    s += '<origin xyz="0.1 0 0"/></joint><link name="ee"/>\n</robot>\n'
    return s
