"""The last leg of a drive: checked against furniture with the arms as they stand, side-stepped."""

import mujoco
import numpy as np

from hoi_assist_env.robot import FetchDeliverController
from hoi_assist_env.robot.legs import LEG_CLEARANCE_M
from hoi_assist_env.robot.path_follower import PathFollower
from hoi_assist_env.world import build_world

#: The table's far end, facing the human (``park_pose(world, "table", zone centre, side)``), and
#: a staging point 1.1 m behind it: the straight leg passes the observer tripod's pole, which
#: stands 0.47 m to its side, within the home-pose right arm's reach.
FAR_END = np.array([0.765, 0.0, np.pi])
STAGE = np.array([1.9, 0.0])


def _controller_at(base) -> FetchDeliverController:
    world = build_world(1, seed=0, randomize=False)
    world.data.qpos[world.index.base_qpos] = base
    mujoco.mj_forward(world.model, world.data)
    return FetchDeliverController(world)


def test_a_leg_past_the_pole_steps_aside_and_the_new_path_is_clear():
    controller = _controller_at((*STAGE, np.pi))
    ctx = controller.ctx
    direct = controller.legs.clearance(STAGE, FAR_END[:2], np.pi)
    assert direct < LEG_CLEARANCE_M  # the right arm passes the pole too close
    follower = PathFollower([STAGE, FAR_END[:2]], np.pi, grid=controller.grid)
    stepped = controller.legs.side_step(follower, ctx.base_pose, ctx.event)
    assert stepped is not None
    side = stepped.waypoints[1]
    # Stepped to the robot's left (-y when facing -x), away from the pole (+y), ends at the goal.
    assert side[1] < STAGE[1] - 0.04 and abs(side[0] - STAGE[0]) < 1e-9
    np.testing.assert_allclose(stepped.goal, FAR_END)
    path = stepped.waypoints
    clear = min(controller.legs.clearance(a, b, np.pi) for a, b in zip(path[:-1], path[1:]))
    assert clear >= LEG_CLEARANCE_M
    # The slanted line's waypoints are evenly spaced, so the follower steers straight along it.
    gaps = np.linalg.norm(np.diff(np.array(path[1:]), axis=0), axis=1)
    assert gaps.max() <= 0.10 + 1e-9 and gaps.max() - gaps.min() < 1e-9
    (event,) = [e for e in controller.events if e.kind == "side_step"]
    assert "to the left" in event.detail


def test_a_clear_leg_is_kept_unchanged():
    start = np.array([1.8, -1.4])
    controller = _controller_at((*start, 0.0))
    follower = PathFollower([start, start + np.array([0.5, 0.0])], 0.0, grid=controller.grid)
    controller.ik.sync(controller.body.arm_setpoints())
    q0 = controller.ik.configuration.q.copy()
    ctx = controller.ctx
    assert controller.legs.side_step(follower, ctx.base_pose, ctx.event) is None
    assert not controller.events
    np.testing.assert_array_equal(controller.ik.configuration.q, q0)


def test_the_follower_is_on_its_last_leg_only_once_turned_and_standing():
    follower = PathFollower([STAGE, FAR_END[:2]], np.pi)
    still = np.zeros(3)
    follower.index = 1
    assert follower.on_last_leg(np.array([*STAGE, np.pi - 0.05]), still)
    assert not follower.on_last_leg(np.array([*STAGE, np.pi - 0.5]), still)  # still turning
    assert not follower.on_last_leg(np.array([*STAGE, np.pi]), np.array([0.2, 0.0, 0.0]))  # moving
    assert not follower.on_last_leg(FAR_END, still)  # arrived
    follower.index = 0
    assert not follower.on_last_leg(np.array([*STAGE, np.pi]), still)
