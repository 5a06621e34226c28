"""Device and tracking figures of the Antonello et al. (2019) lemniscate runs (matplotlib, lazily).

``plot_devices(result, directory)`` writes, for a ``Result`` of kind ``"antonello2019"``:

- ``gimbals.png``: gimbal angles [deg] and gimbal rates [deg/s] with the commanded rates dotted
  and the Table 2 limit (25 deg/s) dashed;
- ``wheels.png``: wheel speeds [rpm] and the wheels' and gimbals' shares of the torque on the base,
  ``|D Omega_dot|`` and ``|C gamma_dot|`` [N m] (Eq. 52);
- ``velocity_error.png``: end-effector velocity error ``|v_ee - x_d'|`` [mm/s] (world axes) over
  the joint error ``|theta_d - theta|`` [mrad];
- ``path3d.png``: desired and actual end-effector paths in 3-D (world, [m]) with the base path.

Every file is written atomically through :func:`smm_dynamics._io.save_figure`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from smm_dynamics import _io
from smm_dynamics.exceptions import InvalidParameter

if TYPE_CHECKING:
    from smm_dynamics.result import Result

__all__ = ["plot_devices"]

_NEEDED = ("gamma", "gamma_dot", "gamma_dot_c", "wheel_speed", "wheel_torque", "gimbal_torque",
           "ee_position", "ee_desired", "ee_velocity", "ee_velocity_desired", "joint_error", "q")  # fmt: skip


def _pyplot() -> Any:
    try:
        import matplotlib
    except ImportError as exc:  # pragma: no cover - matplotlib is a declared dependency
        raise ImportError("plots need matplotlib: pip install matplotlib") from exc
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _save(plt: Any, fig: Any, path: Path) -> Path:
    fig.tight_layout()
    out = _io.save_figure(fig, path, dpi=110)
    plt.close(fig)
    return out


def _gimbals(plt: Any, r: Result, d: Path) -> Path:
    t, limit = r.t, np.degrees(float(r.parameters.get("scenario", {}).get("max_gimbal_rate", np.radians(25.0))))
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5.4), sharex=True)
    for i in range(r["gamma"].shape[1]):
        c = f"C{i}"
        a1.plot(t, np.degrees(r["gamma"][:, i]), color=c, label=f"gimbal {i + 1}")
        a2.plot(t, np.degrees(r["gamma_dot"][:, i]), color=c)
        a2.plot(t, np.degrees(r["gamma_dot_c"][:, i]), ":", color=c)
    for s in (-1, 1):
        a2.axhline(s * limit, ls="--", color="0.5", lw=0.8)
    a1.set(ylabel="gimbal angle [deg]", title=r.name)
    a1.legend(fontsize=8)
    a2.set(xlabel="t [s]", ylabel="gimbal rate [deg/s] (dotted: command)")
    return _save(plt, fig, d / "gimbals.png")


def _wheels(plt: Any, r: Result, d: Path) -> Path:
    t = r.t
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5.4), sharex=True)
    a1.plot(t, r["wheel_speed"] * 30 / np.pi, label=[f"wheel {i + 1}" for i in range(r["wheel_speed"].shape[1])])
    a1.set(ylabel="wheel speed [rpm]", title=r.name)
    a1.legend(fontsize=8)
    a2.plot(t, np.linalg.norm(r["gimbal_torque"], axis=1), label="gimbals |C gamma_dot|")
    a2.plot(t, np.linalg.norm(r["wheel_torque"], axis=1), label="wheels |D Omega_dot|")
    a2.set(xlabel="t [s]", ylabel="torque on the base [N m]")
    a2.legend(fontsize=8)
    return _save(plt, fig, d / "wheels.png")


def _velocity_error(plt: Any, r: Result, d: Path) -> Path:
    t = r.t
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5.4), sharex=True)
    a1.plot(t, 1000 * np.linalg.norm(r["ee_velocity"] - r["ee_velocity_desired"], axis=1))
    a1.set(ylabel="EE velocity error [mm/s]", title=r.name)
    a2.plot(t, 1000 * np.linalg.norm(r["joint_error"], axis=1))
    a2.set(xlabel="t [s]", ylabel="joint error |e| [mrad]")
    return _save(plt, fig, d / "velocity_error.png")


def _path3d(plt: Any, r: Result, d: Path) -> Path:
    fig = plt.figure(figsize=(6.5, 5.5))
    ax = fig.add_subplot(projection="3d")
    des, act, base = r["ee_desired"], r["ee_position"], r["q"][:, :3]
    ax.plot(des[:, 0], des[:, 1], des[:, 2], color="C0", label="desired")
    ax.plot(act[:, 0], act[:, 1], act[:, 2], "--", color="0.4", label="actual")
    ax.plot(base[:, 0], base[:, 1], base[:, 2], color="C3", label="base CoM")
    ax.set(xlabel="x [m]", ylabel="y [m]", zlabel="z [m]", title=r.name)
    ax.legend(fontsize=8)
    return _save(plt, fig, d / "path3d.png")


def plot_devices(result: Result, directory: str | os.PathLike[str]) -> list[Path]:
    """Gimbal, wheel, velocity-error and 3-D path figures of an Antonello et al. run as PNG files.

    Args:
        result: A run of an ``antonello2019-lemniscate-*`` scenario (kind ``"antonello2019"``).
        directory: Output directory (created if missing).

    Returns:
        The paths written: ``gimbals.png``, ``wheels.png``, ``velocity_error.png``, ``path3d.png``.

    Raises:
        InvalidParameter: ``result`` is not an Antonello run or lacks one of the recorded arrays.
    """
    if result.kind != "antonello2019":
        raise InvalidParameter("result", result.kind, "plot_devices needs a Result of kind 'antonello2019'")
    missing = [k for k in _NEEDED if k not in result]
    if missing:
        raise InvalidParameter("result", result.name, f"lacks the arrays {', '.join(missing)}")
    plt, d = _pyplot(), Path(directory)
    return [f(plt, result, d) for f in (_gimbals, _wheels, _velocity_error, _path3d)]
