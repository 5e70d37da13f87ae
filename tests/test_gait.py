"""The gait schedule on the tick grid and the quintic of the initial movement (biped_drake.gait)."""

import numpy as np
import pytest

from biped_drake.gait import DOUBLE, LEFT, RIGHT, GaitSchedule, TickPhases, quintic


def test_schedule_phases():
    """The schedule counts ticks: double support, then swing from m = 0 up to landing."""
    s = GaitSchedule.from_seconds(2**-10, 1.0, 0.5, 0.05, "right")
    assert s.step_ticks == 512 and s.ds_ticks == 51 and s.start_ticks == 1024
    assert s.phase(0).step == -1 and s.phase(1023).support == DOUBLE
    p = s.phase(1024)
    assert (p.step, p.support, p.step_start) == (0, DOUBLE, True)
    p = s.phase(1024 + 51)
    assert (p.support, p.swing_phase) == (RIGHT, 0.0)
    p = s.phase(1024 + 511)
    assert p.support == RIGHT and 0.99 < p.swing_phase < 1.0
    p = s.phase(1024 + 512)
    assert (p.step, p.stance, p.step_start) == (1, LEFT, True)
    with pytest.raises(ValueError, match="double_support"):
        GaitSchedule.from_seconds(2**-10, 1.0, 0.5, 0.6)
    with pytest.raises(ValueError, match="first_support"):
        GaitSchedule.from_seconds(2**-10, 1.0, 0.5, 0.05, "middle")


def test_quintic_boundary_conditions():
    """The quintic meets both end states exactly and its derivatives match (FD)."""
    p, v, a = quintic(1.0, 0.5, -0.2, 2.0, -0.3, 0.7, 1.5, np.array([0.0, 1.5]))
    assert (
        np.allclose(p, [1.0, 2.0]) and np.allclose(v, [0.5, -0.3]) and np.allclose(a, [-0.2, 0.7])
    )
    t, h = 0.6, 1e-6
    pp, vp, _ = quintic(1.0, 0.5, -0.2, 2.0, -0.3, 0.7, 1.5, t + h)
    pm, vm, _ = quintic(1.0, 0.5, -0.2, 2.0, -0.3, 0.7, 1.5, t - h)
    _, v0, a0 = quintic(1.0, 0.5, -0.2, 2.0, -0.3, 0.7, 1.5, t)
    assert abs((pp - pm) / (2 * h) - v0) < 1e-8 and abs((vp - vm) / (2 * h) - a0) < 1e-8


# --------------------------------------------------------------------------------------------
# The leg chain, the IK and the force control against full-body references
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("start", "T", "ds", "ticks"),
    [(1.0, 0.5, 0.05, 4), (0.0, 0.5, 0.05, 4), (1.0, 0.45, 0.05, 4), (1.0, 0.6, 0.0, 3),
     (0.5, 0.4, 0.1, 5), (1.0, 0.55, 0.05, 1)],
)  # fmt: skip
def test_due_events_are_exactly_the_due_ticks(start, T, ds, ticks):
    """The periodic events of TickPhases.due_events fall exactly on the ticks where `due`
    holds (control ticks and the ticks before support changes), and step_events on the
    ticks before step starts, over five gait cycles: the event-driven controllers update
    on the same ticks as a per-tick check would."""
    schedule = GaitSchedule.from_seconds(2**-10, start, T, ds)
    tp = TickPhases(schedule)
    horizon = schedule.start_ticks + 5 * tp.cycle
    fired = set()
    for period, offset in tp.due_events(ticks):
        fired.update(range(offset, horizon, period))
    assert fired == {n for n in range(horizon) if tp.due(n, ticks)}
    steps = set()
    for period, offset in tp.step_events():
        steps.update(range(offset, horizon, period))
    assert steps == {n for n in range(horizon) if tp.step_start(n + 1)}
    assert (
        tp.binary_exact()
        and not TickPhases(GaitSchedule.from_seconds(1e-3, 1, 0.5, 0.05)).binary_exact()
    )


def test_smoothstep_and_its_derivatives():
    """s = r^2 (3 - 2 r) on (0, 1) with its first and second derivatives (central
    differences, 1e-7), clipped outside: 0 before, 1 after, derivatives 0."""
    from biped_drake.gait import smoothstep

    assert smoothstep(-0.5) == (0.0, 0.0, 0.0) and smoothstep(1.5) == (1.0, 0.0, 0.0)
    assert smoothstep(0.5)[0] == 0.5
    eps = 1e-5
    for r in (0.1, 0.37, 0.5, 0.9):
        _, ds, dds = smoothstep(r)
        up, down = smoothstep(r + eps), smoothstep(r - eps)
        assert ds == pytest.approx((up[0] - down[0]) / (2 * eps), abs=1e-7)
        assert dds == pytest.approx((up[1] - down[1]) / (2 * eps), abs=1e-7)
