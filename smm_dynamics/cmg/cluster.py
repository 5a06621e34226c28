"""Single-gimbal control-moment-gyro (SGCMG) cluster geometry.

Conventions (all vectors in base axes):

* Gimbal ``i`` has a fixed unit gimbal axis ``g_i`` and a unit spin axis ``s_i(gamma_i)`` that
  rotates about ``g_i`` by the gimbal angle ``gamma_i`` [rad] (right-hand rule):
  ``s_i(gamma) = s_i(0) cos(gamma) + t_i(0) sin(gamma)`` with the torque (output) axis
  ``t_i = g_i x s_i`` (seed 000 Eqs. 1-2, where ``h_hat = s``, ``f_hat = t``, ``g_hat = g``).
* Rotor ``i`` carries the angular momentum ``h_i s_i`` [N m s] (``h_i > 0``).
* Cluster momentum ``momentum(gamma) = sum_i h_i s_i(gamma)`` (seed 002 Eq. 263) and its Jacobian
  ``jacobian(gamma) = d momentum / d gamma = [h_1 t_1, ..., h_n t_n]`` (seed 002 Eq. 265; equals
  ``mu F`` of seed 000 Eq. 13 for identical rotors).

Sign convention of steering references (used by every law in :mod:`smm_dynamics.cmg.steering`):
``tau_ref`` is the *gyroscopic moment acting on the array*, i.e. the rate of change of the cluster
momentum relative to the base, ``tau = jacobian(gamma) @ gamma_dot`` [N m], base axes. It is
``tau`` of seed 000 Eqs. 13-15 (``tau_ref = M_int,ref - M_d``, with ``M_int`` the moment acting on
the array). The torque the cluster exerts on the base is the opposite, ``-tau`` (less the
``omega x h`` term, see :meth:`Cluster.wrench_on_base`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from smm_dynamics.exceptions import InvalidCluster, ShapeError

__all__ = ["CLUSTER_TYPES", "Cluster"]

#: Values accepted by the ``type`` key of the ``[cmg]`` sidecar table.
CLUSTER_TYPES = ("pyramid", "orthogonal_triad", "parallel", "custom")

_UNIT_TOL = 1e-6


def _unit_orthogonal_to(axis: np.ndarray) -> np.ndarray:
    """A deterministic unit vector orthogonal to the unit vector ``axis``.

    The base x axis projected onto the plane normal to ``axis``; the base y axis instead when
    ``axis`` is (nearly) along x.
    """
    for ref in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])):
        v = ref - axis * float(axis @ ref)
        nv = float(np.linalg.norm(v))
        if nv > 1e-3:
            return v / nv
    raise AssertionError("unreachable: x and y cannot both be parallel to a unit vector")


def _as_float_array(value: Any, key: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidCluster(f"key {key!r}: not numeric ({value!r})") from exc
    if not np.all(np.isfinite(arr)):
        raise InvalidCluster(f"key {key!r}: non-finite value {value!r}")
    return arr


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
        G = _as_float_array(gimbal_axes, "gimbal_axes")
        H0 = _as_float_array(spin_axes0, "spin_axes0")
        if G.ndim != 2 or G.shape[0] != 3 or G.shape[1] < 1:
            raise InvalidCluster(f"key 'gimbal_axes': expected shape (3, n) with n >= 1, got {G.shape}")
        n = G.shape[1]
        if H0.shape != (3, n):
            raise InvalidCluster(f"key 'spin_axes0': expected shape (3, {n}) like gimbal_axes, got {H0.shape}")
        for name, A in (("gimbal_axes", G), ("spin_axes0", H0)):
            norms = np.linalg.norm(A, axis=0)
            bad = np.flatnonzero(np.abs(norms - 1.0) > _UNIT_TOL)
            if bad.size:
                raise InvalidCluster(
                    f"key {name!r}: column {int(bad[0])} is not a unit vector (norm {norms[bad[0]]:.9g})"
                )
        dots = np.einsum("ij,ij->j", G, H0)
        bad = np.flatnonzero(np.abs(dots) > _UNIT_TOL)
        if bad.size:
            raise InvalidCluster(
                f"keys 'gimbal_axes'/'spin_axes0': column {int(bad[0])} not orthogonal (dot product {dots[bad[0]]:.3e})"
            )
        hv = _as_float_array(h, "h")
        if hv.ndim == 0:
            hv = np.full(n, float(hv))
        if hv.shape != (n,):
            raise InvalidCluster(f"key 'h': expected a scalar or shape ({n},), got {hv.shape}")
        if np.any(hv <= 0.0):
            raise InvalidCluster(f"key 'h': rotor momenta must be > 0 N m s, got {hv.tolist()}")
        pos = None
        if position is not None:
            pos = _as_float_array(position, "position")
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
        # Output space: a plane when all gimbal axes are (anti)parallel (seed 000 Sec. II.A,
        # collinear configurations; seed 001), else all of R^3.
        if np.all(np.abs(np.abs(G.T @ G[:, 0]) - 1.0) < _UNIT_TOL):
            a = G[:, 0]
            e1 = _unit_orthogonal_to(a)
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
        """Pyramid cluster of seed 000 Eqs. 54-55.

        Gimbal ``i`` (0-based) sits at azimuth ``a_i = 2 pi i / n`` about base z with
        ``g_i = (sin(skew) cos a_i, sin(skew) sin a_i, cos(skew))`` and
        ``s_i(0) = (-sin a_i, cos a_i, 0)``. For ``n = 4`` these are exactly the columns of
        Eq. 54 (``G``) and Eq. 55 (``H(0)``).

        Args:
            n: Number of gimbals, ``n >= 3``.
            skew: Skew angle beta between each gimbal axis and base z [rad], in ``(0, pi/2]``.
            h: Rotor momentum [N m s], scalar or ``(n,)``.
        """
        if int(n) != n or n < 3:
            raise InvalidCluster(f"key 'n': a pyramid needs an integer n >= 3, got {n!r}")
        skew = float(skew)
        if not (math.isfinite(skew) and 0.0 < skew <= math.pi / 2):
            raise InvalidCluster(f"key 'skew': must be in (0, pi/2] rad, got {skew!r}")
        n = int(n)
        a = 2.0 * np.pi * np.arange(n) / n
        ca, sa = np.cos(a), np.sin(a)
        # Exact zeros/ones at multiples of pi/2 so that n = 4 reproduces Eqs. 54-55 bit for bit.
        ca[np.abs(ca) < 1e-15] = 0.0
        sa[np.abs(sa) < 1e-15] = 0.0
        sb, cb = math.sin(skew), math.cos(skew)
        G = np.vstack([sb * ca, sb * sa, np.full(n, cb)])
        H0 = np.vstack([-sa, ca, np.zeros(n)])
        return cls(G, H0, h, kind="pyramid", _params={"n": n, "skew": skew})

    @classmethod
    def orthogonal_triad(cls, h: float | Sequence[float] = 1.0) -> Cluster:
        """Orthogonally mounted three-CMG cluster of seed 002 Eqs. 271-272.

        ``momentum = h (cos g1 + sin g3, sin g1 + cos g2, cos g3 + sin g2)``: gimbal axes z, x, y
        and zero-angle spin axes x, y, z, so that the Jacobian is Eq. 272.

        Args:
            h: Rotor momentum ``h_r`` [N m s], scalar or ``(3,)``.
        """
        G = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
        H0 = np.eye(3)
        return cls(G, H0, h, kind="orthogonal_triad")

    @classmethod
    def parallel(
        cls,
        n: int = 2,
        h: float | Sequence[float] = 1.0,
        axis: Sequence[float] | np.ndarray = (0.0, 0.0, 1.0),
    ) -> Cluster:
        """``n`` CMGs with a common gimbal axis (seed 001: collinear/parallel array).

        The rotor momenta move in the plane normal to ``axis``. At zero gimbal angle every spin
        axis points along the same in-plane unit vector ``e1`` (base x projected onto the plane;
        base y if ``axis`` is along x), so ``gamma_i`` is the angle of rotor ``i`` from ``e1``
        about ``axis``: for ``axis = z``, ``s_i = (cos gamma_i, sin gamma_i, 0)``.

        Args:
            n: Number of gimbals, ``n >= 1``.
            h: Rotor momentum [N m s], scalar or ``(n,)``.
            axis: Common gimbal axis, base axes, shape ``(3,)``; normalised.
        """
        if int(n) != n or n < 1:
            raise InvalidCluster(f"key 'n': a parallel array needs an integer n >= 1, got {n!r}")
        n = int(n)
        a = _as_float_array(axis, "axis")
        if a.shape != (3,) or float(np.linalg.norm(a)) < 1e-12:
            raise InvalidCluster(f"key 'axis': expected a non-zero 3-vector, got {np.asarray(axis).tolist()}")
        a = a / np.linalg.norm(a)
        e1 = _unit_orthogonal_to(a)
        G = np.tile(a[:, None], (1, n))
        H0 = np.tile(e1[:, None], (1, n))
        return cls(G, H0, h, kind="parallel", _params={"n": n, "axis": a})

    # ------------------------------------------------------------------ spec (TOML sidecar)

    @classmethod
    def from_spec(cls, spec: Mapping[str, Any]) -> Cluster:
        """Build a cluster from the ``[cmg]`` table of a ``NAME.smm.toml`` sidecar.

        Keys: ``type`` (``"pyramid"``, ``"orthogonal_triad"``, ``"parallel"``, ``"custom"``),
        ``h`` (scalar or list of n, [N m s], default 1.0), ``n`` (pyramid/parallel), ``skew``
        (pyramid, [rad]), ``axis`` (parallel, 3-vector), ``gimbal_axes`` and ``spin_axes0``
        (custom: lists of n 3-vectors in base axes), optional ``position`` (3-vector [m], base
        frame, informational).

        Raises:
            InvalidCluster: unknown type or key, missing key, or invalid value; the message names
                the key.
        """
        if not isinstance(spec, Mapping):
            raise InvalidCluster(f"the [cmg] table must be a mapping, got {type(spec).__name__}")
        if "type" not in spec:
            raise InvalidCluster(f"key 'type' is missing; expected one of {', '.join(CLUSTER_TYPES)}")
        kind = spec["type"]
        allowed = {
            "pyramid": {"n", "skew", "h"},
            "orthogonal_triad": {"h"},
            "parallel": {"n", "axis", "h"},
            "custom": {"gimbal_axes", "spin_axes0", "h"},
        }
        if kind not in allowed:
            raise InvalidCluster(f"key 'type': {kind!r} is not one of {', '.join(CLUSTER_TYPES)}")
        extra = sorted(set(spec) - allowed[kind] - {"type", "position"})
        if extra:
            raise InvalidCluster(f"key {extra[0]!r} is not allowed for type {kind!r}")
        h = spec.get("h", 1.0)
        _as_float_array(h, "h")
        if kind == "pyramid":
            n = spec.get("n", 4)
            if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
                raise InvalidCluster(f"key 'n': must be an integer, got {n!r}")
            skew = float(_as_float_array(spec.get("skew", math.acos(0.6)), "skew"))
            c = cls.pyramid(int(n), skew, h)
        elif kind == "orthogonal_triad":
            c = cls.orthogonal_triad(h)
        elif kind == "parallel":
            n = spec.get("n", 2)
            if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
                raise InvalidCluster(f"key 'n': must be an integer, got {n!r}")
            c = cls.parallel(int(n), h, spec.get("axis", (0.0, 0.0, 1.0)))
        else:
            for key in ("gimbal_axes", "spin_axes0"):
                if key not in spec:
                    raise InvalidCluster(f"key {key!r} is missing for type 'custom'")
            G = _as_float_array(spec["gimbal_axes"], "gimbal_axes")
            H0 = _as_float_array(spec["spin_axes0"], "spin_axes0")
            for key, A in (("gimbal_axes", G), ("spin_axes0", H0)):
                if A.ndim != 2 or A.shape[1] != 3:
                    raise InvalidCluster(f"key {key!r}: expected a list of n 3-vectors, got shape {A.shape}")
            c = cls(G.T, H0.T, h)
        if "position" in spec:
            c = cls(c._G, c._H0, c._h, position=spec["position"], kind=c._kind, _params=c._params)
        return c

    def to_spec(self) -> dict[str, Any]:
        """The ``[cmg]`` sidecar table describing this cluster (inverse of :meth:`from_spec`).

        Values are plain Python floats, ints, strings and lists, ready for a TOML writer.
        """
        h: float | list[float] = float(self._h[0]) if np.all(self._h == self._h[0]) else self._h.tolist()
        if self._kind == "pyramid":
            spec: dict[str, Any] = {
                "type": "pyramid",
                "n": int(self._params["n"]),
                "skew": float(self._params["skew"]),
                "h": h,
            }
        elif self._kind == "orthogonal_triad":
            spec = {"type": "orthogonal_triad", "h": h}
        elif self._kind == "parallel":
            spec = {
                "type": "parallel",
                "n": int(self._params["n"]),
                "axis": [float(x) for x in self._params["axis"]],
                "h": h,
            }
        else:
            spec = {
                "type": "custom",
                "gimbal_axes": self._G.T.tolist(),
                "spin_axes0": self._H0.T.tolist(),
                "h": h,
            }
        if self._position is not None:
            spec["position"] = self._position.tolist()
        return spec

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
        """Unit gimbal axes, base axes, shape ``(3, n)`` (``G`` of seed 000 Eq. 4)."""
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

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Cluster):
            return NotImplemented
        return (
            self._n == other._n
            and np.array_equal(self._G, other._G)
            and np.array_equal(self._H0, other._H0)
            and np.array_equal(self._h, other._h)
        )

    __hash__ = None  # type: ignore[assignment]

    # ------------------------------------------------------------------ kinematics

    def check_angles(self, gamma: Any, name: str = "gamma") -> np.ndarray:
        """Validate gimbal angles: finite, shape ``(n,)`` or ``(N, n)``; returned as float array.

        Raises:
            ShapeError: wrong shape.
            InvalidParameter: non-finite entries.
        """
        from smm_dynamics.exceptions import InvalidParameter

        g = np.asarray(gamma, dtype=float)
        if g.ndim not in (1, 2) or g.shape[-1] != self._n:
            raise ShapeError(name, f"({self._n},) or (N, {self._n})", g.shape)
        if not math.isfinite(g.sum()) and not np.all(np.isfinite(g)):  # cheap test first
            raise InvalidParameter(name, g, "must be finite")
        return g

    def spin_axes(self, gamma: np.ndarray) -> np.ndarray:
        """Unit spin axes ``s_i(gamma_i)`` (``H`` of seed 000 Eq. 5), base axes.

        Args:
            gamma: Gimbal angles [rad], shape ``(n,)`` or ``(N, n)``.

        Returns:
            Shape ``(3, n)``, or ``(N, 3, n)`` for a batch.
        """
        g = self.check_angles(gamma)
        c, s = np.cos(g), np.sin(g)
        if g.ndim == 2:
            c, s = c[:, None, :], s[:, None, :]
        return self._H0 * c + self._F0 * s

    def torque_axes(self, gamma: np.ndarray) -> np.ndarray:
        """Unit torque axes ``t_i = g_i x s_i(gamma_i)`` (``F`` of seed 000 Eq. 3), base axes.

        ``d s_i / d gamma_i = t_i``, so ``d momentum / d gamma_i = h_i t_i``.

        Args:
            gamma: Gimbal angles [rad], shape ``(n,)`` or ``(N, n)``.

        Returns:
            Shape ``(3, n)``, or ``(N, 3, n)`` for a batch.
        """
        g = self.check_angles(gamma)
        c, s = np.cos(g), np.sin(g)
        if g.ndim == 2:
            c, s = c[:, None, :], s[:, None, :]
        return self._F0 * c - self._H0 * s

    def momentum(self, gamma: np.ndarray) -> np.ndarray:
        """Cluster angular momentum ``sum_i h_i s_i`` [N m s], base axes (seed 002 Eq. 263).

        Args:
            gamma: Gimbal angles [rad], shape ``(n,)`` or ``(N, n)``.

        Returns:
            Shape ``(3,)``, or ``(N, 3)``.
        """
        return self.spin_axes(gamma) @ self._h

    def jacobian(self, gamma: np.ndarray) -> np.ndarray:
        """``d momentum / d gamma = [h_1 t_1 ... h_n t_n]`` [N m s / rad], base axes.

        Seed 002 Eq. 265 (``D``); ``mu F`` of seed 000 for identical rotors.

        Args:
            gamma: Gimbal angles [rad], shape ``(n,)`` or ``(N, n)``.

        Returns:
            Shape ``(3, n)``, or ``(N, 3, n)``.
        """
        return self.torque_axes(gamma) * self._h

    def wrench_on_base(self, gamma: np.ndarray, gamma_dot: np.ndarray, omega_B: np.ndarray) -> np.ndarray:
        """Effective torque of the cluster on the base, seed 002 Eq. 254.

        ``tau_tilde = -J(gamma) gamma_dot - omega_B x h_cmg(gamma)`` [N m], base axes. Derivation:
        with zero external torque the total momentum ``h = h_SMM + h_cmg`` is inertially
        constant; its inertial derivative in base axes is
        ``dh_SMM/dt|_B + omega x h_SMM + dh_cmg/dt|_B + omega x h_cmg = 0``, so the base-plus-arm
        system feels ``tau_tilde = -(dh_cmg/dt|_B + omega x h_cmg)`` on the right-hand side of its
        angular equations (seed 002 Eq. 253), with ``dh_cmg/dt|_B = J gamma_dot`` (Eq. 264).
        Gimbal-frame and transverse rotor inertia are neglected (the simplified model of seed 002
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
        w = np.asarray(omega_B, dtype=float)
        wshape = (*g.shape[:-1], 3)
        if w.shape != wshape:
            raise ShapeError("omega_B", str(wshape), w.shape)
        c, s = np.cos(g), np.sin(g)
        if g.ndim == 2:
            c, s = c[:, None, :], s[:, None, :]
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

        Inverts Eq. 254 of seed 002 for ``J gamma_dot`` (the step behind Eq. 270):
        ``tau_ref = -torque_on_base - omega_B x h_cmg(gamma)``.

        Args:
            gamma: Gimbal angles [rad], shape ``(n,)``.
            torque_on_base: Desired ``tau_tilde`` on the base [N m], base axes, shape ``(3,)``.
            omega_B: Base angular velocity w.r.t. inertial, base axes [rad/s], shape ``(3,)``.

        Returns:
            ``tau_ref`` [N m], base axes, shape ``(3,)``.
        """
        tb = np.asarray(torque_on_base, dtype=float)
        w = np.asarray(omega_B, dtype=float)
        if tb.shape != (3,):
            raise ShapeError("torque_on_base", "(3,)", tb.shape)
        if w.shape != (3,):
            raise ShapeError("omega_B", "(3,)", w.shape)
        return -tb - np.cross(w, self.momentum(gamma))
