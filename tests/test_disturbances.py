"""Pushes (biped_drake.sim.disturbances) and the plants' external_force input (issue 12)."""

import json

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from biped_drake import DrakePlant, ImpulsePlant, WalkConfig, cli, run_walk
from biped_drake.config import ConfigError, PushConfig
from biped_drake.sim.disturbances import Push, PushSource, parse_push

PLANTS = {"impulse": ImpulsePlant, "drake": DrakePlant}


def test_parse_push_and_its_errors():
    """'T,FX,FY,FZ,DURATION[,BODY]' parses to a Push; bad texts raise one-line ValueErrors."""
    p = parse_push("3.2, 0, 30, 0, 0.1")
    assert (p.time, p.force, p.duration, p.body) == (3.2, (0.0, 30.0, 0.0), 0.1, "")
    np.testing.assert_allclose(p.impulse, [0.0, 3.0, 0.0], rtol=1e-15)
    assert parse_push("1,1,2,3,0.5,head").body == "head"
    for bad, text in [
        ("1,2,3", "5 or 6 fields"),
        ("1,a,0,0,0.1", "must be numbers"),
        ("1,0,0,0,0", "duration must be finite and > 0"),
        ("-1,0,0,0,0.1", "time must be finite and >= 0"),
        ("1,nan,0,0,0.1", "force must be 3 finite numbers"),
    ]:
        with pytest.raises(ValueError, match=text):
            parse_push(bad)


def test_push_source_is_a_function_of_time():
    """PushSource sums the pushes active at t, on [time, time + duration), zero torque."""
    src = PushSource([Push(1.0, (10.0, 0.0, 0.0), 0.5), Push(1.25, (0.0, 5.0, 1.0), 0.5)])
    np.testing.assert_array_equal(src.force_at(0.999), np.zeros(6))
    np.testing.assert_array_equal(src.force_at(1.0), [0, 0, 0, 10, 0, 0])
    np.testing.assert_array_equal(src.force_at(1.3), [0, 0, 0, 10, 5, 1])
    np.testing.assert_array_equal(src.force_at(1.5), [0, 0, 0, 0, 5, 1])
    np.testing.assert_array_equal(src.force_at(1.75), np.zeros(6))
    context = src.CreateDefaultContext()
    context.SetTime(1.3)
    np.testing.assert_array_equal(src.get_output_port().Eval(context), src.force_at(1.3))
    with pytest.raises(TypeError, match="Push objects"):
        PushSource([(1.0, (1, 0, 0), 0.1)])


def _free_flight(cls, robot, h, F, T):
    """Simulate robot floating without gravity under a constant external wrench F for T s;
    return (x, v) at T."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(cls(robot, time_step=h, gravity=(0.0, 0.0, 0.0)))
    src = builder.AddSystem(ConstantVectorSource(F))
    builder.Connect(src.get_output_port(), plant.GetInputPort("external_force"))
    sim = Simulator(builder.Build())
    context = plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
    plant.set_state(context, robot.neutral_configuration(p_B=[0, 0, 2.0]), np.zeros(26))
    sim.AdvanceTo(T)
    return plant.get_state(context)


@pytest.mark.parametrize("plant", PLANTS)
def test_push_changes_the_momentum_by_its_impulse(robot, plant):
    """A constant wrench on the floating base (no gravity, no contact) for T = 1/16 s changes
    the linear momentum m v_com by f T. Both plants integrate with first-order steps, in
    which the momentum map J_com(x) moves with the configuration: measured relative errors
    1.1e-4 (impulse) and 2.1e-4 (SAP) at h = 2^-10 s, halving with h (first order), so the
    bound is 3e-4 at h and the error ratio h / (h/2) is checked to be 2 +- 10 %."""
    F = np.array([0.3, -0.2, 0.1, 5.0, -3.0, 2.0])  # [N m, N] about the base origin, W
    T = 1.0 / 16
    errors = []
    for h in (2.0**-10, 2.0**-11):
        x, v = _free_flight(PLANTS[plant], robot, h, F, T)
        p = robot.total_mass * (robot.com_jacobian(x) @ v)
        errors.append(np.abs(p - F[3:] * T).max() / np.abs(F[3:] * T).max())
    assert errors[0] < 3e-4, errors
    assert 1.8 < errors[0] / errors[1] < 2.2, errors


@pytest.mark.parametrize("plant", PLANTS)
def test_unconnected_external_force_is_zero(robot, plant):
    """Without a connection the external force is zero: free fall equals that of a plant whose
    external_force is fixed to zeros (bitwise)."""
    states = []
    for connect in (False, True):
        system = PLANTS[plant](robot, time_step=2.0**-10)
        sim = Simulator(system)
        context = sim.get_mutable_context()
        system.set_state(context, robot.neutral_configuration(p_B=[0, 0, 2.0]), np.zeros(26))
        if connect:
            system.GetInputPort("external_force").FixValue(context, np.zeros(6))
        sim.AdvanceTo(0.05)
        states.append(system.get_state(context)[1])
    np.testing.assert_array_equal(states[0], states[1])


def test_push_on_another_link(robot):
    """ImpulsePlant(external_body="head"): a lateral push on the head (above the COM) rolls
    the robot the other way than the same push on the base origin (below the COM)."""
    roll = {}
    for body in ("body", "head"):
        builder = DiagramBuilder()
        plant = builder.AddSystem(
            ImpulsePlant(robot, time_step=2.0**-10, gravity=(0, 0, 0), external_body=body)
        )
        src = builder.AddSystem(ConstantVectorSource([0, 0, 0, 0, 20.0, 0]))
        builder.Connect(src.get_output_port(), plant.GetInputPort("external_force"))
        sim = Simulator(builder.Build())
        context = plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
        plant.set_state(context, robot.neutral_configuration(p_B=[0, 0, 2.0]), np.zeros(26))
        sim.AdvanceTo(0.05)
        roll[body] = plant.get_state(context)[1][3]  # omega_B x [rad/s]
    assert roll["head"] * roll["body"] < 0.0 and min(map(abs, roll.values())) > 0.1, roll
    with pytest.raises(ValueError, match="no link named 'nose'"):
        ImpulsePlant(robot, external_body="nose")


def test_pushes_in_the_config_round_trip(tmp_path):
    """pushes: in YAML load as PushConfig (numbers in any YAML form) and dump back equal; bad
    pushes name their field."""
    from biped_drake.config import dump_config, load_config

    path = tmp_path / "c.yaml"
    path.write_text("pushes:\n  - {time: 3, force: [0, 3e1, 0], duration: 0.1}\n")
    config = load_config(path)
    assert config.pushes == [PushConfig(3.0, [0.0, 30.0, 0.0], 0.1, "")]
    (tmp_path / "d.yaml").write_text(dump_config(config))
    assert load_config(tmp_path / "d.yaml") == config
    for text, field in [
        ("pushes:\n  - {time: 3, force: [0, 1], duration: 0.1}\n", "pushes[0].force"),
        ("pushes:\n  - {time: 3, strength: 1}\n", "pushes[0].strength"),
        ("pushes:\n  - {time: 30}\n", "pushes[0].time"),  # after the 10 s run
        ("pushes: 3\n", "pushes"),
    ]:
        path.write_text(text)
        with pytest.raises(ConfigError, match=field.replace("[", r"\[").replace("]", r"\]")):
            load_config(path)
    two = WalkConfig(pushes=[PushConfig(1.0, [1, 0, 0], 0.1, ""), PushConfig(2.0, [1, 0, 0])])
    two.pushes[1].body = "head"
    with pytest.raises(ConfigError, match="one body"):
        two.validate()


def test_push_flag_reaches_the_log_and_summary(tmp_path, capsys):
    """--push adds a push: the walk's log holds it in external_force over its duration, the
    summary's config lists it, the table says so, the figures shade it (run: 1.2 s)."""
    out = tmp_path / "r"
    argv = ["--push", "0.5,0,10,0,0.25", "--duration", "1.2", "--out", str(out)]
    assert cli.walk_main(argv) == 0
    printed = capsys.readouterr().out
    assert "pushes" in printed and "2.5 N s in all" in printed
    with np.load(out / "log.npz") as log:
        F, t = log["external_force"], log["t"]
    on = F[:, 4] != 0.0
    assert np.all(F[on, 4] == 10.0) and np.all(F[:, [0, 1, 2, 3, 5]] == 0.0)
    assert t[on].min() == pytest.approx(0.5, abs=4 * 2**-10)
    assert t[on].max() == pytest.approx(0.75, abs=4 * 2**-10)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["config"]["pushes"][0]["force"] == [0.0, 10.0, 0.0]


@pytest.mark.parametrize(
    ("argv", "text"),
    [
        (["--push", "1,0,30"], "argument --push: pushes: push '1,0,30'"),
        (["--push", "1,0,x,0,0.1"], "must be numbers"),
        (["--push", "20,0,30,0,0.1"], "pushes[0].time: 20 s is not before the end"),
        (["--push", "1,0,30,0,0.1,nose"], "no link named 'nose'"),
        (["--terrain", "slope:50"], "argument --terrain: terrain: terrain spec 'slope:50'"),
        (["--terrain", "moon"], "unknown kind 'moon'"),
    ],
)
def test_push_and_terrain_flags_reject_bad_values(tmp_path, capsys, argv, text):
    """Bad --push and --terrain values: exit 2, one line naming the flag and the problem."""

    def never(*args, **kwargs):
        raise AssertionError("run_walk called despite bad arguments")

    status = cli.walk_main([*argv, "--out", str(tmp_path / "r")], run_walk=never)
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and text in err, err


@pytest.mark.slow
@pytest.mark.parametrize("plant", PLANTS)
def test_blind_walk_down_a_step_on_both_plants(plant):
    """The terrain reaches both plants: walking blind down a 1 cm step at x = 0.8 m, the soles
    come to rest at the lower tread on either plant (the controller assumes z = 0)."""
    config = WalkConfig(duration=6.0, terrain="step:-0.01", blind=True, plant=plant, verify_every=0)
    result = run_walk(config)
    assert result.outcome == "completed", result.reason
    log = result.log
    feet = np.concatenate([log["foot_right"], log["foot_left"]])
    on_step = feet[:, 0] > 0.8 + 0.11  # the whole sole past the riser
    assert np.any(on_step)
    z = feet[on_step, 2]
    # Loaded soles rest at the step height to the plants' penetration (0.1 mm slop; SAP's
    # compliance ~0.1 mm): the minimum over the soles standing on the step.
    assert abs(z.min() + 0.01) < 5e-4, z.min()
