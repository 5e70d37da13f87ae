"""Walking acceptance (issue 4): the paper's walk and the commands a user will try.

Known gaps are marked xfail(strict=True): they fail today, and the marker makes the suite
fail the day they start passing, so the marker gets removed with the fix.
"""

import numpy as np
import pytest

from biped_drake import build_walking_diagram, run_walk
from biped_drake.config import WalkConfig

PLANTS = ["impulse", "drake"]  # the paper's simulator and MultibodyPlant (SAP), issue 6


def walk(duration, velocity=0.25, step_period=0.5, plant="impulse"):
    config = WalkConfig()
    config.plant = plant
    config.duration = duration
    config.gait.velocity = velocity
    config.gait.step_period = step_period
    config.validate()
    wd = build_walking_diagram(config)
    result = run_walk(config, wd=wd)
    assert result.outcome == "completed", result.reason
    return wd, result.log, result.metrics


@pytest.fixture(scope="module", params=PLANTS)
def default_walk(request):
    return walk(10.0, plant=request.param)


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
    compiled interior point; with it off (the default) those steps go to Clarabel.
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


@pytest.mark.slow
def test_default_walk_acceptance(default_walk):
    """Default config, biped20, 10 s: no fall, speed, touchdowns, COM tracking, drift."""
    wd, log, m = default_walk
    assert not m["fell"]
    # Mean forward COM speed over the last 5 s within 10 % of 0.25 m/s.
    assert abs(m["mean_speed"] - 0.25) < 0.025, m["mean_speed"]
    # Touchdowns every 0.5 s, from the contact the plant applied.
    assert m["steps"] >= 16
    assert abs(m["step_period_mean"] - 0.5) < 2 * 2**-10, m["step_period_mean"]
    assert m["step_period_std"] < 2 * 2**-10
    # Horizontal COM tracking of the commanded gait (Fig. 9): RMS < 1 cm over the last 5 s.
    assert m["com_rms_error"] < 0.01, m["com_rms_error"]
    assert abs(m["lateral_drift"]) < 0.15
    assert wd.posture.qp.num_failures == 0
    # The diagram's DynamicsVerifier checked H and b against MultibodyPlant at the simulated
    # states every 0.5 s (21 checks): agreement to rounding (1e-12 relative: ~100x the
    # observed ~1e-15, far below any modelling error).
    assert wd.verifier is not None
    assert m["dynamics_error_H"] < 1e-12 and m["dynamics_error_b"] < 1e-12, m


@pytest.mark.slow
def test_default_walk_zmp_inside_support_polygon(default_walk):
    """The ZMP of the wrenches the plant applied stays inside the support polygon (Fig. 8)."""
    _, _, m = default_walk
    assert m["zmp_margin_min"] > 0.0, m["zmp_margin_min"]


def check_stable(log, m, velocity):
    """No fall, speed within 10 % (2 cm/s at v = 0), COM tracking < 1 cm, lateral drift."""
    assert not m["fell"]
    assert abs(m["mean_speed"] - velocity) < max(0.1 * velocity, 0.02), m["mean_speed"]
    assert m["com_rms_error"] < 0.01, m["com_rms_error"]
    assert abs(m["lateral_drift"]) < 0.15
    assert np.all(np.isfinite(log["x"]))


COMMANDS = [(0.0, 0.5), (0.4, 0.5), (0.25, 0.4), (0.25, 0.6), (0.4, 0.4), (0.4, 0.6), (0.1, 0.45)]
CASES = [pytest.param(v, T, plant) for plant in PLANTS for v, T in COMMANDS]


@pytest.mark.slow
@pytest.mark.parametrize("velocity, step_period, plant", CASES)
def test_walks_over_command_range(velocity, step_period, plant):
    """Velocities in 0-0.4 m/s and step periods in 0.4-0.6 s pass the default walk's
    acceptance (10 s: no fall, speed, COM tracking over the last 5 s, ZMP inside, drift)."""
    _, log, m = walk(10.0, velocity, step_period, plant)
    check_stable(log, m, velocity)
    assert m["zmp_margin_min"] > 0.0, m["zmp_margin_min"]
