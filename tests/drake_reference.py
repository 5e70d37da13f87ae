"""Independent references from Drake's MultibodyPlant (`RobotModel.plant`, parsed from the same
model file) for the tests of the package's own kinematics and control: the sole pose, the sole
Jacobian and bias acceleration, forward and inverse dynamics with foot wrenches.

Everything is returned in the paper's conventions (DESIGN "Conventions of state"): velocity
order [v_B, omega_B, omega], sole rows [angular; linear], wrenches W = [f; n] in W about the
sole center. Only Drake's API and `RobotModel.to_drake` (the one conversion) are used.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces


class DrakeReference:
    """A MultibodyPlant context of a RobotModel at one state (x, v)."""

    def __init__(self, robot, x, v=None):
        self.robot = robot
        self.plant = robot.plant
        self.context = self.plant.CreateDefaultContext()
        self.perm = robot.velocity_permutation()  # v_drake = v_paper[perm]
        v = np.zeros(robot.num_velocities) if v is None else v
        q, vd = robot.to_drake(x, v)
        self.plant.SetPositions(self.context, q)
        self.plant.SetVelocities(self.context, vd)
        self.world = self.plant.world_frame()

    def to_paper(self, a):
        """Return a Drake velocity-indexed vector (or matrix columns) in the paper's order."""
        a = np.asarray(a, dtype=float)
        out = np.empty_like(a)
        if a.ndim == 1:
            out[self.perm] = a
        else:
            out[..., self.perm] = a
        return out

    def to_drake(self, a):
        """Return a paper velocity-indexed vector in Drake's order."""
        return np.asarray(a, dtype=float)[self.perm]

    def _frame(self, foot):
        return self.plant.GetBodyByName(self.robot.link_names[foot.link]).body_frame()

    def sole_pose(self, foot):
        """Return (R_WS, p_WS) of the sole frame of foot (its link frame times (R_LS, center_L))."""
        X_WL = self.plant.CalcRelativeTransform(self.context, self.world, self._frame(foot))
        X_WS = X_WL.multiply(RigidTransform(RotationMatrix(foot.R_LS), foot.center_L))
        return X_WS.rotation().matrix(), X_WS.translation()

    def sole_jacobian(self, foot):
        """Return J (6, nv): [omega; v of the sole center] = J v, paper column order."""
        J = self.plant.CalcJacobianSpatialVelocity(
            self.context, JacobianWrtVariable.kV, self._frame(foot), foot.center_L,
            self.world, self.world,
        )  # fmt: skip
        return self.to_paper(J)

    def sole_bias(self, foot):
        """Return Jdot v (6,): the sole center's [alpha; a] at zero generalized acceleration."""
        A = self.plant.CalcBiasSpatialAcceleration(
            self.context, JacobianWrtVariable.kV, self._frame(foot), foot.center_L,
            self.world, self.world,
        )  # fmt: skip
        return np.r_[A.rotational(), A.translational()]

    def mass_matrix(self):
        """Return H (nv, nv) in the paper's order."""
        M = self.plant.CalcMassMatrix(self.context)
        out = np.empty_like(M)
        out[np.ix_(self.perm, self.perm)] = M
        return out

    def _forces(self, wrenches):
        """MultibodyForces: the force elements (gravity, joint damping) plus the foot wrenches
        [(foot, W [f; n] about its sole center, in W), ...]."""
        forces = MultibodyForces(self.plant)
        self.plant.CalcForceElementsContribution(self.context, forces)
        for foot, W in wrenches:
            W = np.asarray(W, dtype=float)
            body = self.plant.GetBodyByName(self.robot.link_names[foot.link])
            R_WL = self.plant.CalcRelativeTransform(self.context, self.world, self._frame(foot))
            p_LS_W = R_WL.rotation().matrix() @ foot.center_L  # Lo to the sole center, in W
            # the wrench [f; n] about the sole center, applied at the sole center (in W)
            body.AddInForce(
                self.context, p_LS_W, SpatialForce(tau=W[3:], f=W[:3]), self.world, forces
            )
        return forces

    def inverse_dynamics(self, vdot, wrenches=None):
        """Return the generalized forces (nv,) that give vdot with gravity, joint damping and
        the foot wrenches [(foot, W), ...] applied: [0 (base); tau] for a consistent vdot."""
        forces = self._forces(wrenches or [])
        u = self.plant.CalcInverseDynamics(self.context, self.to_drake(vdot), forces)
        return self.to_paper(u)

    def forward_dynamics(self, tau, wrenches=None):
        """Return vdot (nv,) under joint torques tau (N,), gravity, damping and foot wrenches."""
        u = np.r_[np.zeros(6), np.asarray(tau, dtype=float)]
        bias = self.inverse_dynamics(np.zeros(self.robot.num_velocities), wrenches)
        return np.linalg.solve(self.mass_matrix(), u - bias)
