"""The domain of the Eq. 249 normaliser for the planar two-link SMM of Titus 1998 (Table 1).

Eq. 249 divides ``sigma_min(J2_hat(theta))`` by its "maximum over all configurations". Two readings:

* ``"torus"``: the maximum over the whole joint torus ``[-pi, pi]^2``
  (:func:`smm_dynamics.jacobians.task_priority_normaliser`). On ``titus_rr`` it is 50.37, at the
  folded arm ``theta_2 = pi``, where link 2 lies on link 1 with its tip on the shoulder; there
  ``J1`` loses rank and ``sigma_min(J2_hat)`` has a kink (a cusp of the measure, not a favourable
  configuration), so ``k`` stays near 0.25 on the maneuvers and RBTC acts much like BAC.
* ``"collision-free"`` (the default of the scenarios): the maximum over the configurations the
  arm can physically take, :func:`collision_free_normaliser`. A configuration that puts a link
  inside the base or link 2 onto link 1 is not "possible", and the normaliser's stated purpose
  ("k near one when the system is near the most favorable configurations") needs a configuration
  the arm can use.

Geometry (the collision boxes of ``urdf/titus_rr.urdf``): base a 1 m square centred on the base
frame, links 1 m long and ``thickness = 0.05`` m wide, shoulder on the base face at ``x = 0.5``.
A configuration collides when a point of link 1 or link 2 (21 points per link, the shoulder end
of link 1 excluded) lies within ``thickness / 2`` of the base square, or when the tip of link 2
lies within ``thickness`` of link 1 (folded arm). ``J2_hat`` does not depend on the base pose,
so the test is done with the base at the origin, unrotated.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from smm_dynamics.exceptions import InvalidParameter
from smm_dynamics.jacobians import task_priority, task_priority_normaliser
from smm_dynamics.model.space_manipulator import SpaceManipulator

__all__ = ["DOMAINS", "collision_free", "collision_free_normaliser", "normaliser"]

DOMAINS = ("torus", "collision-free")


def _points(robot: SpaceManipulator, q: np.ndarray, data: pin.Data) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shoulder, elbow and tip positions in base axes (x, y) [m]."""
    pin.framesForwardKinematics(robot.model, data, q)
    jid = [robot.model.getJointId(n) for n in robot.arm_joint_names]
    s, e = (data.oMi[j].translation[:2].copy() for j in jid)
    return s, e, data.oMf[robot.ee_frame_id].translation[:2].copy()


def _seg_dist(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    u = float(np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + u * ab)))


def collision_free(
    robot: SpaceManipulator, theta: np.ndarray, *, half_size: float = 0.5, thickness: float = 0.05
) -> bool:
    """Whether the two-link planar arm at ``theta`` (2,) [rad] touches neither the base nor itself.

    Args:
        robot: A planar SpaceManipulator with two revolute arm joints (``titus_rr``).
        theta: Arm joint angles (2,) [rad].
        half_size: Half the side of the square base [m].
        thickness: Link width [m].

    Raises:
        InvalidParameter: not a planar two-joint model.
    """
    if not robot.planar or robot.n_arm != 2:
        raise InvalidParameter("robot", robot.name, "the collision model is for planar two-link arms (titus_rr)")
    data = robot.create_data()
    s, e, t = _points(robot, robot.configuration(arm=list(theta)), data)
    u = np.linspace(0.0, 1.0, 21)[:, None]
    pts = np.vstack([s + u[1:] * (e - s), e + u * (t - e)])
    inside = np.all(np.abs(pts) < half_size + 0.5 * thickness, axis=1)
    return not (bool(inside.any()) or _seg_dist(t, s, e) < thickness)


def collision_free_normaliser(robot: SpaceManipulator, *, n: int = 145) -> float:
    """``max sigma_min(J2_hat)`` over the collision-free configurations of an ``n x n`` grid of ``[-pi, pi]^2``.

    Args:
        robot: A planar two-link SpaceManipulator.
        n: Grid points per joint (145: 2.5 deg steps).

    Returns:
        The grid maximum (a lower bound of the maximum over the collision-free set).
    """
    th = np.linspace(-np.pi, np.pi, n)
    T1, T2 = np.meshgrid(th, th, indexing="ij")
    keep = [(a, b) for a, b in zip(T1.ravel(), T2.ravel(), strict=True) if collision_free(robot, np.array([a, b]))]
    Q = np.array([robot.configuration(arm=[a, b]) for a, b in keep])
    return float(np.max(task_priority(robot, Q, normaliser=1.0).sigma_min_J2_hat))


_CACHE: dict[tuple[str, str], float] = {}


def normaliser(robot: SpaceManipulator, domain: str) -> float:
    """The Eq. 249 normaliser of ``robot`` over ``domain`` (one of :data:`DOMAINS`), cached per model name.

    Raises:
        InvalidParameter: unknown ``domain``.
    """
    if domain not in DOMAINS:
        raise InvalidParameter("normaliser_domain", domain, f"expected one of {', '.join(DOMAINS)}")
    key = (robot.name, domain)
    if key not in _CACHE:
        f = task_priority_normaliser if domain == "torus" else collision_free_normaliser
        _CACHE[key] = f(robot)
    return _CACHE[key]
