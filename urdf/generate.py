"""Regenerate the bundled Titus (1998) URDFs from the parameters of Titus (1998), Tables 1-3 and 10.

Run ``python urdf/generate.py`` from the repository root. The committed URDFs
in ``smm_dynamics/model/bundled/`` (package data) are this script's output; tests check them against the tables again.

Planar models: only the z moments of inertia enter the planar dynamics; the x
and y moments are chosen to make each inertia physically valid in 3-D (a thin
plate for the base, a slender bar for links: I_xx small, I_yy = I_zz).
"""

from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).resolve().parents[1] / "smm_dynamics" / "model" / "bundled"


def inertial(m: float, com: tuple[float, float, float], ixx: float, iyy: float, izz: float) -> str:
    x, y, z = com
    return (
        f'    <inertial>\n      <origin xyz="{x!r} {y!r} {z!r}" rpy="0 0 0"/>\n      <mass value="{m!r}"/>\n'
        f'      <inertia ixx="{ixx!r}" ixy="0" ixz="0" iyy="{iyy!r}" iyz="0" izz="{izz!r}"/>\n    </inertial>\n'
    )


def box_visual(size: tuple[float, float, float], xyz: tuple[float, float, float] = (0, 0, 0)) -> str:
    return (
        f'    <visual>\n      <origin xyz="{xyz[0]!r} {xyz[1]!r} {xyz[2]!r}" rpy="0 0 0"/>\n'
        f'      <geometry><box size="{size[0]!r} {size[1]!r} {size[2]!r}"/></geometry>\n    </visual>\n'
    )


def cyl_visual(length: float, radius: float, xyz: tuple[float, float, float], rpy: tuple[float, float, float]) -> str:
    return (
        f'    <visual>\n      <origin xyz="{xyz[0]!r} {xyz[1]!r} {xyz[2]!r}" rpy="{rpy[0]!r} {rpy[1]!r} {rpy[2]!r}"/>\n'
        f'      <geometry><cylinder length="{length!r}" radius="{radius!r}"/></geometry>\n    </visual>\n'
    )


def link(name: str, body: str = "") -> str:
    return f'  <link name="{name}">\n{body}  </link>\n'


def joint(name: str, jtype: str, parent: str, child: str, xyz, axis=(0, 0, 1), limit=None) -> str:
    s = f'  <joint name="{name}" type="{jtype}">\n    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
    s += f'    <origin xyz="{xyz[0]!r} {xyz[1]!r} {xyz[2]!r}" rpy="0 0 0"/>\n'
    if jtype != "fixed":
        s += f'    <axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>\n'
    if limit is not None:
        s += f'    <limit lower="{limit[0]!r}" upper="{limit[1]!r}" effort="1000" velocity="10"/>\n'
    return s + "  </joint>\n"


PLATE = inertial(100.0, (0, 0, 0), 8.335, 8.335, 16.67) + box_visual((1.0, 1.0, 0.1))


def bar(m: float, length: float, izz: float, com_x: float) -> str:
    return inertial(m, (com_x, 0, 0), 0.01 * izz, izz, izz) + box_visual((length, 0.05, 0.05), (com_x, 0, 0))


def planar_chain(name: str, n: int, length: float, mass: float, izz: float) -> str:
    s = f'<?xml version="1.0"?>\n<robot name="{name}">\n' + link("base", PLATE)
    parent, origin = "base", (0.5, 0.0, 0.0)
    for i in range(1, n + 1):
        s += joint(f"joint{i}", "continuous", parent, f"link{i}", origin)
        s += link(f"link{i}", bar(mass, length, izz, length / 2))
        parent, origin = f"link{i}", (length, 0.0, 0.0)
    s += joint("ee_joint", "fixed", parent, "ee", origin) + link("ee")
    return s + "</robot>\n"


def titus_rp() -> str:
    # The rod (2.0 m, 40 kg) slides through a collar at joint 1; the prismatic
    # coordinate l in [0, 2] m is the distance from joint 1 to the outer tip (the
    # end effector, at the rod frame origin); the rod's CoM is at l - 1.0 m.
    s = '<?xml version="1.0"?>\n<robot name="titus_rp">\n' + link("base", PLATE)
    s += joint("joint1", "continuous", "base", "collar", (0.5, 0.0, 0.0))
    s += link("collar")
    s += joint("joint2", "prismatic", "collar", "rod", (0.0, 0.0, 0.0), axis=(1, 0, 0), limit=(0.0, 2.0))
    s += link("rod", bar(40.0, 2.0, 13.467, -1.0))
    s += joint("ee_joint", "fixed", "rod", "ee", (0.0, 0.0, 0.0)) + link("ee")
    return s + "</robot>\n"


def titus_rrp() -> str:
    # Link 2 carries an extension rod (0.6667 m, 13.33 kg) whose tip, the end
    # effector, is at l in [0.6667, 1.3333] m from joint 2; the rod's CoM is at l - 0.3333 m.
    L, m, izz = 0.6667, 13.33, 0.5383
    s = '<?xml version="1.0"?>\n<robot name="titus_rrp">\n' + link("base", PLATE)
    s += joint("joint1", "continuous", "base", "link1", (0.5, 0.0, 0.0))
    s += link("link1", bar(m, L, izz, L / 2))
    s += joint("joint2", "continuous", "link1", "link2", (L, 0.0, 0.0))
    s += link("link2", bar(m, L, izz, L / 2))
    s += joint("joint3", "prismatic", "link2", "rod", (0.0, 0.0, 0.0), axis=(1, 0, 0), limit=(0.6667, 1.3333))
    s += link("rod", bar(m, L, izz, -0.3333))
    s += joint("ee_joint", "fixed", "rod", "ee", (0.0, 0.0, 0.0)) + link("ee")
    return s + "</robot>\n"


def titus_elbow() -> str:
    # Table 10: 1 m cube base of 1000 kg; link 1 a 0.5 m cylinder along z
    # (0.0785 about its axis, 0.3665 transverse), links 2-3 1 m cylinders along x
    # at the zero configuration (0.1571 about the axis, 2.6965 transverse).
    s = '<?xml version="1.0"?>\n<robot name="titus_elbow">\n'
    s += link("base", inertial(1000.0, (0, 0, 0), 166.67, 166.67, 166.67) + box_visual((1.0, 1.0, 1.0)))
    s += joint("joint1", "continuous", "base", "link1", (0.0, 0.0, 0.5), axis=(0, 0, 1))
    s += link(
        "link1",
        inertial(15.71, (0, 0, 0.25), 0.3665, 0.3665, 0.0785) + cyl_visual(0.5, 0.1, (0, 0, 0.25), (0, 0, 0)),
    )
    s += joint("joint2", "continuous", "link1", "link2", (0.0, 0.0, 0.5), axis=(0, 1, 0))
    cyl_x = (0.0, 1.5707963267948966, 0.0)
    s += link(
        "link2",
        inertial(31.42, (0.5, 0, 0), 0.1571, 2.6965, 2.6965) + cyl_visual(1.0, 0.1, (0.5, 0, 0), cyl_x),
    )
    s += joint("joint3", "continuous", "link2", "link3", (1.0, 0.0, 0.0), axis=(0, 1, 0))
    s += link(
        "link3",
        inertial(31.42, (0.5, 0, 0), 0.1571, 2.6965, 2.6965) + cyl_visual(1.0, 0.1, (0.5, 0, 0), cyl_x),
    )
    s += joint("ee_joint", "fixed", "link3", "ee", (1.0, 0.0, 0.0)) + link("ee")
    return s + "</robot>\n"


def sidecar(root: str, reference: str, description: str, extra: str = "") -> str:
    return (
        f'[model]\nroot = "{root}"\nbase_link = "base"\nee_frame = "ee"\n'
        f'description = "{description}"\nreference = "{reference}"\n{extra}'
    )


MODELS = {
    "titus_rr": (
        planar_chain("titus_rr", 2, 1.0, 20.0, 1.733),
        sidecar("planar", "Titus 1998, Table 1", "planar base with a two-link revolute arm"),
    ),
    "titus_rrr": (
        planar_chain("titus_rrr", 3, 0.6667, 13.33, 0.5383),
        sidecar("planar", "Titus 1998, Table 2", "planar base with a three-link revolute arm"),
    ),
    "titus_rp": (
        titus_rp(),
        sidecar("planar", "Titus 1998, Table 3, Figs. 8-9", "planar base with a revolute-prismatic arm"),
    ),
    "titus_rrp": (
        titus_rrp(),
        sidecar(
            "planar",
            "Titus 1998, Fig. 12 with Table 2 parameters",
            "two revolute links and a prismatic extension",
        ),
    ),
    "titus_elbow": (
        titus_elbow(),
        sidecar(
            "free-flyer",
            "Titus 1998, Table 10, Figs. 43-44, Eq. 271",
            "spatial base with a three-link elbow arm and an orthogonal three-CMG cluster",
            '\n[cmg]\ntype = "orthogonal_triad"\nh = 15.71\n',
        ),
    ),
}

MOUNTED = {
    "ur5_on_satellite": ("ur5", "tool0", "example-robot-data UR5 on a 1 m, 500 kg cube"),
    "panda_on_satellite": ("panda", "panda_hand_tcp", "example-robot-data Panda on a 1 m, 500 kg cube"),
}


def main() -> None:
    for name, (urdf, side) in MODELS.items():
        (HERE / f"{name}.urdf").write_text(urdf)
        (HERE / f"{name}.smm.toml").write_text(side)
    for name, (arm, ee, desc) in MOUNTED.items():
        (HERE / f"{name}.smm.toml").write_text(
            f'[model]\ndescription = "{desc}"\nreference = "smm_dynamics issue 2"\n\n'
            f'[mount]\narm = "{arm}"\nbase_mass = 500.0\nbase_size = 1.0\n'
            f'mount_position = [0.0, 0.0, 0.5]\nmount_rpy = [0.0, 0.0, 0.0]\nee_frame = "{ee}"\n'
        )


if __name__ == "__main__":
    main()
