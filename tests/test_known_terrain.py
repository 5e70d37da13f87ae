"""Known terrain (`control.footholds`, the clearance swing, the planned footholds): where a
sole stands, its frame on the surface, the swing over step edges, and walks up and down
12-degree slopes and 10 cm stairs that the controller is told.

References: the terrains' closed forms (a ramp's plane, the stairs' treads), finite
differences for the swing's velocity and for the pivot's effect on the divergent
component (Eq 37's closed form), and the issue's targets for the walks.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from biped_drake.config import ConfigError, GaitConfig, WalkConfig
from biped_drake.control import dipm
from biped_drake.control.footholds import (
    clearance_height,
    is_flat_ground,
    snap_foothold,
    sole_stand,
    surface_frame,
)
from biped_drake.control.steering import (
    MIN_ADVANCE,
    SNAP_SHIFT,
    Command,
    SteeredGait,
    step_commands,
)
from biped_drake.control.swing import (
    CLEARANCE_PHASES,
    LANDING_PRESS,
    PRESS_DROP,
    clearance_swing,
)
from biped_drake.model.terrain import Flat, Ramp, Steps, terrain_from_spec
from biped_drake.walking.run import run_walk

SOLE = (0.1, 0.05)  # [m] the model's sole half sizes
STAIRS = Steps(0.1, 0.3, start=0.8, count=5)


def test_a_sole_on_a_ramp_stands_on_its_plane():
    """On a 12-deg ramp the fitted plane is the ramp's: height at the centre and normal
    (-sin a, 0, cos a) to 1e-12; across the crease at the ramp's foot the sole does not stand."""
    a = math.radians(12.0)
    ramp = Ramp(a, 0.8)
    stand = sole_stand(ramp, [1.3, 0.05], 0.0, *SOLE)
    assert stand.p[2] == pytest.approx(float(ramp.height(np.array([1.3, 0.05]))), abs=1e-12)
    np.testing.assert_allclose(stand.normal, [-math.sin(a), 0.0, math.cos(a)], atol=1e-12)
    assert sole_stand(ramp, [0.85, 0.0], 0.0, *SOLE) is None


def test_snapping_puts_the_sole_inside_one_tread_with_its_margin():
    """A foothold across a riser moves along the sole's x to the nearest place where the
    sole and its 2 cm margin lie on one tread; toward= prefers the planned side."""
    stand = snap_foothold(STAIRS, [0.85, 0.0], 0.0, *SOLE)
    x = stand.p[0]
    inside_first = 0.8 + 0.12 - 1e-9 <= x <= 1.1 - 0.12 + 1e-9
    inside_ground = x <= 0.8 - 0.12 + 1e-9
    assert inside_first or inside_ground
    assert stand.p[2] == pytest.approx(0.1 if inside_first else 0.0)
    back = snap_foothold(STAIRS, [0.82, 0.0], 0.0, *SOLE, toward=[0.5, 0.0])  # 0.92 is nearer
    assert back.p[0] <= 0.68 + 1e-9 and back.p[2] == 0.0
    ahead = snap_foothold(STAIRS, [0.78, 0.0], 0.0, *SOLE, toward=[0.95, 0.0])  # 0.68 nearer
    assert 0.92 - 1e-9 <= ahead.p[0] <= 0.98 + 1e-9 and ahead.p[2] == pytest.approx(0.1)


def test_surface_frame_is_a_rotation_along_the_normal_facing_the_heading():
    """R_WS is orthonormal with z the normal and x the heading projected onto the surface (in
    the plane of the heading and the normal); on level ground it is R_z(yaw)."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        n = rng.normal(size=3) * [0.2, 0.2, 0.0] + [0.0, 0.0, 1.0]
        n /= np.linalg.norm(n)
        yaw = rng.uniform(-math.pi, math.pi)
        R = surface_frame(n, yaw)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)
        np.testing.assert_allclose(R[:, 2], n, atol=1e-15)
        h = np.array([math.cos(yaw), math.sin(yaw), 0.0])  # x in the plane of h and n
        assert R[:, 0] @ np.cross(h, n) == pytest.approx(0.0, abs=1e-14) and R[:, 0] @ h > 0
    c, s = math.cos(0.4), math.sin(0.4)
    np.testing.assert_allclose(
        surface_frame([0, 0, 1], 0.4), [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-15
    )


def test_clearance_is_the_highest_tread_under_the_swing():
    """From the ground to the first tread the highest ground under the sole's path is the
    tread's; over flat ground it is the ground."""
    assert clearance_height(STAIRS, [0.68, 0, 0], [0.95, 0, 0.1], 0.13) == pytest.approx(0.1)
    assert clearance_height(STAIRS, [0.92, 0, 0.1], [1.25, 0, 0.2], 0.13) == pytest.approx(0.2)
    assert clearance_height(Flat(), [0, 0, 0], [0.3, 0, 0], 0.13) == 0.0
    assert is_flat_ground(Flat()) and is_flat_ground(None) and not is_flat_ground(STAIRS)


def test_the_clearance_swing_rises_first_and_lands_at_rest():
    """The swing starts and ends at its points at rest (after a change of height of more
    than PRESS_DROP, LANDING_PRESS below the landing point), is at `top` between the rise and
    the descent, moves across only in its middle phases, and its velocity is the time
    derivative of its position (central differences, 1e-6 m/s: O(h^2) at h = 1e-5 s)."""
    p0, p1, top, T = np.array([0.68, -0.06, 0.0]), np.array([0.95, -0.06, 0.1]), 0.14, 0.45
    up, x0, x1, down = CLEARANCE_PHASES
    assert 0.0 < LANDING_PRESS <= 0.005  # a few mm: pressed onto the ground, not into it
    drop = p1 - [0.0, 0.0, 0.1 + PRESS_DROP + 0.01]  # a stair down (p0 -> p1: 10 cm up)
    press, low = np.array([0.0, 0.0, LANDING_PRESS]), p0 + [0.3, 0.0, PRESS_DROP - 0.01]
    cases = ((p0, p1, p1 - press), (p1, drop, drop - press), (p0, low, low))
    for p_start, p_end, p_want in cases:
        for m, want in ((0.0, p_start), (1.0, p_want)):
            p, v = clearance_swing(p_start, p_end, top, m, T)
            np.testing.assert_allclose(p, want, atol=1e-15)
            np.testing.assert_allclose(v, 0.0, atol=1e-15)
    np.testing.assert_allclose(clearance_swing(p1, drop, top, 1.0, T, press=0.0)[0], drop)
    for m in np.linspace(up, down, 5):
        assert clearance_swing(p0, p1, top, m, T)[0][2] == pytest.approx(top)
    for m in (0.5 * x0, 0.5 * (1 + x1)):
        assert clearance_swing(p0, p1, top, m, T)[0][0] in (p0[0], p1[0])
    h = 1e-5
    for m in np.linspace(0.05, 0.95, 19):
        _, v = clearance_swing(p0, p1, top, m, T)
        fd = (clearance_swing(p0, p1, top, m + h / T, T)[0]
              - clearance_swing(p0, p1, top, m - h / T, T)[0]) / (2 * h)  # fmt: skip
        np.testing.assert_allclose(v, fd, atol=1e-6)


def test_the_pivot_moves_the_next_divergent_component_by_one_minus_e_omega_t():
    """d xi(k+1) / d c = 1 - e^(omega T) for the step's pivot moved by c (the planner's
    ankle answer to a snapped landing), by central differences of Eq 37's closed form."""
    omega, T = dipm.lipm_omega(0.464), 0.5

    def xi_next(c):
        p, v, _ = dipm.lipm_closed_form(0.02, 0.3, 0.1 + c, omega, T)
        return p + v / omega

    d = (xi_next(1e-4) - xi_next(-1e-4)) / 2e-4
    assert d == pytest.approx(1.0 - math.exp(omega * T), rel=1e-9)


@pytest.mark.parametrize("velocity", [0.25, 0.3])
def test_planned_footholds_on_stairs_all_stand_and_advance(velocity):
    """On 10 cm stairs every commanded foothold's sole stands on one tread, the footholds
    never go back, and the commanded orbit still obeys Eq 37 (1e-13 m)."""
    omega, T = dipm.lipm_omega(0.464), 0.5
    for spec in ("stairs:0.1,0.3", "stairs:-0.1,0.3", "slope:12", "slope:-12"):
        terrain = terrain_from_spec(spec)
        cmd = step_commands([Command(0.0, velocity)], 1.0, T, 30)
        gait = SteeredGait(omega, T, 1.0, 0.12, "right", 3, cmd, terrain=terrain, sole=SOLE)
        xs = []
        for k in range(0, 30):
            p, n = gait.stand(k)
            stand = sole_stand(terrain, p[:2], 0.0, *SOLE)
            assert stand is not None, (spec, k)
            np.testing.assert_allclose(stand.p, p, atol=1e-12)
            xs.append(p[0])
        assert np.all(np.diff(xs) >= -1e-12), spec
        A, B = dipm.dipm_step_matrices(omega, T)
        for k in range(0, 28):
            now, nxt = gait.sagittal(k), gait.sagittal(k + 1)
            np.testing.assert_allclose(A @ now[:2] + B * now[2], nxt[:2], atol=1e-13)


def test_blind_withholds_the_terrain():
    """The controller is told a terrain unless blind; flat ground is no terrain to tell."""
    assert WalkConfig(terrain="slope:12").known_terrain() is not None
    assert WalkConfig(terrain="slope:12", blind=True).known_terrain() is None
    assert WalkConfig().known_terrain() is None
    with pytest.raises(ConfigError) as err:
        WalkConfig(blind="yes")
    assert err.value.field == "blind"


# --------------------------------------------------------------------------------- walks


def _walk(plant: str, terrain: str, velocity: float) -> dict:
    config = WalkConfig(
        plant=plant, terrain=terrain, verify_every=0, gait=GaitConfig(velocity=velocity)
    )
    result = run_walk(config)
    assert result.outcome == "completed", result.summary()
    return result.metrics


@pytest.mark.slow
@pytest.mark.parametrize("plant", ["impulse", "drake"])
@pytest.mark.parametrize("terrain, velocity", [
    ("slope:12", 0.25), ("slope:-12", 0.25), ("stairs:0.1,0.3", 0.25), ("stairs:-0.1,0.3", 0.25),
])  # fmt: skip
def test_known_slopes_and_stairs(plant, terrain, velocity):
    """10 s walks at the default 0.25 m/s from flat ground up and down 12-deg slopes and five
    10 cm stairs of 0.30 m treads: no fall, the speed within 10 % of the command, the body
    within 15 deg of upright, and the loaded sole's centre of pressure >= 5 mm inside it
    (measured +19.3 to +20.0 mm with the terrain's ZMP boxes and landing press, -0.4 to
    0 mm without; docs/decisions.md, "Centre of pressure in the load transfer")."""
    m = _walk(plant, terrain, velocity)
    assert m["mean_speed"] == pytest.approx(velocity, rel=0.1)
    assert m["max_tilt_deg"] < 15.0
    assert m["cop_margin_min"] >= 0.005


def test_the_path_figure_shades_the_known_ground(tmp_path):
    """plot_path draws a walk's top view over the known terrain's heights (a PNG file)."""
    from biped_drake.report.figures import plot_path

    T = 50
    t = np.linspace(0.0, 1.0, T)
    feet = np.stack([t, np.full(T, 0.06), np.zeros(T)], axis=-1)
    log = {
        "t": t, "x": np.tile(np.r_[np.zeros(3), np.eye(3).ravel(), np.zeros(20)], (T, 1)),
        "v": np.zeros((T, 26)), "com": feet, "com_ref": feet, "zmp": feet,
        "wrench_right": np.zeros((T, 6)), "wrench_left": np.zeros((T, 6)),
        "foot_right": feet - [0, 0.12, 0], "foot_left": feet, "support": np.zeros(T, int),
        "heading_ref": np.zeros(T),
    }  # fmt: skip
    path = plot_path(log, tmp_path / "path.png", terrain=STAIRS)
    assert path.stat().st_size > 10_000


def test_the_plan_goes_on_where_no_sole_stands():
    """Over tiles smaller than the sole nothing stands: the plan keeps the nominal footholds
    there (each foot at least MIN_ADVANCE of its stride on) instead of stopping at the tiles'
    edge."""
    omega, T = dipm.lipm_omega(0.464), 0.5
    terrain = terrain_from_spec("tiles:0.01,0.2,1")
    cmd = step_commands([Command(0.0, 0.25)], 1.0, T, 30)
    gait = SteeredGait(omega, T, 1.0, 0.12, "right", 3, cmd, terrain=terrain, sole=SOLE)
    xs = np.array([gait.stand(k)[0][0] for k in range(0, 24)])
    assert xs[-1] > 2.5  # 0.125 m a step from x ~ 0 (the tiles start at 0.8 m)
    assert np.all(xs[2:] - xs[:-2] >= MIN_ADVANCE * 0.25 - 1e-9)


def test_snapshots_draw_the_known_grounds_profile(tmp_path):
    """snapshot_panels with a terrain holds its profile along the walk (the terrain's own
    heights at the COM's mean y) and draw_snapshots draws it (a PNG file)."""
    from biped_drake import RobotModel, model_path
    from biped_drake.report.snapshots import draw_snapshots, snapshot_panels

    robot = RobotModel.from_file(model_path("biped20.urdf"))
    x0 = robot.neutral_configuration()
    X = np.tile(x0, (4, 1))
    X[:, 0] = [0.5, 0.8, 1.1, 1.4]
    log = {"t": np.arange(4.0), "x": X, "com": np.c_[X[:, 0], np.zeros(4), np.full(4, 0.5)]}
    panels = snapshot_panels(log, robot, count=4, terrain=STAIRS)
    x, z = panels["ground"]
    np.testing.assert_array_equal(z, STAIRS.height(np.stack([x, np.zeros_like(x)], axis=-1)))
    assert x.min() < 0.5 and x.max() > 1.4 and z.max() > 0.25  # across three risers
    assert draw_snapshots(panels, tmp_path / "s.png").stat().st_size > 10_000


def test_the_swing_over_terrain_is_planned_once_per_step():
    """TerrainSwing: none on level ground (Eqs 43-44 then), over a riser the top is the upper
    tread plus the swing height and the sole's frames are level (no turn); on a ramp the
    landing's frame turns the sole by the slope; a repeated plan is the cached answer."""
    from biped_drake.control.footholds import TerrainSwing
    from biped_drake.control.plan import PLAN_P_LAND, PLAN_P_SWING0, PLAN_SIZE, PLAN_STEP

    plan = np.zeros(PLAN_SIZE)
    plan[PLAN_STEP] = 3
    plan[PLAN_P_SWING0], plan[PLAN_P_LAND] = [0.2, 0.06, 0.0], [0.45, 0.06, 0.0]
    assert TerrainSwing(STAIRS, 0.04, 0.1).of(plan) is None
    plan[PLAN_P_SWING0], plan[PLAN_P_LAND] = [0.68, 0.06, 0.0], [0.95, 0.06, 0.1]
    swing = TerrainSwing(STAIRS, 0.04, 0.1)
    top, R0, rot = swing.of(plan)
    assert top == pytest.approx(0.14) and np.allclose(R0, np.eye(3)) and np.allclose(rot, 0)
    assert swing.of(plan.copy())[0] is top  # cached
    a = math.radians(12.0)
    ramp = Ramp(a, 0.8)
    plan[PLAN_P_SWING0], plan[PLAN_P_LAND] = [0.6, 0.06, 0.0], [1.0, 0.06, 0.2 * math.tan(a)]
    _, R0, rot = TerrainSwing(ramp, 0.04, 0.1).of(plan)
    np.testing.assert_allclose(R0, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(rot, [0.0, -a, 0.0], atol=1e-12)  # pitch toe-up by the slope


@pytest.mark.slow
def test_known_stairs_with_touchdown_by_contact():
    """Five 10 cm stairs up at 0.3 m/s with gait.touchdown contact (its early-touchdown test
    reads the swing over the terrain): completed at the command's speed, steps on time."""
    g = GaitConfig(velocity=0.3, touchdown="contact")
    result = run_walk(WalkConfig(terrain="stairs:0.1,0.3", verify_every=0, gait=g))
    assert result.outcome == "completed", result.summary()
    assert result.metrics["mean_speed"] == pytest.approx(0.3, rel=0.1)
    assert result.metrics["steps"] == 17


@pytest.mark.parametrize("velocity", [0.2, 0.25, 0.3])
def test_the_plan_keeps_the_commanded_pace_over_the_treads(velocity):
    """Over five 0.30 m treads (whose 6 cm windows allow a foot 0 or 0.30 m of advance) the
    planned footholds keep the commanded pace: 20 steps from flat ground before the stairs
    to flat ground on top cover the nominal 20 v T to within SNAP_SHIFT (uncapped, the plan
    gained ~0.3 m); each foot advances >= MIN_ADVANCE of its stride and no planned step is
    longer than the nominal stride (2 v T) plus a window."""
    T = 0.5
    terrain = terrain_from_spec("stairs:0.1,0.3")
    cmd = step_commands([Command(0.0, velocity)], 1.0, T, 40)
    gait = SteeredGait(dipm.lipm_omega(0.464), T, 1.0, 0.12, "right", 3, cmd, terrain=terrain,
                       sole=SOLE)  # fmt: skip
    x = np.array([gait.stand(k)[0][0] for k in range(40)])
    k0 = 3  # on flat ground, nominal (the first riser is at 0.8 m); k0 + 20 on the top
    assert x[k0] < 0.5 and x[k0 + 20] > 0.8 + 5 * 0.3
    assert abs((x[k0 + 20] - x[k0]) - 20 * velocity * T) <= SNAP_SHIFT + 1e-9
    assert np.all(x[2:] - x[:-2] >= MIN_ADVANCE * 2 * velocity * T - 1e-9)
    assert np.all(np.diff(x) <= 2 * velocity * T + 0.06 + 1e-9)


@pytest.mark.slow
def test_the_adjusted_landing_stays_put_over_the_final_descent_down_stairs():
    """With the step adjustment (gait.adaptation) over known terrain the landing point stays
    put over the swing's last gait.known_terrain_freeze (0.15 s): down five 10 cm stairs the
    loaded sole's centre of pressure stays >= 15 mm inside it (measured +20.0 mm); moved to
    the end (freeze 0) the sole lands on its toe's corner (measured -0.3 mm)."""
    margins = {}
    for freeze in (0.15, 0.0):
        g = GaitConfig(adaptation=True, step_timing=True, known_terrain_freeze=freeze)
        result = run_walk(WalkConfig(terrain="stairs:-0.1,0.3", verify_every=0, gait=g))
        assert result.outcome == "completed", result.summary()
        margins[freeze] = result.metrics["cop_margin_min"]
    assert margins[0.15] >= 0.015
    assert margins[0.0] < 0.005
