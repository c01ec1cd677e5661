"""The behaviour tree's recoveries, each in a staged scene kept short in simulated time."""

import mujoco
import numpy as np
import pytest

from hoi_assist_env.robot import FetchDeliverController
from hoi_assist_env.world import ObjectLayout, Placement, build_world


def staged(layout: dict, base: tuple[float, float, float]):
    world = build_world(1, layout=ObjectLayout(layout), randomize=False)
    world.data.qpos[world.index.base_qpos] = base
    mujoco.mj_forward(world.model, world.data)
    return world


def step_until(world, controller, done, max_s: float) -> None:
    for _ in range(int(max_s / world.control_dt)):
        if done():
            return
        world.step(controller.step())


@pytest.mark.parametrize("perception", ["camera", "oracle"])
def test_spin_search_finds_a_target_behind_the_robot(perception):
    # The robot stands in front of the counter, facing away from it: the can is behind it.
    world = staged({"can": Placement("counter", dx=-0.12, dy=-0.2)}, (2.4, -1.1, np.pi))
    controller = FetchDeliverController(world, perception=perception)
    assert controller.perception.locate("can") is None, "staging: the can must start out of view"
    controller.request(("pick_up", "can"))
    step_until(world, controller, lambda: type(controller._tree.tip()).__name__ == "DriveToTarget", 8.0)
    assert controller.recoveries["spin_search"] == 1
    assert [e.detail for e in controller.events if e.kind == "recovery"] == ["spin_search"]
    found = controller.ctx.pose
    assert found is not None
    assert np.linalg.norm(found.position - world.object_position("can")) < 0.01
    assert abs(world.data.qpos[world.index.base_qpos[2]] - np.pi) > 0.5, "the base turned"


def test_other_arm_when_the_first_cannot_reach():
    # Parked at the counter with the can far on the robot's left: out of the right arm's reach.
    base = (2.81, -1.25, 0.0)
    world = staged({"can": Placement("counter", dx=-0.04, dy=0.0)}, base)
    controller = FetchDeliverController(world, perception="oracle", first_arm="r")
    controller.request(("pick_up", "can"))
    step_until(
        world,
        controller,
        lambda: any(e.kind == "grasped" for e in controller.events) or not controller.busy,
        20.0,
    )
    assert controller.recoveries["other_arm"] == 1, controller.events
    grasped = [e for e in controller.events if e.kind == "grasped"]
    assert grasped and grasped[0].detail.startswith("l arm"), controller.events
    assert any(e.kind == "failed" and e.detail.startswith("r arm") for e in controller.events)
    assert world.object_position("can")[2] > 0.95, "the can is lifted off the counter"


def test_other_arm_drives_to_its_own_parking_pose_first():
    # The cup at the low shelf's right end, the robot parked for its left arm: the left arm
    # cannot reach it from there (the tucked right elbow meets the shelf's side), and the right
    # arm, 0.4 m beside where it would work, could not either until the base moved over for it.
    layout = {
        "cup": Placement("shelf_low", dx=0.134, dy=-0.054),
        "biscuit_box": Placement("shelf_high", dx=0.25, dy=0.0),  # where scenario v1 stores it
    }
    world = staged(layout, (2.2, 1.0, np.pi / 2))
    controller = FetchDeliverController(world, perception="camera", first_arm="l")
    controller.request(("wait", "cup"))
    step_until(
        world,
        controller,
        lambda: any(e.kind == "grasped" for e in controller.events) or not controller.busy,
        30.0,
    )
    assert controller.recoveries["other_arm"] == 1, controller.events
    assert any(e.kind == "failed" and e.detail.startswith("l arm") for e in controller.events)
    parked = [e for e in controller.events if e.kind == "parked" and e.detail.startswith("other arm")]
    assert parked, controller.events
    grasped = [e for e in controller.events if e.kind == "grasped"]
    assert grasped and grasped[0].detail.startswith("r arm"), controller.events
    assert world.object_position("cup")[2] > 0.78, "the cup is lifted off the shelf"
