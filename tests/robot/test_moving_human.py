"""Safety against a moving human: the avatar moves its arms into the robot during a delivery."""

import numpy as np
import pytest

from hoi_assist_env.robot import ControllerStatus, FetchDeliverController
from hoi_assist_env.world import build_world

from .test_controller import assert_delivered_upright, min_human_distance

#: Human arm poses (shoulder flexion, elbow flexion per side, rad) and the ramp time (s):
#: both arms stretched forward across the table toward the robot, fast; the left hand raised to
#: the head as when phoning, the right arm raised forward (the contact seen in env episodes).
MOTIONS = {
    "reach_forward": ((1.5, 0.1, 1.5, 0.1), 0.4),
    "phone": ((1.2, 0.6, 2.4, 2.3), 0.8),
}
JOINTS = ("human_shoulder_flex_r", "human_elbow_flex_r", "human_shoulder_flex_l", "human_elbow_flex_l")


@pytest.mark.parametrize("motion", list(MOTIONS))
def test_delivery_keeps_clearance_while_human_moves_into_the_robot(motion):
    world = build_world(1, seed=0)
    m = world.model
    cols = [int(np.flatnonzero(world.index.human_qpos == m.jnt_qposadr[m.joint(n).id])[0]) for n in JOINTS]
    q0 = world.data.qpos[world.index.human_qpos].copy()
    goal = q0.copy()
    angles, ramp = MOTIONS[motion]
    goal[cols] = angles
    controller = FetchDeliverController(world, perception="oracle")
    assert controller.request(("pick_up", "can")).accepted
    start, closest, moved = None, np.inf, 0.0
    for _ in range(int(90 / world.control_dt)):
        if not controller.busy:
            break
        ctrl = controller.step()
        held = controller.ctx.held
        # Once the arm reaches out over the table with the can: out, hold 2 s, back.
        if (
            start is None
            and held
            and controller.ctx.phase == "deliver"
            and controller.ctx.tcp(held)[0][0] < 0.25
        ):
            start = float(world.data.time)
        if start is not None:
            tau = float(world.data.time) - start
            a = np.clip(tau / ramp, 0, 1) - np.clip((tau - 3.0) / ramp, 0, 1)
            a = 0.5 - 0.5 * np.cos(np.pi * a)
            q = q0 + a * (goal - q0)
            moved = max(moved, float(np.max(np.abs(q - q0))))
            world.set_human_qpos(q)
        world.step(ctrl)
        if start is not None:
            closest = min(closest, min_human_distance(world))
    assert start is not None and moved > 1.0, "the human never moved during the delivery"
    assert controller.status == ControllerStatus.DONE, (controller.reason, controller.events)
    assert_delivered_upright(world, "can")
    assert controller.human_contacts == 0
    assert closest >= 0.15, f"the robot came {closest:.3f} m from the moving human"
    assert controller.min_clearance >= 0.15
    kinds = [e.kind for e in controller.events]
    assert "yield" in kinds and kinds.count("yield") == kinds.count("resumed"), kinds
