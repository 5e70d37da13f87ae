"""Step adjustment (control.step_adjust and the FootstepPlanner's use of it).

References: the LIPM closed form (`dipm.lipm_closed_form`, itself tested against numerical
integration in test_pendulum) for the capture-point law; hand-computed clamps; walks of the
default diagram with and without `gait.adaptation`.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from biped_drake import run_walk
from biped_drake.config import ConfigError, GaitConfig, WalkConfig, load_config
from biped_drake.control import dipm
from biped_drake.control.plan import (
    PLAN_COP,
    PLAN_P_LAND,
    PLAN_P_STANCE,
    PLAN_SHIFT,
    PLAN_STEP,
    PLAN_U,
    PLAN_W_HAT,
)
from biped_drake.control.step_adjust import (
    StepLimits,
    adjusted_landing,
    capture_point,
    filtered_landing,
    landing_error,
)

OMEGA = 4.7  # [1/s] about this robot's sqrt(g / z_c)
LIMITS = StepLimits(0.3, (0.06, 0.36), 1.0)


def test_landing_error_is_the_capture_point_error_at_touchdown():
    """Two LIPM trajectories about the same stance foot (the plan, and a pushed one): the
    error of Eq (1) computed at t equals their capture points' difference at t + tau (to
    rounding: 1e-12 m), for any t and tau."""
    rng = np.random.default_rng(0)
    for _ in range(50):
        p_st = rng.normal(size=2) * 0.1
        p_plan, v_plan = p_st + rng.normal(size=2) * 0.05, rng.normal(size=2) * 0.3
        p_push, v_push = p_plan + rng.normal(size=2) * 0.01, v_plan + rng.normal(size=2) * 0.2
        t, tau = rng.uniform(0.0, 0.3), rng.uniform(0.0, 0.3)

        def xi_at(p0, v0, s, p_st=p_st):
            p, v, _ = dipm.lipm_closed_form(p0, v0, p_st, OMEGA, s)
            return capture_point(p, v, OMEGA)

        delta = landing_error(xi_at(p_push, v_push, t), xi_at(p_plan, v_plan, t), OMEGA, tau)
        expected = xi_at(p_push, v_push, t + tau) - xi_at(p_plan, v_plan, t + tau)
        np.testing.assert_allclose(delta, expected, rtol=0, atol=1e-12)


def test_landing_error_deadband_is_continuous_and_shrinks_toward_zero():
    """Within the (radial) deadband d the error is zero; outside it e (1 - d^2/|e|^2): same
    direction, continuous at |e| = d, within d^2/|e| of e; tau < 0 counts as 0."""
    xi_plan = np.zeros(2)
    d = 0.005
    assert np.all(landing_error([0.003, -0.004], xi_plan, OMEGA, 0.0, d) == 0.0)  # |e| = d
    e = np.array([0.012, -0.009])  # |e| = 0.015 = 3 d: 8/9 of e
    np.testing.assert_allclose(landing_error(e, xi_plan, OMEGA, 0.0, d), e * 8 / 9, atol=1e-16)
    for scale in (1.0 + 1e-9, 1.0 + 1e-6):  # continuous: -> 0 as |e| -> d from outside
        out = landing_error(np.array([0.003, -0.004]) * scale, xi_plan, OMEGA, 0.0, d)
        assert np.hypot(*out) <= 2.1 * d * (scale - 1.0)
    big = np.array([0.05, 0.0])  # a push: within d^2 / |e| = 0.5 mm of Eq (1)
    assert abs(landing_error(big, xi_plan, OMEGA, 0.0, d)[0] - 0.05 + d * d / 0.05) < 1e-15
    np.testing.assert_allclose(
        landing_error([0.01, 0.0], xi_plan, OMEGA, 0.2), [0.01 * math.exp(OMEGA * 0.2), 0.0]
    )
    assert np.all(landing_error([0.01, 0.0], xi_plan, OMEGA, -1.0) == [0.01, 0.0])


def test_adjusted_landing_stays_inside_the_reach_and_speed():
    """nominal + delta when inside; else clamped to |dx| <= L and sigma dy in [w_min, w_max]
    of the stance foot (both landing sides), and moved at most max_foot_speed * dt."""
    stance = np.array([1.0, -0.06])
    nominal = np.array([1.12, 0.06])  # a left landing (sigma = +1), 0.12 m from the stance
    big = 1.0  # dt [s] large enough for the speed bound not to act
    np.testing.assert_allclose(
        adjusted_landing(nominal, [0.01, 0.02], stance, 1, LIMITS, nominal, big), [1.13, 0.08]
    )
    out = adjusted_landing(nominal, [0.5, 0.5], stance, 1, LIMITS, nominal, big)
    np.testing.assert_allclose(out, [1.3, 0.30])  # x: L = 0.3 ahead; y: w_max = 0.36 out
    out = adjusted_landing(nominal, [-0.5, -0.5], stance, 1, LIMITS, nominal, big)
    np.testing.assert_allclose(out, [0.7, 0.0])  # y: w_min = 0.06 (no crossing)
    right = np.array([1.12, -0.18])  # a right landing (sigma = -1) from a left stance at -0.06
    out = adjusted_landing(right, [0.0, 0.5], stance, -1, LIMITS, right, big)
    np.testing.assert_allclose(out, [1.12, -0.12])  # pushed inward: stops at w_min
    dt = 2.0**-8  # a control period: at most 1 m/s * dt
    out = adjusted_landing(nominal, [0.05, 0.0], stance, 1, LIMITS, nominal, dt)
    np.testing.assert_allclose(out, nominal + [dt, 0.0])
    assert np.all(adjusted_landing(nominal, [0.0, 0.0], stance, 1, LIMITS, nominal, dt) == nominal)


def test_reach_keeps_the_soles_apart():
    """With adaptation, the step adjustment's and the placement QP's inner lateral bound is
    the two soles' width plus 1 cm: the feet's collision boxes (0.1 m wide, read here from
    the URDF) and FOOT_CLEARANCE; a nominal step_width below it is a ConfigError naming
    gait.step_width. The paper's planner keeps its clamp of half a step width."""
    import xml.etree.ElementTree as ET

    from biped_drake.walking.diagram import build_walking_diagram
    from biped_drake.walking.setup import FOOT_CLEARANCE, make_setup

    config = WalkConfig()
    root = ET.parse(config.model_file()).getroot()
    widths = [
        float(link.find("collision/geometry/box").get("size").split()[1])
        for link in root.iter("link")
        if link.get("name") in ("r_foot", "l_foot")
    ]
    assert widths == [0.1, 0.1]
    w_min = sum(widths) / 2 + FOOT_CLEARANCE
    assert make_setup(config).planner.lateral_width == pytest.approx((0.06, 0.36), abs=1e-15)
    adapted = build_walking_diagram(WalkConfig(gait=GaitConfig(adaptation=True)))
    adjustment = adapted.planner.adjustment
    assert adjustment.limits.lateral_width == pytest.approx((w_min, 0.36), abs=1e-15)
    assert adjustment.placement.lateral_width == adjustment.limits.lateral_width
    narrow = GaitConfig(adaptation=True, step_width=w_min - 1e-3)
    with pytest.raises(ConfigError, match="gait.step_width"):
        build_walking_diagram(WalkConfig(gait=narrow))
    build_walking_diagram(WalkConfig(gait=GaitConfig(step_width=w_min - 1e-3)))  # paper's


def test_filtered_landing_is_a_first_order_low_pass():
    """tau = 0 passes the target; otherwise each update moves dt / (tau + dt) of the way, so
    a step of the target is followed as (1 - a)^n (exactly, to rounding), and a target
    alternating by +-8 mm (the jitter seen on a side slope) is attenuated below 3 mm."""
    prev, target = np.array([1.0, 0.06]), np.array([1.01, 0.05])
    dt = 2.0**-8
    assert np.all(filtered_landing(prev, target, dt, 0.0) == target)
    a = dt / (0.02 + dt)
    p = prev.copy()
    for n in range(1, 30):
        p = filtered_landing(p, target, dt, 0.02)
        np.testing.assert_allclose(p - target, (prev - target) * (1 - a) ** n, atol=1e-15)
    p = prev.copy()
    swing = []
    for n in range(200):
        p = filtered_landing(p, prev + [0.0, 0.008 * (-1) ** n], dt, 0.02)
        swing.append(p[1] - prev[1])
    assert np.ptp(swing[100:]) < 0.003


def test_pivot_offsets_stay_on_the_sole():
    """The placement QPs' pivot bounds come from the config (lateral 2 cm by default, the
    sagittal QP only when gait.sagittal_cop_offset > 0); a bound reaching the sole's edge
    (half width 0.05 m; the sagittal range, 0.08 m, is inside this robot's half length 0.1 m)
    is a ConfigError naming the field."""
    from biped_drake.walking.diagram import build_walking_diagram

    adjustment = build_walking_diagram(WalkConfig(gait=GaitConfig(adaptation=True))).planner
    adjustment = adjustment.adjustment
    assert adjustment.placement.cop_limit == 0.02 and adjustment.sagittal is None
    g = GaitConfig(adaptation=True, sagittal_cop_offset=0.04)
    sagittal = build_walking_diagram(WalkConfig(gait=g)).planner.adjustment.sagittal
    assert (sagittal.plane, sagittal.cop_limit, sagittal.lateral_width) == (0, 0.04, (-0.3, 0.3))
    g = GaitConfig(adaptation=True, cop_offset=0.05)  # in the config's range, not the sole's
    with pytest.raises(ConfigError, match="gait.cop_offset.*outside the sole"):
        build_walking_diagram(WalkConfig(gait=g))
    with pytest.raises(ConfigError, match="gait.sagittal_cop_offset"):
        GaitConfig(adaptation=True, sagittal_cop_offset=0.09)  # the config's range: 0.08


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"max_step_length": 0.0}, "max_step_length"),
        ({"max_foot_speed": math.nan}, "max_foot_speed"),
        ({"lateral_width": (0.2, 0.1)}, "lateral_width"),
        ({"lateral_width": (-0.1, 0.1)}, "lateral_width"),
    ],
)
def test_step_limits_refuse_bad_values(kwargs, match):
    args = {"max_step_length": 0.3, "lateral_width": (0.06, 0.36), "max_foot_speed": 1.0}
    with pytest.raises(ValueError, match=match):
        StepLimits(**{**args, **kwargs})


def test_adaptation_config(tmp_path):
    """gait.adaptation is a YAML boolean (off/on, false/true); other values, a non-positive
    foot speed and the adaptation's other fields out of range are ConfigErrors naming the
    field."""
    path = tmp_path / "c.yaml"
    path.write_text("gait: {adaptation: on, max_foot_speed: 0.8}\n")
    config = load_config(path)
    assert config.gait.adaptation is True and config.gait.max_foot_speed == 0.8
    path.write_text("gait: {adaptation: off}\n")
    assert load_config(path).gait.adaptation is False
    with pytest.raises(ConfigError, match="gait.adaptation"):
        GaitConfig(adaptation="yes")
    with pytest.raises(ConfigError, match="gait.max_foot_speed"):
        GaitConfig(max_foot_speed=0.0)
    for field, bad in (
        ("adjust_filter", -0.01), ("adjust_filter", 0.5), ("cop_offset", -0.01),
        ("sagittal_cop_offset", float("nan")), ("lateral_horizon", 1.5),
    ):  # fmt: skip
        with pytest.raises(ConfigError, match=f"gait.{field}"):
            GaitConfig(**{field: bad})
    from biped_drake.config import PostureConfig

    for bad in (-0.1, 1.5, "half"):
        with pytest.raises(ConfigError, match="posture.push_yield"):
            PostureConfig(push_yield=bad)
    for bad in (0.0, 1.5, float("nan")):
        with pytest.raises(ConfigError, match="posture.hip_weight"):
            PostureConfig(hip_weight=bad)


def _steps(log):
    """Return {step k: the plans in force during it (rows)} of a walk's log."""
    plan = log["plan"]
    return {int(k): plan[plan[:, PLAN_STEP] == k] for k in np.unique(plan[:, PLAN_STEP])}


def test_a_push_in_the_swing_moves_the_landing_point_toward_it():
    """A 5 N s push to the left (+y) at mid-swing of step 4 (left foot swinging): with
    adaptation the planned left landing moves left during the push (by cm: the capture-point
    error), then back as the posture controller's ankle strategy absorbs the push; the
    next step's command is shifted by the adjustment in force at the touchdown. Without
    adaptation the landing point is the DIPM's throughout (and the feet collide in step 5:
    the paper's answer to this push steps the right sole into the left one)."""
    push = "3.275,0,50,0,0.1"
    logs = {}
    for adaptation in (False, True):
        config = WalkConfig(duration=4.2, verify_every=0, gait=GaitConfig(adaptation=adaptation))
        config.pushes.append(load_push(push))
        result = run_walk(config)
        if adaptation:
            assert result.outcome == "completed"
        else:
            assert result.outcome == "fell" and "feet collide" in result.reason
            assert result.end_time > 3.6  # the log holds step 5's start
        logs[adaptation] = _steps(result.log)
    paper, adapted = logs[False][4], logs[True][4]
    assert np.all(paper[:, PLAN_P_LAND][:, :2] == paper[:, PLAN_U])
    moved = adapted[:, PLAN_P_LAND][:, :2] - adapted[:, PLAN_U]
    assert 0.02 < moved[:, 1].max() < 0.2  # outward, toward the push
    assert np.abs(moved[:, 0]).max() < moved[:, 1].max()
    # the shift is the adjustment at the step decision, at most one control period (the log
    # period) after the last logged sample: within the foot's speed times that period
    period = WalkConfig().control_period
    shift = logs[True][5][0, PLAN_SHIFT]
    assert np.abs(shift - moved[-1]).max() <= config.gait.max_foot_speed * period
    assert abs(shift[1]) > 0.0
    assert np.all(logs[False][5][:, PLAN_SHIFT] == 0.0)


@pytest.mark.parametrize("cop_offset", [0.0, 0.02])
def test_a_push_toward_the_stance_leg_is_answered_in_two_steps(cop_offset):
    """A 5.2 N s push toward the stance (right) foot in the double support of step 4: the
    left landing moves inward only to the soles' bound (0.11 m from the stance foot: no
    crossover, the soles never meet); the walk goes on. With landings only (cop_offset 0)
    the next step, by the right leg, lands outward of its nominal 0.12 m by more than 1 cm;
    with the ankle strategy the pivot offsets (within their 2 cm bound) take the rest, and
    the steps after the pushed one keep the nominal width within 1 mm."""
    g = GaitConfig(adaptation=True, cop_offset=cop_offset)
    config = WalkConfig(duration=5.0, verify_every=0, gait=g)
    config.pushes.append(load_push("3.0,0,-52,0,0.1"))
    result = run_walk(config)
    assert result.outcome == "completed"
    assert result.log["foot_penetration"].max() == 0.0
    steps = _steps(result.log)
    w_min = 0.11
    gap = steps[4][:, PLAN_P_LAND][:, 1] - steps[4][:, PLAN_P_STANCE][:, 1]  # the left one
    assert gap.min() == pytest.approx(w_min, abs=1e-12)  # held at the bound, never inside it
    assert gap[-1] < w_min + 0.001  # and still there (within 1 mm) at the touchdown
    cop = result.log["plan"][:, PLAN_COP]
    assert np.abs(cop).max() <= cop_offset + 1e-12 and np.all(cop[:, 0] == 0.0)
    for k in (5, 6, 7):  # the right, left, right landings after the pushed step
        last = steps[k][-1]
        width = abs(last[PLAN_P_STANCE][1] - last[PLAN_P_LAND][1])
        if cop_offset == 0.0 and k == 5:
            assert width > 0.12 + 0.01
        elif cop_offset > 0.0:
            assert width == pytest.approx(0.12, abs=0.001)


def load_push(text):
    """Return the PushConfig of a 'T,FX,FY,FZ,DURATION' spec."""
    from biped_drake.config import PushConfig
    from biped_drake.sim.disturbances import parse_push

    p = parse_push(text)
    return PushConfig(p.time, list(p.force), p.duration, p.body)


@pytest.mark.slow
def test_adaptation_keeps_the_nominal_walk_and_survives_a_push_the_paper_does_not():
    """The 10 s default walk with adaptation keeps COM RMS <= 1 mm and the ZMP margin >= 20 mm
    (issue "Recover"); an 8 N s push to the left at mid-swing, beyond the paper's 5.25 N s
    (README push map), and a 1.5 N s one at 80 % of the swing, beyond the paper's 0.25 N s
    (the swing foot must follow a landing point moving in the last 0.09 s, and the next,
    inward, step is held at the soles' bound by the placement QP), are survived with
    adaptation and not without."""
    result = run_walk(WalkConfig(duration=10.0, verify_every=0, gait=GaitConfig(adaptation=True)))
    assert result.outcome == "completed"
    assert result.metrics["com_rms_error"] <= 1e-3
    assert result.metrics["zmp_margin_min"] >= 0.020
    for push in ("3.275,0,80,0,0.1", "3.41,0,15,0,0.1"):
        outcomes = {}
        for adaptation in (False, True):
            g = GaitConfig(adaptation=adaptation)
            config = WalkConfig(duration=7.5, verify_every=0, gait=g)
            config.pushes.append(load_push(push))
            outcomes[adaptation] = run_walk(config).outcome
        # the paper's controller falls (or its state diverges as it does: "stopped")
        assert outcomes[False] in ("fell", "stopped") and outcomes[True] == "completed", push


@pytest.mark.slow
def test_the_sagittal_placement_keeps_the_nominal_walk():
    """With the sagittal placement QP too (pivots up to 4 cm ahead or behind), the 10 s
    default walk keeps COM RMS <= 1 mm and the ZMP margin >= 20 mm, its x pivot offsets
    inside the bound; and the planner's disturbance estimate is not fooled by them (the
    one-step prediction includes the ending step's pivot offset: without it the estimate
    fed the offsets back and the walk fell at 5.3 s)."""
    g = GaitConfig(adaptation=True, sagittal_cop_offset=0.04)
    result = run_walk(WalkConfig(duration=10.0, verify_every=0, gait=g))
    assert result.outcome == "completed"
    assert result.metrics["com_rms_error"] <= 1e-3
    assert result.metrics["zmp_margin_min"] >= 0.020
    plan = result.log["plan"]
    assert np.abs(plan[:, PLAN_COP][:, 0]).max() <= 0.04 + 1e-12
    assert np.abs(plan[:, PLAN_W_HAT][:, 0]).max() < 0.005  # [m]: the COM row of w_hat


@pytest.mark.slow
def test_the_landing_filter_steadies_the_landing_point_on_a_side_slope():
    """A blind 5 deg side slope with touchdown by contact (10 s): unfiltered, the landing
    point moves by 1.6 mm RMS per control period (the capture-point noise, amplified) and
    the walk ends by the stance sole sliding into the swing foot; with gait.adjust_filter
    20 ms it moves less than half as much and the walk completes (measured: 0.57 mm)."""
    change, outcome = {}, {}
    for tau in (0.0, 0.02):
        g = GaitConfig(adaptation=True, touchdown="contact", adjust_filter=tau)
        config = WalkConfig(
            duration=10.0, verify_every=0, gait=g, terrain="side-slope:5", blind=True
        )
        result = run_walk(config)
        plan = result.log["plan"]
        same = plan[1:, PLAN_STEP] == plan[:-1, PLAN_STEP]
        moves = np.linalg.norm(np.diff(plan[:, PLAN_P_LAND][:, :2], axis=0), axis=1)[same]
        change[tau], outcome[tau] = float(np.sqrt(np.mean(moves**2))), result.outcome
    assert outcome[0.02] == "completed"
    assert change[0.02] < 0.5 * change[0.0]


@pytest.mark.slow
def test_the_posture_controller_yields_to_a_step_that_answers_a_backward_push():
    """14 N s backward at mid-swing of step 4 (t = 3.275 s; the README push map's -x cell at
    50 %, 13.75 N s without the yield): with posture.push_yield 0 the posture controller
    drives the COM back onto the step's pendulum with the stance sole's force and leans the
    body back past 30 deg (a fall); with the default 0.5 the walk goes on, and the same 10 s
    walk without a push is bitwise the one without the yield (its landings never move by a
    centimetre)."""
    from biped_drake.config import PostureConfig

    outcomes = {}
    for push_yield in (0.0, 0.5):
        g = GaitConfig(adaptation=True, step_timing=True)
        config = WalkConfig(duration=7.5, verify_every=0, gait=g,
                            posture=PostureConfig(push_yield=push_yield))  # fmt: skip
        config.pushes.append(load_push("3.275,-140,0,0,0.1"))
        result = run_walk(config)
        outcomes[push_yield] = (result.outcome, result.reason)
    assert outcomes[0.0][0] == "fell" and "tilt" in outcomes[0.0][1]
    assert outcomes[0.5][0] == "completed"
    logs = []
    for push_yield in (0.0, 0.5):
        g = GaitConfig(adaptation=True)
        config = WalkConfig(duration=10.0, verify_every=0, gait=g,
                            posture=PostureConfig(push_yield=push_yield))  # fmt: skip
        logs.append(run_walk(config).log["x"])
    assert np.array_equal(logs[0], logs[1])


def test_is_lateral_reads_the_heading_frame():
    """is_lateral: |sideways| > |along| in the frame turned by the heading about z."""
    from biped_drake.control.step_adjust import is_lateral

    assert is_lateral([0.01, 0.02], 0.0) and not is_lateral([0.02, 0.01], 0.0)
    h = math.radians(90.0)  # walking along +y: a move along x is sideways
    assert is_lateral([0.02, 0.01], h) and not is_lateral([0.01, 0.02], h)
    h = math.radians(30.0)
    side = [-math.sin(h), math.cos(h)]
    assert is_lateral(side, h) and not is_lateral([math.cos(h), math.sin(h)], h)
