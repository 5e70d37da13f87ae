"""Typed, validated configuration of the walking run (paper: SIMULATION RESULTS), YAML-backed.

The defaults are the paper's values: walking velocity 0.25 m/s, walking period 0.5 s/step,
double support period 0.05 s, characteristic polynomial (z - 0.3)^3 of the DIPM foot placement.

A YAML file holds any subset of the fields, nested as the dataclasses are, e.g.::

    duration: 20.0
    gait:
      velocity: 0.3
      poles: [0.3, 0.3, 0.3]
    contact:
      friction: 0.6

Load it with ``load_config(path)`` (unknown keys and bad values raise ``ConfigError``, a
``ValueError`` whose message starts with the dotted field name, e.g. ``gait.velocity: ...``)
and write one back with ``dump_config(config)`` (``pydrake.common.yaml.yaml_dump_typed``);
both live in ``biped_drake.config_yaml`` and are importable from here too.
Units: SI, stated per field [m], [s], [m/s].
"""

import typing
from dataclasses import dataclass, field
from pathlib import Path

from biped_drake import model_path, models_dir
from biped_drake.config_checks import ConfigError, as_float_list, choice, in_range, vector

__all__ = [
    "CommandConfig",
    "ConfigError",
    "ContactConfig",
    "GaitConfig",
    "PostureConfig",
    "PushConfig",
    "WalkConfig",
]  # and, from biped_drake.config_yaml (module __getattr__): load_config, dump_config, ...

PLANTS = ("impulse", "drake")
MAX_TIME_STEP = 0.002  # [s] the coarsest plant step the default walk runs at (2^-8 diverges)
SUPPORT_FEET = ("right", "left")


# --- the configuration ------------------------------------------------------------------------


@dataclass
class GaitConfig:
    """Walking pattern and DIPM foot placement (paper Eqs 37-44, SIMULATION RESULTS)."""

    velocity: float = 0.25  # [m/s] commanded forward walking velocity (paper: 0.25)
    # steering (extension; control.steering): the velocity to the left [m/s] and the yaw
    # rate [rad/s] of the heading frame; with `commands` these are the values before the first
    lateral_velocity: float = 0.0
    yaw_rate: float = 0.0
    max_step_yaw: float = 0.35  # [rad] bound on the yaw turned per step |yaw_rate| T
    step_period: float = 0.5  # [s] walking period per step T (paper: 0.5 s/step)
    double_support: float = 0.05  # [s] double support period per step (paper: 0.05)
    step_width: float = 0.12  # [m] lateral distance between the left and right foot centers
    swing_height: float = 0.04  # [m] peak height of the swing foot above the ground (Eq 44)
    start_time: float = 1.0  # [s] initial COM movement on both feet, then walk (paper: [0, 1])
    poles: list[float] = field(default_factory=lambda: [0.3, 0.3, 0.3])  # roots of phi(z)
    com_height: float = 0.0  # [m] pendulum height z_c; 0 = the COM height of the standing pose
    max_step_length: float = 0.3  # [m] bound on |landing x - support x| of the planner
    first_support: str = "right"  # foot that supports the first step: "right" or "left"
    ramp_steps: int = 3  # the step length ramps up to v T over this many steps (0: none)
    disturbance_gain: float = 0.5  # DIPM disturbance estimate filter gain (0: the paper's)
    adaptation: bool = False  # step adjustment every control period (False: the paper's)
    max_foot_speed: float = 1.0  # [m/s] how fast the step adjustment may move a landing point
    # [m] capture-point errors at touchdown below this are left to the DIPM (step adjustment)
    adjust_deadband: float = 0.001
    # [s] time constant of the step adjustment's low-pass on the landing point at lift-off,
    # shrinking toward the touchdown (walking.planner.StepAdjustment; 0: none)
    adjust_filter: float = 0.0
    # [s] over known terrain, in a swing between heights more than 5 cm apart (a stair), the
    # landing point stays put over the swing's last this long (the step adjustment's last
    # moves put the soles on their toes' corners down stairs; 0: never)
    known_terrain_freeze: float = 0.15
    # steps of the lateral placement QP with adaptation (control.step_mpc; 0: Eq 39, clamped)
    lateral_horizon: int = 3
    # [m] the placement QP's ankle strategy: how far each step's pendulum pivot (the centre of
    # pressure) may move from the stance sole's centre (control.step_mpc; 0: landings only)
    cop_offset: float = 0.02
    # [m] the same in x: > 0 places the sagittal landings by the placement QP too, each
    # step's pivot up to this far ahead of or behind the sole's centre (0: Eq 39 in x)
    sagittal_cop_offset: float = 0.0
    # the shoulders swing to cancel the legs' yaw momentum (control.arm_swing; paper ref. [17])
    arm_swing: bool = False
    # when a swing ends: "time" (the paper's: at its nominal tick) or "contact" (when the
    # swing sole carries touchdown_force, from the swing phase earliest_touchdown on; late,
    # the foot goes on down at up to extension_speed for at most max_swing_extension)
    touchdown: str = "time"
    touchdown_force: float = 30.0  # [N]
    # [N] in the swing's final descent, up to its nominal tick, a load above this latches
    # the touch and the step starts on that tick (0: off, touchdown_force); early contacts
    # and the extension need touchdown_force
    touch_force: float = 0.0
    earliest_touchdown: float = 0.5  # swing phase m in (0, 1]
    max_swing_extension: float = 0.2  # [s]
    extension_speed: float = 0.3  # [m/s]
    # [m] a contact ends the swing early only while its reference is this high above the
    # landing point (the ground higher than expected); later ones wait for the nominal tick
    early_touchdown_height: float = 0.005
    # touchdown by contact, blind: the next landing on the plane of the stance sole (its
    # measured orientation; control.ground_estimate), level while the sole is tilted less
    # than ground_min_tilt, tilted at most ground_max_tilt [deg]
    ground_estimate: bool = False
    ground_min_tilt: float = 2.0  # [deg]
    ground_max_tilt: float = 12.0  # [deg]
    # [deg] and only when the swing sole stood on ground within this of the stance sole's
    # (a sole across an edge tilts alone; 0: the stance sole alone)
    ground_agree: float = 0.0
    # [rad/s] a stance sole turning faster than this is not read (still landing, or rocking
    # on an edge under a push: the planner keeps what it read before)
    ground_settled_rate: float = 0.2
    # the swing in progress shortened (or lengthened) when its landing point is out of reach
    # (control.step_timing; needs adaptation), its duration from lift-off kept within
    # [min_swing, the nominal swing + max_swing_stretch]; timing_weight [m/s]: a change of
    # the touchdown by one second weighs as much as that much landing out of reach
    step_timing: bool = False
    min_swing: float = 0.25  # [s]
    # [s] (0: never lengthened; lengthening lost every cell it changed on the push map)
    max_swing_stretch: float = 0.0
    timing_weight: float = 0.05  # [m/s]

    def __post_init__(self):
        self.poles = as_float_list(self.poles)
        self.validate()

    def validate(self, prefix: str = "gait") -> None:
        """Raise ConfigError naming the first invalid field; return None when all are valid."""
        p = f"{prefix}."
        in_range(p + "velocity", self.velocity, 0.0, 0.6, unit="m/s")
        T = in_range(p + "step_period", self.step_period, 0.3, 1.0, unit="s")
        in_range(p + "max_step_yaw", self.max_step_yaw, 0.0, 0.6, lo_open=True, unit="rad")
        check_steering(p, self.lateral_velocity, self.yaw_rate, T, self.max_step_yaw)
        ds = in_range(p + "double_support", self.double_support, 0.0, unit="s")
        if ds >= 0.5 * T:
            raise ConfigError(
                p + "double_support",
                f"must be less than half the step period ({0.5 * T:g} s), got {ds:g}",
            )
        in_range(p + "step_width", self.step_width, 0.0, 0.5, lo_open=True, unit="m")
        in_range(p + "swing_height", self.swing_height, 0.0, 0.2, lo_open=True, unit="m")
        in_range(p + "start_time", self.start_time, 0.0, unit="s")
        poles = vector(p + "poles", self.poles, 3)
        for i, z in enumerate(poles):
            if abs(z) >= 1.0:
                raise ConfigError(
                    f"{p}poles[{i}]", f"must lie inside the unit circle (|z| < 1), got {z:g}"
                )
        h = in_range(p + "com_height", self.com_height, 0.0, 2.0, unit="m")
        if 0.0 < h < 0.05:
            raise ConfigError(
                p + "com_height", f"must be 0 (standing pose) or >= 0.05 m, got {h:g}"
            )
        L = in_range(p + "max_step_length", self.max_step_length, 0.0, 1.0, lo_open=True)
        if self.velocity * T > L:
            raise ConfigError(
                p + "velocity",
                f"step length velocity * step_period = {self.velocity * T:g} m exceeds "
                f"{p}max_step_length = {L:g} m",
            )
        choice(p + "first_support", self.first_support, SUPPORT_FEET)
        n = self.ramp_steps
        if isinstance(n, bool) or not isinstance(n, int) or not 0 <= n <= 20:
            raise ConfigError(p + "ramp_steps", f"must be an integer in [0, 20], got {n!r}")
        in_range(p + "disturbance_gain", self.disturbance_gain, 0.0, 1.0, hi_open=True)
        if not isinstance(self.adaptation, bool):
            raise ConfigError(p + "adaptation", f"must be true or false, got {self.adaptation!r}")
        in_range(p + "max_foot_speed", self.max_foot_speed, 0.0, 10.0, lo_open=True, unit="m/s")
        in_range(p + "adjust_deadband", self.adjust_deadband, 0.0, 0.05, unit="m")
        in_range(p + "adjust_filter", self.adjust_filter, 0.0, 0.2, unit="s")
        in_range(p + "known_terrain_freeze", self.known_terrain_freeze, 0.0, 1.0, unit="s")
        n = self.lateral_horizon
        if isinstance(n, bool) or not isinstance(n, int) or not 0 <= n <= 10:
            raise ConfigError(p + "lateral_horizon", f"must be an integer in [0, 10], got {n!r}")
        in_range(p + "cop_offset", self.cop_offset, 0.0, 0.05, unit="m")
        in_range(p + "sagittal_cop_offset", self.sagittal_cop_offset, 0.0, 0.08, unit="m")
        if not isinstance(self.arm_swing, bool):
            raise ConfigError(p + "arm_swing", f"must be true or false, got {self.arm_swing!r}")
        choice(p + "touchdown", self.touchdown, ("time", "contact"))
        in_range(p + "touchdown_force", self.touchdown_force, 0.0, 1000.0, lo_open=True, unit="N")
        in_range(p + "touch_force", self.touch_force, 0.0, 1000.0, unit="N")
        in_range(p + "earliest_touchdown", self.earliest_touchdown, 0.0, 1.0, lo_open=True)
        in_range(p + "max_swing_extension", self.max_swing_extension, 0.0, 1.0, unit="s")
        in_range(p + "extension_speed", self.extension_speed, 0.0, 2.0, unit="m/s")
        in_range(p + "early_touchdown_height", self.early_touchdown_height, 0.0, 0.2, unit="m")
        if not isinstance(self.ground_estimate, bool):
            raise ConfigError(
                p + "ground_estimate", f"must be true or false, got {self.ground_estimate!r}"
            )
        if self.ground_estimate and self.touchdown != "contact":
            raise ConfigError(p + "ground_estimate", "needs gait.touchdown: contact")
        hi = in_range(p + "ground_max_tilt", self.ground_max_tilt, 0.0, 30.0, lo_open=True,
                      unit="deg")  # fmt: skip
        in_range(p + "ground_min_tilt", self.ground_min_tilt, 0.0, hi, hi_open=True, unit="deg")
        in_range(p + "ground_agree", self.ground_agree, 0.0, 30.0, unit="deg")
        in_range(p + "ground_settled_rate", self.ground_settled_rate, 0.0, 100.0, lo_open=True,
                 unit="rad/s")  # fmt: skip
        if not isinstance(self.step_timing, bool):
            raise ConfigError(p + "step_timing", f"must be true or false, got {self.step_timing!r}")
        if self.step_timing and not self.adaptation:
            raise ConfigError(p + "step_timing", "needs gait.adaptation: true (step adjustment)")
        lo = in_range(p + "min_swing", self.min_swing, 0.0, 2.0, lo_open=True, unit="s")
        in_range(p + "max_swing_stretch", self.max_swing_stretch, 0.0, 1.0, unit="s")
        in_range(p + "timing_weight", self.timing_weight, 0.0, 10.0, unit="m/s")
        if self.step_timing and lo > T - ds:
            raise ConfigError(
                p + "min_swing",
                f"must not exceed the nominal swing step_period - double_support = {T - ds:g} "
                f"s with step_timing on, got {lo:g}",
            )


@dataclass
class PostureConfig:
    """Posture controller: COM/attitude feedback (Eq 16) and the foot-wrench QP (Eqs 22-36)."""

    kp_com: list[float] = field(default_factory=lambda: [64.0, 64.0, 225.0])  # [1/s^2]
    kd_com: list[float] = field(default_factory=lambda: [16.0, 16.0, 30.0])  # [1/s]
    kp_att: list[float] = field(default_factory=lambda: [64.0, 64.0, 32.0])  # [1/s^2]
    kd_att: list[float] = field(default_factory=lambda: [12.0, 12.0, 8.6])  # [1/s]
    weights: list[float] = field(default_factory=lambda: [1.0] * 6)  # diag of C1 (Eq 26)
    eps: float = 1e-3  # [-] weight of the left/right balance term (Eq 24)
    zmp_margin: float = 0.01  # [m] shrinks the ZMP box half-sizes d_x, d_y of each sole
    yaw_friction: float = 0.05  # [m] mu', bound of |n_z| per unit f_z (yaw friction)
    # [-] the QP's friction coefficient is this fraction of the contact's (a margin: the
    # wrench it asks for stays inside the cone the plant enforces)
    friction_margin: float = 0.9
    # On a non-flat terrain the controller is told (WalkConfig.known_terrain), instead of
    # zmp_margin and of one ZMP box in every phase: [m] the margin, and the half-sizes
    # [d_x, d_y] of each sole's box while both feet support (null: the single-support box).
    # They keep the centres of pressure off the soles' edges on slopes and stairs, where the
    # QP's request reaches its box (docs/decisions.md, "Centre of pressure in the load
    # transfer"); on flat ground the paper's box is kept.
    terrain_zmp_margin: float = 0.02
    terrain_double_support_box: typing.Optional[list[float]] = field(  # noqa: UP045
        default_factory=lambda: [0.05, 0.025]
    )
    # [-] in single support while the step answers a push (its landing point moved by the
    # step adjustment, gait.adaptation, by more than control.step_adjust.PUSHED_STEP), the
    # sagittal COM feedback of Eq 16 is scaled by 1 - push_yield: the posture controller
    # leaves that part of the push to the step instead of tipping the body to fight it
    # (control.posture.yield_to_step; 0: the paper's; no effect without adaptation)
    push_yield: float = 0.5
    # [-] the hip strategy: in the same phase the QP's weights of the moment about the COM's
    # horizontal axes (w4, w5 of Eq 26) are scaled by hip_weight, so the QP meets the COM
    # force and lets the body turn (angular momentum) where the soles cannot give both
    # (1: the paper's; no effect without adaptation)
    hip_weight: float = 1.0

    def __post_init__(self):
        for name in (
            "kp_com",
            "kd_com",
            "kp_att",
            "kd_att",
            "weights",
            "terrain_double_support_box",
        ):
            setattr(self, name, as_float_list(getattr(self, name)))
        self.validate()

    def validate(self, prefix: str = "posture") -> None:
        """Raise ConfigError naming the first invalid field; return None when all are valid."""
        p = f"{prefix}."
        for name in ("kp_com", "kd_com", "kp_att", "kd_att"):
            vector(p + name, getattr(self, name), 3, lo=0.0)
        vector(p + "weights", self.weights, 6, lo=0.0, lo_open=True)
        in_range(p + "eps", self.eps, 0.0, lo_open=True)
        in_range(p + "zmp_margin", self.zmp_margin, 0.0, 0.05, hi_open=True, unit="m")
        in_range(p + "yaw_friction", self.yaw_friction, 0.0, unit="m")
        in_range(p + "friction_margin", self.friction_margin, 0.0, 1.0, lo_open=True)
        in_range(p + "push_yield", self.push_yield, 0.0, 1.0)
        in_range(p + "hip_weight", self.hip_weight, 0.0, 1.0, lo_open=True)
        in_range(
            p + "terrain_zmp_margin", self.terrain_zmp_margin, 0.0, 0.05, hi_open=True, unit="m"
        )
        if self.terrain_double_support_box is not None:
            vector(p + "terrain_double_support_box", self.terrain_double_support_box, 2, lo=0.0,
                    lo_open=True, unit="m")  # fmt: skip

    def contact_box(self, half_length: float, half_width: float, terrain_known: bool):
        """Return the QP's ZMP box of a sole of the given half-sizes [m]: (d_x, d_y) in single
        support and (d_x, d_y) or None in double support (ConfigError if they do not fit)."""
        margin = self.terrain_zmp_margin if terrain_known else self.zmp_margin
        name = "posture.terrain_zmp_margin" if terrain_known else "posture.zmp_margin"
        box = (half_length - margin, half_width - margin)
        if min(box) <= 0.0:
            raise ConfigError(name, f"{margin} m leaves no ZMP box in the {2 * half_width} m sole")
        double = self.terrain_double_support_box if terrain_known else None
        if double is not None and not (0.0 < double[0] <= box[0] and 0.0 < double[1] <= box[1]):
            raise ConfigError(
                "posture.terrain_double_support_box",
                f"must fit the single-support box {box[0]:g} x {box[1]:g} m, got {double}",
            )
        return box, None if double is None else tuple(double)


@dataclass
class ContactConfig:
    """Contact with the environment (paper: impulse contact, Coulomb friction, restitution)."""

    friction: float = 0.8  # [-] Coulomb friction coefficient mu
    restitution: float = 0.0  # [-] restitution coefficient lambda, 0 = plastic impact
    # impulse plant only: the steps its exact shortcuts do not certify are solved first by
    # the compiled, KKT-certified interior point (True), then by Clarabel through
    # MathematicalProgram if it does not certify; False: Clarabel directly
    interior_point: bool = True

    def __post_init__(self):
        self.validate()

    def validate(self, prefix: str = "contact") -> None:
        """Raise ConfigError naming the first invalid field; return None when all are valid."""
        p = f"{prefix}."
        in_range(p + "friction", self.friction, 0.0, 2.0, lo_open=True)
        in_range(p + "restitution", self.restitution, 0.0, 1.0)
        if not isinstance(self.interior_point, bool):
            raise ConfigError(
                p + "interior_point", f"must be true or false, got {self.interior_point!r}"
            )


def check_steering(prefix: str, lateral_velocity, yaw_rate, T: float, max_step_yaw: float):
    """Raise ConfigError unless |lateral_velocity| <= MAX_LATERAL_VELOCITY and the yaw per
    step |yaw_rate| T <= max_step_yaw (fields named with prefix)."""
    in_range(prefix + "lateral_velocity", lateral_velocity, -MAX_LATERAL_VELOCITY,
              MAX_LATERAL_VELOCITY, unit="m/s")  # fmt: skip
    w = in_range(prefix + "yaw_rate", yaw_rate, unit="rad/s")
    if abs(w) * T > max_step_yaw + 1e-12:
        raise ConfigError(
            prefix + "yaw_rate",
            f"turns {abs(w) * T:g} rad per step (|yaw_rate| * step_period), more than "
            f"gait.max_step_yaw = {max_step_yaw:g} rad",
        )


MAX_LATERAL_VELOCITY = 0.2  # [m/s] the sideways command's bound (the feet step out v_y T)


@dataclass
class CommandConfig:
    """One entry of the command timeline (`WalkConfig.commands`; control.steering): from time
    t [s] on (from the first step that starts then or later), the fields given; those left
    out keep their previous values (at first: gait.velocity, lateral_velocity, yaw_rate)."""

    t: float = 0.0  # [s]
    velocity: typing.Optional[float] = None  # [m/s] forward, heading frame  # noqa: UP045
    lateral_velocity: typing.Optional[float] = None  # [m/s] to the left  # noqa: UP045
    yaw_rate: typing.Optional[float] = None  # [rad/s] counterclockwise  # noqa: UP045


@dataclass
class PushConfig:
    """A push on the robot (`biped_drake.sim.disturbances.Push`): DESIGN "Disturbances"."""

    time: float = 0.0  # [s] start
    force: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # [N] in W
    duration: float = 0.1  # [s]
    body: str = ""  # link name; "" = the base (torso)

    def __post_init__(self):
        self.force = as_float_list(self.force)

    def validate(self, prefix: str = "pushes[0]") -> None:
        """Raise ConfigError naming the first invalid field; return None when all are valid."""
        p = f"{prefix}."
        in_range(p + "time", self.time, 0.0, unit="s")
        vector(p + "force", self.force, 3)
        in_range(p + "duration", self.duration, 0.0, lo_open=True, unit="s")
        if not isinstance(self.body, str):
            raise ConfigError(p + "body", f"must be a link name, got {self.body!r}")

    def push(self):
        """Return this push as a `biped_drake.sim.disturbances.Push`."""
        from biped_drake.sim.disturbances import Push

        return Push(self.time, tuple(self.force), self.duration, self.body)


@dataclass
class WalkConfig:
    """Everything one walking run needs; defaults reproduce the paper's SIMULATION RESULTS."""

    model: str = "biped20.urdf"  # shipped model name (biped_drake.model_path) or a file path
    duration: float = 10.0  # [s] simulated time
    time_step: float = 2.0**-10  # [s] plant step in (0, 0.002]; exact in binary (drake#15021)
    control_ticks: int = 4  # upper-layer control period = control_ticks * time_step (~3.9 ms)
    gait: GaitConfig = field(default_factory=GaitConfig)
    posture: PostureConfig = field(default_factory=PostureConfig)
    contact: ContactConfig = field(default_factory=ContactConfig)
    plant: str = "impulse"  # "impulse" (the paper's simulator) or "drake" (MultibodyPlant)
    meshcat: bool = False  # show the run live in Drake's Meshcat
    # plant steps between checks of the Newton-Euler H, b against MultibodyPlant (the
    # diagram's DynamicsVerifier; 512 = every 0.5 s); 0 = no verifier in the diagram
    verify_every: int = 512
    # the world of both plants: a terrain spec (biped_drake.model.terrain.terrain_from_spec,
    # e.g. "step:0.02" or "slope:5"); the controller is told it unless blind
    terrain: str = "flat"
    blind: bool = False  # the controller assumes flat ground at z = 0 whatever the terrain
    pushes: list[PushConfig] = field(default_factory=list)  # pushes on the robot
    # the command timeline: [{t: 0, velocity: 0.25}, {t: 4, yaw_rate: 0.3}, ...] (steering)
    commands: list[CommandConfig] = field(default_factory=list)

    def terrain_model(self):
        """Return the Terrain of the ``terrain`` spec (ConfigError naming the field if bad)."""
        from biped_drake.model.terrain import terrain_from_spec

        try:
            return terrain_from_spec(self.terrain)
        except (TypeError, ValueError) as err:
            raise ConfigError("terrain", str(err)) from None

    def __post_init__(self):
        self.validate()

    @property
    def control_period(self) -> float:
        """Return the control period control_ticks * time_step [s]."""
        return self.control_ticks * self.time_step

    def validate(self) -> None:
        """Raise ConfigError naming the first invalid field; return None when all are valid."""
        if not isinstance(self.model, str) or not self.model.strip():
            raise ConfigError("model", f"must be a non-empty file name or path, got {self.model!r}")
        in_range("duration", self.duration, 0.0, lo_open=True, unit="s")
        try:
            dt = in_range("time_step", self.time_step, 0.0, MAX_TIME_STEP, lo_open=True, unit="s")
        except ConfigError as err:
            raise ConfigError(
                "time_step",
                f"{err.reason} (explicit Euler: the default walk diverges at coarser steps, "
                "e.g. at t = 2.2 s with 2^-8 s)",
            ) from None
        n = self.control_ticks
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ConfigError("control_ticks", f"must be an integer >= 1, got {n!r}")
        for name, cls in (
            ("gait", GaitConfig),
            ("posture", PostureConfig),
            ("contact", ContactConfig),
        ):
            sub = getattr(self, name)
            if not isinstance(sub, cls):
                raise ConfigError(name, f"must be a {cls.__name__}, got {type(sub).__name__}")
            sub.validate(name)
        if n * dt > self.gait.step_period / 10.0:
            raise ConfigError(
                "control_ticks",
                f"control period control_ticks * time_step = {n * dt:g} s must be at most "
                f"gait.step_period / 10 = {self.gait.step_period / 10.0:g} s",
            )
        choice("plant", self.plant, PLANTS)
        if not isinstance(self.meshcat, bool):
            raise ConfigError("meshcat", f"must be true or false, got {self.meshcat!r}")
        k = self.verify_every
        if isinstance(k, bool) or not isinstance(k, int) or k < 0:
            raise ConfigError("verify_every", f"must be an integer >= 0 (plant steps), got {k!r}")
        self.terrain_model()
        if not isinstance(self.blind, bool):
            raise ConfigError("blind", f"must be true or false, got {self.blind!r}")
        self._validate_pushes()
        self._validate_commands()

    def known_terrain(self):
        """Return the Terrain the controller is told (None: blind, or flat ground z = 0)."""
        from biped_drake.control.footholds import is_flat_ground

        terrain = self.terrain_model()
        return None if self.blind or is_flat_ground(terrain) else terrain

    @property
    def steered(self) -> bool:
        """Return True when the walk is steered (a lateral velocity, a yaw rate or a command
        timeline): its gait is `control.steering.SteeredGait`, not the paper's straight one."""
        g = self.gait
        return bool(self.commands) or g.lateral_velocity != 0.0 or g.yaw_rate != 0.0

    def command_timeline(self) -> list:
        """Return the timeline as `control.steering.Command`s (fields left out filled in)."""
        from biped_drake.control.steering import Command

        g = self.gait
        now = {"velocity": g.velocity, "lateral_velocity": g.lateral_velocity,
               "yaw_rate": g.yaw_rate}  # fmt: skip
        out = [Command(0.0, **now)]
        for c in self.commands:
            for key in now:
                if getattr(c, key) is not None:
                    now[key] = getattr(c, key)
            out.append(Command(float(c.t), **now))
        return out

    def _validate_commands(self) -> None:
        """Raise ConfigError for a bad command entry or times out of order."""
        if not isinstance(self.commands, list):
            raise ConfigError("commands", f"must be a list of commands, got {self.commands!r}")
        g, last = self.gait, 0.0
        for i, c in enumerate(self.commands):
            name = f"commands[{i}]"
            if not isinstance(c, CommandConfig):
                raise ConfigError(name, f"must be a CommandConfig, got {type(c).__name__}")
            t = in_range(name + ".t", c.t, 0.0, unit="s")
            if t < last:
                raise ConfigError(
                    name + ".t", f"{t:g} s is before the previous command ({last:g} s)"
                )
            last = t
            if c.velocity is not None:
                in_range(name + ".velocity", c.velocity, 0.0, 0.6, unit="m/s")
                if c.velocity * g.step_period > g.max_step_length:
                    raise ConfigError(
                        name + ".velocity",
                        f"step length velocity * step_period = {c.velocity * g.step_period:g} m "
                        f"exceeds gait.max_step_length = {g.max_step_length:g} m",
                    )
            check_steering(
                name + ".",
                0.0 if c.lateral_velocity is None else c.lateral_velocity,
                0.0 if c.yaw_rate is None else c.yaw_rate,
                g.step_period, g.max_step_yaw,
            )  # fmt: skip

    def _validate_pushes(self) -> None:
        """Raise ConfigError for a bad push, one after the run, or pushes on two bodies."""
        if not isinstance(self.pushes, list):
            raise ConfigError("pushes", f"must be a list of pushes, got {self.pushes!r}")
        for i, push in enumerate(self.pushes):
            name = f"pushes[{i}]"
            if not isinstance(push, PushConfig):
                raise ConfigError(name, f"must be a PushConfig, got {type(push).__name__}")
            push.validate(name)
            if push.time >= self.duration:
                raise ConfigError(
                    f"{name}.time",
                    f"{push.time:g} s is not before the end of the run ({self.duration:g} s)",
                )
        bodies = {p.body for p in self.pushes}
        if len(bodies) > 1:
            raise ConfigError("pushes", f"all pushes must act on one body, got {sorted(bodies)}")

    def model_file(self) -> Path:
        """Return the model file's absolute path: a shipped model name first, else a path."""
        name = self.model
        if Path(name).name == name:  # a bare name: look among the shipped models first
            try:
                return model_path(name)
            except FileNotFoundError:
                pass
        path = Path(name).expanduser()
        if path.is_dir():
            raise IsADirectoryError(f"model: {name!r} is a directory, not a URDF/SDFormat file")
        if not path.is_file():
            raise FileNotFoundError(
                f"model: {name!r} is neither a shipped model (in {models_dir()}) nor a file"
            )
        return path.resolve()


_YAML_FUNCTIONS = ("config_to_dict", "dump_config", "load_config")


def __getattr__(name: str):
    """Return load_config, dump_config, config_to_dict: reading and writing a WalkConfig as
    YAML lives in biped_drake.config_yaml (imported on first use, no import cycle)."""
    if name in _YAML_FUNCTIONS:
        from biped_drake import config_yaml

        return getattr(config_yaml, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
