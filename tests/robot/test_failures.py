"""A failed fetch leaves a clean state: the object in hand is delivered on the next request, and
requests that would fail at once are refused cheaply, logged once."""

import numpy as np

from hoi_assist_env.robot import ControllerStatus, FetchDeliverController
from hoi_assist_env.world import build_world

from .test_controller import assert_delivered_upright, run_until_idle


def test_failed_delivery_keeps_the_object_and_the_next_request_delivers_it():
    world = build_world(1, seed=0)
    controller = FetchDeliverController(world, perception="oracle")
    best = controller.spots.best
    controller.spots.best = lambda *args, **kwargs: None  # staged: no free spot in the zone
    assert controller.request(("pick_up", "can")).accepted
    run_until_idle(world, controller)
    assert controller.status == ControllerStatus.FAILED and controller.reason == "unreachable"
    assert controller.ctx.held is not None, "the can should stay in the hand"
    # Another object while the hand is not free: refused at once, the refusal logged once.
    n_events = len(controller.events)
    for _ in range(30):
        result = controller.request(("approach", "bottle"))
        assert not result.accepted and "holding can" in result.reason, result.reason
        world.step(controller.step())
    assert len(controller.events) == n_events + 1
    assert not controller.busy
    # The can again: only the delivery is retried (no new grasp), and it succeeds.
    controller.spots.best = best
    result = controller.request(("pick_up", "can"))
    assert result.accepted, result.reason
    run_until_idle(world, controller)
    assert controller.status == ControllerStatus.DONE, (controller.reason, controller.events)
    assert_delivered_upright(world, "can")
    assert [e.kind for e in controller.events].count("grasped") == 1


def test_object_on_the_floor_is_refused_cheaply():
    world = build_world(1, seed=0)
    controller = FetchDeliverController(world, perception="camera")
    adr = world.index.object_qpos["can"]
    world.data.qpos[adr : adr + 3] = [1.0, 1.0, 0.05]
    world.step()
    # The robot knows only what it saw: its map of the home still has the can on the table ...
    assert np.linalg.norm(controller.perception.last_seen("can")[0][:2] - [1.0, 1.0]) > 0.1
    result = controller.request(("pick_up", "can"))
    assert result.accepted, "a can the robot has not seen fall is fetched from where it looks"
    controller.reset()  # ... a map made with the can on the floor refuses it
    assert np.allclose(
        controller.perception.last_seen("can")[0], world.data.xpos[world.index.object_body["can"]]
    )
    for _ in range(10):
        result = controller.request(("pick_up", "can"))
        assert not result.accepted and "dropped" in result.reason, result.reason
    assert [e.kind for e in controller.events] == ["refused"]
    assert controller.status == ControllerStatus.IDLE and np.all(np.isfinite(controller.step()))


def test_tube_rack_on_the_high_shelf_is_refused_up_front():
    world = build_world(1, seed=0)  # the default layout keeps the tube rack on the high shelf
    controller = FetchDeliverController(world, perception="oracle")
    result = controller.request(("approach", "test_tube"))
    assert not result.accepted and "tube_rack is on the shelf_high" in result.reason, result.reason
    assert "can, cup, bottle" in result.reason
    assert controller.status == ControllerStatus.IDLE
    assert controller.request(("pick_up", "can")).accepted  # still usable


def test_a_drop_is_one_dropped_event_and_no_other_pose_recovery():
    world = build_world(1, seed=0)
    controller = FetchDeliverController(world, perception="oracle")
    assert controller.request(("pick_up", "can")).accepted
    for _ in range(3000):  # until the can is carried toward the human
        world.step(controller.step())
        if controller.ctx.held is not None and controller.ctx.phase == "deliver":
            break
    assert controller.ctx.phase == "deliver", controller.events
    m, body = world.model, world.index.object_body["can"]
    adr, dof = world.index.object_qpos["can"], m.jnt_dofadr[m.body_jntadr[body]]
    world.data.qpos[adr : adr + 3] = [1.0, 1.0, 0.05]  # out of the fingers, onto the floor
    world.data.qvel[dof : dof + 6] = 0.0
    run_until_idle(world, controller)
    kinds = [e.kind for e in controller.events]
    assert kinds.count("dropped") == 1, controller.events
    assert controller.recoveries["other_pose"] == 0 and controller.recoveries["regrasp"] == 1
    assert controller.status == ControllerStatus.FAILED


def test_an_object_that_fell_after_the_request_fails_as_fallen():
    """Fetch seed 5069: a tube rack lost while carrying lay off its surface; the retry failed as
    "unreachable". The cause now says what happened."""
    import mujoco

    world = build_world(1, seed=0)
    controller = FetchDeliverController(world, perception="camera")
    assert controller.request(("pick_up", "can")).accepted
    adr = world.index.object_qpos["can"]
    world.data.qpos[adr : adr + 2] -= [0.35, 0.0]  # fallen in front of the counter, on its side
    world.data.qpos[adr + 2] = 0.033
    world.data.qpos[adr + 3 : adr + 7] = [np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0]
    mujoco.mj_forward(world.model, world.data)
    run_until_idle(world, controller)
    assert controller.status == ControllerStatus.FAILED and controller.reason == "fallen", controller.events
    assert any("tipped over or fallen" in e.detail for e in controller.events)
