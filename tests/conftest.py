"""Shared fixtures: the shipped robot models (parsed once per test module), seeded states, and
`require_tool` for tests that need a program CI installs."""

import os

import numpy as np
import pytest

from biped_drake import model_path
from biped_drake.model.legs import find_legs
from biped_drake.model.robot import RobotModel
from biped_drake.rotation import rodrigues


@pytest.fixture(scope="module")
def robot():
    """The paper's 20-axis biped (models/biped20.urdf)."""
    return RobotModel.from_file(model_path("biped20.urdf"))


@pytest.fixture(scope="module")
def legs(robot):
    """biped20's legs {RIGHT: Leg, LEFT: Leg}."""
    return find_legs(robot)


def rotation_exp(w):
    """Return exp([w x]) (Rodrigues)."""
    return rodrigues(np.asarray(w, float))


def random_state(robot, rng):
    """Return a seeded (x, v) of biped20: joints in +-0.6 rad, attitude within ~0.5 rad."""
    x = robot.neutral_configuration(p_B=rng.normal(size=3), theta=rng.uniform(-0.6, 0.6, 20))
    x[3:12] = rotation_exp(rng.normal(size=3) * 0.5).ravel()
    return x, rng.normal(size=robot.num_velocities)


def require_tool(found, what: str) -> None:
    """Skip the calling test when `what` (a program .ci/run installs) is missing, with the
    reason; but fail it when the environment variable CI is "true": CI installs the tool, so
    there a missing tool is a broken environment, not a test to skip."""
    if found:
        return
    if os.environ.get("CI") == "true":
        pytest.fail(f"{what} is not installed, but CI=true (.ci/run installs it): cannot test")
    pytest.skip(f"{what} not installed (.ci/run installs it; with CI=true this test fails)")
