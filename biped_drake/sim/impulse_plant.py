"""ImpulsePlant: the paper's simulator (Eqs 45-49, 65-84) as a discrete Drake LeafSystem.

Every time_step h the discrete update reads the pre-update state (x, v) and the joint torque
and computes, with the robot's Newton-Euler dynamics (biped_drake.model.dynamics):

  u = [0 (6); tau - D omega]            joint torques minus viscous damping (Eq 62)
  Δf_b = h (u - b(x, v))                the uncontrollable impulse (Eq 66)
  active points: collision-box vertices and sphere bottoms at or below the terrain
  v(t+h) = v_+ of the impulse problem   (Eqs 66-71, exact cone; `biped_drake.contact`), or
           v + H^-1 Δf_b without contact (Eq 48)
  p_B(t+h) = p_B + h v_B                (Eq 45)
  A_B(t+h) = T(h omega_B) A_B           (Eqs 46, 49: Rodrigues, then one orthonormalizing
                                         Newton step A <- A (3 I - A^T A) / 2)
  theta(t+h) = theta + h omega          (Eq 47)

The position update is the paper's explicit Euler: it uses v(t), the velocity before this
step's impulse. Penetration is corrected at the velocity level (`contact.penetration_bias`,
beta = 0.1, slop = 0.1 mm by default): a loaded point's separation speed is bounded below
by beta * (depth - slop) / h, so an impact's penetration decays geometrically to the slop
and never builds up.

Ports (DESIGN "Public API"): inputs "joint_torque" (N) [N m] (unconnected = zero torque, as
for MultibodyPlant's actuation input) and "external_force" (6: [torque (3) [N m], force (3)
[N]] in W about the origin of the ``external_body`` link, the base by default; unconnected =
zero; it adds h J^T [n; f] to the uncontrollable impulse of Eq 66); outputs "state" = [x; v]
(18 + 2N), "foot_wrenches"
(6 per foot, `robot.feet` order: [f (3) [N], n (3) [N m] about the sole center], world,
impulse / h), "contact_impulses" (3 per candidate point, world [N s], zero when inactive),
"contact_active" (per candidate point, 1.0 or 0.0). All outputs are functions of discrete
state only (group 0: [x; v]; group 1: the last step's impulses, active flags and contact
points, from which foot_wrenches is computed when read — each sole center is an affine
combination of its box's vertices — plus the sole centers for feet without such a
combination), so no output depends on the input:
the plant has no direct feedthrough and a controller may read its state and feed torque
back in the same step (same-time events read the pre-update state). The contact outputs
describe the step that produced the current state (from t - h to t).

Cost per step (benchmarks/plant.py): the dynamics (kinematics, H, b) come from the
RobotModel, which memoizes the last x, so a controller reading the same state pays for them
once; the contact problem is solved by `contact.ImpulseSolver` with each active point's link
as its rigid group (the stick/separate shortcut, then the active set, then Clarabel).

Explicit Euler and stiff joint gains: a joint PD (or damping) of gain Kd on a joint whose
effective inertia is I is stable only for Kd h / I < 2; the lightest joints of biped20
(shoulder yaw, ankle roll in flight) have I ~ 1.3e-3 kg m^2, so Kd <= ~1 N m s/rad at
h = 2^-10 s (the tests and demos use Kp = 150 N m/rad, Kd = 1 N m s/rad).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, DiscreteStateIndex, LeafSystem

from biped_drake import contact
from biped_drake.model.dynamics import GRAVITY
from biped_drake.model.legs import sole_jacobian_into
from biped_drake.model.terrain import Flat, Terrain
from biped_drake.sim import impulse_kernels
from biped_drake.sim.divergence import (
    MAX_ANGULAR_SPEED,
    MAX_LINEAR_SPEED,
    SimulationDiverged,
    all_finite,
    first_excess,
    likely_cause,
    torque_excess,
)

__all__ = ["ImpulsePlant"]


def _positive_step(time_step) -> float:
    if isinstance(time_step, bool) or not isinstance(
        time_step, (int, float, np.integer, np.floating)
    ):
        raise TypeError(f"time_step must be a real number [s], got {type(time_step).__name__}")
    h = float(time_step)
    if not math.isfinite(h) or h <= 0.0:
        raise ValueError(f"time_step must be finite and > 0 [s], got {h}")
    return h


class ImpulsePlant(LeafSystem):
    """The paper's impulse-contact simulator of a RobotModel as a discrete LeafSystem.

    robot: a `biped_drake.RobotModel`; time_step h [s] > 0; terrain: a
    `biped_drake.model.terrain.Terrain`; friction μ >= 0; restitution λ in [0, 1]; gravity (3,)
    [m/s^2] in W. stabilization (beta in [0, 0.25]) and slop [m] >= 0: the penetration
    correction (`contact.penetration_bias`). stick_shortcut, active_set, max_active_set,
    max_iterations, interior_point (the compiled, KKT-certified path before Clarabel): see
    `contact.ImpulseSolver` (the active set's rigid groups are the robot's links).
    max_linear_speed [m/s], max_angular_speed [rad/s]: a step whose base or joint speeds
    exceed them (or are not finite) raises SimulationDiverged naming the time, the speed
    and the likely cause (torques too large, time step too coarse); never garbage states.
    external_body: the link the "external_force" input acts on (default the base).
    initial_configuration: the default state's configuration x (default the neutral one,
    `RobotModel.neutral_configuration`), at rest.
    """

    def __init__(
        self,
        robot,
        time_step: float = 1e-3,
        terrain: Terrain | None = None,
        friction: float = 0.8,
        restitution: float = 0.0,
        gravity=(0.0, 0.0, -GRAVITY),
        *,
        stabilization: float = 0.1,
        slop: float = 1e-4,
        stick_shortcut: bool = True,
        active_set: bool = True,
        max_active_set: int = 3,
        max_iterations: int = 100,
        interior_point: bool = True,
        max_linear_speed: float = MAX_LINEAR_SPEED,
        max_angular_speed: float = MAX_ANGULAR_SPEED,
        external_body: str | None = None,
        initial_configuration=None,
    ):
        super().__init__()
        if not hasattr(robot, "dynamics_terms") or not hasattr(robot, "contact_links"):
            raise TypeError(f"robot must be a biped_drake.RobotModel, got {type(robot).__name__}")
        h = _positive_step(time_step)
        terrain = Flat() if terrain is None else terrain
        if not isinstance(terrain, Terrain):
            raise TypeError(f"terrain must be a biped_drake.model.terrain.Terrain, got {terrain!r}")
        g = np.asarray(gravity, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ValueError(f"gravity must be a finite 3-vector [m/s^2], got {gravity!r}")
        beta = float(stabilization)
        if not (0.0 <= beta <= 0.25):
            raise ValueError(f"stabilization must be in [0, 0.25], got {beta}")
        slop = float(slop)
        if not (math.isfinite(slop) and slop >= 0.0):
            raise ValueError(f"slop must be finite and >= 0 [m], got {slop}")
        for name, bound in (
            ("max_linear_speed", max_linear_speed),
            ("max_angular_speed", max_angular_speed),
        ):
            if not (math.isfinite(float(bound)) and float(bound) > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {bound!r}")
        body = robot.link_names[0] if external_body is None else external_body
        self._external_link = robot.link_index(body)  # ValueError naming the links
        # ImpulseSolver validates friction (>= 0) and restitution ([0, 1]) with ValueError.
        self._solver = contact.ImpulseSolver(
            friction,
            restitution,
            stick_shortcut=stick_shortcut,
            active_set=active_set,
            max_active_set=max_active_set,
            max_iterations=max_iterations,
            interior_point=interior_point,
            relax_targets=True,  # a jam drops the position correction, not the run
        )
        self.robot = robot
        self.time_step = h
        self.terrain = terrain
        self.friction = self._solver.friction
        self.restitution = self._solver.restitution
        self.gravity = g
        self.stabilization = beta
        self.slop = slop
        self.max_linear_speed = float(max_linear_speed)
        self.max_angular_speed = float(max_angular_speed)
        self.external_body = body
        self._resolve(robot)
        x0 = robot.neutral_configuration()
        if initial_configuration is not None:
            x0 = robot.check_x(initial_configuration)
        self._declare(robot, x0)

    def _resolve(self, robot) -> None:
        """Resolve the index arrays and work arrays of the step (once, not per step)."""
        N = robot.num_joints
        nv = robot.num_velocities
        self._N, self._nv, self._nx = N, nv, 12 + N
        self._damping = np.asarray(robot.damping, dtype=float).copy()
        self._effort = np.asarray(robot.joint_effort, dtype=float).copy()
        self._links = np.asarray(robot.contact_links, dtype=int).copy()
        self._radius = np.asarray(robot.contact_radius, dtype=float).copy()
        self._p_L = np.asarray(robot.contact_p_L, dtype=float).reshape(-1, 3, 1).copy()
        mc = self._links.shape[0]
        self._mc = mc
        # Flat-ground fast path of contact.contact_geometry (same results, fewer calls).
        self._flat = type(self.terrain) is Flat
        self._height = float(self.terrain.height0) if self._flat else 0.0
        self._p_L3 = self._p_L[:, :, 0].copy()  # (mc, 3) for the flat-ground kernel
        self._up = np.tile([0.0, 0.0, 1.0], (mc, 1))
        # work arrays of the flat-ground kernel (overwritten each step, then copied out)
        self._p_WC = np.empty((mc, 3))
        self._phi = np.empty(mc)
        self._active = np.empty(mc, dtype=np.int64)
        self._J_ext = np.empty((6, nv))  # the external force's body Jacobian
        feet = list(robot.feet)
        self.feet = feet
        nf = len(feet)
        self._nf = nf
        # Membership of candidate points in feet (by link) and each foot's sole center.
        self._foot_of_point = np.full(mc, -1, dtype=int)
        for k, foot in enumerate(feet):
            self._foot_of_point[self._links == foot.link] = k
        self._foot_links = np.array([foot.link for foot in feet], dtype=int)
        self._foot_center_L = np.array([foot.center_L for foot in feet], dtype=float).reshape(nf, 3)
        self._center_weights = self._sole_center_weights()
        self._slop = self.slop
        self._beta_h = self.stabilization / self.time_step
        self._zero_tau = np.zeros(N)
        self._zero_v = np.zeros(nv)
        self._dfb = np.empty(nv)  # the compiled step's outputs (overwritten each step)
        self._v_next = np.empty(nv)
        # the compiled flat-ground step's constants (impulse_kernels.flat_step)
        k, solver = impulse_kernels, self._solver
        self._params = np.zeros(12)
        for i, value in (
            (k.P_H, self.time_step), (k.P_HEIGHT, self._height), (k.P_SLOP, self._slop),
            (k.P_BETA_H, self._beta_h), (k.P_RESTITUTION, solver.restitution),
            (k.P_TOLERANCE, solver.tolerance), (k.P_MU, solver.friction),
            (k.P_MU_CONE, solver._mu_cone), (k.P_MU_DUAL, solver._mu_dual),
            (k.P_W_FACTOR, solver._w_factor), (k.P_MAX_LINEAR, self.max_linear_speed),
            (k.P_MAX_ANGULAR, self.max_angular_speed),
        ):  # fmt: skip
            self._params[i] = value
        self._iparams = np.zeros(7, dtype=np.int64)
        self._iparams[k.I_INTERIOR_POINT] = solver.interior_point
        self._iparams[k.I_MAX_INTERIOR_POINT] = solver.max_interior_point
        self._iparams[k.I_DIM] = solver._dim
        self._iparams[k.I_SHORTCUT] = solver.shortcut
        self._iparams[k.I_ACTIVE_SET] = solver.active_set
        self._iparams[k.I_MAX_ACTIVE_SET] = solver.max_active_set
        # Discrete state group 1, the last step's contact results: impulses (3 mc) [N s],
        # active flags (mc), candidate contact points (3 mc) [m] and sole centers (3 nf) [m]
        # in W (the centers only when they are not an affine combination of the points,
        # see _sole_center_weights); foot_wrenches is computed from them when read.
        self._info_size = 7 * mc + 3 * nf
        self._sl_impulse = slice(0, 3 * mc)
        self._sl_active = slice(3 * mc, 4 * mc)
        self._sl_points = slice(4 * mc, 7 * mc)
        self._sl_centers = slice(7 * mc, 7 * mc + 3 * nf)

    def _declare(self, robot, x0) -> None:
        """Declare the state (default [x0; 0]), the ports and the periodic step."""
        mc, nf = self._mc, self._nf
        self._state_index = self.DeclareDiscreteState(
            np.concatenate([x0, np.zeros(robot.num_velocities)])
        )
        self._info_index = self.DeclareDiscreteState(self._info_size)
        self._torque_port = self.DeclareVectorInputPort("joint_torque", robot.num_joints)
        self._external_port = self.DeclareVectorInputPort("external_force", 6)
        self.DeclareStateOutputPort("state", self._state_index)
        info = {self.discrete_state_ticket(DiscreteStateIndex(int(self._info_index)))}
        self.DeclareVectorOutputPort(
            "foot_wrenches", BasicVector(6 * nf), self._calc_wrenches, prerequisites_of_calc=info
        )
        self.DeclareVectorOutputPort(
            "contact_impulses", BasicVector(3 * mc), self._calc_impulses, info
        )
        self.DeclareVectorOutputPort("contact_active", BasicVector(mc), self._calc_active, info)
        self.DeclarePeriodicDiscreteUpdateEvent(self.time_step, 0.0, self._step)

    def _sole_center_weights(self) -> np.ndarray | None:
        """Return C (nf, mc) with sole centers = C @ candidate points, or None.

        A sole center is an affine combination (weights summing to 1) of its foot's box
        vertices (for a box foot: e.g. the mean of its 4 bottom corners), which holds under
        any rigid motion. None if some foot has no exact combination (e.g. sphere contacts):
        the step then stores the centers.
        """
        C = np.zeros((self._nf, self._mc))
        for k in range(self._nf):
            on = np.flatnonzero((self._foot_of_point == k) & (self._radius == 0.0))
            if on.size == 0:
                return None
            P = np.vstack([self._p_L[on, :, 0].T, np.ones(on.size)])  # (4, n)
            target = np.append(self._foot_center_L[k], 1.0)
            a = np.linalg.lstsq(P, target, rcond=None)[0]
            if np.abs(P @ a - target).max() > 1e-12:
                return None
            C[k, on] = a
        return C

    def get_input_port(self, port_index=None):
        """Return input port port_index; without one, "joint_torque" (DESIGN "Public API":
        ``plant.get_input_port()`` is the torque input, "external_force" is the other)."""
        if port_index is None:
            return self.GetInputPort("joint_torque")
        return LeafSystem.get_input_port(self, port_index)

    # ------------------------------------------------------------------ public helpers
    @property
    def num_contact_points(self) -> int:
        """Number of candidate contact points (the robot's box vertices and spheres)."""
        return self._mc

    def solver_stats(self) -> dict[str, int]:
        """Return how contact steps were solved so far (all contexts of this plant together).

        "stick": the exact stick/separate shortcut; "active_set": the exact active-set
        method; "interior_point": the compiled interior point; "clarabel": Drake's
        Clarabel through MathematicalProgram (`contact.ImpulseSolver`).
        """
        s = self._solver
        return {
            "stick": s.num_stick,
            "active_set": s.num_active_set,
            "interior_point": s.num_interior_point,
            "clarabel": s.num_clarabel,
        }

    def set_state(self, context, x, v) -> None:
        """Set the plant's state [x; v] in its own context (validated; contact info cleared)."""
        x = self.robot.check_x(x)
        v = self.robot.check_v(v)
        context.get_mutable_discrete_state(self._state_index).SetFromVector(np.concatenate([x, v]))
        context.get_mutable_discrete_state(self._info_index).SetFromVector(
            np.zeros(self._info_size)
        )

    def get_state(self, context) -> tuple[np.ndarray, np.ndarray]:
        """Return copies of (x, v) from the plant's context."""
        s = context.get_discrete_state(self._state_index).get_value()
        return s[: self._nx].copy(), s[self._nx :].copy()

    # ------------------------------------------------------------------ outputs
    def _calc_impulses(self, context, output) -> None:
        output.SetFromVector(
            context.get_discrete_state(self._info_index).get_value()[self._sl_impulse]
        )

    def _calc_active(self, context, output) -> None:
        output.SetFromVector(
            context.get_discrete_state(self._info_index).get_value()[self._sl_active]
        )

    # ------------------------------------------------------------------ the step
    def _inputs(self, context) -> tuple[np.ndarray, np.ndarray | None]:
        """Return (joint torques (N,) [N m], external wrench (6,) or None), checked finite."""
        tau, F = self._zero_tau, None
        if self._N and self._torque_port.HasValue(context):
            tau = self._torque_port.Eval(context)
            if not all_finite(tau):
                names = [self.robot.joint_names[i] for i in np.flatnonzero(~np.isfinite(tau))]
                raise ValueError(
                    f"ImpulsePlant: non-finite joint_torque at t = {context.get_time():.9g} s "
                    f"(joints {names})"
                )
        if self._external_port.HasValue(context):
            F = self._external_port.Eval(context)
            if not all_finite(F):
                raise ValueError(
                    f"ImpulsePlant: non-finite external_force at t = {context.get_time():.9g} s"
                )
            if not F.any():
                F = None
        return tau, F

    def _step(self, context, discrete_state) -> None:
        """One explicit Euler step with the contact impulse (Eqs 45-49, 65-71)."""
        h = self.time_step
        nx = self._nx
        s = context.get_discrete_state(self._state_index).get_value()
        if not all_finite(s):
            bad = np.nonzero(~np.isfinite(s))[0].tolist()
            raise ValueError(
                f"ImpulsePlant: non-finite state at t = {context.get_time():.9g} s "
                f"(entries {bad} of [x; v])"
            )
        x = s[:nx]
        v = s[nx:]
        tau, F = self._inputs(context)
        # memoized: a controller reading the same state computed them
        kin, H, b = self.robot.dynamics_terms(x, v, self.gravity)
        extra = self._zero_v
        if F is not None:  # an external wrench [n; f] about the body origin: u += J^T [n; f]
            link = self._external_link
            sole_jacobian_into(kin.S, kin.mask[link], kin.p_WL[link], self._J_ext)
            extra = self._J_ext.T @ F
        info = discrete_state.get_mutable_vector(self._info_index).get_mutable_value()
        out = discrete_state.get_mutable_vector(self._state_index).get_mutable_value()
        try:
            if self._mc and self._flat:
                v_next = self._flat_step(kin, H, b, s, tau, F is not None, extra, info, out)
                if v_next is None:  # certified, checked and written by the compiled step
                    return
            else:
                dfb = -h * b  # Eq 66: h (u - b), u = [0; tau - D omega] (Eq 62: damping)
                dfb[6:] += h * (tau - self._damping * v[6:])
                if F is not None:
                    dfb += h * extra
                v_next = self._velocity_step(kin, H, v, dfb, info)
        except (RuntimeError, ValueError, np.linalg.LinAlgError) as err:
            # H (or the links' Delassus operator) not positive definite, or a solver failure:
            # at speeds or torques out of range the state has diverged, else the solve failed
            t = context.get_time()
            fast = first_excess(v, self.max_linear_speed, self.max_angular_speed) >= 0
            if fast or torque_excess(tau, self._effort) is not None:
                raise SimulationDiverged(
                    f"ImpulsePlant: the state diverged at t = {t:.9g} s ({err}); likely cause: "
                    f"{likely_cause(h, tau, self._effort, self.robot.joint_names)}"
                ) from err
            raise RuntimeError(
                f"ImpulsePlant: contact solve failed at t = {t:.9g} s: {err}"
            ) from err
        i = first_excess(v_next, self.max_linear_speed, self.max_angular_speed)
        if i >= 0:
            self._diverged(context.get_time() + h, v_next, i, tau)
        impulse_kernels.euler_positions(x, v, h, out)  # Eqs 45-47, 49 (Rodrigues, orthonormal)
        out[nx:] = v_next

    def _velocity_step(self, kin, H, v, dfb, info) -> np.ndarray:
        """Return v(t+h) on any terrain: the impulse problem's v_+ (Eqs 66-71) or, without
        contact, Eq 48; write the step's contact results into info."""
        info[:] = 0.0
        idx = ()
        if self._mc:
            # candidate points (box vertices, sphere centers) in W
            centers = np.empty((self._mc, 3))
            impulse_kernels.link_points(kin.R_WL, kin.p_WL, self._links, self._p_L3, centers)
            phi, n_W, p_WC = contact.contact_geometry(self.terrain, centers, self._radius)
            idx = np.flatnonzero(phi <= 0.0)  # active: touching or penetrating
        if not len(idx):
            return v + np.linalg.solve(H, dfb)  # Eq 48 without contact
        f_W, v_next = self._contact(kin, H, v, dfb, idx, phi, n_W, p_WC)
        info[self._sl_impulse].reshape(-1, 3)[idx] = f_W
        info[self._sl_active][idx] = 1.0
        info[self._sl_points] = p_WC.ravel()
        self._record_centers(kin, info)
        return v_next

    def _flat_step(self, kin, H, b, s, tau, pushed, extra, info, out) -> np.ndarray | None:
        """The step on flat ground: one compiled call (`impulse_kernels.flat_step`) up to the
        compiled interior point, which writes out and info when it certifies the step (then
        None); else return v(t+h) from Eq 48 (no contact) or from the solver's last method
        (`contact.ImpulseSolver`: Clarabel)."""
        iparams = self._iparams
        iparams[impulse_kernels.I_EXTRA] = pushed
        dfb, v_next = self._dfb, self._v_next
        status, excess, n = impulse_kernels.flat_step(
            s, tau, extra, H, b, self._damping, kin.R_WL, kin.p_WL, kin.mask, kin.S,
            self._links, self._p_L3, self._radius, self._params, iparams, self._p_WC,
            self._phi, self._active, dfb, v_next, info, out,
        )  # fmt: skip
        v = s[self._nx :]
        if status == impulse_kernels.NO_CONTACT:
            info[:] = 0.0
            return v + np.linalg.solve(H, dfb)  # Eq 48 without contact
        if status == impulse_kernels.NOT_SPD:
            raise ValueError("H must be symmetric positive definite (Cholesky failed)")
        if status == impulse_kernels.UNCERTIFIED:  # the same problem, on to Clarabel
            idx = self._active[:n].copy()
            f_W, v_next = self._contact(kin, H, v, dfb, idx, self._phi, None, self._p_WC)
            impulse_kernels.record_contact(info, idx, f_W, self._p_WC)  # flat: frames are W
            excess = -1
        elif status == impulse_kernels.STICK:
            self._solver.num_stick += 1
        elif status == impulse_kernels.ACTIVE_SET:
            self._solver.num_active_set += 1
        else:
            self._solver.num_interior_point += 1
        if self._center_weights is None:
            self._record_centers(kin, info)
        if excess >= 0 or status == impulse_kernels.UNCERTIFIED:
            return v_next.copy()  # checked (and written) by the caller
        return None

    def _record_centers(self, kin, info) -> None:
        """Write the feet's sole centers (W) into info when the points do not give them."""
        if self._center_weights is None and self._nf:
            R = kin.R_WL[self._foot_links]
            info[self._sl_centers] = (
                kin.p_WL[self._foot_links] + (R @ self._foot_center_L[:, :, None])[:, :, 0]
            ).ravel()

    def _diverged(self, t: float, v, i: int, tau) -> None:
        """Raise SimulationDiverged for the speed v[i] beyond its bound at time t [s]."""
        names = ["base v_x", "base v_y", "base v_z", "base w_x", "base w_y", "base w_z"]
        name = names[i] if i < 6 else f"joint {self.robot.joint_names[i - 6]!r}"
        unit, bound = ("m/s", self.max_linear_speed) if i < 3 else ("rad/s", self.max_angular_speed)
        cause = likely_cause(self.time_step, tau, self._effort, self.robot.joint_names)
        raise SimulationDiverged(
            f"ImpulsePlant: the state diverged at t = {t:.9g} s: {name} speed {v[i]:.3g} {unit} "
            f"(bound {bound:g}); likely cause: {cause}"
        )

    def _contact(self, kin, H, v, dfb, idx, phi, n_W, p_WC):
        """Return (impulses (m,3) [N s] in W, v_+) of the active points idx (Eqs 65-71)."""
        p = p_WC.take(idx, axis=0)
        links = self._links.take(idx)  # each link is a rigid group (contact.ImpulseSolver)
        J = self.robot.point_jacobians(kin, links, p)
        bias = (-self._slop - phi.take(idx)) * self._beta_h  # contact.penetration_bias
        n = self._up if n_W is None else n_W
        res = self._solver._solve(H, J, n.take(idx, axis=0), v, dfb, bias, links, p)
        return res.impulse_W, res.v_plus

    def _calc_wrenches(self, context, output) -> None:
        """foot_wrenches from the stored impulses [N s], points and sole centers (W) / h."""
        info = context.get_discrete_state(self._info_index).get_value()
        p_WC = info[self._sl_points].reshape(-1, 3)
        if self._center_weights is not None:
            centers = self._center_weights @ p_WC
        else:
            centers = info[self._sl_centers].reshape(-1, 3)
        out = np.empty(6 * self._nf)
        impulse_kernels.foot_wrenches(
            info[self._sl_impulse].reshape(-1, 3), p_WC, centers, self._foot_of_point,
            1.0 / self.time_step, out,
        )  # fmt: skip
        output.SetFromVector(out)
