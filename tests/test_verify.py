"""DynamicsVerifier: the in-diagram comparison of Newton-Euler H, b with MultibodyPlant."""

import dataclasses
import logging

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from biped_drake import model_path
from biped_drake.model.robot import RobotModel
from biped_drake.sim.impulse_plant import ImpulsePlant
from biped_drake.sim.verify import DynamicsVerifier

h = 2.0**-10  # [s]
EVERY = 16  # plant steps between checks


def _diagram(robot, gravity=(0.0, 0.0, -9.81), verifier_robot=None):
    builder = DiagramBuilder()
    plant = builder.AddSystem(ImpulsePlant(robot, time_step=h, gravity=gravity))
    verifier = builder.AddSystem(
        DynamicsVerifier(verifier_robot or robot, h, every=EVERY, gravity=gravity)
    )
    builder.Connect(plant.GetOutputPort("state"), verifier.get_input_port())
    return builder.Build(), plant, verifier


def _tumbling_state(robot, rng):
    """A flying, tumbling state with the joints away from zero (no contact)."""
    theta = rng.uniform(-0.8, 0.8, robot.num_joints)
    x = robot.neutral_configuration(p_B=(0.0, 0.0, 3.0), theta=theta)
    v = rng.normal(size=robot.num_velocities)
    return x, v


@pytest.mark.parametrize("name", ["biped20.urdf", "box.urdf"])
@pytest.mark.parametrize("gravity", [(0.0, 0.0, -9.81), (1.0, -2.0, -5.0)])
def test_verifier_reports_agreement_in_diagram(name, gravity, caplog):
    """Along a simulated trajectory the robot's H and b match MultibodyPlant to ~1e-12."""
    robot = RobotModel.from_file(model_path(name))
    diagram, plant, verifier = _diagram(robot, gravity)
    sim = Simulator(diagram)
    context = sim.get_mutable_context()
    x, v = _tumbling_state(robot, np.random.default_rng(11))
    plant.set_state(plant.GetMyMutableContextFromRoot(context), x, v)
    with caplog.at_level(logging.INFO, logger="biped_drake.sim.verify"):
        sim.AdvanceTo(0.25)
    err = verifier.get_output_port().Eval(verifier.GetMyContextFromRoot(context))
    # both are exact recursions in double precision (the lead's tests see ~1e-15)
    assert np.all(err < 1e-10), err
    assert err[2] >= err[0] and err[3] >= err[1]  # worst-so-far columns
    lines = [r for r in caplog.records if r.name == "biped_drake.sim.verify"]
    assert len(lines) == 0.25 / (EVERY * h)  # checks at t = 0, 16 h, ..., before 0.25 s
    assert all(r.levelno == logging.INFO for r in lines)
    assert "relative error H" in lines[-1].getMessage()


def test_verifier_detects_a_wrong_model(caplog):
    """A 1 % mass error in the numpy tree shows up as a ~1e-2 error and a WARNING line."""
    robot = RobotModel.from_file(model_path("biped20.urdf"))
    wrong = RobotModel.from_file(model_path("biped20.urdf"))
    wrong.tree = dataclasses.replace(wrong.tree, mass=wrong.tree.mass * 1.01)
    diagram, plant, verifier = _diagram(robot, verifier_robot=wrong)
    sim = Simulator(diagram)
    context = sim.get_mutable_context()
    x, v = _tumbling_state(robot, np.random.default_rng(12))
    plant.set_state(plant.GetMyMutableContextFromRoot(context), x, v)
    with caplog.at_level(logging.INFO, logger="biped_drake.sim.verify"):
        sim.AdvanceTo(2 * EVERY * h)
    err = verifier.get_output_port().Eval(verifier.GetMyContextFromRoot(context))
    assert 1e-3 < err[2] < 0.05  # mass enters H linearly: ~1 % of its entries
    assert any(r.levelno == logging.WARNING for r in caplog.records)


def test_verifier_has_no_direct_feedthrough():
    """The verifier's output is its state: no direct feedthrough, so it never closes a loop."""
    robot = RobotModel.from_file(model_path("box.urdf"))
    assert not DynamicsVerifier(robot, h).HasAnyDirectFeedthrough()


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        (dict(time_step=0.0), ValueError, "time_step"),
        (dict(time_step="x"), TypeError, "time_step"),
        (dict(every=0), ValueError, "every"),
        (dict(every=1.5), TypeError, "every"),
        (dict(gravity=(0.0, 1.0)), ValueError, "gravity"),
        (dict(tolerance=0.0), ValueError, "tolerance"),
    ],
)
def test_verifier_bad_arguments(kwargs, exc, match):
    """Bad verifier arguments raise naming the argument."""
    robot = RobotModel.from_file(model_path("box.urdf"))
    args = dict(time_step=h) | kwargs
    with pytest.raises(exc, match=match):
        DynamicsVerifier(robot, **args)


@pytest.mark.parametrize("kind", ["impulse", "drake"])
def test_joint_pd_holds_either_plant(kind):
    """add_joint_pd: one PD on the paper state drives either plant; tau = -kp theta - kd omega."""
    from pydrake.systems.framework import DiagramBuilder as Builder

    from biped_drake.sim.drake_plant import DrakePlant
    from biped_drake.sim.joint_pd import add_joint_pd

    robot = RobotModel.from_file(model_path("biped20.urdf"))
    cls = ImpulsePlant if kind == "impulse" else DrakePlant
    plant = cls(robot, time_step=h, friction=0.8)
    builder = Builder()
    builder.AddSystem(plant)
    pd = add_joint_pd(builder, plant, 150.0, 1.0, np.zeros(robot.num_joints))
    sim = Simulator(builder.Build())
    context = sim.get_mutable_context()
    x = robot.neutral_configuration()
    low = robot.contact_points_W(robot.kinematics(x))[:, 2].min()
    rng = np.random.default_rng(3)
    theta = rng.uniform(-0.05, 0.05, robot.num_joints)
    x = robot.neutral_configuration(p_B=(0.0, 0.0, 0.005 - low), theta=theta)
    omega = rng.normal(size=robot.num_joints) * 0.1
    v = np.concatenate([np.zeros(6), omega])
    plant.set_state(plant.GetMyMutableContextFromRoot(context), x, v)
    tau = pd.get_output_port().Eval(pd.GetMyContextFromRoot(context))
    np.testing.assert_allclose(tau, -150.0 * theta - 1.0 * omega, rtol=1e-12, atol=1e-12)
    sim.AdvanceTo(0.3)
    x1, v1 = plant.get_state(plant.GetMyContextFromRoot(context))
    # dropped 5 mm, held: it lands and settles near its standing height on either plant
    # (ImpulsePlant's slop 0.1 mm, DrakePlant's compliance ~35 um)
    assert abs(x1[2] - (-low)) < 1e-3
    assert np.abs(x1[12:]).max() < 0.05


def test_joint_pd_bad_arguments():
    """add_joint_pd rejects negative or non-finite gains and a wrong-size reference."""
    from pydrake.systems.framework import DiagramBuilder as Builder

    from biped_drake.sim.joint_pd import add_joint_pd

    robot = RobotModel.from_file(model_path("biped20.urdf"))
    plant = ImpulsePlant(robot, time_step=h)
    N = robot.num_joints
    for kp, kd, ref, match in (
        (-1.0, 1.0, np.zeros(N), "kp and kd"),
        (1.0, float("nan"), np.zeros(N), "kp and kd"),
        (1.0, 1.0, np.zeros(N - 1), "theta_ref"),
    ):
        with pytest.raises(ValueError, match=match):  # before anything is added or wired
            add_joint_pd(Builder(), plant, kp, kd, ref)


@pytest.mark.parametrize(
    "args, match",
    [
        (["--height", "-1"], "--height must be finite and > 0"),
        (["--restitution", "2"], "--restitution must be in"),
        (["--model", "cat"], "invalid choice"),
        (["--time-step", "x"], "--time-step must be a number"),
    ],
)
def test_drop_demo_rejects_bad_arguments(args, match):
    """diagrams/drop.py: a bad argument gives one error line on stderr and exit status 2."""
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "diagrams" / "drop.py"
    proc = subprocess.run([sys.executable, str(script), *args], capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and match in lines[0], proc.stderr


def test_drop_demo_runs_both_plants():
    """diagrams/drop.py: the box drop runs on both plants and both settle near 0.025 m."""
    import importlib.util
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "diagrams" / "drop.py"
    spec = importlib.util.spec_from_file_location("drop_demo", script)
    drop = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(drop)
    args = drop.parse_args(["--model", "box", "--duration", "0.5"])
    robot = RobotModel.from_file(model_path("box.urdf"))
    args.height = 0.05
    for run in (drop.run_impulse, drop.run_sap):
        r = run(robot, model_path("box.urdf"), args)
        # the box's COM rests 0.025 m above its sole; ImpulsePlant within its slop (0.1 mm),
        # SAP within its compliance (< 1 mm)
        assert 0.024 < r["height"] <= 0.025
        assert 0.0 < r["settle"] < 0.5 and r["wall"] > 0.0
