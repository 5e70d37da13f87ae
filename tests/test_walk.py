"""Walking acceptance (issue 4): the paper's walk, the commands a user will try, the options.

Every bound comes from a measured walk (the MEASURED table below) with a stated margin:
the COM tracking error, the lateral drift and the speed error may grow to twice what was
measured, the ZMP margin may shrink to half of it; the steps are counted exactly and each
touchdown lags its schedule by at most twice the measured lag. A change that moves a metric past its
bound is either a regression or a change to re-measure on purpose (``python
tests/test_walk.py`` prints the table from fresh walks). The margins are far tighter than
what separates a good walk from a bad one: the paper's DIPM without the disturbance
compensation (gait.disturbance_gain = 0) tracks the COM 10x worse and fails the default
walk's acceptance (test_papers_dipm_walks_with_its_steady_com_error).

Known gaps would be marked xfail(strict=True): they fail today, and the marker makes the
suite fail the day they start passing (there are none in this file today).
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from biped_drake import build_walking_diagram, contact, run_walk
from biped_drake.config import WalkConfig
from biped_drake.model.terrain import Flat
from biped_drake.walking.run import collect_log

PLANTS = ["impulse", "drake"]  # the paper's simulator and MultibodyPlant (SAP), issue 6
DURATION = 10.0  # [s] every acceptance walk (the metrics window: its last 5 s)


@dataclass(frozen=True)
class Measured:
    """What one 10 s walk measured (report.compute_metrics over the last 5 s)."""

    steps: int  # touchdowns after the first lift-off
    lag: int  # [ticks] largest |touchdown time - scheduled touchdown|
    speed_error: float  # [m/s] mean COM speed minus the reference's over the same window
    com_rms: float  # [m] horizontal COM tracking error, RMS
    zmp_margin: float  # [m] smallest ZMP distance inside the support polygon
    drift: float  # [m] mean COM y over the window minus the initial COM y


# Measured on commit 237580c (the layout of issue 11) by this file's `walk` on the project's
# machine, each a 10 s walk; ``python tests/test_walk.py`` reprints the table from fresh walks.
# Keys: (plant, velocity [m/s], step period [s], option), option "" for the defaults.
MEASURED = {
    ("impulse", 0.25, 0.5, ""): Measured(17, 4, +1.156e-04, 3.741e-04, 2.472e-02, +1.477e-05),
    ("drake", 0.25, 0.5, ""): Measured(17, 4, -3.676e-04, 1.093e-03, 2.359e-02, -1.483e-05),
    # the command range (test_walks_over_command_range)
    ("impulse", 0.0, 0.5, ""): Measured(17, 4, -3.971e-05, 3.519e-04, 3.136e-02, +1.999e-05),
    ("impulse", 0.4, 0.5, ""): Measured(17, 4, +2.912e-05, 3.901e-04, 1.000e-02, +2.694e-06),
    ("impulse", 0.25, 0.4, ""): Measured(22, 6, +6.054e-05, 1.310e-04, 1.001e-02, -5.150e-04),
    ("impulse", 0.25, 0.6, ""): Measured(14, 6, -8.998e-05, 8.275e-04, 1.014e-02, -8.799e-04),
    ("impulse", 0.4, 0.4, ""): Measured(22, 8, +1.301e-04, 2.619e-04, 9.925e-03, -5.098e-04),
    ("impulse", 0.4, 0.6, ""): Measured(14, 8, -2.679e-04, 9.253e-04, 9.731e-03, -8.183e-04),
    ("impulse", 0.1, 0.45, ""): Measured(19, 4, +4.779e-05, 1.895e-04, 2.654e-02, +1.260e-03),
    ("drake", 0.0, 0.5, ""): Measured(17, 4, +1.171e-05, 1.091e-03, 3.472e-02, -6.895e-06),
    ("drake", 0.4, 0.5, ""): Measured(17, 4, -5.838e-04, 1.100e-03, 9.504e-03, -3.149e-05),
    ("drake", 0.25, 0.4, ""): Measured(22, 4, -5.981e-05, 4.900e-04, 9.639e-03, -5.084e-04),
    ("drake", 0.25, 0.6, ""): Measured(14, 4, -1.459e-03, 2.956e-03, 2.922e-02, -8.616e-04),
    ("drake", 0.4, 0.4, ""): Measured(22, 6, -1.014e-04, 5.053e-04, 9.352e-03, -5.079e-04),
    ("drake", 0.4, 0.6, ""): Measured(14, 6, -2.519e-03, 4.329e-03, 9.517e-03, -8.618e-04),
    ("drake", 0.1, 0.45, ""): Measured(19, 5, -6.462e-05, 6.934e-04, 1.546e-02, +1.152e-03),
    # the options (a test each)
    ("impulse", 0.25, 0.5, "biped14"):
        Measured(17, 4, +1.162e-04, 3.769e-04, 2.506e-02, +1.484e-05),
    ("impulse", 0.25, 0.5, "left"): Measured(17, 4, +1.156e-04, 3.741e-04, 2.472e-02, -1.477e-05),
    ("impulse", 0.25, 0.5, "ramp0"): Measured(17, 4, +1.612e-05, 3.556e-04, 1.414e-02, +3.475e-05),
    ("impulse", 0.25, 0.5, "restitution"):
        Measured(17, 4, +2.758e-04, 5.043e-04, 2.284e-02, +7.495e-06),
    ("impulse", 0.25, 0.5, "dipm"): Measured(17, 4, -2.757e-05, 3.713e-03, 2.476e-02, +1.479e-05),
}  # fmt: skip
MARGIN = 2.0  # errors may grow, the ZMP margin shrink, by this factor over the measurement

# The configuration changes of the options (WalkConfig attribute paths).
OPTIONS = {
    "": {},
    "biped14": {"model": "biped14.urdf"},
    "left": {"gait.first_support": "left"},
    "ramp0": {"gait.ramp_steps": 0},
    "restitution": {"contact.restitution": 0.3},
    "dipm": {"gait.disturbance_gain": 0.0},
}


def make_config(duration, velocity=0.25, step_period=0.5, plant="impulse", option=""):
    """Return the WalkConfig of a walk: the defaults with the command and an option."""
    config = WalkConfig()
    config.plant = plant
    config.duration = duration
    config.gait.velocity = velocity
    config.gait.step_period = step_period
    for path, value in OPTIONS[option].items():
        obj = config
        *parents, name = path.split(".")
        for parent in parents:
            obj = getattr(obj, parent)
        setattr(obj, name, value)
    config.validate()
    return config


def walk(duration, velocity=0.25, step_period=0.5, plant="impulse", option=""):
    """Run a walk; return (its WalkingDiagram, its WalkResult)."""
    config = make_config(duration, velocity, step_period, plant, option)
    wd = build_walking_diagram(config)
    return wd, run_walk(config, wd=wd)


def reference_speed(log, window):
    """Return the COM reference's mean forward speed [m/s] over the metrics window."""
    t, ref = log["t"], log["com_ref"]
    i0 = int(np.searchsorted(t, t[-1] - window - 1e-9))
    return float((ref[-1, 0] - ref[i0, 0]) / (t[-1] - t[i0]))


def touchdown_lag(wd, metrics) -> int:
    """Return the largest |touchdown time - scheduled touchdown| [ticks] of a walk."""
    s = wd.setup.schedule
    td = np.asarray(metrics["touchdown_times"])
    scheduled = s.start_time + np.arange(1, td.size + 1) * s.step_period
    return int(np.round(np.abs(td - scheduled) / s.time_step).max(initial=0))


def check_acceptance(wd, result, expect: Measured):
    """The walking acceptance against a measured walk (the module docstring's margins)."""
    m, log = result.metrics, result.log
    assert result.outcome == "completed", result.reason
    assert not m["fell"] and np.all(np.isfinite(log["x"]))
    # Touchdowns: the measured count (the schedule's touchdowns from t0 + T until 4 log
    # samples before the end, the debounce window), each within twice the measured lag of
    # the scheduled t0 + k T, k = 1, 2, ... (the contact is read every 4 ticks and a sole
    # lands a few ticks off its schedule: measured 4 ticks at 0.5 s/step, up to 8 elsewhere)
    lag = touchdown_lag(wd, m)
    assert m["steps"] == expect.steps, m["steps"]
    assert lag <= MARGIN * expect.lag, f"touchdown lag {lag} ticks > {MARGIN * expect.lag:g}"
    # Speed against the reference's over the same window (the command, up to the gait's
    # periodic speed variation over a window that is not a whole number of steps).
    bounds = {
        "speed_error": (m["mean_speed"] - reference_speed(log, m["window"]), expect.speed_error),
        "com_rms_error": (m["com_rms_error"], expect.com_rms),
        "lateral_drift": (m["lateral_drift"], expect.drift),
    }
    for key, (value, measured) in bounds.items():
        bound = MARGIN * abs(measured)
        assert abs(value) <= bound, f"{key} {value:.3e}: |.| > {bound:.3e} ({MARGIN:g}x measured)"
    bound = expect.zmp_margin / MARGIN
    zmp = m["zmp_margin_min"]
    assert zmp >= bound, f"zmp_margin_min {zmp:.3e} < {bound:.3e} (measured / {MARGIN:g})"
    assert wd.posture.qp.num_failures == 0
    # The diagram's DynamicsVerifier checked H and b against MultibodyPlant at the simulated
    # states every 0.5 s (21 checks): agreement to rounding (1e-12 relative: ~1000x the
    # measured <= 8e-15, far below any modelling error).
    assert wd.verifier is not None
    assert m["dynamics_error_H"] < 1e-12 and m["dynamics_error_b"] < 1e-12, m


def acceptance_walk(plant, velocity=0.25, step_period=0.5, option=""):
    """Walk DURATION s and check it against MEASURED; return (wd, result)."""
    wd, result = walk(DURATION, velocity, step_period, plant, option)
    check_acceptance(wd, result, MEASURED[(plant, velocity, step_period, option)])
    return wd, result


@pytest.fixture(scope="module")
def impulse_walk():
    return walk(DURATION)


@pytest.fixture(scope="module", params=PLANTS)
def default_walk(request):
    if request.param == "impulse":
        return request.getfixturevalue("impulse_walk")
    return walk(DURATION, plant=request.param)


def test_verifier_in_the_walking_diagram():
    """The walking diagram holds the MultibodyPlant verifier; verify_every = 0 leaves it out."""
    config = WalkConfig(duration=0.05, verify_every=16)
    wd = build_walking_diagram(config)
    assert wd.verifier is not None and wd.verifier.period == 16 * config.time_step
    result = run_walk(config, wd=wd)
    log = result.log
    dyn = log["dynamics_error"]
    assert dyn.shape == (log["t"].shape[0], 4)
    # checks at t = 0, 16 h, 32 h, 48 h: the last sample holds the worst errors so far
    assert 0.0 < dyn[-1, 2] < 1e-12 and 0.0 < dyn[-1, 3] < 1e-12, dyn[-1]
    m = result.metrics
    assert m["dynamics_error_H"] == dyn[:, 2].max()
    assert build_walking_diagram(WalkConfig(verify_every=0)).verifier is None


def test_interior_point_option_reaches_the_plant():
    """contact.interior_point = True: the impulse plant's uncertified steps skip Clarabel.

    2 s of the default walk (standing, then the first steps: the feet's landings and
    lift-offs are the steps the exact shortcuts do not certify) with the option on uses the
    compiled interior point (the default); with it off those steps go to Clarabel.
    """
    counts = {}
    for flag in (False, True):
        config = WalkConfig(duration=2.0, verify_every=0)
        config.contact.interior_point = flag
        wd = build_walking_diagram(config)
        assert wd.plant._solver.interior_point is flag
        assert run_walk(config, wd=wd).outcome == "completed"
        counts[flag] = wd.plant.solver_stats()
    assert counts[False]["interior_point"] == 0 and counts[False]["clarabel"] > 0
    assert counts[True]["interior_point"] > 0
    assert counts[True]["clarabel"] < counts[False]["clarabel"]


@pytest.mark.parametrize("plant", ["impulse", "drake"])
def test_bare_simulator_starts_from_the_standing_pose(plant):
    """Simulator(wd.diagram) with no set_state walks as run_walk: the plant's default state
    is the setup's standing pose at rest, so the logged states agree bitwise."""
    config = WalkConfig(duration=0.3, plant=plant, verify_every=0)
    wd = build_walking_diagram(config)
    sim = Simulator(wd.diagram)
    x0, v0 = wd.plant.get_state(wd.plant.GetMyContextFromRoot(sim.get_context()))
    np.testing.assert_array_equal(x0, wd.setup.x0)
    np.testing.assert_array_equal(v0, 0.0)
    sim.AdvanceTo(config.duration)
    log = collect_log(wd, sim.get_context())
    result = run_walk(config)
    assert result.outcome == "completed"
    for key in ("t", "x", "v"):
        np.testing.assert_array_equal(log[key], result.log[key])


def test_diagram_has_no_algebraic_loop():
    """The diagram builds (Drake rejects algebraic loops) and the plant has no feedthrough."""
    wd = build_walking_diagram(WalkConfig())
    plant = wd.plant
    for i in range(plant.num_input_ports()):
        for o in range(plant.num_output_ports()):
            assert not plant.HasDirectFeedthrough(i, o)
    # The upper layer's outputs copy state; only the torque output reads the plant state.
    for system in (wd.planner, wd.posture):
        for o in range(system.num_output_ports()):
            for i in range(system.num_input_ports()):
                assert not system.HasDirectFeedthrough(i, o)


# ------------------------------------------------------------------ the contact along a walk
def contact_step_residuals(wd, n_list):
    """Simulate the walk to each tick n of n_list and recompute the impulse problem of the
    plant's step n -> n + 1 from its pre-step state and torque (Eqs 66, 79-84).

    Returns a list of (n, solver path, residuals of the applied impulses, residuals of the
    applied impulses scaled by 1.1, P [N s], V [m/s]) for the steps with active points.
    """
    plant, robot = wd.plant, wd.setup.robot
    h = wd.setup.config.time_step
    sim = Simulator(wd.diagram)
    ctx = sim.get_mutable_context()
    pc = plant.GetMyMutableContextFromRoot(ctx)
    plant.set_state(pc, wd.setup.x0, np.zeros(robot.num_velocities))
    sim.Initialize()
    out = []
    for n in n_list:
        # AdvanceTo(t) at the current time would run the events due at t: only move forward
        if ctx.get_time() < n * h:
            sim.AdvanceTo(n * h)
        x, v = plant.get_state(pc)
        tau = plant.GetInputPort("joint_torque").Eval(pc).copy()
        external = plant.GetInputPort("external_force")
        assert not external.HasValue(pc) or not np.any(external.Eval(pc))  # no push here
        before = dict(plant.solver_stats())
        sim.AdvanceTo((n + 1) * h)
        after = plant.solver_stats()
        path = [key for key in after if after[key] != before[key]]
        _, v1 = plant.get_state(pc)
        impulses = plant.GetOutputPort("contact_impulses").Eval(pc).reshape(-1, 3)
        active = plant.GetOutputPort("contact_active").Eval(pc) > 0.5
        kin = robot.kinematics(x)
        phi, n_W, p_WC = contact.contact_geometry(
            Flat(), robot.contact_points_W(kin), robot.contact_radius
        )
        np.testing.assert_array_equal(active, phi <= 0.0)  # touching or penetrating
        if not active.any():
            assert not path
            continue
        assert len(path) == 1, path  # one solve per step
        H = robot.mass_matrix(x, kin)
        dfb = -h * robot.bias(x, v, kin)  # Eq 66: h (u - b), u = [0; tau - D omega]
        dfb[6:] += h * (tau - robot.damping * v[6:])
        J = robot.point_jacobians(kin, robot.contact_links[active], p_WC[active])
        bias = contact.penetration_bias(phi[active], h, plant.stabilization, plant.slop)
        args = (plant.friction, plant.restitution, bias, H, dfb)
        res = contact.kkt_residuals(J, n_W[active], v, v1, impulses[active], *args)
        wrong = contact.kkt_residuals(J, n_W[active], v, v1, 1.1 * impulses[active], *args)
        P, V = float(np.abs(impulses).max()), max(1.0, float(np.abs(v).max()))
        out.append((n, path[0], res, wrong, P, V))
    return out


REL = 1e-8  # the contact solvers' relative accuracy (Clarabel's, the active set's certificate)


def kkt_tolerances(P, V):
    """Tolerance of each residual of kkt_residuals for impulse scale P, velocity scale V."""
    return {
        "eq66": 1e-12 * P,  # v_+ is computed from the impulses: rounding only
        "eq79": REL * P,
        "eq80": REL * P * V,
        "eq81": REL * P * V,
        "eq82": REL * P,
        "eq83": REL * V,
        "eq84": REL * max(P * V, V),  # both cases at once: [N s m/s] and [m/s]
    }


def test_walk_contact_steps_satisfy_the_impulse_kkt_conditions():
    """Along 1.6 s of the default walk (standing, weight shift, lift-off, swing, landing) the
    impulses the plant applied satisfy Eqs 66, 79-84 recomputed from its state and torque,
    on each solver path; the same impulses scaled by 1.1 violate Eq 66 beyond tolerance."""
    config = WalkConfig(duration=1.6, verify_every=0)
    wd = build_walking_diagram(config)
    touchdown = wd.setup.schedule.step_start_tick(1)  # the first landing (t = 1.5 s)
    ticks = sorted(set(range(1, 1640, 7)) | set(range(touchdown - 8, touchdown + 8)))
    steps = contact_step_residuals(wd, ticks)
    paths = {}
    for n, path, res, wrong, P, V in steps:
        tol = kkt_tolerances(P, V)
        for key, value in res.items():
            # measured (relative to tol): <= 0.022 (eq66), 0 (eq79, eq82), <= 0.18 (the
            # active set's eq81, eq84), <= 0.05 (Clarabel's), <= 0.001 (the stick shortcut's)
            assert value <= tol[key], (n, path, key, value, tol[key])
        # 10 % more impulse than applied: a momentum mismatch of 0.1 |K f|, measured >= 0.18 P
        # (0.05 P: a margin of 3.6), 1e11 times the tolerance
        assert wrong["eq66"] > tol["eq66"] and wrong["eq66"] >= 0.05 * P, (n, path, wrong)
        paths[path] = paths.get(path, 0) + 1
    # every solver path of the walk was checked: the stick shortcut (resting feet), the
    # active set and the compiled interior point (lift-offs and landings); measured
    # 192 / 38 / 19 steps (with contact.interior_point false, the last 20 are Clarabel's)
    assert paths.get("stick", 0) > 100 and paths.get("active_set", 0) > 5, paths
    assert paths.get("interior_point", 0) > 5, paths


# ------------------------------------------------------------------ acceptance walks
@pytest.mark.slow
def test_default_walk_acceptance(default_walk):
    """Default config, biped20, 10 s: no fall, steps, speed, COM tracking, ZMP, drift, QP, H/b."""
    wd, result = default_walk
    plant = wd.setup.config.plant
    check_acceptance(wd, result, MEASURED[(plant, 0.25, 0.5, "")])
    assert result.metrics["mean_speed"] == pytest.approx(0.25, abs=2e-3)


@pytest.mark.slow
def test_default_walk_zmp_inside_support_polygon(default_walk):
    """The ZMP of the wrenches the plant applied stays inside the support polygon (Fig. 8)."""
    _, result = default_walk
    # the posture QP keeps the ZMP 10 mm inside each sole (posture.zmp_margin); the walk's
    # margin may shrink to half its measured 24 mm, which is still past the QP's 10 mm
    assert result.metrics["zmp_margin_min"] > 0.010, result.metrics["zmp_margin_min"]


COMMANDS = [(0.0, 0.5), (0.4, 0.5), (0.25, 0.4), (0.25, 0.6), (0.4, 0.4), (0.4, 0.6), (0.1, 0.45)]
CASES = [pytest.param(v, T, plant) for plant in PLANTS for v, T in COMMANDS]


@pytest.mark.slow
@pytest.mark.parametrize("velocity, step_period, plant", CASES)
def test_walks_over_command_range(velocity, step_period, plant):
    """Velocities in 0-0.4 m/s and step periods in 0.4-0.6 s pass the default walk's
    acceptance against their own measured walks (10 s, both plants)."""
    acceptance_walk(plant, velocity, step_period)


# ------------------------------------------------------------------ the options
@pytest.mark.slow
def test_biped14_walks():
    """The 14-axis model of Fig. 4 (models/biped14.urdf) walks the default gait."""
    wd, _ = acceptance_walk("impulse", option="biped14")
    assert wd.setup.robot.num_joints == 14


@pytest.mark.slow
def test_left_first_support_mirrors_the_right_first_walk(impulse_walk):
    """first_support = "left" walks, and its COM path is the right-first walk's mirrored in
    y (x and z equal, y negated; the soles and support phases swapped likewise)."""
    _, left = acceptance_walk("impulse", option="left")
    _, right = impulse_walk
    L, R = left.log, right.log
    assert L["t"].shape == R["t"].shape
    # The model (and so the standing pose, the gait and the controller) is mirror-symmetric
    # about the x-z plane: the walks differ only by the contact solves' accuracy. The
    # uncertified steps' solver (the compiled interior point, default) stops at the KKT
    # tolerance 1e-8 relative, and the mirrored problems (points in another order, y
    # negated) stop at different iterates within it: 9.4e-8 m measured after 10 s (2.4e-11
    # m with Clarabel, which overshoots its tolerance further). 1e-6 m is 3e-5 of the 3 cm
    # lateral sway.
    amplitude = np.abs(R["com"][:, 1]).max()
    assert amplitude > 0.02  # [m] the sway is there to mirror
    tol = 1e-6
    np.testing.assert_allclose(L["com"][:, 1], -R["com"][:, 1], rtol=0, atol=tol)
    np.testing.assert_allclose(L["com"][:, [0, 2]], R["com"][:, [0, 2]], rtol=0, atol=tol)
    flip = np.array([1.0, -1.0, 1.0])
    np.testing.assert_allclose(L["foot_left"], R["foot_right"] * flip, rtol=0, atol=tol)
    np.testing.assert_allclose(L["foot_right"], R["foot_left"] * flip, rtol=0, atol=tol)
    swapped = np.choose(R["support"], [0, 2, 1, 3])  # right <-> left, double and none kept
    np.testing.assert_array_equal(L["support"], swapped)
    assert left.metrics["touchdown_feet"][0] == "right"  # the left stood first: the right lands


@pytest.mark.slow
def test_walk_without_a_start_ramp():
    """ramp_steps = 0: the step length is v T from the first step; the walk still passes."""
    acceptance_walk("impulse", option="ramp0")


@pytest.mark.slow
def test_walk_with_restitution():
    """contact.restitution = 0.3: the landings bounce (Eq 83) and the walk still passes."""
    wd, _ = acceptance_walk("impulse", option="restitution")
    assert wd.plant.restitution == 0.3


@pytest.mark.slow
def test_papers_dipm_walks_with_its_steady_com_error(impulse_walk):
    """gait.disturbance_gain = 0 (the paper's DIPM, no disturbance compensation) walks; its
    COM error is the README's ~3.7 mm on the impulse plant, 10x the compensated walk's, and
    it fails the default walk's acceptance."""
    wd, result = acceptance_walk("impulse", option="dipm")
    error = result.metrics["com_rms_error"]
    # the README's value: measured 3.71 mm; +-20 % (the constant per-step disturbance the
    # DIPM amplifies is itself a rounding-sensitive creep of the contact)
    assert 0.8 * 3.71e-3 < error < 1.2 * 3.71e-3, error
    assert error > 5.0 * impulse_walk[1].metrics["com_rms_error"]
    with pytest.raises(AssertionError, match="com_rms_error"):
        check_acceptance(wd, result, MEASURED[("impulse", 0.25, 0.5, "")])


@pytest.mark.slow
def test_walk_cli_on_the_drake_plant(tmp_path):
    """`walk --plant drake` (2 s) exits 0 and writes a summary.json of a completed SAP walk
    whose metrics (the start of walking, 1-2 s) match a measured walk."""
    from biped_drake.cli import walk_main

    out = tmp_path / "run"
    argv = ["--plant", "drake", "--duration", "2", "--out", str(out), "--no-figures"]
    assert walk_main(argv) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["outcome"] == "completed" and summary["end_time"] == 2.0
    assert summary["config"]["plant"] == "drake"
    m = summary["metrics"]
    assert not m["fell"] and m["window"] == 1.0
    with np.load(out / "log.npz") as z:
        ref = reference_speed({"t": z["t"], "com_ref": z["com_ref"]}, m["window"])
    assert ref == pytest.approx(0.1875, abs=1e-12)  # the ramp's first steps: 0.75 v
    # measured: speed 0.1924 m/s (+4.94 mm/s), COM error 3.24 mm, ZMP margin 30.7 mm
    assert abs(m["mean_speed"] - ref) <= MARGIN * 4.94e-3, m["mean_speed"]
    assert m["com_rms_error"] <= MARGIN * 3.24e-3, m["com_rms_error"]
    assert m["zmp_margin_min"] >= 30.7e-3 / MARGIN, m["zmp_margin_min"]
    assert m["steps"] == 1


def _measure() -> None:
    """Print the MEASURED table from fresh walks (to re-measure after an intended change)."""
    for plant, v, T, option in MEASURED:
        wd, result = walk(DURATION, v, T, plant, option)
        m = result.metrics
        err = m["mean_speed"] - reference_speed(result.log, m["window"])
        row = (
            f"{m['steps']}, {touchdown_lag(wd, m)}, {err:+.3e}, {m['com_rms_error']:.3e}, "
            f"{m['zmp_margin_min']:.3e}, {m['lateral_drift']:+.3e}"
        )
        note = (
            f"{result.outcome}, QP failures {wd.posture.qp.num_failures}, "
            f"H {m['dynamics_error_H']:.0e}, b {m['dynamics_error_b']:.0e}"
        )
        print(f'    ("{plant}", {v}, {T}, "{option}"): Measured({row}),  # {note}', flush=True)


if __name__ == "__main__":
    _measure()
