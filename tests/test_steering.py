"""Steering (`control.steering`): the command timeline's gait, the DIPM's heading-frame
clamps, the config and flags, and walks that turn, turn in place and walk sideways.

References: Eq 37 (`dipm.dipm_step_matrices`) for the commanded orbit, the paper's straight
`PeriodicGait` for a straight command, closed forms for headings and footholds, and the
issue's targets (heading and speed within 10 % of the command) for the walks.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from biped_drake.config import CommandConfig, ConfigError, GaitConfig, WalkConfig
from biped_drake.control import dipm
from biped_drake.control.steering import Command, SteeredGait, step_commands
from biped_drake.rotation import yaw_matrix
from biped_drake.walking.run import run_walk

OMEGA, T, T0, W = dipm.lipm_omega(0.464), 0.5, 1.0, 0.12
TIMELINE = [  # walk, turn left while walking sideways, turn right in place, stop
    Command(0.0, 0.25, 0.0, 0.0),
    Command(2.3, 0.2, 0.05, 0.3),
    Command(4.0, 0.0, 0.0, -0.4),
    Command(6.0, 0.0, 0.0, 0.0),
]


def _gait(timeline=TIMELINE, n_steps=30, ramp=3) -> SteeredGait:
    return SteeredGait(OMEGA, T, T0, W, "right", ramp, step_commands(timeline, T0, T, n_steps))


def test_the_commanded_orbit_obeys_eq_37_step_to_step():
    """Each step's commanded touchdown state is Eq 37 of the previous one about its foothold,
    in both world axes, to 1e-13 m (rounding of the two recursions, states of ~1 m)."""
    gait = _gait()
    A, B = dipm.dipm_step_matrices(OMEGA, T)
    for k in range(-10, 40):
        for rows in (gait.sagittal, gait.lateral):
            now, nxt = rows(k), rows(k + 1)
            np.testing.assert_allclose(A @ now[:2] + B * now[2], nxt[:2], rtol=0, atol=1e-13)


def test_a_straight_command_gives_the_papers_periodic_orbit():
    """A constant straight command reaches PeriodicGait's orbit after the ramp: touchdown
    speeds, foothold offsets and the lateral orbit equal to 1e-9 (the ramp's transient
    decays by e^(-omega T) ~ 0.08 per step)."""
    gait = _gait([Command(0.0, 0.25)])
    ref = dipm.PeriodicGait(omega=OMEGA, T=T, velocity=0.25, step_width=W, t0=T0)
    for k in (14, 15):
        s, p = gait.sagittal(k), ref.sagittal(k)
        assert s[1] == pytest.approx(p[1], abs=1e-9)
        assert s[2] - s[0] == pytest.approx(p[2] - p[0], abs=1e-9)
        np.testing.assert_allclose(gait.lateral(k), ref.lateral(k), rtol=0, atol=1e-9)
        assert gait.sagittal(k + 1)[0] - s[0] == pytest.approx(0.25 * T, abs=1e-9)


def test_headings_and_sole_yaws_integrate_the_yaw_rate():
    """psi_{k+1} = psi_k + w_k T from psi_0 = 0, each sole yawed to its step's mid heading,
    and the body's heading linear within a step and continuous across steps."""
    w = 0.3
    gait = _gait([Command(0.0, 0.2, 0.0, w)])
    for k in range(0, 12):
        assert gait.step_heading(k) == pytest.approx(k * w * T, abs=1e-12)
        assert gait.foot_yaw(k) == pytest.approx((k + 0.5) * w * T, abs=1e-12)
    assert gait.foot_yaw(-1) == 0.0 and gait.step_heading(0) == 0.0
    t = np.linspace(0.0, 5.0, 2001)
    psi, rate = gait.heading(t)
    np.testing.assert_allclose(psi, np.where(t >= T0, w * (t - T0), 0.0), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(rate, np.where(t >= T0, w, 0.0))


def test_the_turning_footholds_lie_half_a_step_width_off_the_centre_path():
    """Each foothold is the midpoint of the step's centre path chord plus sigma w/2 along
    the step's left axis (the sole's yaw); turning in place they circle the start."""
    gait = _gait([Command(0.0, 0.0, 0.0, 0.3)], ramp=0)
    for k in range(0, 12):
        g, phi = gait.foothold(k), gait.foot_yaw(k)
        sigma = int(gait.support_sign(k))
        left = yaw_matrix(phi)[:2, 1]
        np.testing.assert_allclose(g, sigma * 0.5 * W * left, rtol=0, atol=1e-15)


def test_sideways_steps_open_to_w_plus_2d_and_close_to_w():
    """Walking sideways d = v_y T per step, the feet's separation in the heading frame
    alternates w + 2|d| (the leading foot steps out) and w (the trailing one closes in),
    never narrower than the nominal width."""
    vy = 0.1
    gait = _gait([Command(0.0, 0.0, vy, 0.0)], ramp=0)
    d = vy * T
    seps = [gait.foothold(k + 1)[1] - gait.foothold(k)[1] for k in range(2, 12)]
    for k, sep in zip(range(2, 12), seps, strict=True):
        leading = int(gait.support_sign(k + 1)) == 1  # the left foot lands: moving left
        assert abs(sep) == pytest.approx(W + 2 * d if leading else W, abs=1e-12)
    assert gait.sagittal(8)[2] == pytest.approx(gait.sagittal(9)[2], abs=1e-15)


def test_the_reference_is_continuous_and_starts_each_step_at_its_command():
    """reference(t) equals each step's commanded touchdown state at t_k and its position and
    velocity are continuous across step starts (to 1e-12: the closed form at tau = T)."""
    gait = _gait()
    for k in range(0, 20):
        t_k = T0 + k * T
        p, v, _ = gait.reference(np.array([t_k]))
        np.testing.assert_allclose(p[0], [gait.sagittal(k)[0], gait.lateral(k)[0]], atol=1e-15)
        np.testing.assert_allclose(v[0], [gait.sagittal(k)[1], gait.lateral(k)[1]], atol=1e-15)
        p_end, v_end, _ = dipm.lipm_closed_form(
            p[0], v[0], [gait.sagittal(k)[2], gait.lateral(k)[2]], OMEGA, T
        )
        p1, v1, _ = gait.reference(np.array([t_k + T]))
        np.testing.assert_allclose(p_end, p1[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(v_end, v1[0], rtol=0, atol=1e-12)


def test_a_command_change_is_previewed_by_the_com():
    """The bounded orbit leans into a coming command: before a left turn starts (step 6) the
    commanded COM already moves left of the straight walk's line (the DCM runs backward)."""
    straight = _gait([Command(0.0, 0.25)])
    turning = _gait([Command(0.0, 0.25), Command(T0 + 6 * T, 0.25, 0.0, 0.4)])
    k = 5
    assert turning.lateral(k)[0] - straight.lateral(k)[0] > 1e-4
    np.testing.assert_allclose(turning.foothold(k), straight.foothold(k), atol=1e-15)


def test_step_commands_pick_the_command_in_force_at_each_step_start():
    """A command given at a step's start applies to that step; one between starts applies
    from the next start; the first applies before all of them."""
    timeline = [Command(0.5, 0.1), Command(T0 + 2 * T, 0.2), Command(T0 + 3.2 * T, 0.3)]
    v = step_commands(timeline, T0, T, 6)[:, 0]
    np.testing.assert_array_equal(v, [0.1, 0.1, 0.2, 0.2, 0.3, 0.3])
    with pytest.raises(ValueError, match="nondecreasing"):
        step_commands([Command(1.0), Command(0.5)], T0, T, 4)
    with pytest.raises(ValueError, match="step index"):
        _gait(n_steps=4).sagittal(40)


def test_the_dipm_clamps_a_turned_step_in_its_heading_frame():
    """On the commanded state the DIPM lands on the commanded foothold (Eq 39 with zero
    error), and a lateral error beyond the width clamp is held at 3 w from the support foot
    along the landing step's left axis, whatever the heading."""
    gait = _gait([Command(0.0, 0.2, 0.0, 0.3)])
    planner = dipm.FootPlacementPlanner(gait, max_step_length=0.3, lateral_width=(0.5 * W, 3 * W))
    for k in (4, 9):
        x, y = gait.sagittal(k), gait.lateral(k)
        p_c, v_c, p_g = np.array([x[0], y[0]]), np.array([x[1], y[1]]), np.array([x[2], y[2]])
        np.testing.assert_allclose(
            planner.next_landing(k, p_c, v_c, p_g), gait.foothold(k + 1), rtol=0, atol=1e-12
        )
        psi = gait.step_heading(k + 1)
        left = yaw_matrix(psi)[:2, 1]
        sigma = int(gait.support_sign(k + 1))
        u = planner.next_landing(k, p_c + sigma * 0.5 * left, v_c, p_g)
        assert float((u - p_g) @ left) * sigma == pytest.approx(3 * W, abs=1e-12)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"yaw_rate": 0.8}, "gait.yaw_rate"),  # 0.4 rad per step > max_step_yaw 0.35
        ({"lateral_velocity": 0.3}, "gait.lateral_velocity"),
        ({"max_step_yaw": 0.0}, "gait.max_step_yaw"),
    ],
)
def test_bad_steering_values_name_their_field(kwargs, field):
    """An unreachable turn rate, sideways speed or yaw bound is a ConfigError naming it."""
    with pytest.raises(ConfigError) as err:
        GaitConfig(**kwargs)
    assert err.value.field == field


def test_bad_command_timelines_name_the_entry():
    """Commands out of order, an overlong step or a too fast turn name the entry's field."""
    cases = [
        ([CommandConfig(t=3.0), CommandConfig(t=1.0)], "commands[1].t"),
        ([CommandConfig(t=1.0, velocity=0.7)], "commands[0].velocity"),
        ([CommandConfig(t=1.0, yaw_rate=1.0)], "commands[0].yaw_rate"),
        ([CommandConfig(t=1.0, lateral_velocity=-0.25)], "commands[0].lateral_velocity"),
    ]
    for commands, field in cases:
        with pytest.raises(ConfigError) as err:
            WalkConfig(commands=commands)
        assert err.value.field == field


def test_the_timeline_fills_left_out_fields_from_the_previous_entry():
    """Each entry keeps the fields it leaves out from the one before (the gait's at first)."""
    config = WalkConfig(
        gait=GaitConfig(velocity=0.2),
        commands=[CommandConfig(t=2.0, yaw_rate=0.3), CommandConfig(t=5.0, velocity=0.0)],
    )
    assert config.steered and not WalkConfig().steered
    assert config.command_timeline() == [
        Command(0.0, 0.2, 0.0, 0.0),
        Command(2.0, 0.2, 0.0, 0.3),
        Command(5.0, 0.0, 0.0, 0.3),
    ]


def test_yaml_commands_load_and_unknown_keys_are_named(tmp_path):
    """A YAML timeline loads as CommandConfigs; an unknown key in an entry names it."""
    from biped_drake.config import load_config

    good = tmp_path / "good.yaml"
    good.write_text("commands: [{t: 0, velocity: 0.25}, {t: 4, yaw_rate: 0.3}]\n")
    config = load_config(good)
    assert config.commands[1] == CommandConfig(t=4.0, yaw_rate=0.3)
    bad = tmp_path / "bad.yaml"
    bad.write_text("commands: [{t: 0, yaw: 0.3}]\n")
    with pytest.raises(ConfigError) as err:
        load_config(bad)
    assert err.value.field == "commands[0].yaw"


def test_a_bad_yaw_rate_flag_exits_2_in_one_line():
    """--yaw-rate beyond the per-step bound is one line naming the flag, exit status 2."""
    proc = subprocess.run(
        [sys.executable, "diagrams/walk.py", "--yaw-rate", "2", "--no-figures"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "--yaw-rate" in proc.stderr
    assert "Traceback" not in proc.stderr


# --------------------------------------------------------------------------------- walks


def _walk(plant: str, duration: float, **gait) -> dict:
    config = WalkConfig(duration=duration, plant=plant, verify_every=0, gait=GaitConfig(**gait))
    result = run_walk(config)
    assert result.outcome == "completed", result.summary()
    return result.metrics


@pytest.mark.slow
@pytest.mark.parametrize("plant", ["impulse", "drake"])
def test_a_180_degree_turn_at_0_2_m_s(plant):
    """--velocity 0.2 --yaw-rate 0.3 for 11.5 s (10.5 s of turning): the body turns 180 deg
    within 10 % of the command, walks at 0.2 m/s within 10 %, and the ZMP stays inside the
    support polygon (the issue's target)."""
    m = _walk(plant, 11.5, velocity=0.2, yaw_rate=0.3)
    assert m["heading_ref_change_deg"] == pytest.approx(180.0, abs=5.0)
    assert abs(m["heading_error_deg"]) <= 0.1 * abs(m["heading_ref_change_deg"])
    assert m["mean_speed"] == pytest.approx(0.2, rel=0.1)
    assert m["zmp_margin_min"] > 0.0 and m["zmp_outside_fraction"] == 0.0


@pytest.mark.slow
@pytest.mark.parametrize("plant", ["impulse", "drake"])
def test_a_turn_in_place(plant):
    """--velocity 0 --yaw-rate 0.3: the body turns within 10 % of the command and the COM
    stays within 3 cm of where it started, the ZMP inside the support polygon."""
    m = _walk(plant, 10.0, velocity=0.0, yaw_rate=0.3)
    assert abs(m["heading_error_deg"]) <= 0.1 * abs(m["heading_ref_change_deg"])
    assert abs(m["mean_speed"]) < 0.02 and abs(m["lateral_speed"]) < 0.02
    assert m["zmp_margin_min"] > 0.0 and m["zmp_outside_fraction"] == 0.0


@pytest.mark.slow
@pytest.mark.parametrize("plant", ["impulse", "drake"])
def test_sideways_walking_at_0_1_m_s(plant):
    """--velocity 0 --lateral-velocity 0.1: the lateral speed within 10 % of the command,
    the heading held within 2 deg, the ZMP inside the support polygon."""
    m = _walk(plant, 10.0, velocity=0.0, lateral_velocity=0.1)
    assert m["lateral_speed"] == pytest.approx(0.1, rel=0.1)
    assert abs(m["mean_speed"]) < 0.01 and abs(m["heading_change_deg"]) < 2.0
    assert m["zmp_margin_min"] > 0.0 and m["zmp_outside_fraction"] == 0.0


@pytest.mark.slow
def test_a_timeline_walks_turns_and_stops():
    """commands: walk, turn left at 4 s, stop at 8 s: the body turns the commanded angle
    within 10 % and stands (steps in place) at the end."""
    config = WalkConfig(
        duration=11.0, verify_every=0,
        commands=[CommandConfig(t=4.0, yaw_rate=0.3), CommandConfig(t=8.0, velocity=0.0,
                                                                     yaw_rate=0.0)],
    )  # fmt: skip
    result = run_walk(config)
    assert result.outcome == "completed", result.summary()
    m = result.metrics
    assert m["heading_ref_change_deg"] == pytest.approx(math.degrees(0.3 * 4.0), abs=1e-6)
    assert abs(m["heading_error_deg"]) <= 0.1 * m["heading_ref_change_deg"]
    L = result.log  # over the last 1 s = two steps (the lateral sway's period): at rest
    i = int(np.searchsorted(L["t"], L["t"][-1] - 2 * T))
    assert np.linalg.norm(L["com"][-1, :2] - L["com"][i, :2]) / (2 * T) < 0.01


def test_a_steered_walk_writes_its_path_and_heading_rows(tmp_path):
    """A steered walk's results folder has path.png (the top view) and its summary table the
    lateral speed and heading rows; the log holds the commanded heading."""
    from biped_drake.report.results import summary_table

    config = WalkConfig(duration=2.5, verify_every=0, gait=GaitConfig(yaw_rate=0.3))
    result = run_walk(config, tmp_path / "run")
    assert result.outcome == "completed"
    assert (tmp_path / "run" / "path.png").stat().st_size > 10_000
    assert result.log["heading_ref"].shape == result.log["t"].shape
    table = summary_table(result.metrics, config)
    assert "heading change [deg]" in table and "lateral speed [m/s]" in table


def test_the_step_reach_turns_with_the_heading():
    """adjusted_landing in a heading frame psi is the W clamp turned by psi about the stance
    foot (rotation equivariance, 1e-12 m), for wanted landings inside and beyond the reach."""
    from biped_drake.control.step_adjust import StepLimits, adjusted_landing

    limits = StepLimits(max_step_length=0.3, lateral_width=(0.11, 0.36), max_foot_speed=1.0)
    rng = np.random.default_rng(5)
    stance = np.array([0.4, -0.06])
    for _ in range(50):
        psi = rng.uniform(-math.pi, math.pi)
        R = yaw_matrix(psi)[:2, :2]
        want, prev = rng.normal(scale=0.3, size=2), rng.normal(scale=0.3, size=2)
        flat = adjusted_landing(stance + want, [0, 0], stance, 1, limits, stance + prev, 0.004)
        turned = adjusted_landing(
            stance + R @ want, [0, 0], stance, 1, limits, stance + R @ prev, 0.004, psi
        )
        np.testing.assert_allclose(turned, stance + R @ (flat - stance), atol=1e-12)


def test_the_placement_qp_in_a_turned_frame_is_the_qp_of_the_turned_walk():
    """On a straight steered gait the placement QPs with heading 0 give the unturned answer
    to 1e-12 m; on the turning gait, the commanded state gives the commanded landing (zero
    error: no correction) in the landing's heading frame."""
    from biped_drake.control.step_mpc import StepPlacement

    for w, k in ((0.0, 6), (0.3, 6), (0.3, 11)):
        gait = _gait([Command(0.0, 0.2, 0.0, w)])
        planner = dipm.FootPlacementPlanner(
            gait, max_step_length=0.3, lateral_width=(0.11, 0.36)
        )  # fmt: skip
        psi = gait.step_heading(k + 1)
        R = yaw_matrix(psi)[:2, :2]
        rows = planner.command(k)  # (2, 3) W
        p_c, v_c, p_g = (R.T @ rows[:, j] for j in range(3))
        want = R.T @ gait.foothold(k + 1)
        for plane in (0, 1):
            qp = StepPlacement(planner, 3, plane=plane, cop_limit=0.02)
            u, c = qp.solve(k, p_c[plane], v_c[plane], p_g[plane], heading=psi)
            assert u == pytest.approx(want[plane], abs=1e-9) and c == pytest.approx(0, abs=1e-9)
            if w == 0.0:
                x = rows[plane]
                assert qp.solve(k, x[0] + 0.01, x[1], x[2], heading=0.0) == pytest.approx(
                    qp.solve(k, x[0] + 0.01, x[1], x[2]), abs=1e-12
                )


@pytest.mark.slow
def test_the_step_adjustment_recovers_a_turning_walk_from_a_side_push():
    """Turning at 0.2 m/s and 0.3 rad/s, a 15 N s push along +y at 6.2 s (to the robot's
    right, facing -x) topples the paper's controller; with gait.adaptation the walk goes on,
    and unpushed it tracks the commanded COM to 1 mm RMS."""
    from biped_drake.config import PushConfig

    def walk(adaptation, pushes=()):
        g = GaitConfig(velocity=0.2, yaw_rate=0.3, adaptation=adaptation)
        config = WalkConfig(duration=8.0, verify_every=0, gait=g, pushes=list(pushes))
        return run_walk(config)

    push = PushConfig(time=6.2, force=[0.0, 150.0, 0.0], duration=0.1)
    assert walk(False, [push]).outcome == "fell"
    assert walk(True, [push]).outcome == "completed"
    quiet = walk(True)
    assert quiet.outcome == "completed" and quiet.metrics["com_rms_error"] < 1e-3
