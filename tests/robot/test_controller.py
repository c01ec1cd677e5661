"""The fetch-and-deliver controller end to end: requests, a physical fetch, the refusal policy."""

import numpy as np
import pytest

from hoi_assist_env.robot import ControllerStatus, FetchDeliverController
from hoi_assist_env.vocabulary import label_id
from hoi_assist_env.world import build_world


def run_until_idle(world, controller, max_s: float = 90.0) -> None:
    steps = int(max_s / world.control_dt)
    for _ in range(steps):
        if not controller.busy:
            return
        world.step(controller.step())


def assert_delivered_upright(world, name: str) -> None:
    pos = world.object_position(name)
    z_axis = world.data.xmat[world.index.object_body[name]].reshape(3, 3)[:, 2]
    assert world.reach_zone.contains(pos), f"{name} ended at {pos}, outside the reach zone"
    assert z_axis[2] > np.cos(np.deg2rad(10)), f"{name} is not upright (z axis {z_axis})"
    assert abs(pos[2] - world.reach_zone.centre[2]) < 0.01, f"{name} does not rest on the table: {pos}"


@pytest.mark.parametrize("perception", ["camera", "oracle"])
def test_fetch_can_from_counter(perception):
    world = build_world(1, seed=0)
    controller = FetchDeliverController(world, perception=perception)
    result = controller.request(("pick_up", "can"))
    assert result.accepted and result.reason == "accepted"
    assert controller.status == ControllerStatus.APPROACHING and controller.busy
    run_until_idle(world, controller)
    assert controller.status == ControllerStatus.DONE, (controller.reason, controller.events)
    assert_delivered_upright(world, "can")
    kinds = [e.kind for e in controller.events]
    assert kinds.index("grasped") < kinds.index("delivered")
    assert controller.human_contacts == 0
    assert world.physics_warnings() == {}


def test_invalid_requests_are_refused_and_controller_stays_usable():
    world = build_world(1, seed=0)
    controller = FetchDeliverController(world, perception="oracle")
    for label, words in [
        (("idle", None), "names no object"),
        (("work", "laptop"), "not fetchable"),
        (("talk", "phone"), "phone_stand"),
        (("pick_up", "spoon"), "unknown label"),
        (999, "out of range"),
        ("can", "label id"),
    ]:
        result = controller.request(label)
        assert not result.accepted
        assert words in result.reason, result.reason
        assert controller.status == ControllerStatus.IDLE
    assert [e.kind for e in controller.events] == ["refused"] * 6
    ctrl = controller.step()
    assert ctrl.shape == (world.model.nu,) and np.all(np.isfinite(ctrl))
    result = controller.request(label_id("pick_up", "can"))
    assert result.accepted and controller.target == "can"
