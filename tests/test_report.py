"""Tests of the walking-run metrics, table, results folder and figures in biped_drake.report."""

import json
import math

import numpy as np
import pytest

from biped_drake import report
from biped_drake.config import GaitConfig, WalkConfig, load_config
from biped_drake.gait import DOUBLE, LEFT, NONE, RIGHT

DT = 2.0**-7  # [s] sample period, exact in binary so every event time below is exact
T_STEP = 0.5  # [s] step period of the synthetic gait
DS = 2.0**-4  # [s] double support per step (8 samples)
T0 = 1.0  # [s] start of walking (initial double support before)
SPEED = 0.25  # [m/s]
Y_SHIFT = 0.02  # [m] COM y offset from t = 2 s on (the lateral drift, exactly)
E_REF = np.array([0.003, -0.004, 0.0])  # [m] com - com_ref, constant: horizontal RMS 0.005
Z0 = 0.5  # [m] COM height
HALF_W = 0.06  # [m] foot-center y = -/+ HALF_W (right/left)


def rot_x(angle):
    """Return the rotation matrix about the world x axis by angle [rad]."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def synthetic_log(duration=10.0, n_joints=2):
    """Return a log with closed-form metrics (see the module constants).

    Support: double until T0, then per step period: single support on the stance foot
    (right for even steps) for T_STEP - DS, then double support for DS (the swing foot has
    touched down). The feet stay at x = 0 (so footprint geometry is fixed): y = -/+ HALF_W.
    The ZMP sits at the stance foot center in single support, midway in double support.
    """
    n = round(duration / DT)
    t = np.arange(n + 1) * DT
    m = np.floor((t - T0) / T_STEP)
    tau = t - T0 - m * T_STEP
    support = np.where(m % 2 == 0, RIGHT, LEFT)
    support = np.where(tau >= T_STEP - DS, DOUBLE, support)
    support[t < T0] = DOUBLE
    com = np.zeros((t.size, 3))
    com[:, 0] = 0.1 + SPEED * t
    # Lateral sway, period 1.5 s: zero at t = 0, odd about the window center 0.75 * duration.
    sway = 0.01 * np.sin(2 * np.pi * (t - 0.75 * duration) / 1.5)
    com[:, 1] = 0.03 + np.where(t >= 2.0, Y_SHIFT, 0.0) + sway
    com[:, 2] = Z0
    foot_r = np.tile([0.0, -HALF_W, 0.0], (t.size, 1))
    foot_l = np.tile([0.0, HALF_W, 0.0], (t.size, 1))
    zmp = np.where((support == RIGHT)[:, None], foot_r, 0.5 * (foot_r + foot_l))
    zmp = np.where((support == LEFT)[:, None], foot_l, zmp)
    x = np.zeros((t.size, 12 + n_joints))
    x[:, 0:3] = com + [0.0, 0.0, 0.3]
    x[:, 3:12] = np.eye(3).ravel()
    wr = np.zeros((t.size, 6))
    wl = np.zeros((t.size, 6))
    wr[:, 2] = np.where(np.isin(support, (0, 1)), 140.0, 0.0)
    wl[:, 2] = np.where(np.isin(support, (0, 2)), 140.0, 0.0)
    return {
        "t": t,
        "x": x,
        "v": np.zeros((t.size, 6 + n_joints)),
        "com": com,
        "com_ref": com - E_REF,
        "zmp": zmp,
        "wrench_right": wr,
        "wrench_left": wl,
        "foot_right": foot_r,
        "foot_left": foot_l,
        "support": support,
    }


def expected_touchdowns(duration=10.0):
    """Return the touchdown times [s] of synthetic_log: T0 + m T + (T - DS) within the log."""
    m = np.arange(100)
    td = T0 + m * T_STEP + (T_STEP - DS)
    return td[td <= duration]


# --- gait metrics -------------------------------------------------------------------------------


def test_speed_distance_and_window():
    """Distance = v * duration and mean speed = v over the last 5 s (exact up to rounding)."""
    mtr = report.compute_metrics(synthetic_log())
    assert mtr["duration"] == 10.0
    assert mtr["window"] == 5.0
    assert mtr["distance"] == pytest.approx(SPEED * 10.0, abs=1e-12)  # float rounding only
    assert mtr["mean_speed"] == pytest.approx(SPEED, abs=1e-12)


def test_short_log_uses_last_half_as_window():
    """A 4 s log uses its last 2 s as the window."""
    mtr = report.compute_metrics(synthetic_log(duration=4.0))
    assert mtr["window"] == 2.0
    assert mtr["mean_speed"] == pytest.approx(SPEED, abs=1e-12)


def test_touchdowns_and_step_period():
    """Touchdowns at T0 + m T + T - DS, alternating left/right; periods exactly T."""
    mtr = report.compute_metrics(synthetic_log())
    td = expected_touchdowns()
    assert mtr["steps"] == td.size == 18
    np.testing.assert_allclose(mtr["touchdown_times"], td, rtol=0, atol=0)  # exact binary times
    assert mtr["touchdown_feet"] == ["left", "right"] * 9  # right stands first: left lands
    assert mtr["step_period_mean"] == T_STEP
    assert mtr["step_period_std"] == 0.0
    assert mtr["step_period_min"] == mtr["step_period_max"] == T_STEP


def test_double_support_excludes_the_initial_phase():
    """Double support mean is DS over the 18 inner phases (the standing start not counted)."""
    mtr = report.compute_metrics(synthetic_log())
    assert mtr["double_support_phases"] == 18
    assert mtr["double_support_mean"] == DS


def test_initial_landing_and_standing_are_not_steps():
    """A drop onto the ground (support 3 -> 0) and the standing phase before lift-off are
    not counted: same steps and double-support phases as without the drop."""
    log = synthetic_log()
    log["support"][:5] = NONE
    mtr = report.compute_metrics(log)
    assert mtr["steps"] == 18 and mtr["touchdown_times"][0] == expected_touchdowns()[0]
    assert mtr["double_support_phases"] == 18 and mtr["double_support_mean"] == DS


def test_no_lift_off_means_no_steps():
    """A log that never leaves double support has no steps and no step statistics."""
    mtr = report.compute_metrics(synthetic_log(duration=0.75))
    assert mtr["steps"] == 0 and mtr["step_period_mean"] is None
    assert mtr["double_support_mean"] is None


def test_touchdowns_function_on_a_hand_sequence():
    """A foot entering support (from single support of the other foot or from flight) counts."""
    s = [0, 1, 1, 0, 2, 2, 0, 1, 3, 3, 2, 0]
    idx, foot = report.touchdowns(s)
    assert idx.tolist() == [3, 6, 10, 11]
    assert foot.tolist() == [LEFT, RIGHT, LEFT, RIGHT]


def test_com_rms_error_and_lateral_drift():
    """RMS horizontal error = |E_REF_xy| = 0.005 m; drift = Y_SHIFT (sway averages out)."""
    mtr = report.compute_metrics(synthetic_log())
    assert mtr["com_rms_error"] == pytest.approx(0.005, abs=1e-15)  # constant error: exact
    assert mtr["com_rms_error_x"] == pytest.approx(0.003, abs=1e-15)
    assert mtr["com_rms_error_y"] == pytest.approx(0.004, abs=1e-15)
    # The sway is odd about the window's center and the samples are symmetric about it:
    # its mean cancels to rounding (~1e-17 per sample; 1e-12 leaves room).
    assert mtr["lateral_drift"] == pytest.approx(Y_SHIFT, abs=1e-12)


def test_no_fall_and_fall_by_height():
    """Upright at constant height: not fallen; COM below 70 % of its start at t = 6: fell at 6."""
    log = synthetic_log()
    mtr = report.compute_metrics(log)
    assert mtr["fell"] is False and mtr["fall_time"] is None
    assert mtr["max_tilt_deg"] == 0.0 and mtr["min_com_height"] == Z0
    log["com"][log["t"] >= 6.0, 2] = 0.71 * Z0  # above the threshold: not a fall
    assert report.compute_metrics(log)["fell"] is False
    log["com"][log["t"] >= 6.0, 2] = 0.69 * Z0
    mtr = report.compute_metrics(log)
    assert mtr["fell"] is True and mtr["fall_time"] == 6.0


def test_fall_by_tilt():
    """A base tilted 31 deg about x from t = 7 s counts as a fall at 7 s; 29 deg does not."""
    for angle, fell in ((29.0, False), (31.0, True)):
        log = synthetic_log()
        late = log["t"] >= 7.0
        log["x"][late, 3:12] = rot_x(math.radians(angle)).ravel()
        mtr = report.compute_metrics(log)
        assert mtr["fell"] is fell
        assert mtr["max_tilt_deg"] == pytest.approx(angle, abs=1e-9)  # arccos rounding
        if fell:
            assert mtr["fall_time"] == 7.0


def test_wall_time_and_real_time_factor():
    """real_time_factor = simulated duration / wall time; a bad wall time is rejected."""
    mtr = report.compute_metrics(synthetic_log(), wall_time=4.0)
    assert mtr["wall_time"] == 4.0 and mtr["real_time_factor"] == 2.5
    assert report.compute_metrics(synthetic_log())["real_time_factor"] is None
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="wall_time"):
            report.compute_metrics(synthetic_log(), wall_time=bad)


def test_metrics_are_json_serializable():
    """Metrics are plain Python (json.dumps with allow_nan=False accepts them)."""
    json.dumps(report.compute_metrics(synthetic_log(), 1.0), allow_nan=False)


# --- ZMP margin and support polygon -------------------------------------------------------------


def test_zmp_margin_of_the_synthetic_gait():
    """Single support at the sole center: half the width 0.05 m; double, midway: 0.1 m."""
    log = synthetic_log()
    margins = report.zmp_margins(log)
    s = log["support"]
    np.testing.assert_allclose(margins[s != 0], 0.05, atol=1e-15)  # rounding of 0.06 - 0.01
    # Double support: hull of the two soles is [-0.1, 0.1] x [-0.11, 0.11]; center: 0.1 in x.
    np.testing.assert_allclose(margins[s == 0], 0.1, atol=1e-15)
    assert report.compute_metrics(log)["zmp_margin_min"] == pytest.approx(0.05, abs=1e-15)


def test_zmp_margin_min_and_outside_fraction():
    """A ZMP 0.04 m off-center laterally: margin 0.01; one 0.02 m beyond the toe: -0.02."""
    log = synthetic_log()
    s = log["support"]
    i_in = int(np.flatnonzero(s == RIGHT)[3])
    i_out = int(np.flatnonzero(s == LEFT)[5])
    log["zmp"][i_in] = log["foot_right"][i_in] + [0.0, 0.04, 0.0]
    log["zmp"][i_out] = log["foot_left"][i_out] + [0.12, 0.0, 0.0]
    margins = report.zmp_margins(log)
    assert margins[i_in] == pytest.approx(0.01, abs=1e-15)
    assert margins[i_out] == pytest.approx(-0.02, abs=1e-15)
    mtr = report.compute_metrics(log)
    assert mtr["zmp_margin_min"] == pytest.approx(-0.02, abs=1e-15)
    assert mtr["zmp_outside_fraction"] == 1.0 / np.count_nonzero(s != NONE)


def test_single_support_polygon_is_the_stance_sole_only():
    """In single support the other foot's sole is not support: a ZMP under it is outside."""
    log = synthetic_log()
    s = log["support"]
    i_r = int(np.flatnonzero(s == RIGHT)[2])
    i_l = int(np.flatnonzero(s == LEFT)[2])
    log["zmp"][i_r] = log["foot_left"][i_r]
    log["zmp"][i_l] = log["foot_right"][i_l]
    margins = report.zmp_margins(log)
    # 0.12 m between the foot centers minus the 0.05 m half width of the stance sole.
    np.testing.assert_allclose(margins[[i_r, i_l]], -0.07, atol=1e-15)


def test_no_support_samples_are_excluded():
    """Samples with support 3 (no contact) get NaN margin and do not enter the minimum."""
    log = synthetic_log()
    log["support"][100:110] = NONE
    log["zmp"][100:110] = [5.0, 5.0, 0.0]  # far outside: would dominate if counted
    margins = report.zmp_margins(log)
    assert np.all(np.isnan(margins[100:110]))
    assert report.compute_metrics(log)["zmp_margin_min"] == pytest.approx(0.05, abs=1e-15)


def test_zmp_margin_follows_the_logged_contact_not_the_phases():
    """With log["contact"] (the feet the plant loaded) unlike log["support"] (the debounced
    phases), the support polygon is made of the soles in contact: a foot not yet loaded in a
    double-support phase, a blip of double contact in single support, no contact at all."""
    log = synthetic_log()
    s = log["support"]
    contact = s.copy()
    i_ds = int(np.flatnonzero((s == DOUBLE) & (log["t"] > T0))[2])  # ZMP midway (0, 0)
    contact[i_ds] = RIGHT  # the left sole already touches but carries no load yet
    i_blip = int(np.flatnonzero(s == RIGHT)[4])
    contact[i_blip] = DOUBLE  # the swing sole brushed the ground for a sample
    log["zmp"][i_blip] = log["foot_left"][i_blip]  # the ZMP under the brushing sole
    i_air = int(np.flatnonzero(s == LEFT)[3])
    contact[i_air] = NONE  # a sample with no foot loaded
    plain = report.zmp_margins(log)
    log["contact"] = contact
    margins = report.zmp_margins(log)
    # the right sole alone (center y = -0.06, half width 0.05): the midpoint is 0.01 outside
    assert plain[i_ds] == pytest.approx(0.1, abs=1e-15)
    assert margins[i_ds] == pytest.approx(-0.01, abs=1e-15)
    # both soles: the left sole's center is 0.05 inside their hull (half its width), while
    # the right sole alone leaves it 0.07 outside (the phases' answer)
    assert plain[i_blip] == pytest.approx(-0.07, abs=1e-15)
    assert margins[i_blip] == pytest.approx(0.05, abs=1e-15)
    assert not np.isnan(plain[i_air]) and np.isnan(margins[i_air])
    same = np.ones(s.size, dtype=bool)
    same[[i_ds, i_blip, i_air]] = False
    np.testing.assert_array_equal(margins[same], plain[same])
    mtr = report.compute_metrics(log)
    assert mtr["zmp_margin_min"] == pytest.approx(-0.01, abs=1e-15)
    assert mtr["zmp_outside_fraction"] == 1.0 / np.count_nonzero(contact != NONE)
    for bad in (contact[:-1], np.full_like(contact, 7)):
        with pytest.raises(ValueError, match="contact"):
            report.zmp_margins(log | {"contact": bad})


def box_signed_distance(q, a, b):
    """Return the signed distance of points q (n, 2) to the box [-a, a] x [-b, b] (+ inside)."""
    dx = np.abs(q[:, 0]) - a
    dy = np.abs(q[:, 1]) - b
    outside = np.hypot(np.maximum(dx, 0), np.maximum(dy, 0))
    inside = np.minimum(-dx, -dy)
    return np.where((dx <= 0) & (dy <= 0), inside, -outside)


def test_polygon_margin_matches_the_box_closed_form():
    """For one sole, polygon_margin equals the closed-form signed distance to the rectangle."""
    rng = np.random.default_rng(0)
    q = rng.uniform(-0.3, 0.3, size=(2000, 2))
    corners = report.sole_corners(np.zeros((q.shape[0], 3)))
    pts = np.concatenate([corners, corners], axis=1)  # single support: the 4 corners twice
    got = report.polygon_margin(pts, q)
    np.testing.assert_allclose(got, box_signed_distance(q, 0.1, 0.05), atol=1e-14)  # rounding


def reference_hull(points):
    """Return the CCW convex hull of 2-D points (Andrew's monotone chain; independent code)."""
    pts = sorted(map(tuple, points))

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def reference_margin(hull, q):
    """Return the signed distance of q to a CCW convex polygon by per-edge loops (+ inside)."""
    best, inside = math.inf, True
    for i in range(len(hull)):
        a, b = hull[i], hull[(i + 1) % len(hull)]
        d = b - a
        if d[0] * (q[1] - a[1]) - d[1] * (q[0] - a[0]) < 0:
            inside = False
        u = min(1.0, max(0.0, float(np.dot(q - a, d) / np.dot(d, d))))
        best = min(best, float(np.linalg.norm(a + u * d - q)))
    return best if inside else -best


def test_polygon_margin_double_support_matches_reference_hull():
    """Two yawed, offset soles: margin equals an independent hull + per-edge reference."""
    rng = np.random.default_rng(1)
    n = 300
    c_r = np.column_stack([rng.uniform(-0.1, 0.1, n), rng.uniform(-0.1, -0.05, n)])
    c_l = np.column_stack([rng.uniform(0.0, 0.3, n), rng.uniform(0.05, 0.15, n)])
    yaw_r, yaw_l = rng.uniform(-0.5, 0.5, n), rng.uniform(-0.5, 0.5, n)
    pts = np.concatenate([report.sole_corners(c_r, yaw_r), report.sole_corners(c_l, yaw_l)], axis=1)
    q = 0.5 * (c_r + c_l) + rng.normal(0.0, 0.1, size=(n, 2))
    got = report.polygon_margin(pts, q)
    want = [reference_margin(reference_hull(pts[k]), q[k]) for k in range(n)]
    np.testing.assert_allclose(got, want, atol=1e-12)  # rounding of ~1 m coordinates
    assert np.any(got > 0) and np.any(got < 0)  # both cases were exercised


def test_polygon_margin_is_rigid_motion_invariant():
    """Rotating and translating polygon and point together leaves the margin unchanged."""
    rng = np.random.default_rng(2)
    n = 200
    pts = rng.normal(size=(n, 8, 2))
    q = rng.normal(size=(n, 2))
    ang = rng.uniform(-np.pi, np.pi)
    R = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
    shift = rng.normal(size=2)
    a = report.polygon_margin(pts, q)
    b = report.polygon_margin(pts @ R.T + shift, q @ R.T + shift)
    np.testing.assert_allclose(a, b, atol=1e-12)  # rounding of O(1) coordinates


def test_sole_corners_yaw():
    """A sole yawed 90 deg spans 0.1 m in x and 0.2 m in y; its corners are CCW."""
    c = report.sole_corners([1.0, 2.0, 0.0], yaw=np.pi / 2)
    np.testing.assert_allclose(np.ptp(c, axis=0), [0.1, 0.2], atol=1e-15)
    np.testing.assert_allclose(c.mean(axis=0), [1.0, 2.0], atol=1e-15)
    d1, d2 = c[1] - c[0], c[2] - c[1]
    assert d1[0] * d2[1] - d1[1] * d2[0] > 0  # CCW


def test_logged_yaw_is_used():
    """With foot_yaw_right = 90 deg, a ZMP 0.07 m ahead of the right foot is 0.02 m outside."""
    log = synthetic_log()
    i = int(np.flatnonzero(log["support"] == RIGHT)[0])
    log["foot_yaw_right"] = np.full(log["t"].size, np.pi / 2)
    log["foot_yaw_left"] = np.zeros(log["t"].size)
    log["zmp"][i] = log["foot_right"][i] + [0.07, 0.0, 0.0]
    assert report.zmp_margins(log)[i] == pytest.approx(-0.02, abs=1e-12)


# --- input checks -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda L: L.pop("zmp"), "missing keys"),
        (lambda L: L.__setitem__("com", L["com"][:, :2]), "com"),
        (lambda L: L.__setitem__("support", L["support"][:-1]), "support"),
        (lambda L: L.__setitem__("x", L["x"][:, :10]), "x"),
        (lambda L: L.__setitem__("support", np.full_like(L["support"], 4)), "support"),
        (lambda L: L.__setitem__("t", L["t"][::-1].copy()), "increasing"),
        (lambda L: L.__setitem__("foot_yaw_left", np.zeros(3)), "foot_yaw_left"),
    ],
)
def test_bad_log_is_rejected(change, match):
    """A log with a missing key, a wrong shape or bad values raises ValueError naming it."""
    log = synthetic_log(duration=2.0)
    change(log)
    with pytest.raises(ValueError, match=match):
        report.compute_metrics(log)


def test_log_must_be_a_mapping():
    """A non-mapping log raises TypeError."""
    with pytest.raises(TypeError, match="log"):
        report.check_log([1, 2, 3])


# --- table, results folder, figures --------------------------------------------------------------


def test_summary_table_shows_measured_command_and_paper_values():
    """The table lists each metric, the command and the paper's 0.25 m/s, 0.5 s, 0.05 s."""
    mtr = report.compute_metrics(synthetic_log(), wall_time=4.0)
    config = WalkConfig(gait=GaitConfig(velocity=0.3))
    text = report.summary_table(mtr, config)
    lines = text.splitlines()
    speed = next(line for line in lines if line.startswith("mean speed"))
    assert speed.split()[-3:] == ["0.250", "0.300", "0.25"]  # this run, command, paper
    period = next(line for line in lines if line.startswith("step period"))
    assert "0.500 ± 0.000" in period and period.split()[-1] == "0.50"
    ds = next(line for line in lines if line.startswith("double support"))
    assert ds.split()[-3:] == ["0.062", "0.050", "0.05"]
    assert "real-time factor" in text and "2.50" in text
    assert next(line for line in lines if line.startswith("outcome")).split()[1] == "completed"
    assert next(line for line in lines if line.startswith("max body tilt")).split()[4] == "0.0"
    assert len({len(line) for line in lines}) <= 2  # aligned columns (rule may differ)


def test_fall_definition_has_four_criteria():
    """fall_mask: tilt over 30 deg, COM under 70 % of nominal, a non-foot link touching, or
    the feet interpenetrating by more than 5 mm."""
    nominal = 0.46
    tilt = np.array([0.0, 30.0, 30.5, 0.0, 0.0, 0.0, 0.0])
    height = np.array([0.46, 0.46, 0.46, 0.7 * 0.46 + 1e-9, 0.7 * 0.46 - 1e-9, 0.46, 0.46])
    clearance = np.array([0.01, 0.01, 0.01, 0.01, 0.01, 1e-9, 0.0])
    mask = report.fall_mask(tilt, height, clearance, nominal)
    np.testing.assert_array_equal(mask, [False, False, True, False, True, False, True])
    assert report.fall_reason(0.0, 0.46, 0.01, nominal) is None
    assert "tilt 30.5 deg > 30 deg" in report.fall_reason(30.5, 0.46, 0.01, nominal)
    assert "COM height" in report.fall_reason(0.0, 0.3, 0.01, nominal)
    assert "'r_shin' touches" in report.fall_reason(0.0, 0.46, -0.01, nominal, "r_shin")
    feet = np.array([0.0, 0.005, 0.005 + 1e-9])
    mask = report.fall_mask(np.zeros(3), np.full(3, 0.46), np.full(3, 0.01), nominal, feet)
    np.testing.assert_array_equal(mask, [False, False, True])
    assert "feet collide" in report.fall_reason(0.0, 0.46, 0.01, nominal, "", 0.006)


def test_fall_from_logged_monitor_signals():
    """With the FallMonitor's signals in the log, the metrics use them (clearance included)."""
    log = synthetic_log()
    T = log["t"].size
    log["tilt"] = np.zeros(T)
    log["com_height"] = np.full(T, Z0)
    log["body_clearance"] = np.where(log["t"] >= 5.0, -0.002, 0.02)
    log["com_height_nominal"] = np.array(Z0)
    mtr = report.compute_metrics(log)
    assert mtr["fell"] is True and mtr["fall_time"] == 5.0
    assert mtr["nominal_com_height"] == Z0


def test_metrics_of_a_one_sample_log():
    """A run that stopped at its first sample still has metrics (None where undefined)."""
    log = {k: v[:1] for k, v in synthetic_log().items()}
    mtr = report.compute_metrics(log, 0.01)
    assert mtr["duration"] == 0.0 and mtr["mean_speed"] is None and mtr["steps"] == 0
    assert mtr["fell"] is False


def test_write_results_records_the_outcome(tmp_path):
    """summary.json starts with outcome, end_time and reason; a bad outcome is refused."""
    log = synthetic_log(duration=2.0)
    outcome = {"outcome": "stopped", "end_time": 1.5, "reason": "RuntimeError: solve failed"}
    paths = report.write_results(tmp_path, log, report.compute_metrics(log), None, outcome)
    summary = json.loads(paths["summary.json"].read_text())
    assert list(summary)[:3] == ["outcome", "end_time", "reason"]
    assert (summary["outcome"], summary["end_time"]) == ("stopped", 1.5)
    assert summary["reason"] == "RuntimeError: solve failed"
    with pytest.raises(ValueError, match="outcome must be one of"):
        report.write_results(tmp_path, log, {}, None, {"outcome": "crashed", "end_time": 1.0})


def test_clear_results_removes_a_previous_runs_files_only(tmp_path):
    """clear_results deletes the run's files (figures too) and leaves other files alone."""
    for name in ("log.npz", "summary.json", "zmp.png", "replay.html", "notes.txt"):
        (tmp_path / name).write_text("x")
    assert report.holds_results(tmp_path)
    removed = {p.name for p in report.clear_results(tmp_path)}
    assert removed == {"log.npz", "summary.json", "zmp.png", "replay.html"}
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]
    assert not report.holds_results(tmp_path)


def test_summary_table_shows_outcome_and_reason():
    """The table's first row is the outcome with its time; the reason follows the table."""
    mtr = report.compute_metrics(synthetic_log(), wall_time=4.0)
    text = report.summary_table(
        mtr, None, {"outcome": "fell", "end_time": 3.25, "reason": "body tilt 31.0 deg"}
    )
    lines = text.splitlines()
    assert lines[2].split()[:5] == ["outcome", "fell", "at", "t", "="]
    assert "3.250 s" in lines[2] and lines[-1] == "reason: body tilt 31.0 deg"


def test_summary_table_without_steps_or_config():
    """A run without steps and without a config still gives a table with '-' placeholders."""
    log = synthetic_log(duration=0.5)  # all double support: no touchdown
    text = report.summary_table(report.compute_metrics(log))
    assert "steps (touchdowns)" in text and "-" in text


def test_write_results(tmp_path):
    """log.npz holds the log; summary.json the config and metrics; config.yaml reloads."""
    log = synthetic_log(duration=3.0)
    mtr = report.compute_metrics(log, 1.5)
    config = WalkConfig(duration=3.0)
    paths = report.write_results(tmp_path / "run", log, mtr, config)
    assert set(paths) == {"log.npz", "summary.json", "config.yaml"}
    with np.load(paths["log.npz"]) as z:
        for key, value in log.items():
            np.testing.assert_array_equal(z[key], value)
    summary = json.loads(paths["summary.json"].read_text())
    assert summary["metrics"] == json.loads(json.dumps(mtr))
    assert summary["config"]["gait"]["velocity"] == 0.25
    assert summary["config"]["duration"] == 3.0
    assert load_config(paths["config.yaml"]) == config


def test_write_results_with_dict_config_and_nan(tmp_path):
    """A dict config is stored as is; NaN metrics become null (strict JSON)."""
    paths = report.write_results(tmp_path, synthetic_log(2.0), {"x": float("nan")}, {"a": 1})
    assert "config.yaml" not in paths
    summary = json.loads(paths["summary.json"].read_text())
    assert summary["config"] == {"a": 1} and summary["metrics"] == {"x": None}
    assert summary["outcome"] == "completed" and summary["end_time"] == 2.0


def assert_png(path):
    """Assert path is a non-trivial PNG image (signature, size, not a blank canvas)."""
    from matplotlib.image import imread

    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    img = imread(path)
    assert img.shape[0] > 200 and img.shape[1] > 200
    assert img[..., :3].std() > 0.05  # drawn content, not a uniform background


@pytest.mark.parametrize("name", report.FIGURES)
def test_figures_are_written(tmp_path, name):
    """Each figure function writes a non-empty PNG."""
    log = synthetic_log(duration=4.0)
    fn = {"zmp.png": report.plot_zmp, "com.png": report.plot_com, "forces.png": report.plot_forces}
    path = fn[name](log, tmp_path / "sub" / name)
    assert path == tmp_path / "sub" / name
    assert_png(path)


def test_write_figures_edge_cases(tmp_path):
    """write_figures copes with flight phases, yawed feet and impact peaks."""
    log = synthetic_log(duration=3.0)
    log["support"][:20] = NONE
    log["foot_yaw_right"] = np.full(log["t"].size, 0.3)
    log["foot_yaw_left"] = np.full(log["t"].size, -0.3)
    log["wrench_left"][200, 2] = 5000.0  # an impact peak (clipped in the plot)
    paths = report.write_figures(log, tmp_path)
    assert [p.name for p in paths] == list(report.FIGURES)
    for p in paths:
        assert_png(p)


def test_zmp_of_point_forces_is_their_fz_weighted_center():
    """For point forces applied on the plane z = h the ZMP is sum(f_z p) / sum(f_z)."""
    rng = np.random.default_rng(3)
    for hgt in (0.0, 0.07):
        pts = np.c_[rng.uniform(-0.2, 0.2, (6, 2)), np.full(6, hgt)]
        f = np.c_[rng.normal(0, 20, (6, 2)), rng.uniform(10, 100, 6)]  # tangential parts too
        feet = np.array([[0.05, -0.06, hgt], [-0.02, 0.06, hgt + 0.01]])
        owner = np.array([0, 0, 0, 1, 1, 1])
        W = np.zeros((2, 6))
        for k in range(2):
            sel = owner == k
            W[k, :3] = f[sel].sum(axis=0)
            W[k, 3:] = np.cross(pts[sel] - feet[k], f[sel]).sum(axis=0)
        expected = (f[:, 2:] * pts).sum(axis=0) / f[:, 2].sum()
        # Tolerance: float round-off of sums of ~1e2 N m terms.
        np.testing.assert_allclose(report.zmp(feet, W, hgt), expected, atol=1e-12)
    assert np.all(np.isnan(report.zmp(feet, np.zeros((2, 6)))))  # no load: no ZMP
    # vectorized over samples: (T, nf, 3) soles and (T, nf, 6) wrenches give (T, 3)
    Z = report.zmp(np.stack([feet, feet]), np.stack([W, np.zeros((2, 6))]), hgt)
    np.testing.assert_allclose(Z[0], expected, atol=1e-12)
    assert np.all(np.isnan(Z[1]))


# --- write_figures in worker processes ----------------------------------------------------------

fork_only = pytest.mark.skipif(
    report.figures.default_workers(2) < 2, reason="needs fork and 2 cores for worker processes"
)


def robot_log(robot, duration=3.0):
    """Return synthetic_log with x sized for robot (upright base, zero joints): snapshots too."""
    return synthetic_log(duration=duration, n_joints=robot.num_positions - 12)


def png_pixels(path):
    """Return the RGBA pixels of a PNG."""
    from matplotlib.image import imread

    return imread(path)


@fork_only
def test_parallel_figures_equal_the_serial_ones(tmp_path, robot):
    """In worker processes write_figures writes the same files, pixel for pixel, in order."""
    log = robot_log(robot)
    serial = report.write_figures(log, tmp_path / "serial", robot, workers=1)
    parallel = report.write_figures(log, tmp_path / "parallel", robot, workers=2)
    names = [*report.FIGURES, "snapshots.png"]
    assert [p.name for p in serial] == [p.name for p in parallel] == names
    assert all(p.parent == tmp_path / "parallel" for p in parallel)
    assert sorted(q.name for q in (tmp_path / "parallel").iterdir()) == sorted(names)
    for a, b in zip(serial, parallel, strict=True):
        np.testing.assert_array_equal(png_pixels(a), png_pixels(b))


@pytest.mark.parametrize("workers", [1, pytest.param(2, marks=fork_only)])
def test_a_failing_figure_is_an_error_naming_it(tmp_path, monkeypatch, workers):
    """A figure that raises is a FigureError naming it and the cause; the others are written."""

    def broken(log, path):
        raise ValueError("no COM today")

    monkeypatch.setattr(report.figures, "plot_com", broken)
    with pytest.raises(report.figures.FigureError, match=r"com\.png.*ValueError.*no COM today"):
        report.write_figures(synthetic_log(duration=3.0), tmp_path, workers=workers)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["forces.png", "zmp.png"]


@fork_only
def test_a_dead_worker_is_an_error_not_a_missing_figure(tmp_path, monkeypatch):
    """A worker process that dies while drawing makes write_figures raise FigureError."""
    import os

    parent = os.getpid()

    def dies(log, path):
        if os.getpid() != parent:  # never end the test process itself
            os._exit(3)
        raise RuntimeError("ran in the test process")

    monkeypatch.setattr(report.figures, "plot_forces", dies)
    with pytest.raises(report.figures.FigureError, match="worker process died") as err:
        report.write_figures(synthetic_log(duration=3.0), tmp_path, workers=2)
    assert "forces.png" in str(err.value).split(" not written")[0]
    assert not (tmp_path / "forces.png").exists()


def test_failing_snapshots_name_the_figure(tmp_path, robot):
    """A log that does not fit the robot: FigureError naming snapshots.png; the rest written."""
    with pytest.raises(report.figures.FigureError, match=r"snapshots\.png.*columns"):
        report.write_figures(synthetic_log(duration=3.0), tmp_path, robot)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(report.FIGURES)


@fork_only
def test_figures_are_drawn_here_when_fork_fails(tmp_path, monkeypatch, caplog):
    """If no worker can be forked the figures are drawn in this process, with a warning."""
    import os

    def no_fork():
        raise OSError("Resource temporarily unavailable")

    monkeypatch.setattr(os, "fork", no_fork)
    paths = report.write_figures(synthetic_log(duration=3.0), tmp_path, workers=2)
    assert [p.name for p in paths] == list(report.FIGURES)
    assert all(p.is_file() for p in paths)
    assert "cannot fork" in caplog.text


def test_workers_default_and_without_fork(tmp_path, monkeypatch):
    """default_workers is 1..jobs; without fork write_figures draws here, whatever workers."""
    import multiprocessing

    assert 1 <= report.figures.default_workers(4) <= 4
    assert report.figures.default_workers(1) == 1
    with pytest.raises(ValueError, match="workers must be >= 1"):
        report.write_figures(synthetic_log(duration=3.0), tmp_path, workers=0)
    monkeypatch.setattr(multiprocessing, "get_all_start_methods", lambda: ["spawn"])
    assert report.figures.default_workers(4) == 1
    paths = report.write_figures(synthetic_log(duration=3.0), tmp_path, workers=3)
    assert [p.name for p in paths] == list(report.FIGURES)


@fork_only
def test_started_figure_workers_write_the_same_figures_and_ignore_ctrl_c(tmp_path, robot):
    """FigureWorkers started ahead (as run_walk does before the walk) write the same PNGs as
    drawing here; its workers ignore SIGINT (the parent handles Ctrl-C) and stop on close."""
    import os
    import signal

    log = robot_log(robot)
    serial = report.write_figures(log, tmp_path / "serial", robot, workers=1)
    with report.figures.FigureWorkers(2) as workers:
        pids = list(workers.pool._processes)
        assert len(pids) == 2
        for pid in pids:
            os.kill(pid, signal.SIGINT)  # a Ctrl-C reaches the whole process group
        ahead = report.write_figures(log, tmp_path / "ahead", robot, workers=workers)
    assert workers.pool is None
    assert [p.name for p in ahead] == [p.name for p in serial]
    for a, b in zip(serial, ahead, strict=True):
        np.testing.assert_array_equal(png_pixels(a), png_pixels(b))
    for pid in pids:  # stopped and reaped by close()
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


def test_figure_workers_without_fork_draw_here(tmp_path, monkeypatch):
    """Where fork is unavailable FigureWorkers has no pool and write_figures draws here."""
    import multiprocessing

    monkeypatch.setattr(multiprocessing, "get_all_start_methods", lambda: ["spawn"])
    workers = report.figures.FigureWorkers(2)
    assert workers.pool is None
    paths = report.write_figures(synthetic_log(duration=3.0), tmp_path, workers=workers)
    assert [p.name for p in paths] == list(report.FIGURES)
    workers.close()
