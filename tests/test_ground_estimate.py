"""The ground estimated from the stance sole (`control.ground_estimate`; issue "Recover",
item 4: "slopes handled through the measured sole orientation").

References: closed forms (a rotated frame's z axis, the plane through a point), the
known-terrain swing (`control.footholds.TerrainSwing`) over a `Slope` with the same plane,
and the walks' own outcome with the estimate off.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from biped_drake.config import ConfigError, GaitConfig
from biped_drake.control.footholds import TerrainSwing
from biped_drake.control.ground_estimate import LEVEL, GroundEstimate, GroundSwing, plane_height
from biped_drake.control.plan import (
    PLAN_GROUND,
    PLAN_N_SWING0,
    PLAN_P_LAND,
    PLAN_P_STANCE,
    PLAN_P_SWING0,
    PLAN_SIZE,
    PLAN_STEP,
    PLAN_YAW,
)
from biped_drake.model.terrain import Slope
from biped_drake.rotation import rodrigues

EST = GroundEstimate(math.radians(2.0), math.radians(12.0))


def _tilted(deg: float, azimuth: float, yaw: float = 0.3) -> np.ndarray:
    """R_WS of a sole yawed by yaw, then tilted by deg about the horizontal axis at azimuth."""
    axis = np.array([math.cos(azimuth), math.sin(azimuth), 0.0])
    return rodrigues(math.radians(deg) * axis) @ rodrigues(np.array([0.0, 0.0, yaw]))


@pytest.mark.parametrize("deg", [0.0, 1.0, 1.99])
def test_a_sole_tilted_less_than_min_tilt_reads_level_ground(deg):
    """Exactly LEVEL (the leg controller then keeps Eqs 43-44, bitwise)."""
    n = EST.normal(_tilted(deg, 0.7))
    assert np.array_equal(n, LEVEL)


@pytest.mark.parametrize("deg, azimuth", [(3.0, 0.0), (8.0, 1.9), (11.9, -2.5)])
def test_the_normal_is_the_sole_frame_z_axis_within_the_limits(deg, azimuth):
    R = _tilted(deg, azimuth)
    n = EST.normal(R)
    np.testing.assert_allclose(n, R[:, 2], atol=1e-15)  # a unit vector: only rounding
    assert math.degrees(math.acos(n[2])) == pytest.approx(deg, abs=1e-9)


def test_a_steeper_sole_is_clipped_to_max_tilt_keeping_its_azimuth():
    R = _tilted(20.0, 1.1)
    n = EST.normal(R)
    assert np.linalg.norm(n) == pytest.approx(1.0, abs=1e-15)
    assert math.degrees(math.acos(n[2])) == pytest.approx(12.0, abs=1e-9)
    z = R[:, 2]
    assert math.atan2(n[1], n[0]) == pytest.approx(math.atan2(z[1], z[0]), abs=1e-12)


def test_an_upside_down_or_nan_frame_reads_level():
    assert np.array_equal(EST.normal(np.diag([1.0, -1.0, -1.0])), LEVEL)
    assert np.array_equal(EST.normal(np.full((3, 3), np.nan)), LEVEL)


def test_bad_limits_are_rejected():
    with pytest.raises(ValueError, match="min_tilt < max_tilt"):
        GroundEstimate(0.2, 0.1)


def test_the_landing_normal_needs_both_soles_tilted_alike_with_agree():
    """agree 0: the stance sole's; agree 3 deg: LEVEL unless the swing sole at lift-off
    stood on ground within 3 deg of it (a sole across an edge tilts alone)."""
    alone = GroundEstimate(math.radians(2.0), math.radians(12.0))
    both = GroundEstimate(math.radians(2.0), math.radians(12.0), math.radians(3.0))
    slope = EST.normal(_tilted(8.0, 0.0))
    near = EST.normal(_tilted(6.0, 0.2))  # 2.4 deg from slope
    far = EST.normal(_tilted(8.0, 1.0))  # 7.7 deg from slope
    assert np.array_equal(alone.landing_normal(slope, LEVEL), slope)
    assert np.array_equal(both.landing_normal(slope, LEVEL), LEVEL)  # the first step on
    assert np.array_equal(both.landing_normal(slope, near), slope)
    assert np.array_equal(both.landing_normal(slope, far), LEVEL)
    assert np.array_equal(both.landing_normal(LEVEL, slope), LEVEL)  # level stance: level
    with pytest.raises(ValueError, match="agree"):
        GroundEstimate(0.0, 0.2, -0.1)


def test_the_plane_height_is_the_slope_terrains():
    """A Slope through a point with the same normal: the same height everywhere."""
    ramp = Slope(math.radians(7.0), direction=(0.6, 0.8), origin=(0.4, -0.1, 0.03))
    point = np.array([0.9, 0.2, float(ramp.height(np.array([0.9, 0.2])))])
    n = ramp.normal(point[:2]).reshape(3)
    rng = np.random.default_rng(3)
    for p in rng.uniform(-1.0, 1.0, size=(20, 2)):
        assert plane_height(p, point, n) == pytest.approx(float(ramp.height(p)), abs=1e-14)


def _plan(p0, p1, p_st, n0, n1, yaw=(0.0, 0.1, -0.05)):
    plan = np.zeros(PLAN_SIZE)
    plan[PLAN_STEP] = 4
    plan[PLAN_P_SWING0], plan[PLAN_P_LAND], plan[PLAN_P_STANCE] = p0, p1, p_st
    plan[PLAN_N_SWING0], plan[PLAN_GROUND] = n0, n1
    plan[PLAN_YAW] = yaw
    return plan


def test_the_swing_over_a_level_estimate_is_eqs_43_44():
    plan = _plan([0.0, 0.06, 0.0], [0.25, 0.06, 0.01], [0.12, -0.06, 0.0], LEVEL, LEVEL)
    assert GroundSwing(0.04, 0.1).of(plan) is None


def test_the_swing_over_an_estimated_slope_is_the_known_slopes():
    """The plane of the estimate as a known Slope terrain: the same lift-off frame and
    rotation, and the same top to the terrain path's sampling (the plane's highest point
    under the path is at its end either way)."""
    ramp = Slope(math.radians(8.0), direction=(1.0, 0.2), origin=(0.0, 0.0, 0.0))

    def on(xy):
        return np.array([xy[0], xy[1], float(ramp.height(np.array(xy)))])

    p0, p1, p_st = on([0.1, 0.06]), on([0.36, 0.07]), on([0.23, -0.06])
    n = ramp.normal(p_st[:2]).reshape(3)
    plan = _plan(p0, p1, p_st, n, n)
    est = GroundSwing(0.04, 0.1).of(plan)
    known = TerrainSwing(ramp, 0.04, 0.1).of(plan)
    assert known is not None and est is not None
    assert est[0] == pytest.approx(known[0], abs=1e-12)
    np.testing.assert_allclose(est[1], known[1], atol=1e-15)
    np.testing.assert_allclose(est[2], known[2], atol=1e-15)


def test_the_config_needs_touchdown_by_contact():
    with pytest.raises(ConfigError, match="gait.ground_estimate.*touchdown: contact"):
        GaitConfig(ground_estimate=True)
    with pytest.raises(ConfigError, match="gait.ground_min_tilt"):
        GaitConfig(ground_estimate=True, touchdown="contact", ground_min_tilt=15.0)
    GaitConfig(ground_estimate=True, touchdown="contact")  # valid


def _walk(terrain, estimate: bool, duration: float, **gait):
    from biped_drake import WalkConfig, run_walk

    g = GaitConfig(
        adaptation=True, step_timing=True, touchdown="contact", ground_estimate=estimate, **gait
    )
    return run_walk(WalkConfig(duration=duration, verify_every=0, gait=g, terrain=terrain,
                               blind=True))  # fmt: skip


def test_on_level_ground_the_estimate_changes_nothing():
    """The soles stay within 2 deg of level: the walk is bitwise the walk without it."""
    on, off = (_walk("flat", e, 3.0) for e in (True, False))
    assert on.outcome == off.outcome == "completed"
    np.testing.assert_array_equal(on.log["x"], off.log["x"])
    np.testing.assert_array_equal(
        on.log["plan"][:, PLAN_GROUND], np.tile(LEVEL, (len(on.log["t"]), 1))
    )


@pytest.mark.slow
def test_up_a_blind_6_degree_slope_the_estimate_keeps_walking():
    """slope:6 (from x = 0.8 m), blind, touchdown by contact: without the estimate every
    step up lands early on its toe and the walk falls (README's contact-timed sweep); with
    it the landings go onto the plane the stance sole stands on (measured: completed at
    0.219 m/s over 10 s in the sweep; here 8 s)."""
    off = _walk("slope:6", False, 8.0)
    assert off.outcome == "fell"
    on = _walk("slope:6", True, 8.0)
    assert on.outcome == "completed", on.reason
    ground = on.log["plan"][:, PLAN_GROUND]
    tilt = np.degrees(np.arccos(np.clip(ground[:, 2], -1.0, 1.0)))
    late = on.log["t"] > 6.0  # on the slope: the slope read from the soles (they rock
    assert np.median(tilt[late]) == pytest.approx(6.0, abs=0.05)  # by up to 1 deg landing)


def test_the_link_angular_speed_is_the_frames_rate_of_turn():
    """|omega| from the motion subspace against the finite difference of the sole frame
    (central, h = 1e-6 s: truncation ~h^2, rounding ~1e-16/h; 1e-6 relative)."""
    from biped_drake.control.ground_estimate import link_angular_speed
    from biped_drake.model.robot import RobotModel
    from biped_drake.rotation import rotation_log
    from biped_drake.sim.impulse_kernels import euler_positions  # Eqs 45-49: x(t + h)

    robot = RobotModel.from_file("models/biped20.urdf")
    rng = np.random.default_rng(5)
    x, v = robot.random_state(rng, joint_range=0.5)
    foot = robot.feet[0]
    kin = robot.kinematics(x)
    w = link_angular_speed(kin, foot.link, v)
    h = 1e-6
    R = []
    for s in (-1.0, 1.0):
        x_s = np.empty_like(x)
        euler_positions(x, v, s * h, x_s)
        R.append(robot.foot_pose(robot.kinematics(x_s), foot)[0])
    w_fd = np.linalg.norm(rotation_log(R[1] @ R[0].T)) / (2 * h)
    assert w == pytest.approx(w_fd, rel=1e-6)
    assert w > 0.1  # a random state turns the sole


def test_a_turning_sole_is_not_read():
    est = GroundEstimate(0.0, 0.2, settled=0.2)
    assert est.is_settled(0.19) and not est.is_settled(0.21)
    with pytest.raises(ValueError, match="settled"):
        GroundEstimate(0.0, 0.2, settled=0.0)


@pytest.mark.slow
def test_down_a_blind_8_degree_slope_the_recovering_controller_walks_on():
    """The issue's "slopes up and down 8 deg", blind: completed at >= 80 % of the command
    (measured 0.243 m/s). The plane goes through the stance sole where it is after it turned
    onto the slope; through its position at the touchdown the next swing landed 52 ms late
    and the walk fell at 5.3 s."""
    r = _walk("slope:-8", True, 10.0, sagittal_cop_offset=0.04)
    assert r.outcome == "completed", r.reason
    assert r.metrics["mean_speed"] >= 0.8 * 0.25


@pytest.mark.slow
def test_a_sole_rocking_under_a_push_is_not_read_as_a_slope():
    """The push map's weakest cell (80 % of the swing, inward, 7.25 N s) on flat ground:
    read while it rocked at 2-25 rad/s, the stance sole moved the landing by up to 1.2 cm
    and the walk fell; with the rate gate it walks on, bitwise as without the estimate."""
    from biped_drake import WalkConfig, run_walk
    from biped_drake.config import PushConfig

    def walk(estimate: bool, rate: float = 0.2):
        g = GaitConfig(adaptation=True, step_timing=True, touchdown="contact",
                       ground_estimate=estimate, sagittal_cop_offset=0.04,
                       ground_settled_rate=rate)  # fmt: skip
        push = PushConfig(time=3.41, force=[0.0, -72.5, 0.0], duration=0.1)
        return run_walk(WalkConfig(duration=5.5, verify_every=0, gait=g, pushes=[push]))

    on, off = walk(True), walk(False)
    assert on.outcome == off.outcome == "completed", (on.reason, off.reason)
    np.testing.assert_array_equal(on.log["x"], off.log["x"])
    assert walk(True, rate=100.0).outcome == "fell"  # every sole read, rocking or not
