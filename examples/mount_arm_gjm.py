"""Mount a UR5 on a 500 kg satellite and compute its Generalized Jacobian (GJM).

The GJM ``J*`` maps arm joint rates to the end-effector twist of the free-floating SMM with zero
momentum (Umetani and Yoshida 1989; Titus 1998, Eqs. 112-122). The script checks it against
Pinocchio: the base velocity that keeps the momentum zero (``smm.free_floating_velocity``) plus the
joint rates give, through ``pin.getFrameVelocity``, the same twist as ``J* theta_dot``.

Run: ``python examples/mount_arm_gjm.py``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import smm_dynamics as smm


def main() -> None:
    """Mount the arm, compute the GJM, check it with Pinocchio and print the numbers."""
    robot = smm.mount_arm("ur5", smm.model.SatelliteBase(500.0, size=1.0))  # UR5 on the top face of a 1 m cube
    q = robot.configuration(arm=[0.3, -1.2, 1.5, -0.4, 1.0, 0.2])
    J = smm.generalized_jacobian(robot, q, task="pose")  # (6, n_arm): [linear; angular], world axes

    theta_dot = np.array([0.1, -0.2, 0.15, 0.05, -0.1, 0.2])  # [rad/s]
    v = smm.free_floating_velocity(robot, q, theta_dot)  # base velocity for zero momentum, then theta_dot
    data = robot.create_data()
    pin.forwardKinematics(robot.model, data, q, v)
    twist = pin.getFrameVelocity(robot.model, data, robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED).vector
    p = smm.momentum(robot, q, v)

    # the fixed-base Jacobian of the same arm: what a ground robot would use
    J_fixed = pin.computeFrameJacobian(robot.model, data, q, robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED)[:, 6:]
    s = np.linalg.svd(J, compute_uv=False)

    print(f"model: {robot.name}, nq = {robot.nq}, nv = {robot.nv}, total mass = {robot.total_mass:.2f} kg")
    print(f"GJM shape: {J.shape}")
    print(f"GJM check |J* theta_dot - Pinocchio twist| = {np.abs(J @ theta_dot - twist).max():.3e}")
    print(f"momentum |p| = {np.linalg.norm(p.linear):.3e} N s, |L| = {np.linalg.norm(p.angular):.3e} N m s")
    print(f"base speed = {np.linalg.norm(v[:3]):.4f} m/s, base rate = {np.linalg.norm(v[3:6]):.4f} rad/s")
    print(f"sigma_min(J*) = {s[-1]:.4f}, condition = {s[0] / s[-1]:.2f}")
    print(f"|J* - J_fixed| / |J_fixed| = {np.linalg.norm(J - J_fixed) / np.linalg.norm(J_fixed):.4f}")


if __name__ == "__main__":
    main()
