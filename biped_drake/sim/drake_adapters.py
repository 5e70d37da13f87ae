"""The DrakePlant's two adapter systems between its MultibodyPlant and ImpulsePlant's ports.

- `PaperAdapter`: the MultibodyPlant state and contact results -> the paper's state [x; v]
  (with the divergence check) and the contact outputs (foot wrenches, impulses, active
  points);
- `ExternalForce`: the "external_force" input [torque, force] (W) -> the MultibodyPlant's
  ExternallyAppliedSpatialForce on a body.

Imports: numpy, pydrake, biped_drake (rotation, sim.divergence).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ContactResults, ExternallyAppliedSpatialForce
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from biped_drake.rotation import cross
from biped_drake.sim.divergence import (
    MAX_ANGULAR_SPEED,
    MAX_LINEAR_SPEED,
    SimulationDiverged,
    first_excess,
)

__all__ = ["ExternalForce", "PaperAdapter"]


class PaperAdapter(LeafSystem):
    """MultibodyPlant state and contact results -> the paper's state and contact outputs."""

    def __init__(self, robot, time_step, nq, nv, point_of_geometry):
        super().__init__()
        self.robot = robot
        self._h = float(time_step)
        self._nq = nq
        self._point_of_geometry = dict(point_of_geometry)  # GeometryId value -> point index
        self._index_points(robot)
        self._declare_ports(robot.num_joints, nq, nv)

    def _index_points(self, robot) -> None:
        """The foot of each contact point, and the slices of the contact info vector."""
        feet = list(robot.feet)
        nf, mc = len(feet), len(robot.contact_links)
        self._feet, self._nf, self._mc = feet, nf, mc
        self._foot_of_point = np.full(mc, -1, dtype=int)
        for k, foot in enumerate(feet):
            self._foot_of_point[np.asarray(robot.contact_links) == foot.link] = k
        self._foot_of_point_clipped = np.maximum(self._foot_of_point, 0)
        self._membership = np.zeros((nf, mc))  # 1 where point j is on foot k
        on = self._foot_of_point >= 0
        self._membership[self._foot_of_point[on], np.flatnonzero(on)] = 1.0
        self._sl_wrench = slice(0, 6 * nf)
        self._sl_impulse = slice(6 * nf, 6 * nf + 3 * mc)
        self._sl_active = slice(6 * nf + 3 * mc, 6 * nf + 4 * mc)
        self._info_size = 6 * nf + 4 * mc

    def _declare_ports(self, N, nq, nv) -> None:
        """Inputs mbp_state, contact_results; outputs state and the contact info's parts."""
        nf, mc = self._nf, self._mc
        self._mbp_state = self.DeclareVectorInputPort("mbp_state", nq + nv)
        self._contacts = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults())
        )
        state_ticket = {self._mbp_state.ticket()}
        self.DeclareVectorOutputPort(
            "state",
            BasicVector(18 + 2 * N),
            self._calc_state,
            prerequisites_of_calc=state_ticket,
        )
        self._info = self.DeclareCacheEntry(
            "contact info [wrenches, impulses, active]",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(np.zeros(self._info_size)),
                calc=self._calc_info,
            ),
            {self._mbp_state.ticket(), self._contacts.ticket()},
        )
        info = {self._info.ticket()}
        for name, sl, size in (
            ("foot_wrenches", self._sl_wrench, 6 * nf),
            ("contact_impulses", self._sl_impulse, 3 * mc),
            ("contact_active", self._sl_active, mc),
        ):
            self.DeclareVectorOutputPort(
                name,
                BasicVector(size),
                lambda context, output, sl=sl: output.SetFromVector(self._info.Eval(context)[sl]),
                prerequisites_of_calc=info,
            )

    def _calc_state(self, context, output) -> None:
        s = self._mbp_state.Eval(context)
        x, v = self.robot.from_drake(s[: self._nq], s[self._nq :])
        i = first_excess(v, MAX_LINEAR_SPEED, MAX_ANGULAR_SPEED)
        if i >= 0 or not np.all(np.isfinite(x)):
            what = f"speed {v[i]:.3g} of velocity {i}" if i >= 0 else "non-finite positions"
            raise SimulationDiverged(
                f"DrakePlant: the state diverged at t = {context.get_time():.9g} s ({what}); "
                "likely cause: joint torques or external forces too large, or a time step too "
                "coarse"
            )
        output.SetFromVector(np.concatenate([x, v]))

    def _calc_info(self, context, value) -> None:
        """Sum the last step's point forces per candidate point and per foot (world)."""
        robot = self.robot
        results = self._contacts.Eval(context)
        info = np.zeros(self._info_size)
        n = results.num_point_pair_contacts()
        if n:
            force = np.zeros((self._mc, 3))
            point = np.zeros((self._mc, 3))
            active = np.zeros(self._mc)
            lookup = self._point_of_geometry.get
            for i in range(n):
                c = results.point_pair_contact_info(i)
                pair = c.point_pair()
                j = lookup(pair.id_B.get_value())
                sign = 1.0  # contact_force() acts on body B
                if j is None:
                    j = lookup(pair.id_A.get_value())
                    sign = -1.0
                if j is None:  # not one of the robot's spheres (cannot happen: filtered)
                    continue
                force[j] += sign * c.contact_force()
                point[j] = c.contact_point()
                active[j] = 1.0
            info[self._sl_impulse] = (force * self._h).ravel()
            info[self._sl_active] = active
            if self._nf:
                s = self._mbp_state.Eval(context)
                x, _ = robot.from_drake(s[: self._nq])
                kin = robot.kinematics(x)  # memoized: the controller reads the same x
                centers = np.array([robot.foot_pose(kin, foot)[1] for foot in self._feet])
                r = point - centers[self._foot_of_point_clipped]  # off-foot rows: unused
                info[self._sl_wrench] = np.hstack(
                    [self._membership @ force, self._membership @ cross(r, force)]
                ).ravel()
        value.set_value(info)


class ExternalForce(LeafSystem):
    """Input "external_force" [torque (3), force (3)] in W about a body's origin (zero when
    unconnected) -> the MultibodyPlant's list of ExternallyAppliedSpatialForce."""

    def __init__(self, body_index):
        super().__init__()
        self._body_index = body_index
        self._input = self.DeclareVectorInputPort("external_force", 6)
        self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc,
        )

    def _calc(self, context, output) -> None:
        F = self._input.Eval(context) if self._input.HasValue(context) else np.zeros(6)
        force = ExternallyAppliedSpatialForce()
        force.body_index = self._body_index
        force.p_BoBq_B = np.zeros(3)
        force.F_Bq_W = SpatialForce(tau=F[:3], f=F[3:])
        output.set_value([force])
