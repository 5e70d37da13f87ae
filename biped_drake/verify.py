"""DynamicsVerifier: checks the plant's Newton-Euler H and b against MultibodyPlant in a diagram.

The "MultibodyPlant used to verify mass matrices" of the design (issue 3, item 4). Every
``every`` plant steps (a periodic discrete update of period every * time_step) it reads the
plant's state [x; v], computes

  H, b = C v + g            with the robot's Newton-Euler recursion (biped_drake.dynamics)
  H_mbp, b_mbp              with a MultibodyPlant of the same model in its own context:
                            CalcMassMatrix, and CalcBiasTerm - CalcGravityGeneralizedForces
                            (Drake's q, v via robot.to_drake; rows/columns permuted to the
                            paper's velocity order),

and stores the relative errors max|H - H_mbp| / max|H_mbp| and max|b - b_mbp| / max|b_mbp|,
with the worst values so far, in its discrete state, copied to the output port
"relative_error" = [H error, b error, worst H error, worst b error] (no direct feedthrough).
Each check logs one line on the ``biped_drake.verify`` logger (INFO; WARNING when an error
exceeds ``tolerance``).

The verification MultibodyPlant is the robot's own finalized continuous plant
(``robot.plant``), used only through this system's private context: it is never added to the
diagram, so the Simulator never integrates it (DESIGN "Drake practices").

Also here, for comparisons with Drake's own contact solver (diagrams/drop.py,
benchmarks/plant.py): `add_sap_plant`, a discrete SAP MultibodyPlant of the same model that
touches the ground only at the robot's contact points, and `add_joint_pd` with
`paper_pd_rows` / `sap_pd_rows`, the same joint PD hold for either plant's state layout.
"""

from __future__ import annotations

import logging
import math

import numpy as np
from pydrake.systems.framework import LeafSystem

__all__ = ["DynamicsVerifier"]

_log = logging.getLogger(__name__)


class DynamicsVerifier(LeafSystem):
    """Compares the robot's H and b with MultibodyPlant's every ``every`` plant steps.

    robot: `biped_drake.robot.RobotModel`; time_step [s]: the plant's step; every >= 1: steps
    between checks; gravity (3,) [m/s^2]: the plant's gravity; tolerance: the relative error
    above which a check logs a warning.
    """

    def __init__(
        self, robot, time_step: float, every: int = 64, gravity=(0.0, 0.0, -9.81), tolerance=1e-9
    ):
        super().__init__()
        if isinstance(time_step, bool) or not isinstance(time_step, (int, float)):
            raise TypeError(f"time_step must be a real number [s], got {type(time_step).__name__}")
        if not (math.isfinite(time_step) and time_step > 0.0):
            raise ValueError(f"time_step must be finite and > 0 [s], got {time_step}")
        if isinstance(every, bool) or not isinstance(every, (int, np.integer)):
            raise TypeError(f"every must be an int (plant steps), got {type(every).__name__}")
        if every < 1:
            raise ValueError(f"every must be >= 1 plant step, got {every}")
        g = np.asarray(gravity, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ValueError(f"gravity must be a finite 3-vector [m/s^2], got {gravity!r}")
        tolerance = float(tolerance)
        if not tolerance > 0.0:
            raise ValueError(f"tolerance must be > 0, got {tolerance}")
        self.robot = robot
        self.period = float(time_step) * int(every)
        self.gravity = g
        self.tolerance = tolerance
        self._mbp = robot.plant
        self._mbp_context = self._mbp.CreateDefaultContext()
        self._perm = np.asarray(robot.velocity_permutation(), dtype=int)  # v_d = v_p[perm]
        self._nx = robot.num_positions
        g_mbp = np.asarray(self._mbp.gravity_field().gravity_vector())
        # MultibodyPlant's own gravity when it matches; otherwise the exact identity of a
        # uniform field on a floating tree: g(x) = H(x) [-gravity; 0; 0] (a rigid translation
        # of every link with acceleration -gravity), with MultibodyPlant's H.
        self._use_mbp_gravity = bool(np.array_equal(g_mbp, g))
        size = robot.num_positions + robot.num_velocities
        self._input = self.DeclareVectorInputPort("state", size)
        self._state = self.DeclareDiscreteState(4)
        self.DeclareStateOutputPort("relative_error", self._state)
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._check)

    def compare(self, x, v) -> tuple[float, float]:
        """Return the relative errors (H, b) of the robot's dynamics vs MultibodyPlant at (x, v)."""
        robot = self.robot
        kin = robot.kinematics(x)
        H = robot.mass_matrix(x, kin)
        b = robot.bias(x, v, kin, self.gravity)
        q_d, v_d = robot.to_drake(x, v)
        mbp, ctx = self._mbp, self._mbp_context
        mbp.SetPositions(ctx, q_d)
        mbp.SetVelocities(ctx, v_d)
        perm = self._perm
        H_mbp = np.empty_like(H)
        H_mbp[np.ix_(perm, perm)] = mbp.CalcMassMatrix(ctx)
        b_mbp = np.empty_like(b)
        if self._use_mbp_gravity:
            b_mbp[perm] = mbp.CalcBiasTerm(ctx) - mbp.CalcGravityGeneralizedForces(ctx)
        else:
            b_mbp[perm] = mbp.CalcBiasTerm(ctx)
            b_mbp += H_mbp[:, :3] @ (-self.gravity)
        err_H = float(np.abs(H - H_mbp).max() / max(np.abs(H_mbp).max(), 1e-300))
        err_b = float(np.abs(b - b_mbp).max() / max(np.abs(b_mbp).max(), 1e-300))
        return err_H, err_b

    def _check(self, context, discrete_state) -> None:
        s = self._input.Eval(context)
        if not np.all(np.isfinite(s)):
            raise ValueError(
                f"DynamicsVerifier: non-finite state at t = {context.get_time():.9g} s"
            )
        err_H, err_b = self.compare(s[: self._nx], s[self._nx :])
        old = context.get_discrete_state(self._state).get_value()
        worst_H, worst_b = max(old[2], err_H), max(old[3], err_b)
        discrete_state.get_mutable_vector(self._state).SetFromVector(
            [err_H, err_b, worst_H, worst_b]
        )
        level = logging.WARNING if max(err_H, err_b) > self.tolerance else logging.INFO
        _log.log(
            level,
            "t = %.6f s: Newton-Euler vs MultibodyPlant relative error H %.2e, b %.2e "
            "(worst %.2e, %.2e)",
            context.get_time(),
            err_H,
            err_b,
            worst_H,
            worst_b,
        )


# ---------------------------------------------------------------------- MultibodyPlant twins
def add_sap_plant(
    builder,
    robot,
    model_file,
    time_step: float,
    friction: float = 0.8,
    point_radius: float = 1e-3,
    point_stiffness: float | None = None,
):
    """Add a discrete MultibodyPlant (SAP) of the model, touching the ground only at robot's points.

    The same model file is parsed into a discrete plant (step time_step [s], SAP contact
    approximation, point contact) with a ground half space at z = 0. Its own collision
    boxes are filtered out; instead a small sphere (radius point_radius [m]) stands for each
    of the robot's contact points: a box vertex on a foot gets a sphere whose lowest point is
    the vertex when the sole is flat (center shifted by the radius into the box along the
    sole normal), a robot contact sphere is copied as is. Friction: Coulomb mu (static =
    dynamic). point_stiffness [N/m]: None for Drake's default (from the plant's penetration
    allowance). Returns (plant, scene_graph); the plant's q, v use robot.to_drake's layout.
    """
    from pydrake.geometry import (
        AddContactMaterial,
        CollisionFilterDeclaration,
        GeometrySet,
        HalfSpace,
        ProximityProperties,
        Sphere,
    )
    from pydrake.math import RigidTransform
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import (
        AddMultibodyPlantSceneGraph,
        ContactModel,
        CoulombFriction,
        DiscreteContactApproximation,
    )

    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=float(time_step))
    Parser(plant).AddModels(str(model_file))
    plant.set_contact_model(ContactModel.kPoint)
    plant.set_discrete_contact_approximation(DiscreteContactApproximation.kSap)
    props = ProximityProperties()
    AddContactMaterial(
        friction=CoulombFriction(friction, friction),
        point_stiffness=point_stiffness,
        properties=props,
    )
    ground = plant.RegisterCollisionGeometry(
        plant.world_body(), RigidTransform(), HalfSpace(), "ground", props
    )
    feet = {foot.link: foot for foot in robot.feet}
    own = []
    for body_name in sorted({robot.link_names[k] for k in robot.contact_links}):
        own += list(plant.GetCollisionGeometriesForBody(plant.GetBodyByName(body_name)))
    points = []
    for i, (link, p_L, radius) in enumerate(
        zip(robot.contact_links, robot.contact_p_L, robot.contact_radius, strict=True)
    ):
        body = plant.GetBodyByName(robot.link_names[link])
        if radius > 0.0:
            center, r = p_L, radius
        else:
            center, r = p_L.copy(), point_radius
            foot = feet.get(int(link))
            if foot is not None:
                z_S = foot.R_LS[:, 2]
                up = (p_L - foot.center_L) @ z_S > 1e-9  # a top vertex: shift down instead
                center = p_L + (-r if up else r) * z_S
        points.append(
            plant.RegisterCollisionGeometry(
                body, RigidTransform(center), Sphere(r), f"contact_point_{i}", props
            )
        )
    plant.Finalize()
    manager = scene_graph.collision_filter_manager()
    manager.Apply(CollisionFilterDeclaration().ExcludeWithin(GeometrySet(own + [ground])))
    # The layout must be robot.plant's (same file, same parse order): check it once.
    if plant.num_positions() != robot.plant.num_positions() or any(
        plant.GetJointByName(name).position_start()
        != robot.plant.GetJointByName(name).position_start()
        for name in robot.joint_names
    ):
        raise RuntimeError("SAP plant coordinates differ from robot.plant's")
    return plant, scene_graph


def add_joint_pd(builder, state_port, torque_port, gain_rows, kp: float, kd: float, theta_ref):
    """Add a C++ joint PD hold tau = kp (theta_ref - theta) - kd omega; return the system.

    gain_rows(kp, kd) -> (D (N, n_state), offset (N,)) builds the affine map for a given
    state layout: `paper_pd_rows` for the ImpulsePlant, `sap_pd_rows` for MultibodyPlant.
    """
    from pydrake.systems.primitives import AffineSystem

    D, y0 = gain_rows(kp, kd, np.asarray(theta_ref, dtype=float))
    pd = builder.AddSystem(AffineSystem(D=D, y0=y0))
    builder.Connect(state_port, pd.get_input_port())
    builder.Connect(pd.get_output_port(), torque_port)
    return pd


def paper_pd_rows(robot):
    """Return gain_rows for the paper state [x; v]: theta = x[12:], omega = v[6:]."""
    N = robot.num_joints

    def rows(kp, kd, theta_ref):
        D = np.zeros((N, 18 + 2 * N))
        D[:, 12 : 12 + N] = -kp * np.eye(N)
        D[:, 18 + N :] = -kd * np.eye(N)
        return D, kp * theta_ref

    return rows


def sap_pd_rows(robot, plant):
    """Return gain_rows for a MultibodyPlant's state [q; v] and its actuation input order."""
    nq = plant.num_positions()
    actuators = [plant.get_joint_actuator(a) for a in plant.GetJointActuatorIndices()]
    joint_of_actuator = [robot.joint_index(a.joint().name()) for a in actuators]
    starts = [a.input_start() for a in actuators]  # offset in the actuation input vector
    if sorted(joint_of_actuator) != list(range(robot.num_joints)):
        raise ValueError("the model must have one actuator per revolute joint")
    q_start = [plant.GetJointByName(n).position_start() for n in robot.joint_names]
    v_start = [plant.GetJointByName(n).velocity_start() for n in robot.joint_names]

    def rows(kp, kd, theta_ref):
        D = np.zeros((len(joint_of_actuator), nq + plant.num_velocities()))
        y0 = np.zeros(len(joint_of_actuator))
        for a, k in zip(starts, joint_of_actuator, strict=True):
            D[a, q_start[k]] = -kp
            D[a, nq + v_start[k]] = -kd
            y0[a] = kp * theta_ref[k]
        return D, y0

    return rows
