"""Physical model of the rigid satellite with identical SGCMG assemblies (Valk et al. 2018, Sec. II, Table 2).

Parameters (:class:`SatelliteParameters`), the attitude-hold reference generator of Eq. 64
(:class:`StationKeeping`), the total inertia ``J_S`` and the total angular momentum, and the
initial body rate of Eq. 59. The equations of motion that use them are in
:mod:`smm_dynamics.cmg.servo`; the simulator in :mod:`smm_dynamics.cmg.satellite`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from smm_dynamics._checks import finite_array, numbers, positive_fields
from smm_dynamics.cmg.attitude import mrp_to_matrix
from smm_dynamics.cmg.cluster import Cluster
from smm_dynamics.exceptions import InvalidParameter, ShapeError

__all__ = [
    "SatelliteParameters",
    "StationKeeping",
    "body_inertia_total",
    "initial_body_rate",
    "total_momentum_inertial",
]


@dataclass(frozen=True)
class SatelliteParameters:
    """Physical and servo parameters of the satellite with identical gimbal assemblies.

    Defaults are Valk et al. 2018, Table 2 with the two corrections the published figures need: body
    z inertia 500 kg m^2 (the table prints 50) and massless gimbal frames (``J_T = J_W``).

    Attributes:
        body_inertia: ``J_B`` in body axes, including the gimbal-assembly masses [kg m^2],
            shape ``(3, 3)`` (a ``(3,)`` diagonal is accepted).
        J_Tf, J_Tg, J_Th: Gimbal-assembly (gimbal + wheel) inertia about the f, g, h axes [kg m^2].
        J_Wh: Flywheel inertia about its spin axis [kg m^2].
        wheel_speed: Commanded flywheel rate ``Omega_c`` [rad/s].
        k_gimbal: Gimbal-rate servo gain ``k_gd`` of Eq. (16) [1/s].
        k_wheel: Flywheel-speed servo gain ``k_Omega`` of Eq. (57) [1/s].
    """

    body_inertia: np.ndarray = field(default_factory=lambda: np.diag([214.0, 201.0, 500.0]))
    J_Tf: float = 0.01
    J_Tg: float = 0.01
    J_Th: float = 0.02
    J_Wh: float = 0.02
    wheel_speed: float = 500.0
    k_gimbal: float = 40.0
    k_wheel: float = 1e-5

    def __post_init__(self) -> None:
        j = numbers("body_inertia", self.body_inertia)
        if j.shape == (3,):
            j = np.diag(j)
        if j.shape != (3, 3):
            raise ShapeError("body_inertia", "(3, 3) or (3,)", j.shape)
        if not np.allclose(j, j.T, atol=1e-12) or np.linalg.eigvalsh(j).min() <= 0.0:
            raise InvalidParameter("body_inertia", j.tolist(), "must be symmetric positive definite")
        object.__setattr__(self, "body_inertia", j)
        # J_Tg, J_Wh > 0: Phi must be invertible
        positive_fields(self, J_Tf=True, J_Tg=False, J_Th=True, J_Wh=False, k_gimbal=False)
        positive_fields(self, wheel_speed=True, k_wheel=True)
        if self.J_Th < self.J_Wh:
            raise InvalidParameter("J_Th", self.J_Th, f"the assembly spin inertia must be >= J_Wh = {self.J_Wh}")

    @property
    def rotor_momentum(self) -> float:
        """Nominal rotor momentum ``mu = J_Wh Omega_c`` [N m s]."""
        return self.J_Wh * self.wheel_speed


@dataclass(frozen=True)
class StationKeeping:
    """Attitude-hold reference generator of Valk et al. 2018, Eq. (64).

    ``M_int,ref = J_B (k_p rho + k_v omega) + M_ext,known``.

    Attributes:
        k_p: Proportional gain [1/s^2].
        k_v: Damping gain [1/s].
        known_disturbance: The disturbance the generator feeds forward, body axes [N m], shape
            ``(3,)``; ``None`` uses the simulated external moment (the paper's "known" M_ext).
    """

    k_p: float = 7.0
    k_v: float = 3.0
    known_disturbance: np.ndarray | None = None


def body_inertia_total(params: SatelliteParameters, cluster: Cluster, gamma: np.ndarray) -> np.ndarray:
    """``J_S`` of Valk et al. 2018 (below Eq. 2), body axes [kg m^2], shape ``(3, 3)``."""
    F = cluster.torque_axes(gamma)
    G = cluster.gimbal_axes
    H = cluster.spin_axes(gamma)
    return params.body_inertia + params.J_Tf * F @ F.T + params.J_Tg * G @ G.T + params.J_Th * H @ H.T


def initial_body_rate(
    params: SatelliteParameters,
    cluster: Cluster,
    gamma0: np.ndarray,
    wheel_speed: np.ndarray | None = None,
) -> np.ndarray:
    """Body rate that makes the total angular momentum zero with gimbals at rest (Eq. 59).

    ``omega(t0) = -J_S^-1(t0) J_Wh H(t0) Omega(t0)`` (the PDF prints ``-mu J_S^-1 H Omega``; with
    ``mu = J_Wh Omega_c`` that would count the wheel speed twice, so we take the momentum balance
    ``J_S omega + J_Wh H Omega = 0``, which is what "overall momentum equals 0" requires).

    Args:
        params: Satellite parameters.
        cluster: The CMG array (gimbal and zero-angle spin axes in body axes).
        gamma0: Initial gimbal angles [rad], shape ``(n,)``.
        wheel_speed: Flywheel rates [rad/s], shape ``(n,)``; default ``Omega_c`` for all.

    Returns:
        ``omega(t0)`` in body axes [rad/s], shape ``(3,)``.
    """
    g = cluster.check_angles(gamma0, "gamma0")
    n = cluster.n
    om = np.full(n, params.wheel_speed) if wheel_speed is None else finite_array("wheel_speed", wheel_speed, (n,))
    js = body_inertia_total(params, cluster, g)
    return -np.linalg.solve(js, params.J_Wh * cluster.spin_axes(g) @ om)


def total_momentum_inertial(
    params: SatelliteParameters,
    cluster: Cluster,
    rho: np.ndarray,
    omega: np.ndarray,
    gamma: np.ndarray,
    gamma_dot: np.ndarray,
    wheel_speed: np.ndarray,
) -> np.ndarray:
    """Total angular momentum of satellite and array about the system centre of mass.

    ``h_N = C_NB (J_S omega + J_Tg G gamma_dot + J_Wh H Omega)`` (first row of ``Phi`` times the
    velocities).

    Args:
        params: Satellite parameters.
        cluster: The CMG array.
        rho: MRPs of the body, shape ``(3,)`` or ``(T, 3)``.
        omega: Body rate, body axes [rad/s], shape ``(3,)`` or ``(T, 3)``.
        gamma: Gimbal angles [rad], shape ``(n,)`` or ``(T, n)``.
        gamma_dot: Gimbal rates [rad/s], same shape as ``gamma``.
        wheel_speed: Flywheel rates [rad/s], same shape as ``gamma``.

    Returns:
        Momentum in inertial axes [N m s], shape ``(3,)`` or ``(T, 3)``.

    Raises:
        ShapeError: an argument whose shape does not match ``rho``'s leading dimension.
        InvalidParameter: a non-finite entry.
    """
    single = np.ndim(rho) == 1
    lead = () if single else (np.shape(rho)[0],)
    n = cluster.n
    rho_a, w_a, g_a, gd_a, om_a = (
        np.atleast_2d(finite_array(name, value, (*lead, width)))
        for name, value, width in (
            ("rho", rho, 3),
            ("omega", omega, 3),
            ("gamma", gamma, n),
            ("gamma_dot", gamma_dot, n),
            ("wheel_speed", wheel_speed, n),
        )
    )
    G = cluster.gimbal_axes
    out = np.empty((rho_a.shape[0], 3))
    for k in range(rho_a.shape[0]):
        js = body_inertia_total(params, cluster, g_a[k])
        hb = js @ w_a[k] + params.J_Tg * G @ gd_a[k] + params.J_Wh * cluster.spin_axes(g_a[k]) @ om_a[k]
        out[k] = mrp_to_matrix(rho_a[k]) @ hb
    return out[0] if single else out
