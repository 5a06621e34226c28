"""Attitude kinematics in modified Rodrigues parameters (MRPs) and the Eq. 64 reference.

Conventions (Valk et al. 2018, Sec. VI-A, after Schaub and Junkins):

- ``rho`` are the MRPs of the body frame B relative to the inertial frame N,
  ``rho = e tan(phi / 4)`` for the principal axis ``e`` and angle ``phi``; shape ``(3,)``.
- ``C_NB = mrp_to_matrix(rho)`` maps body-axes components to inertial components,
  ``v_N = C_NB @ v_B``.
- The kinematic differential equation is
  ``rho_dot = 1/4 [(1 - rho^T rho) I + 2 [rho x] + 2 rho rho^T] omega_B``,
  with ``omega_B`` the body angular velocity w.r.t. N in body axes [rad/s].
- The shadow set ``rho_s = -rho / (rho^T rho)`` describes the same attitude; switching to it
  whenever ``|rho| > 1`` keeps ``|rho| <= 1`` (principal angle at most 180 deg).
"""

from __future__ import annotations

import numpy as np

from smm_dynamics._checks import vec3
from smm_dynamics.exceptions import ShapeError

__all__ = [
    "mrp_derivative",
    "mrp_from_quaternion",
    "mrp_principal_angle",
    "mrp_shadow",
    "mrp_to_matrix",
    "quaternion_from_mrp",
    "reference_moment",
]


def mrp_derivative(rho: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Time derivative of the MRPs.

    Args:
        rho: MRPs of the body w.r.t. the inertial frame, shape ``(3,)``.
        omega: Angular velocity of the body w.r.t. the inertial frame, in body axes [rad/s],
            shape ``(3,)``.

    Returns:
        ``rho_dot`` [1/s], shape ``(3,)``.
    """
    r = vec3("rho", rho)
    w = vec3("omega", omega)
    s = float(r @ r)
    rxw = np.array([r[1] * w[2] - r[2] * w[1], r[2] * w[0] - r[0] * w[2], r[0] * w[1] - r[1] * w[0]])
    return 0.25 * ((1.0 - s) * w + 2.0 * rxw + 2.0 * r * float(r @ w))


def mrp_shadow(rho: np.ndarray) -> np.ndarray:
    """Return the MRP set with norm at most one (the shadow set if ``|rho| > 1``).

    Args:
        rho: MRPs, shape ``(3,)``.

    Returns:
        ``rho`` itself if ``|rho| <= 1``, else ``-rho / |rho|^2``; shape ``(3,)``.
    """
    r = vec3("rho", rho)
    s = float(r @ r)
    return -r / s if s > 1.0 else r.copy()


def mrp_to_matrix(rho: np.ndarray) -> np.ndarray:
    """Direction cosine matrix ``C_NB`` (body axes to inertial axes) of the MRPs.

    Args:
        rho: MRPs of the body w.r.t. the inertial frame, shape ``(3,)``.

    Returns:
        Rotation matrix, shape ``(3, 3)``, with ``v_N = C_NB @ v_B``.
    """
    r = vec3("rho", rho)
    s = float(r @ r)
    rx = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
    # C_BN = I + (8 [r]^2 - 4 (1 - s) [r]) / (1 + s)^2  (Schaub and Junkins); C_NB is its transpose.
    c_bn = np.eye(3) + (8.0 * rx @ rx - 4.0 * (1.0 - s) * rx) / (1.0 + s) ** 2
    return c_bn.T


def quaternion_from_mrp(rho: np.ndarray) -> np.ndarray:
    """Unit quaternion ``[qx, qy, qz, qw]`` of the MRPs (body w.r.t. inertial).

    Args:
        rho: MRPs, shape ``(3,)``.

    Returns:
        Quaternion with scalar last, shape ``(4,)``; ``qw >= 0`` when ``|rho| <= 1``.
    """
    r = vec3("rho", rho)
    s = float(r @ r)
    return np.concatenate([2.0 * r / (1.0 + s), [(1.0 - s) / (1.0 + s)]])


def mrp_from_quaternion(q: np.ndarray) -> np.ndarray:
    """MRPs of a unit quaternion ``[qx, qy, qz, qw]``, taking the set with ``|rho| <= 1``.

    Args:
        q: Unit quaternion, scalar last, shape ``(4,)``.

    Returns:
        MRPs, shape ``(3,)``.
    """
    a = np.asarray(q, dtype=float)
    if a.shape != (4,):
        raise ShapeError("q", "(4,)", a.shape)
    a = a / np.linalg.norm(a)
    if a[3] < 0.0:
        a = -a
    return a[:3] / (1.0 + a[3])


def mrp_principal_angle(rho: np.ndarray) -> np.ndarray:
    """Principal rotation angle ``phi = 4 atan(|rho|)`` [rad].

    Args:
        rho: MRPs, shape ``(3,)`` or a stack ``(T, 3)``.

    Returns:
        Angle(s) [rad], shape ``()`` or ``(T,)``.
    """
    r = np.asarray(rho, dtype=float)
    if r.shape[-1] != 3:
        raise ShapeError("rho", "(3,) or (T, 3)", r.shape)
    return 4.0 * np.arctan(np.linalg.norm(r, axis=-1))


def reference_moment(
    inertia: np.ndarray,
    rho: np.ndarray,
    omega: np.ndarray,
    k_p: float,
    k_v: float,
    external_moment: np.ndarray | None = None,
) -> np.ndarray:
    """Internal reference moment for station keeping, Valk et al. 2018, Eq. (64).

    ``M_int,ref = J_B (k_p rho + k_v omega) + M_ext``. The satellite body feels ``-M_int``, so with
    perfect tracking ``J_B omega_dot ~ -J_B (k_p rho + k_v omega)``: a stable second-order
    regulation of the attitude to ``rho = 0``.

    Args:
        inertia: Body inertia ``J_B`` in body axes [kg m^2], shape ``(3, 3)``.
        rho: MRPs of the body w.r.t. the inertial frame, shape ``(3,)``.
        omega: Body angular velocity in body axes [rad/s], shape ``(3,)``.
        k_p: Proportional gain [1/s^2]; its product with ``rho`` is read as [rad/s^2].
        k_v: Damping gain [1/s].
        external_moment: Known disturbance moment on the body, body axes [N m], shape ``(3,)``.

    Returns:
        ``M_int,ref`` in body axes [N m], shape ``(3,)``.
    """
    j = np.asarray(inertia, dtype=float)
    if j.shape != (3, 3):
        raise ShapeError("inertia", "(3, 3)", j.shape)
    m = j @ (k_p * vec3("rho", rho) + k_v * vec3("omega", omega))
    if external_moment is not None:
        m = m + vec3("external_moment", external_moment)
    return m
