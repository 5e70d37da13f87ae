"""Step timing adaptation (control.step_timing, the StepClock's re-timed phase, and the
FootstepPlanner's use of them).

References: the LIPM closed form (`dipm.lipm_closed_form`, tested against numerical
integration in test_pendulum) for the capture point at a touchdown; a brute-force search over
the candidate ticks for Eq (2)'s minimum; finite differences for the re-timed phase's rate;
walks of the adapted controller with and without the step timing.
"""

from __future__ import annotations

import numpy as np
import pytest

from biped_drake.config import ConfigError, GaitConfig, PushConfig, WalkConfig
from biped_drake.control import dipm
from biped_drake.control.plan import (
    PLAN_SIZE,
    PLAN_STANCE,
    PLAN_START,
    PLAN_STEP,
    PLAN_TIMING,
    StepClock,
)
from biped_drake.control.step_adjust import StepLimits, adjusted_landing, capture_point
from biped_drake.control.step_timing import (
    REACH_TOLERANCE,
    StepTiming,
    choose_touchdown,
    retimed_delta,
)
from biped_drake.gait import GaitSchedule
from biped_drake.walking.run import run_walk

OMEGA = 4.7  # [1/s] about this robot's sqrt(g / z_c)
H = 2.0**-10  # [s] the default time step
LIMITS = StepLimits(0.3, (0.11, 0.36), 1.0)
SCHEDULE = GaitSchedule.from_seconds(H, 1.0, 0.5, 0.05)
# swings of 0.25 s to the nominal 0.45 s plus 0.1 s, 20 ms left at least, every 4 ticks
TIMING = StepTiming(256, 461 + 102, 20, 4, 0.05)


def _xi_at(p0, v0, pivot, s):
    """Return the capture point (2,) s [s] later of the LIPM from (p0, v0) about pivot."""
    p, v, _ = dipm.lipm_closed_form(np.asarray(p0), np.asarray(v0), np.asarray(pivot), OMEGA, s)
    return capture_point(p, v, OMEGA)


def test_the_retimed_landing_keeps_the_planned_capture_point_offset():
    """Two LIPMs about the pivot (the plan and a pushed state): landing at u + retimed_delta
    tau ahead puts the pushed capture point then, relative to the landing, where the plan's
    was relative to u at its nominal touchdown tau_0 ahead (1e-12 m); at tau = tau_0 it is
    step_adjust.landing_error's delta exactly."""
    from biped_drake.control.step_adjust import landing_error

    rng = np.random.default_rng(3)
    for _ in range(50):
        q = rng.normal(size=2) * 0.1
        p_plan, v_plan = q + rng.normal(size=2) * 0.05, rng.normal(size=2) * 0.3
        p_push, v_push = p_plan + rng.normal(size=2) * 0.01, v_plan + rng.normal(size=2) * 0.2
        u = q + rng.normal(size=2) * 0.2
        tau_0, tau = rng.uniform(0.05, 0.45), rng.uniform(0.02, 0.6)
        xi, xi_plan = _xi_at(p_push, v_push, q, 0.0), _xi_at(p_plan, v_plan, q, 0.0)
        delta = retimed_delta(xi, xi_plan, q, OMEGA, tau_0, tau)
        offset = _xi_at(p_push, v_push, q, tau) - (u + delta)
        planned = _xi_at(p_plan, v_plan, q, tau_0) - u
        np.testing.assert_allclose(offset, planned, rtol=0, atol=1e-12)
        same = retimed_delta(xi, xi_plan, q, OMEGA, tau_0, tau_0, 0.001)
        assert np.array_equal(same, landing_error(xi, xi_plan, OMEGA, tau_0, 0.001))


def _inward_push(dy: float = 0.04):
    """A right stance foot at the origin, the left foot swinging to (0.12, 0.12), the capture
    point pushed dy [m] toward the stance foot's outside (-y) at the step's start."""
    q, u = np.zeros(2), np.array([0.12, 0.12])
    xi_plan = np.array([0.03, 0.008])  # the nominal capture point, 8 mm inside the sole
    return q, u, xi_plan, xi_plan + np.array([0.0, -dy])


def _residual(end, t, nominal, u, xi, xi_plan, q, previous):
    """Return |want - reach| [m] of a touchdown at tick end, from the LIPM closed form."""
    tau, tau_0 = end * H - t, nominal * H - t
    want = u + (_xi_at(xi, 0.0, q, tau) - q) - (_xi_at(xi_plan, 0.0, q, tau_0) - q)
    got = adjusted_landing(want, np.zeros(2), q, 1, LIMITS, previous, tau)
    return float(np.hypot(*(want - got)))


@pytest.mark.parametrize("dy", [0.04, 0.002])
@pytest.mark.parametrize("weight", [0.0, 0.05])
def test_a_push_toward_the_stance_leg_retimes_the_swing_to_eq2s_minimum(dy, weight):
    """The inward push: the landing wanted at the nominal touchdown lies inside the soles'
    bound; the chosen touchdown is the brute-force minimum of Eq (2) over the candidate
    ticks, its residual computed from the LIPM closed form (a capture point at rest is the
    COM of a pendulum at rest: xi(tau) of the state (xi, 0) is xi's divergence). The 4 cm
    push moves the capture point past the pivot, and the shortest swing asks the least
    inward; the 2 mm one leaves it short of the plan on the swing side, and a longer swing
    lets it diverge out to where the soles' bound allows (with the weight, the earliest such
    touchdown: within 1 mm of the reach)."""
    q, u, xi_plan, xi = _inward_push(dy)
    lift_off, nominal = 1000, 1000 + 461
    now = lift_off + 10
    t = now * H
    times = (t, H, lift_off, nominal, nominal)
    r_nominal = _residual(nominal, t, nominal, u, xi, xi_plan, q, u)
    assert r_nominal > 0.005  # out of reach by more than 5 mm
    timing = StepTiming(256, 461 + 102, 20, 4, weight)
    end, delta = choose_touchdown(timing, times, u, xi, xi_plan, q, OMEGA, q, 1, LIMITS, u)

    def cost(e):
        r = _residual(e, t, nominal, u, xi, xi_plan, q, u)
        return r * r + (weight * (e - nominal) * H) ** 2

    ends = timing.end_ticks(lift_off, now, nominal, nominal)
    assert end == min(ends, key=cost)
    tau = end * H - t
    np.testing.assert_array_equal(delta, retimed_delta(xi, xi_plan, q, OMEGA, nominal * H - t, tau))
    if dy == 0.04:
        assert end == ends[0] == lift_off + 257  # the shortest swing on the 4-tick grid
    else:
        assert nominal < end < ends[-1]
        if weight > 0.0:
            assert _residual(end, t, nominal, u, xi, xi_plan, q, u) < 1e-3


def test_a_reachable_landing_keeps_its_timing():
    """The same step with the capture point where the plan has it (and 5 mm off, within
    reach): the touchdown stays where it is planned, the delta that of that touchdown."""
    q, u, xi_plan, _ = _inward_push()
    lift_off, current, nominal = 1000, 1000 + 430, 1000 + 461
    t = (lift_off + 50) * H
    for xi in (xi_plan, xi_plan + np.array([0.005, 0.0])):
        times = (t, H, lift_off, current, nominal)
        end, delta = choose_touchdown(TIMING, times, u, xi, xi_plan, q, OMEGA, q, 1, LIMITS, u)
        assert end == current
        tau, tau_0 = current * H - t, nominal * H - t
        np.testing.assert_array_equal(delta, retimed_delta(xi, xi_plan, q, OMEGA, tau_0, tau))
        assert _residual(end, t, nominal, u, xi, xi_plan, q, u) <= REACH_TOLERANCE


def test_without_a_stretch_a_short_capture_point_keeps_the_nominal_touchdown():
    """The 2 mm inward push with max_swing_ticks at the nominal swing (gait.max_swing_stretch
    0, the default): shortening would ask for a landing farther inside the bound, so the
    touchdown stays nominal."""
    q, u, xi_plan, xi = _inward_push(0.002)
    lift_off, nominal = 1000, 1461
    times = ((lift_off + 10) * H, H, lift_off, nominal, nominal)
    short = StepTiming(256, 461, 20, 4, 0.05)
    assert choose_touchdown(short, times, u, xi, xi_plan, q, OMEGA, q, 1, LIMITS, u)[0] == nominal


def test_candidate_ticks_stay_within_the_limits():
    """Every candidate but the current one lies in [lift-off + min swing, lift-off + max
    swing] and at least min_remaining ticks ahead; the nominal tick is one of them when
    within; before lift-off the shortest swing counts from the lift-off."""
    rng = np.random.default_rng(5)
    for _ in range(200):
        lift_off = int(rng.integers(100, 5000))
        now = lift_off + int(rng.integers(-51, 450))
        nominal = lift_off + 461
        current = nominal + int(rng.integers(-150, 60))
        ends = TIMING.end_ticks(lift_off, now, current, nominal)
        assert ends == sorted(set(ends)) and current in ends
        lo = max(lift_off + TIMING.min_swing_ticks, now + TIMING.min_remaining_ticks)
        hi = lift_off + TIMING.max_swing_ticks
        assert all(lo <= e <= hi for e in ends if e != current)
        if lo <= nominal:
            assert nominal in ends
    with pytest.raises(ValueError, match="min <= max"):
        StepTiming(300, 200, 20, 4, 0.05)
    with pytest.raises(ValueError, match="weight"):
        StepTiming(200, 300, 20, 4, -1.0)


def _plan(k: int, start: int, clock: StepClock) -> np.ndarray:
    plan = np.zeros(PLAN_SIZE)
    plan[PLAN_STEP], plan[PLAN_STANCE] = k, SCHEDULE.stance_of(k)
    clock.start(plan, start)
    return plan


def test_a_retimed_swing_keeps_its_phase_continuous_and_lands_at_its_new_end():
    """A swing re-timed at tick n to end earlier: its phase at n is unchanged, rises at the
    pace 1 / swing_duration (exact differences), reaches 1 at the new end and holds; the
    clock's nominal plan has the schedule's pace."""
    clock = StepClock(SCHEDULE)
    start = SCHEDULE.step_start_tick(4)
    plan = _plan(4, start, clock)
    assert plan[PLAN_START] == start
    assert clock.swing_duration(plan) == SCHEDULE.swing_duration
    n = start + SCHEDULE.ds_ticks + 100
    m = clock.swing_phase(plan, n)
    new_end = start + SCHEDULE.step_ticks - 120
    plan[PLAN_TIMING] = [n, m, new_end]
    assert clock.swing_phase(plan, n) == m and clock.end(plan) == new_end
    rate = 1.0 / clock.swing_duration(plan)
    for j in (n, n + 7, new_end - 1):
        step = (clock.swing_phase(plan, j + 1) - clock.swing_phase(plan, j)) / H
        assert step == pytest.approx(rate, rel=1e-9)
    assert clock.swing_phase(plan, new_end) == 1.0 and clock.late(plan, new_end) == 0.0
    assert clock.swing_phase(plan, new_end + 5) == 1.0 and clock.late(plan, new_end + 5) == 5 * H


def test_step_timing_config_is_checked():
    """Bad values name their field (ConfigError); the timing needs the step adjustment and
    a nominal swing no shorter than the shortest one."""
    with pytest.raises(ConfigError, match="gait.step_timing"):
        GaitConfig(step_timing=True)
    with pytest.raises(ConfigError, match="gait.step_timing"):
        GaitConfig(adaptation=True, step_timing="yes")
    with pytest.raises(ConfigError, match="gait.min_swing"):
        GaitConfig(adaptation=True, step_timing=True, min_swing=0.46)
    for field, value in (("min_swing", 0.0), ("max_swing_stretch", -0.1), ("timing_weight", -1)):
        with pytest.raises(ConfigError, match=f"gait.{field}"):
            GaitConfig(**{field: value})
    GaitConfig(step_period=0.3, min_swing=0.26)  # off: the shortest swing is not checked


def _walk(timing: bool, push: float | None, duration: float):
    g = GaitConfig(adaptation=True, step_timing=timing)
    pushes = [] if push is None else [PushConfig(3.0, [0.0, -push / 0.1, 0.0], 0.1)]
    return run_walk(WalkConfig(duration=duration, verify_every=0, gait=g, pushes=pushes))


@pytest.mark.slow
def test_an_undisturbed_walk_is_the_adapted_walk_exactly():
    """The 6 s default walk with adaptation: with the step timing on, no swing is re-timed
    and the state log is bitwise the one without it (the planner's per-tick clock acts on the
    same ticks); COM RMS <= 1 mm, ZMP margin >= 20 mm."""
    with_timing, without = _walk(True, None, 6.0), _walk(False, None, 6.0)
    assert with_timing.outcome == without.outcome == "completed"
    assert np.array_equal(with_timing.log["x"], without.log["x"])
    plan = with_timing.log["plan"]
    walking = plan[:, PLAN_STEP] >= 0
    ends = plan[walking][:, PLAN_TIMING][:, 2] - plan[walking][:, PLAN_START]
    assert np.all(ends == SCHEDULE.step_ticks)
    assert with_timing.metrics["com_rms_error"] <= 1e-3
    assert with_timing.metrics["zmp_margin_min"] >= 0.020


@pytest.mark.slow
def test_a_push_toward_the_stance_leg_is_survived_by_a_shorter_swing():
    """7 N s toward the stance (right) foot at the start of step 4 (t = 3 s), above the
    adapted controller's 6.25 N s (README push map): without the step timing the inward
    landing at the soles' bound meets the stance foot (a fall); with it the swing's planned
    touchdown moves earlier (never below gait.min_swing; as the posture controller brings the
    capture point back, later again), the next step starts at the last one planned, and the
    walk goes on."""
    without, with_timing = _walk(False, 7.0, 6.0), _walk(True, 7.0, 6.0)
    assert without.outcome == "fell"
    assert with_timing.outcome == "completed"
    plan = with_timing.log["plan"]
    step4 = plan[plan[:, PLAN_STEP] == 4]
    start, ends = step4[0, PLAN_START], step4[:, PLAN_TIMING][:, 2]
    lift_off = start + SCHEDULE.ds_ticks
    assert ends.min() < start + SCHEDULE.step_ticks - 0.1 / H  # by more than 0.1 s
    assert (ends.min() - lift_off) * H >= GaitConfig().min_swing - 1e-12
    step5 = plan[plan[:, PLAN_STEP] == 5]
    assert step5[0, PLAN_START] == ends[-1]
