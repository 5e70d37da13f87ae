"""Touchdown by contact (`gait.touchdown: contact`): the step clock read from the plan, the
swing's extension below its landing point, and walks whose steps follow the actual
touchdowns.

References: the fixed schedule (`GaitSchedule.phase`) for steps that start on their
nominal ticks, finite differences for the extension's rate, and the schedule's ticks for
the walks' step starts.
"""

from __future__ import annotations

import numpy as np
import pytest

from biped_drake.config import ConfigError, GaitConfig, WalkConfig
from biped_drake.control.plan import PLAN_SIZE, PLAN_STANCE, PLAN_START, PLAN_STEP, StepClock
from biped_drake.control.swing import EXTENSION_RISE, swing_extension
from biped_drake.gait import DOUBLE, GaitSchedule
from biped_drake.walking.run import run_walk

SCHEDULE = GaitSchedule.from_seconds(2.0**-10, 1.0, 0.5, 0.05)


def _plan(k: int, start: int) -> np.ndarray:
    plan = np.zeros(PLAN_SIZE)
    plan[PLAN_STEP], plan[PLAN_STANCE] = k, SCHEDULE.stance_of(k)
    StepClock(SCHEDULE).start(plan, start)
    return plan


def test_the_clock_of_steps_on_their_nominal_ticks_is_the_schedule():
    """For steps started on the schedule's ticks the clock's support and swing phase equal
    GaitSchedule.phase's at every tick of the step (exactly), and nothing is late."""
    clock = StepClock(SCHEDULE)
    for k in (0, 1, 4):
        start = SCHEDULE.step_start_tick(k)
        plan = _plan(k, start)
        for n in range(start, start + SCHEDULE.step_ticks):
            ph = SCHEDULE.phase(n)
            assert clock.support(plan, n) == ph.support
            assert clock.swing_phase(plan, n) == ph.swing_phase
            assert clock.late(plan, n) == 0.0
    before = _plan(-1, 0)
    assert clock.support(before, 10) == DOUBLE and clock.swing_phase(before, 10) == -1.0


def test_a_late_step_holds_its_swing_phase_and_counts_its_extension():
    """Past its nominal end a step stays in single support on its stance foot with m = 1,
    late by whole ticks; a step started off the schedule's ticks keeps its own phases."""
    clock = StepClock(SCHEDULE)
    start = SCHEDULE.step_start_tick(3) + 17  # a step started 17 ticks late
    plan = _plan(3, start)
    n_T, n_ds = SCHEDULE.step_ticks, SCHEDULE.ds_ticks
    assert clock.support(plan, start + n_ds - 1) == DOUBLE
    assert clock.support(plan, start + n_ds) == plan[PLAN_STANCE]
    assert clock.swing_phase(plan, start + n_ds) == 0.0
    for extra in (0, 1, 40):
        n = start + n_T + extra
        assert clock.swing_phase(plan, n) == 1.0
        assert clock.support(plan, n) == plan[PLAN_STANCE]
        assert clock.late(plan, n) == extra * SCHEDULE.time_step


def test_the_extension_starts_at_rest_and_tends_to_its_speed():
    """d(0) = d'(0) = 0, the rate is d's derivative (central differences, 1e-9 m/s) and
    tends to the speed; the depth after tau is below speed * tau."""
    assert swing_extension(0.0, 0.3) == (0.0, 0.0)
    assert swing_extension(-1.0, 0.3) == (0.0, 0.0)
    for tau in (1e-3, 0.01, 0.05, 0.2):
        eps = 1e-7
        fd = (swing_extension(tau + eps, 0.3)[0] - swing_extension(tau - eps, 0.3)[0]) / (2 * eps)
        depth, rate = swing_extension(tau, 0.3)
        assert rate == pytest.approx(fd, abs=1e-9)
        assert 0.0 < depth < 0.3 * tau and 0.0 < rate < 0.3
    assert swing_extension(100 * EXTENSION_RISE, 0.3)[1] == pytest.approx(0.3, rel=1e-3)


def test_touchdown_config_is_checked():
    for field, value in (
        ("touchdown", "force"), ("touchdown_force", 0.0), ("earliest_touchdown", 0.0),
        ("max_swing_extension", -0.1), ("extension_speed", 3.0),
        ("early_touchdown_height", -0.01),
    ):  # fmt: skip
        with pytest.raises(ConfigError, match=f"gait.{field}"):
            GaitConfig(**{field: value})


def _starts(result, config):
    """Return the ticks at which steps 0, 1, ... started (the plan's PLAN_START)."""
    plan = result.log["plan"]
    return np.unique(plan[plan[:, PLAN_STEP] >= 0][:, PLAN_START]).astype(int)


@pytest.mark.slow
def test_on_flat_ground_every_step_starts_on_its_nominal_tick():
    """The default walk with adaptation and touchdown by contact (6 s): every touchdown is
    detected within the nominal swing (the sole touches in its last millimetres, before or
    at the nominal tick, and the step starts on that tick); the metrics stay within the
    nominal targets."""
    g = GaitConfig(adaptation=True, touchdown="contact")
    config = WalkConfig(duration=6.0, verify_every=0, gait=g)
    result = run_walk(config)
    assert result.outcome == "completed"
    schedule = GaitSchedule.from_seconds(config.time_step, 1.0, 0.5, 0.05)
    starts = _starts(result, config)
    assert len(starts) >= 10
    assert list(starts) == [schedule.step_start_tick(k) for k in range(len(starts))]
    assert result.metrics["com_rms_error"] <= 1e-3
    assert result.metrics["zmp_margin_min"] >= 0.020


@pytest.mark.slow
def test_the_steps_follow_the_touchdowns_on_blind_steps():
    """A blind step down of 2 cm: the swing onto the lower tread goes on down past its
    nominal end and the next step starts when that sole lands (late, within the extension
    limit); a blind step up of 2 cm: the swing onto it ends before its nominal tick (early).
    (Whether these walks then go on is the terrain sweep's measure: README.)"""
    for terrain, sign in (("step:-0.02", +1), ("step:0.02", -1)):
        g = GaitConfig(adaptation=True, touchdown="contact")
        config = WalkConfig(duration=5.0, verify_every=0, gait=g, terrain=terrain, blind=True)
        result = run_walk(config)
        starts = _starts(result, config)
        durations = np.diff(starts) - (starts[2] - starts[1])  # ticks off the nominal step
        off = durations[np.nonzero(durations)[0]]
        assert off.size >= 1, terrain
        assert np.sign(off[0]) == sign, (terrain, off)
        if sign > 0:
            assert off[0] * config.time_step <= g.max_swing_extension


@pytest.mark.slow
def test_a_blind_step_up_is_walked_on_with_touchdown_by_contact():
    """A blind 2 cm step up (10 s walks, adaptation on): with the swing ended by time the
    landing foot is driven into the higher tread and the walk falls; ended by contact (the
    sole loaded early, the step started then, the DIPM planning from the nominal-time state)
    it walks on at >= 80 % of the commanded speed (the terrain sweep's pass)."""
    outcomes = {}
    for touchdown in ("time", "contact"):
        g = GaitConfig(adaptation=True, touchdown=touchdown)
        config = WalkConfig(duration=10.0, verify_every=0, gait=g, terrain="step:0.02", blind=True)
        outcomes[touchdown] = run_walk(config)
    assert outcomes["time"].outcome == "fell"
    assert outcomes["contact"].outcome == "completed"
    assert outcomes["contact"].metrics["mean_speed"] >= 0.8 * 0.25


@pytest.mark.slow
def test_a_light_touch_in_the_final_descent_keeps_the_nominal_ticks():
    """0.4 m/s, 0.5 s/step on flat ground: the swing reaches its landing point at rest and
    its sole is barely loaded at the nominal tick; at the 30 N touchdown force every other
    step starts ~11 ms late (measured: 522-524 ticks instead of 512), with gait.touch_force
    5 N every step starts on its nominal tick."""

    def starts(touch_force):
        g = GaitConfig(adaptation=True, step_timing=True, touchdown="contact", velocity=0.4,
                       touch_force=touch_force)  # fmt: skip
        config = WalkConfig(duration=4.0, verify_every=0, gait=g)
        result = run_walk(config)
        assert result.outcome == "completed"
        return np.diff(_starts(result, config))

    step = GaitSchedule.from_seconds(1.0 / 1024, 1.0, 0.5, 0.05).step_ticks
    late = starts(0.0)
    assert np.any(late[1:] > step)  # the first step is the initial movement's
    on_time = starts(5.0)
    assert np.all(on_time[1:] == step)
