"""A joint PD hold for either plant (tests, benchmarks, demos), as a C++ AffineSystem.

Imports: numpy, pydrake.systems.primitives.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["add_joint_pd"]


def add_joint_pd(builder, plant, kp: float, kd: float, theta_ref):
    """Add a C++ joint PD hold tau = kp (theta_ref - theta) - kd omega; return the system.

    plant: an `biped_drake.ImpulsePlant` or a `biped_drake.DrakePlant`
    (the same ports: "state" = paper [x; v], "joint_torque" in robot.joint_names order), so
    the same AffineSystem on the paper state holds either plant. kp [N m/rad], kd
    [N m s/rad] >= 0; theta_ref (N,) [rad]. Explicit Euler (ImpulsePlant) needs
    kd h / I < 2 on the lightest joint (I its effective inertia).
    """
    from pydrake.systems.primitives import AffineSystem

    robot = plant.robot
    N = robot.num_joints
    kp, kd = float(kp), float(kd)
    if not (math.isfinite(kp) and math.isfinite(kd) and kp >= 0.0 and kd >= 0.0):
        raise ValueError(f"kp and kd must be finite and >= 0, got {kp}, {kd}")
    theta_ref = np.asarray(theta_ref, dtype=float)
    if theta_ref.shape != (N,) or not np.all(np.isfinite(theta_ref)):
        raise ValueError(f"theta_ref must be finite of shape ({N},), got {theta_ref.shape}")
    nx = robot.num_positions
    D = np.zeros((N, nx + robot.num_velocities))
    D[:, 12:nx] = -kp * np.eye(N)  # theta = x[12:]
    D[:, nx + 6 :] = -kd * np.eye(N)  # omega = v[6:]
    pd = builder.AddSystem(AffineSystem(D=D, y0=kp * theta_ref))
    pd.set_name("joint_pd")
    builder.Connect(plant.GetOutputPort("state"), pd.get_input_port())
    builder.Connect(pd.get_output_port(), plant.GetInputPort("joint_torque"))
    return pd
