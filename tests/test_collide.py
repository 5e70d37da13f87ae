"""model.collide: box-box penetration depth against Drake's SceneGraph signed distance."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.geometry import Box, ProximityProperties
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder

from biped_drake.model.collide import box_penetration

SIZES = [(0.2, 0.1, 0.05), (0.12, 0.3, 0.07)]  # a foot box and another box [m]


def _drake_pair():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    bodies = []
    for i, size in enumerate(SIZES):
        body = plant.AddRigidBody(f"b{i}", SpatialInertia.SolidBoxWithMass(1.0, *size))
        plant.RegisterCollisionGeometry(
            body, RigidTransform(), Box(*size), f"c{i}", ProximityProperties()
        )
        bodies.append(body)
    plant.Finalize()
    diagram = builder.Build()
    return plant, scene_graph, bodies, diagram.CreateDefaultContext()


def test_penetration_depth_is_drakes_signed_distance():
    """On 300 seeded pose pairs (about half interpenetrating), the depth equals Drake's
    -signed distance where they interpenetrate and 0 where apart (1e-12 m: both are exact
    for boxes, measured 8e-17)."""
    plant, scene_graph, bodies, context = _drake_pair()
    plant_context = plant.GetMyContextFromRoot(context)
    rng = np.random.default_rng(0)
    penetrating = 0
    for _ in range(300):
        poses = [
            RigidTransform(RollPitchYaw(*rng.normal(size=3) * 0.4), rng.normal(size=3) * 0.08)
            for _ in SIZES
        ]
        for body, pose in zip(bodies, poses, strict=True):
            plant.SetFreeBodyPose(plant_context, body, pose)
        query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
        distance = query.ComputeSignedDistancePairwiseClosestPoints()[0].distance
        depth = box_penetration(
            poses[0].rotation().matrix(), poses[0].translation(), np.array(SIZES[0]) / 2,
            poses[1].rotation().matrix(), poses[1].translation(), np.array(SIZES[1]) / 2,
        )  # fmt: skip
        assert depth == pytest.approx(max(0.0, -distance), abs=1e-12)
        penetrating += distance < 0.0
    assert 50 < penetrating < 250  # both branches are exercised


def test_parallel_boxes_closed_form():
    """Axis-aligned boxes overlapping by (0.03, 0.02, 0.05) m: depth 0.02 m (the least
    overlap); apart by 1 mm along y: 0."""
    eye, half = np.eye(3), np.array([0.1, 0.05, 0.025])
    assert box_penetration(eye, np.zeros(3), half, eye, [0.17, 0.08, 0.0], half) == (
        pytest.approx(0.02, abs=1e-15)
    )
    assert box_penetration(eye, np.zeros(3), half, eye, [0.0, 0.101, 0.0], half) == 0.0


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((np.eye(2), np.zeros(3), np.ones(3), np.eye(3), np.zeros(3), np.ones(3)), "R_WA"),
        ((np.eye(3), [0, 0, np.nan], np.ones(3), np.eye(3), np.zeros(3), np.ones(3)), "p_WA"),
        ((np.eye(3), np.zeros(3), -np.ones(3), np.eye(3), np.zeros(3), np.ones(3)), "half"),
    ],
)
def test_bad_arguments(args, match):
    with pytest.raises(ValueError, match=match):
        box_penetration(*args)


def test_the_robots_feet_pair_is_the_box_test_of_their_sole_poses():
    """RobotModel.foot_penetration (one compiled call from the links' poses) equals
    box_penetration of the two feet's boxes built from RobotModel.foot_pose (1e-15 m:
    rounding), on random leg configurations that make the feet overlap and not."""
    from biped_drake.config import WalkConfig
    from biped_drake.model.robot import RobotModel

    robot = RobotModel.from_file(WalkConfig().model_file())
    x0 = robot.neutral_configuration()
    rng = np.random.default_rng(5)
    overlapping = 0
    for _ in range(200):
        x = x0.copy()
        x[12:] += rng.uniform(-0.6, 0.6, robot.num_joints)
        kin = robot.kinematics(x)
        boxes = []
        for foot in robot.feet[:2]:
            R_WS, p_WSo = robot.foot_pose(kin, foot)
            half = np.array([foot.half_length, foot.half_width, foot.half_height])
            boxes += [R_WS, p_WSo + half[2] * R_WS[:, 2], half]
        want = box_penetration(*boxes)
        assert robot.foot_penetration(kin) == pytest.approx(want, abs=1e-15)
        overlapping += want > 0.0
    assert 10 <= overlapping <= 190  # both cases are exercised
