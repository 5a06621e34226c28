"""Bidirectional path planning of a free-floating SMM (Nakamura and Mukherjee 1991, as Titus 1998, App. D.2).

Planar models (``root = "planar"``), the setting of the document's example (Maneuver Three on
``titus_rr``). States (Eq. 340): ``x = [r_0 (2), phi, theta (n)]``, the base frame origin in world
axes [m], the base angle [rad] and the arm joint angles [rad]. With zero momentum the base
velocity follows from the joint rates (Eqs. 342-343, the base rows of ``M v = 0``), so
``x_dot = G theta_dot`` (Eqs. 344-345), ``G = [R(phi) V_lin; V_ang; I]`` with
``[V_lin; V_ang] = -M_bb^-1 M_bm`` (base twist in base axes per joint rate, Pinocchio's planar
layout; ``R(phi)`` turns the base-axes velocity into world axes: the ``U`` blocks of Eq. 341).

Two copies of the SMM, one started at ``X_0`` and one at ``X_d`` (Eq. 356), are driven by
``u = -K_hat^# dx`` (Eq. 354), ``K_hat = K [G_1, -G_2]`` (Eq. 353), ``dx = x_1 - x_2`` (Eq. 348),
``K = gain * I`` (the document: the identity), ``#`` the Moore-Penrose pseudoinverse. Then
``V = dx^T K dx / 2`` (Eq. 347) obeys ``V_dot = -dx^T K_hat K_hat^# dx <= 0`` (Eq. 355). The plan
ends when ``|dx| <= tol`` at ``t_f`` (Eq. 358); the real trajectory is ``x_1(t)`` then
``x_2(2 t_f - t)`` (Eq. 359).

Readings taken (the text leaves them open):

* the translation: the document keeps ``r_0`` in ``x`` ("we did not eliminate the base
  translation", App. D.2), so ``dx`` and ``K`` include it (``translation=True``, the default);
  ``translation=False`` is Nakamura and Mukherjee's form with ``x = [phi, theta]``. The two give
  different plans (``K_hat`` has 2 + n or 2 (2 + n) rows), contrary to "this does not change the
  results"; both are offered and tested.
* ``r_0`` is not integrated but computed from the holonomic linear-momentum constraint: the
  centre of mass stays at ``com`` [m] (world axes), ``r_0 = com - R(phi) c_B(theta)`` with
  ``c_B`` the centre of mass in base axes. This is the document's argument for the
  translation ("the linear momentum constraint is holonomic"), and no integration drift of the
  centre of mass can occur.
* the integration: the two halves form a plant without Pinocchio model whose vector state is
  ``[phi_1, theta_1, phi_2, theta_2]``, run by the engine's fixed-step RK4
  (:func:`smm_dynamics.sim.engine.run`) with a stop rule at ``|dx| <= tol``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from smm_dynamics.exceptions import InvalidParameter, ShapeError
from smm_dynamics.sim import engine

if TYPE_CHECKING:
    from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = ["BidirectionalPlan", "PlanReference", "Planner", "PlannerSettings"]


@dataclass(frozen=True)
class PlannerSettings:
    """Parameters of the App. D.2 planner.

    Attributes:
        gain: ``K = gain * I`` of Eq. 347 (the document: the identity, 1), > 0. As printed,
            Eq. 354 divides the rates by it (``K_hat^# = [G_1, -G_2]^# / gain``): ``|dx|^2``
            decays as ``exp(-2 t / gain)`` at best.
        translation: Keep ``r_0`` in the state (the document's form, Eq. 340) or not.
        tol: Convergence test ``|dx| <= tol`` of Eq. 358 (mixed units: m and rad), > 0.
        dt: RK4 step of the virtual system [s], > 0.
        max_time: Longest plan half ``t_f`` [s], > 0; a plan not converged by then is returned
            with ``converged = False``.
    """

    gain: float = 1.0
    translation: bool = True
    tol: float = 1e-4
    dt: float = 0.01
    max_time: float = 40.0

    def __post_init__(self) -> None:
        for name in ("gain", "tol", "dt", "max_time"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val) or val <= 0:
                raise InvalidParameter(name, val, "must be a finite number > 0")
        if not isinstance(self.translation, bool):
            raise InvalidParameter("translation", self.translation, "must be true or false")
        if self.dt > self.max_time:
            raise InvalidParameter("dt", self.dt, f"must not exceed max_time = {self.max_time}")


@dataclass(frozen=True)
class BidirectionalPlan:
    """A converged (or abandoned) run of the virtual two-SMM system.

    Attributes:
        t: Samples of the plan half ``[0, t_f]`` [s], (T,).
        z1: ``[phi, theta]`` of the half started at ``X_0`` [rad], (T, 1 + n).
        z2: ``[phi, theta]`` of the half started at ``X_d`` [rad], (T, 1 + n).
        lyapunov: ``V = dx^T K dx / 2`` of Eq. 347 at the samples, (T,).
        sigma_min: Smallest singular value of ``K_hat`` at the samples, (T,).
        converged: ``|dx(t_f)| <= tol``.
        stop_reason: Why the run ended (``None``: ``max_time`` reached).
    """

    t: np.ndarray
    z1: np.ndarray
    z2: np.ndarray
    lyapunov: np.ndarray
    sigma_min: np.ndarray
    converged: bool
    stop_reason: str | None

    @property
    def t_f(self) -> float:
        """Meeting time ``t_f`` of Eq. 358 [s]."""
        return float(self.t[-1])

    def trajectory(self) -> tuple[np.ndarray, np.ndarray]:
        """Eq. 359: ``(t (2T - 1,), z (2T - 1, 1 + n))`` from ``X_0`` at 0 to ``X_d`` at ``2 t_f`` [s, rad]."""
        t = np.concatenate([self.t, 2.0 * self.t_f - self.t[-2::-1]])
        return t, np.concatenate([self.z1, self.z2[-2::-1]])


class _TwoHalves:
    """The virtual system of Eq. 346 as an engine plant (no Pinocchio model, vector state)."""

    model = None

    def __init__(self, planner: Planner) -> None:
        self.planner = planner
        self.nx = 2 * planner.nz

    def rhs(self, t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray, u: Any) -> tuple[np.ndarray, np.ndarray]:
        """``(empty, [G_1 u_1, G_2 u_2][phi, theta rows])`` with ``u`` of Eq. 354."""
        p = self.planner
        z1, z2 = x[: p.nz], x[p.nz :]
        G1, G2 = p.G(z1), p.G(z2)
        u_all = -np.linalg.pinv(p.settings.gain * np.hstack([G1, -G2])) @ (p.state(z1) - p.state(z2))
        n = p.n_arm
        return np.zeros(0), np.concatenate([G1[-p.nz :] @ u_all[:n], G2[-p.nz :] @ u_all[n:]])

    def post_step(self, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """No normalisation (the state is a vector of angles)."""
        return q, v, x


class Planner:
    """The App. D.2 planner on a planar SMM whose centre of mass stays at ``com``.

    Args:
        robot: A planar SpaceManipulator.
        com: Centre of mass of the system, world axes [m], (2,) or (3,) (z ignored).
        settings: :class:`PlannerSettings`.

    Raises:
        InvalidParameter: a spatial model.
        ShapeError: ``com`` not of 2 or 3 coordinates.
    """

    def __init__(self, robot: SpaceManipulator, com: Any, settings: PlannerSettings | None = None) -> None:
        if not robot.planar:
            raise InvalidParameter("robot", robot.name, "the bidirectional planner is implemented for planar models")
        c = np.asarray(com, dtype=float).reshape(-1)
        if c.size not in (2, 3) or not np.all(np.isfinite(c)):
            raise ShapeError("com", "(2,) or (3,) finite", c.shape)
        self.robot = robot
        self.com = c[:2].copy()
        self.settings = settings or PlannerSettings()
        self.n_arm = robot.n_arm
        self.nz = 1 + robot.n_arm
        self.data = robot.create_data()

    def _check_z(self, z: Any, name: str) -> np.ndarray:
        a = np.asarray(z, dtype=float)
        if a.shape != (self.nz,):
            raise ShapeError(name, f"({self.nz},) = [phi, theta]", a.shape)
        if not np.all(np.isfinite(a)):
            raise InvalidParameter(name, a.tolist(), "must be finite")
        return a

    def configuration(self, z: np.ndarray) -> np.ndarray:
        """Pinocchio ``q`` of ``z = [phi, theta]`` with the centre of mass at ``com`` (nq,)."""
        q = self.robot.configuration(base_orientation=float(z[0]), arm=z[1:])
        c = pin.centerOfMass(self.robot.model, self.data, q)
        q[:2] += self.com - c[:2]
        return q

    def state(self, z: np.ndarray) -> np.ndarray:
        """``x`` of Eq. 340: ``[r_0, phi, theta]`` (``translation``) or ``[phi, theta]``."""
        if not self.settings.translation:
            return np.asarray(z, dtype=float)
        return np.concatenate([self.configuration(z)[:2], z])

    def G(self, z: np.ndarray) -> np.ndarray:
        """``G`` of Eq. 345 at ``z``: ``x_dot = G theta_dot``, (len(x), n_arm) [m/rad, -]."""
        q = self.configuration(z)
        M = pin.crba(self.robot.model, self.data, q)
        M = np.triu(M) + np.triu(M, 1).T
        V = -np.linalg.solve(M[:3, :3], M[:3, 3:])  # Eq. 343, base axes
        rows = [V[2:3], np.eye(self.n_arm)]
        if self.settings.translation:
            c, s = q[2], q[3]
            rows.insert(0, np.array([[c, -s], [s, c]]) @ V[:2])
        return np.vstack(rows)

    def lyapunov(self, z1: np.ndarray, z2: np.ndarray) -> float:
        """``V = dx^T K dx / 2`` of Eq. 347."""
        dx = self.state(z1) - self.state(z2)
        return 0.5 * self.settings.gain * float(dx @ dx)

    def plan(self, z_start: Any, z_end: Any) -> BidirectionalPlan:
        """Run the virtual system from ``(X_0, X_d)`` (Eq. 356) until ``|dx| <= tol`` or ``max_time``.

        Args:
            z_start: ``[phi, theta]`` of ``X_0`` [rad], (1 + n,).
            z_end: ``[phi, theta]`` of ``X_d`` [rad], (1 + n,).

        Returns:
            The :class:`BidirectionalPlan`, sampled every step.

        Raises:
            ShapeError: states of the wrong length.
            InvalidParameter: non-finite states.
        """
        a, b = self._check_z(z_start, "z_start"), self._check_z(z_end, "z_end")
        st = self.settings
        nz = self.nz

        def stop(t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray) -> str | None:
            d = float(np.linalg.norm(self.state(x[:nz]) - self.state(x[nz:])))
            return f"converged: |dx| = {d:.3g} <= {st.tol:g} at t = {t:.6g} s" if d <= st.tol else None

        def observe(t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray, u: Any) -> dict[str, Any]:
            z1, z2 = x[:nz], x[nz:]
            K_hat = st.gain * np.hstack([self.G(z1), -self.G(z2)])
            return {"V": self.lyapunov(z1, z2), "sigma": float(np.linalg.svd(K_hat, compute_uv=False)[-1])}

        tr = engine.run(
            _TwoHalves(self),
            None,
            None,
            np.concatenate([a, b]),
            duration=st.max_time,
            dt=st.dt,
            options=engine.RunOptions(observe=observe, stop=stop),
        )
        reason = tr.stop_reason
        return BidirectionalPlan(
            t=tr.t,
            z1=tr.x[:, :nz],
            z2=tr.x[:, nz:],
            lyapunov=np.asarray(tr.outputs["V"]),
            sigma_min=np.asarray(tr.outputs["sigma"]),
            converged=bool(reason is not None and reason.startswith("converged")),
            stop_reason=reason,
        )


class PlanReference:
    """``r_d(t)`` of Eq. 360: the end-effector along the Eq. 359 trajectory, for the RMRC outer loop.

    Piecewise linear between the plan samples (``r_dot_d`` the slope of the segment), held at
    ``X_d``'s end-effector position after ``2 t_f``.

    Args:
        planner: The :class:`Planner` of the plan (its ``configuration`` gives the base position).
        plan: The :class:`BidirectionalPlan`.
    """

    def __init__(self, planner: Planner, plan: BidirectionalPlan) -> None:
        t, z = plan.trajectory()
        robot = planner.robot
        data = robot.create_data()
        r = np.empty((t.size, 2))
        for i, zi in enumerate(z):
            pin.framesForwardKinematics(robot.model, data, planner.configuration(zi))
            r[i] = data.oMf[robot.ee_frame_id].translation[:2]
        self.t, self.z, self.r = t, z, r

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``(r_d (2,), r_dot_d (2,))`` at time ``t`` [s], world axes [m, m/s]."""
        if t >= self.t[-1]:
            return self.r[-1].copy(), np.zeros(2)
        i = int(np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.t.size - 2))
        h = self.t[i + 1] - self.t[i]
        s = (max(t, 0.0) - self.t[i]) / h
        slope = (self.r[i + 1] - self.r[i]) / h
        return self.r[i] + s * (self.r[i + 1] - self.r[i]), slope
