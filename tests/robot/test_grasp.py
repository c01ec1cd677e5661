"""Parking clear of other objects: the robot's boxes, the advance they allow, what the camera sees."""

import mujoco
import numpy as np
import pytest

from hoi_assist_env.robot import FetchDeliverController
from hoi_assist_env.robot.grasp import (
    OBJECT_GAP_M,
    obstacle_advance,
    park_pose,
    robot_boxes,
)
from hoi_assist_env.robot.perception import Perception
from hoi_assist_env.world import ObjectLayout, Placement, build_world

#: A can at the counter's front with a mug 19 cm to its right (seen from the robot): the scene
#: of the assistance episode where the tucked right elbow knocked the mug over.
NEIGHBOURS = {
    "can": Placement("counter", dx=-0.182, dy=-0.239),
    "mug": Placement("counter", dx=-0.182, dy=-0.429),
}


def staged(layout: dict, base: tuple[float, float, float]):
    world = build_world(1, layout=ObjectLayout(layout), randomize=False)
    world.data.qpos[world.index.base_qpos] = base
    mujoco.mj_forward(world.model, world.data)
    return world


def test_obstacle_advance_counts_only_points_in_a_box_way():
    boxes = np.array([[0.4, 0.6, -0.45, -0.25, 0.9, 1.1]])  # one elbow box, base frame
    ref = np.array([1.0, 2.0])
    # heading +y: ahead is +y, left is -x
    ahead_in_way = np.array([[1.3, 3.0, 1.0]])  # lateral -0.3 (right), 1.0 ahead
    assert obstacle_advance(boxes, np.pi / 2, ref, ahead_in_way) == pytest.approx(1.0 - 0.6 - OBJECT_GAP_M)
    beside = np.array([[0.7, 3.0, 1.0]])  # lateral +0.3: the other side
    too_low = np.array([[1.3, 3.0, 0.85]])
    behind = np.array([[1.3, 1.5, 1.0]])
    for points in (beside, too_low, behind, np.zeros((0, 3))):
        assert obstacle_advance(boxes, np.pi / 2, ref, points) == np.inf


def test_robot_boxes_are_in_the_base_frame():
    a = staged({"can": Placement("counter")}, (1.0, -1.0, 0.0))
    b = staged({"can": Placement("counter")}, (2.0, -0.5, 2.0))
    np.testing.assert_allclose(robot_boxes(a), robot_boxes(b), atol=1e-9)
    boxes = robot_boxes(a)
    assert np.all(boxes[:, 1] >= boxes[:, 0]) and np.all(boxes[:, 5] >= boxes[:, 4])
    assert boxes[:, 1].max() > 0.6  # the grippers reach ~0.68 m ahead of the base origin


@pytest.mark.parametrize("perception", ["camera", "oracle"])
def test_object_points_see_the_neighbour_not_the_target(perception):
    world = staged(NEIGHBOURS, (2.2, -1.0, 0.0))
    seen = Perception(world, perception).object_points(("can",), world.object_position("can")[:2])
    assert len(seen) > 20
    mug, can = world.object_position("mug"), world.object_position("can")
    assert np.all(np.linalg.norm(seen[:, :2] - mug[:2], axis=1) < 0.09), "points of the mug only"
    assert np.linalg.norm(seen[:, :2] - can[:2], axis=1).min() > 0.05


def test_park_pose_stops_short_of_the_neighbour():
    world = staged(NEIGHBOURS, (2.2, -1.0, 0.0))
    can = world.object_position("can")[:2]
    seen = Perception(world, "oracle").object_points(("can",), can)
    free = park_pose(world, "counter", can, "r")
    blocked = park_pose(world, "counter", can, "r", obstacles=seen)
    assert blocked[0] < free[0] - 0.05 and blocked[1] == pytest.approx(free[1])
    # the left arm parks the base left of the can: the mug is then ahead of the body, which
    # stays lower than the tucked right elbow, so the pose is stopped less
    left_free = park_pose(world, "counter", can, "l")
    left = park_pose(world, "counter", can, "l", obstacles=seen)
    assert left_free[0] - left[0] < free[0] - blocked[0]


def test_fetch_next_to_another_object_leaves_it_standing():
    world = staged(NEIGHBOURS, (2.2, -1.0, 0.0))
    mug_start = world.object_position("mug")
    controller = FetchDeliverController(world, perception="camera", first_arm="r")
    controller.request(("pick_up", "can"))
    for _ in range(int(60.0 / world.control_dt)):
        if not controller.busy:
            break
        world.step(controller.step())
    assert any(e.kind == "parked" and e.detail.startswith("l arm first") for e in controller.events)
    assert any(e.kind == "delivered" for e in controller.events), controller.events
    assert np.linalg.norm(world.object_position("mug") - mug_start) < 0.005, "the mug was pushed"


def test_an_estimate_whose_top_was_cut_off_still_finds_its_surface(default_world):
    """Fetch seed 201: a bottle 1.5 m away at the image's top edge came out 8.6 cm low (its top
    cut off); the fetch was refused as "resting on no known surface" before the robot moved. The
    lowest object point seen bounds the origin from above, and the counter lies in between."""
    from hoi_assist_env.robot.grasp import surface_of

    low_estimate = np.array([3.37, -1.468, 0.814])  # the trial's estimate; the counter is at 0.90
    assert surface_of(default_world, low_estimate) is None
    assert surface_of(default_world, low_estimate, lowest_z=0.93) == "counter"
    # the bound only widens the estimate's range upward to the lowest point seen: a point seen
    # below the counter's height cannot rest on it
    assert surface_of(default_world, low_estimate, lowest_z=0.85) is None
    # and the footprint still decides: the same heights beside the counter rest on nothing
    assert surface_of(default_world, low_estimate + [0.0, 2.5, 0.0], lowest_z=0.93) is None
