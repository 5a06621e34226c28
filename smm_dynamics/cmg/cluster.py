"""Single-gimbal control-moment-gyro (SGCMG) cluster geometry.

Conventions (all vectors in base axes):

* Gimbal ``i`` has a fixed unit gimbal axis ``g_i`` and a unit spin axis ``s_i(gamma_i)`` that
  rotates about ``g_i`` by the gimbal angle ``gamma_i`` [rad] (right-hand rule):
  ``s_i(gamma) = s_i(0) cos(gamma) + t_i(0) sin(gamma)`` with the torque (output) axis
  ``t_i = g_i x s_i`` (Valk et al. 2018, Eqs. 1-2, where ``h_hat = s``, ``f_hat = t``, ``g_hat = g``).
* Rotor ``i`` carries the angular momentum ``h_i s_i`` [N m s] (``h_i > 0``).
* Cluster momentum ``momentum(gamma) = sum_i h_i s_i(gamma)`` (Titus 1998, Eq. 263) and its Jacobian
  ``jacobian(gamma) = d momentum / d gamma = [h_1 t_1, ..., h_n t_n]`` (Titus 1998, Eq. 265; equals
  ``mu F`` of Valk et al. 2018, Eq. 13 for identical rotors).

Sign convention of steering references (used by every law in :mod:`smm_dynamics.cmg.steering`):
``tau_ref`` is the *gyroscopic moment acting on the array*, i.e. the rate of change of the cluster
momentum relative to the base, ``tau = jacobian(gamma) @ gamma_dot`` [N m], base axes. It is
``tau`` of Valk et al. 2018, Eqs. 13-15 (``tau_ref = M_int,ref - M_d``, with ``M_int`` the moment acting on
the array). The torque the cluster exerts on the base is the opposite, ``-tau`` (less the
``omega x h`` term, see :meth:`Cluster.wrench_on_base`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from smm_dynamics._checks import finite_array
from smm_dynamics.cmg.geometry import (
    CLUSTER_TYPES,
    UNIT_TOL,
    as_float_array,
    orthogonal_triad_geometry,
    parallel_geometry,
    pyramid_geometry,
    unit_orthogonal_to,
)
from smm_dynamics.exceptions import InvalidCluster, InvalidParameter, ShapeError

__all__ = ["CLUSTER_TYPES", "Cluster"]


def _cos_sin(g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``cos(gamma)``, ``sin(gamma)`` shaped to scale the columns of ``(3, n)`` axes (or a batch)."""
    c, s = np.cos(g), np.sin(g)
    if g.ndim == 2:
        return c[:, None, :], s[:, None, :]
    return c, s


class Cluster:
    """A cluster of ``n`` single-gimbal CMGs with constant rotor momenta.

    The object is immutable: its arrays are read-only.

    Args:
        gimbal_axes: Unit gimbal axes ``g_i`` as columns, base axes, shape ``(3, n)``.
        spin_axes0: Unit spin axes ``s_i`` at zero gimbal angle, base axes, shape ``(3, n)``; each
            column orthogonal to the corresponding gimbal axis.
        h: Rotor angular momentum magnitude [N m s], positive; a scalar or shape ``(n,)``.
        position: Optional location of the cluster in the base frame [m], shape ``(3,)``;
            informational only (a pure moment source does not depend on it).
        kind: Name of the constructor that built it (``"custom"`` for a direct call).

    Raises:
        InvalidCluster: axes not of shape ``(3, n)``, not unit, not orthogonal, non-finite, or a
            non-positive rotor momentum.
    """

    __slots__ = (
        "_F0",
        "_G",
        "_H0",
        "_h",
        "_kind",
        "_m",
        "_mu",
        "_n",
        "_output_basis",
        "_params",
        "_position",
        "_uniform",
    )

    def __init__(
        self,
        gimbal_axes: np.ndarray,
        spin_axes0: np.ndarray,
        h: float | Sequence[float] | np.ndarray,
        *,
        position: Sequence[float] | np.ndarray | None = None,
        kind: str = "custom",
        _params: Mapping[str, Any] | None = None,
    ) -> None:
        G = as_float_array(gimbal_axes, "gimbal_axes")
        H0 = as_float_array(spin_axes0, "spin_axes0")
        if G.ndim != 2 or G.shape[0] != 3 or G.shape[1] < 1:
            raise InvalidCluster(f"key 'gimbal_axes': expected shape (3, n) with n >= 1, got {G.shape}")
        n = G.shape[1]
        if H0.shape != (3, n):
            raise InvalidCluster(f"key 'spin_axes0': expected shape (3, {n}) like gimbal_axes, got {H0.shape}")
        for name, A in (("gimbal_axes", G), ("spin_axes0", H0)):
            norms = np.linalg.norm(A, axis=0)
            bad = np.flatnonzero(np.abs(norms - 1.0) > UNIT_TOL)
            if bad.size:
                raise InvalidCluster(
                    f"key {name!r}: column {int(bad[0])} is not a unit vector (norm {norms[bad[0]]:.9g})"
                )
        dots = np.einsum("ij,ij->j", G, H0)
        bad = np.flatnonzero(np.abs(dots) > UNIT_TOL)
        if bad.size:
            raise InvalidCluster(
                f"keys 'gimbal_axes'/'spin_axes0': column {int(bad[0])} not orthogonal (dot product {dots[bad[0]]:.3e})"
            )
        hv = as_float_array(h, "h")
        if hv.ndim == 0:
            hv = np.full(n, float(hv))
        if hv.shape != (n,):
            raise InvalidCluster(f"key 'h': expected a scalar or shape ({n},), got {hv.shape}")
        if np.any(hv <= 0.0):
            raise InvalidCluster(f"key 'h': rotor momenta must be > 0 N m s, got {hv.tolist()}")
        pos = None
        if position is not None:
            pos = as_float_array(position, "position")
            if pos.shape != (3,):
                raise InvalidCluster(f"key 'position': expected shape (3,), got {pos.shape}")
            pos.setflags(write=False)

        G = np.ascontiguousarray(G)
        H0 = np.ascontiguousarray(H0)
        F0 = np.ascontiguousarray(np.cross(G.T, H0.T).T)
        for A in (G, H0, F0, hv):
            A.setflags(write=False)
        self._G, self._H0, self._F0, self._h = G, H0, F0, hv
        self._mu = float(np.mean(hv))
        self._uniform = bool(np.all(hv == hv[0]))
        self._n = n
        self._position = pos
        self._kind = str(kind)
        self._params = dict(_params or {})
        # Output space: a plane when all gimbal axes are (anti)parallel (Valk et al. 2018, Sec. II.A,
        # collinear configurations; Berry et al. 2016), else all of R^3.
        if np.all(np.abs(np.abs(G.T @ G[:, 0]) - 1.0) < UNIT_TOL):
            a = G[:, 0]
            e1 = unit_orthogonal_to(a)
            basis = np.column_stack([e1, np.cross(a, e1)])
            self._m = 2
        else:
            basis = np.eye(3)
            self._m = 3
        basis.setflags(write=False)
        self._output_basis = basis

    # ------------------------------------------------------------------ constructors

    @classmethod
    def pyramid(cls, n: int = 4, skew: float = math.acos(0.6), h: float | Sequence[float] = 1.0) -> Cluster:
        """Pyramid cluster of Valk et al. 2018, Eqs. 54-55.

        Gimbal ``i`` (0-based) sits at azimuth ``a_i = 2 pi i / n`` about base z with
        ``g_i = (sin(skew) cos a_i, sin(skew) sin a_i, cos(skew))`` and
        ``s_i(0) = (-sin a_i, cos a_i, 0)``. For ``n = 4`` these are exactly the columns of
        Eq. 54 (``G``) and Eq. 55 (``H(0)``).

        Args:
            n: Number of gimbals, ``n >= 3``.
            skew: Skew angle beta between each gimbal axis and base z [rad], in ``(0, pi/2]``.
            h: Rotor momentum [N m s], scalar or ``(n,)``.
        """
        G, H0, params = pyramid_geometry(n, skew)
        return cls(G, H0, h, kind="pyramid", _params=params)

    @classmethod
    def orthogonal_triad(cls, h: float | Sequence[float] = 1.0) -> Cluster:
        """Orthogonally mounted three-CMG cluster of Titus 1998, Eqs. 271-272.

        ``momentum = h (cos g1 + sin g3, sin g1 + cos g2, cos g3 + sin g2)``: gimbal axes z, x, y
        and zero-angle spin axes x, y, z, so that the Jacobian is Eq. 272.

        Args:
            h: Rotor momentum ``h_r`` [N m s], scalar or ``(3,)``.
        """
        G, H0, params = orthogonal_triad_geometry()
        return cls(G, H0, h, kind="orthogonal_triad", _params=params)

    @classmethod
    def parallel(
        cls,
        n: int = 2,
        h: float | Sequence[float] = 1.0,
        axis: Sequence[float] | np.ndarray = (0.0, 0.0, 1.0),
    ) -> Cluster:
        """``n`` CMGs with a common gimbal axis (Berry et al. 2016: collinear/parallel array).

        The rotor momenta move in the plane normal to ``axis``. At zero gimbal angle every spin
        axis points along the same in-plane unit vector ``e1`` (base x projected onto the plane;
        base y if ``axis`` is along x), so ``gamma_i`` is the angle of rotor ``i`` from ``e1``
        about ``axis``: for ``axis = z``, ``s_i = (cos gamma_i, sin gamma_i, 0)``.

        Args:
            n: Number of gimbals, ``n >= 1``.
            h: Rotor momentum [N m s], scalar or ``(n,)``.
            axis: Common gimbal axis, base axes, shape ``(3,)``; a non-unit vector is normalised
                with a warning that names the change.
        """
        G, H0, params = parallel_geometry(n, axis)
        return cls(G, H0, h, kind="parallel", _params=params)

    # ------------------------------------------------------------------ spec (TOML sidecar)

    @classmethod
    def from_spec(cls, spec: Mapping[str, Any]) -> Cluster:
        """Build a cluster from the ``[cmg]`` table of a ``NAME.smm.toml`` sidecar.

        See :func:`smm_dynamics.cmg.spec.cluster_from_spec` for the keys; a table with
        ``wheel_speed`` and ``wheel_inertia`` gives a :class:`~smm_dynamics.cmg.vscmg.VSCMGCluster`.

        Raises:
            InvalidCluster: unknown type or key, missing key, or invalid value; the message names
                the key.
        """
        from smm_dynamics.cmg.spec import cluster_from_spec

        return cluster_from_spec(spec)

    def to_spec(self) -> dict[str, Any]:
        """The ``[cmg]`` sidecar table describing this cluster (inverse of :meth:`from_spec`).

        Values are plain Python floats, ints, strings and lists, ready for a TOML writer.
        """
        from smm_dynamics.cmg.spec import cluster_to_spec

        return cluster_to_spec(self)

    # ------------------------------------------------------------------ properties

    @property
    def n(self) -> int:
        """Number of gimbals."""
        return self._n

    @property
    def m(self) -> int:
        """Dimension of the output-moment space: 2 for a common gimbal axis, else 3."""
        return self._m

    @property
    def output_basis(self) -> np.ndarray:
        """Orthonormal basis of the output-moment space, base axes, shape ``(3, m)``.

        The identity for ``m = 3``; for a parallel array the two in-plane directions
        ``(e1, axis x e1)``.
        """
        return self._output_basis

    @property
    def gimbal_axes(self) -> np.ndarray:
        """Unit gimbal axes, base axes, shape ``(3, n)`` (``G`` of Valk et al. 2018, Eq. 4)."""
        return self._G

    @property
    def spin_axes0(self) -> np.ndarray:
        """Unit spin axes at zero gimbal angle, base axes, shape ``(3, n)``."""
        return self._H0

    @property
    def torque_axes0(self) -> np.ndarray:
        """Unit torque axes ``g x s`` at zero gimbal angle, base axes, shape ``(3, n)``."""
        return self._F0

    @property
    def h(self) -> np.ndarray:
        """Rotor momentum magnitudes [N m s], shape ``(n,)``."""
        return self._h

    @property
    def h_nominal(self) -> float:
        """Mean rotor momentum ``mu`` [N m s]; the scale that normalises ``J`` into ``F``."""
        return self._mu

    @property
    def uniform_h(self) -> bool:
        """True when every rotor has the same momentum (then ``J = mu F`` exactly)."""
        return self._uniform

    @property
    def position(self) -> np.ndarray | None:
        """Cluster location in the base frame [m], shape ``(3,)``, or None (informational)."""
        return self._position

    @property
    def kind(self) -> str:
        """``"pyramid"``, ``"orthogonal_triad"``, ``"parallel"`` or ``"custom"``."""
        return self._kind

    def __repr__(self) -> str:
        return f"Cluster(kind={self._kind!r}, n={self._n}, h={self._h.tolist()})"

    @property
    def geometry_parameters(self) -> dict[str, Any]:
        """Parameters of the constructor that built the geometry (``n``, ``skew``, ``axis``), a copy."""
        return dict(self._params)

    def __eq__(self, other: object) -> bool:
        # Same class only: a VSCMGCluster is never equal to a constant-speed Cluster.
        if not isinstance(other, Cluster) or type(other) is not type(self):
            return NotImplemented
        return (
            self._n == other._n
            and np.array_equal(self._G, other._G)
            and np.array_equal(self._H0, other._H0)
            and np.array_equal(self._h, other._h)
            and self._same_extra(other)
        )

    def _same_extra(self, other: Cluster) -> bool:
        """Equality of what a subclass adds (nothing here)."""
        return True

    __hash__ = None  # type: ignore[assignment]

    # ------------------------------------------------------------------ kinematics

    def check_angles(self, gamma: npt.ArrayLike, name: str = "gamma") -> np.ndarray:
        """Validate gimbal angles: finite, shape ``(n,)`` or ``(N, n)``; returned as float array.

        Raises:
            ShapeError: wrong shape.
            InvalidParameter: non-finite entries.
        """
        g = np.asarray(gamma, dtype=float)
        if g.ndim not in (1, 2) or g.shape[-1] != self._n:
            raise ShapeError(name, f"({self._n},) or (N, {self._n})", g.shape)
        if not math.isfinite(g.sum()) and not np.all(np.isfinite(g)):  # cheap test first
            raise InvalidParameter(name, g, "must be finite")
        return g

    def spin_axes(self, gamma: np.ndarray) -> np.ndarray:
        """Unit spin axes ``s_i(gamma_i)`` (``H`` of Valk et al. 2018, Eq. 5), base axes.

        Args:
            gamma: Gimbal angles [rad], shape ``(n,)`` or ``(N, n)``.

        Returns:
            Shape ``(3, n)``, or ``(N, 3, n)`` for a batch.
        """
        c, s = _cos_sin(self.check_angles(gamma))
        return self._H0 * c + self._F0 * s

    def torque_axes(self, gamma: np.ndarray) -> np.ndarray:
        """Unit torque axes ``t_i = g_i x s_i(gamma_i)`` (``F`` of Valk et al. 2018, Eq. 3), base axes.

        ``d s_i / d gamma_i = t_i``, so ``d momentum / d gamma_i = h_i t_i``.

        Args:
            gamma: Gimbal angles [rad], shape ``(n,)`` or ``(N, n)``.

        Returns:
            Shape ``(3, n)``, or ``(N, 3, n)`` for a batch.
        """
        c, s = _cos_sin(self.check_angles(gamma))
        return self._F0 * c - self._H0 * s

    def momentum(self, gamma: np.ndarray) -> np.ndarray:
        """Cluster angular momentum ``sum_i h_i s_i`` [N m s], base axes (Titus 1998, Eq. 263).

        Args:
            gamma: Gimbal angles [rad], shape ``(n,)`` or ``(N, n)``.

        Returns:
            Shape ``(3,)``, or ``(N, 3)``.
        """
        return self.spin_axes(gamma) @ self._h

    def device_momentum(
        self, gamma: np.ndarray, gamma_dot: np.ndarray | None = None, wheel_speed: np.ndarray | None = None
    ) -> np.ndarray:
        """Momentum of the rotors relative to the base, ``sum_i h_i s_i`` [N m s], base axes.

        The signature of :meth:`VSCMGCluster.device_momentum`; a constant-speed cluster has no
        gimbal inertia (Titus 1998, Eq. 263) and fixed rotor momenta ``h``.

        Args:
            gamma: Gimbal angles [rad], shape ``(n,)`` or ``(N, n)``.
            gamma_dot: Gimbal rates [rad/s] (checked, no contribution), same shape, or None.
            wheel_speed: Must be None: the rotor momenta of a constant-speed cluster are ``h``.

        Returns:
            Shape ``(3,)``, or ``(N, 3)``.

        Raises:
            InvalidParameter: ``wheel_speed`` given.
        """
        if wheel_speed is not None:
            raise InvalidParameter("wheel_speed", "given", "a constant-speed Cluster has fixed rotor momenta h")
        if gamma_dot is not None:
            self.check_angles(gamma_dot, "gamma_dot")
        return self.momentum(gamma)

    def jacobian(self, gamma: np.ndarray) -> np.ndarray:
        """``d momentum / d gamma = [h_1 t_1 ... h_n t_n]`` [N m s / rad], base axes.

        Titus 1998, Eq. 265 (``D``); ``mu F`` of Valk et al. 2018 for identical rotors.

        Args:
            gamma: Gimbal angles [rad], shape ``(n,)`` or ``(N, n)``.

        Returns:
            Shape ``(3, n)``, or ``(N, 3, n)``.
        """
        return self.torque_axes(gamma) * self._h

    def wrench_on_base(self, gamma: np.ndarray, gamma_dot: np.ndarray, omega_B: np.ndarray) -> np.ndarray:
        """Effective torque of the cluster on the base, Titus 1998, Eq. 254.

        ``tau_tilde = -J(gamma) gamma_dot - omega_B x h_cmg(gamma)`` [N m], base axes. Derivation:
        with zero external torque the total momentum ``h = h_SMM + h_cmg`` is inertially
        constant; its inertial derivative in base axes is
        ``dh_SMM/dt|_B + omega x h_SMM + dh_cmg/dt|_B + omega x h_cmg = 0``, so the base-plus-arm
        system feels ``tau_tilde = -(dh_cmg/dt|_B + omega x h_cmg)`` on the right-hand side of its
        angular equations (Titus 1998, Eq. 253), with ``dh_cmg/dt|_B = J gamma_dot`` (Eq. 264).
        Gimbal-frame and transverse rotor inertia are neglected (the simplified model of Titus 1998
        Eq. 263). With ``omega_B = 0`` this is ``-tau`` of the steering convention.

        Args:
            gamma: Gimbal angles [rad], shape ``(n,)`` or ``(N, n)``.
            gamma_dot: Gimbal rates [rad/s], same shape as ``gamma``.
            omega_B: Angular velocity of the base w.r.t. the inertial frame, base axes [rad/s],
                shape ``(3,)`` or ``(N, 3)``.

        Returns:
            Torque on the base [N m], base axes, shape ``(3,)`` or ``(N, 3)``.
        """
        g = self.check_angles(gamma)
        gd = self.check_angles(gamma_dot, "gamma_dot")
        if gd.shape != g.shape:
            raise ShapeError("gamma_dot", str(g.shape), gd.shape)
        w = finite_array("omega_B", omega_B, (*g.shape[:-1], 3))
        c, s = _cos_sin(g)
        S = self._H0 * c + self._F0 * s
        T = self._F0 * c - self._H0 * s
        hdot = np.einsum("...ij,...j->...i", T, self._h * gd)
        hc = S @ self._h
        if g.ndim == 1:  # np.cross costs ~10 us on single 3-vectors; this path is hot in simulators
            w0, w1, w2 = w.tolist()
            h0, h1, h2 = hc.tolist()
            return -hdot - np.array([w1 * h2 - w2 * h1, w2 * h0 - w0 * h2, w0 * h1 - w1 * h0])
        return -hdot - np.cross(w, hc)

    def reference_from_base_torque(
        self, gamma: np.ndarray, torque_on_base: np.ndarray, omega_B: np.ndarray
    ) -> np.ndarray:
        """Steering reference ``tau_ref`` that realises a desired effective torque on the base.

        Inverts Eq. 254 of Titus 1998 for ``J gamma_dot`` (the step behind Eq. 270):
        ``tau_ref = -torque_on_base - omega_B x h_cmg(gamma)``.

        Args:
            gamma: Gimbal angles [rad], shape ``(n,)``.
            torque_on_base: Desired ``tau_tilde`` on the base [N m], base axes, shape ``(3,)``.
            omega_B: Base angular velocity w.r.t. inertial, base axes [rad/s], shape ``(3,)``.

        Returns:
            ``tau_ref`` [N m], base axes, shape ``(3,)``.
        """
        tb = finite_array("torque_on_base", torque_on_base, (3,))
        w = finite_array("omega_B", omega_B, (3,))
        return -tb - np.cross(w, self.momentum(gamma))
