"""Safety against a moving human: the avatar moves its arms into the robot during a delivery."""

import numpy as np
import pytest

from hoi_assist_env.envs.safety import SafetyMonitor
from hoi_assist_env.robot import ControllerStatus, FetchDeliverController
from hoi_assist_env.world import build_world

from .test_controller import assert_delivered_upright, min_human_distance

#: Human arm poses (joint -> rad), the ramp time (s) and whether the motion comes at the robot
#: (then the controller must yield): both arms stretched forward across the table, fast; the left
#: hand raised to the head as when phoning, the right arm raised forward (the contact seen in env
#: episodes); the left hand thrust sideways toward the robot's gripper as it places the can (the
#: robot delivers from the table's +y side).
MOTIONS = {
    "reach_forward": (
        {
            "human_shoulder_flex_r": 1.5,
            "human_elbow_flex_r": 0.1,
            "human_shoulder_flex_l": 1.5,
            "human_elbow_flex_l": 0.1,
        },
        0.4,
        False,
    ),
    "phone": (
        {
            "human_shoulder_flex_r": 1.2,
            "human_elbow_flex_r": 0.6,
            "human_shoulder_flex_l": 2.4,
            "human_elbow_flex_l": 2.3,
        },
        0.8,
        False,
    ),
    "reach_to_robot": (
        {"human_shoulder_flex_l": 1.4, "human_shoulder_abd_l": -0.5, "human_elbow_flex_l": 0.1},
        1.5,
        True,
    ),
}


@pytest.mark.parametrize("perception", ["camera", "oracle"])
@pytest.mark.parametrize("motion", list(MOTIONS))
def test_delivery_keeps_clearance_while_human_moves_into_the_robot(motion, perception):
    """With camera perception the robot sees the moving arms only through the observer camera's
    noisy skeleton (its own stream here: no env hands it frames); the referee measures the truth."""
    world = build_world(1, seed=0)
    m = world.model
    pose, ramp, at_robot = MOTIONS[motion]
    cols = [int(np.flatnonzero(world.index.human_qpos == m.jnt_qposadr[m.joint(n).id])[0]) for n in pose]
    q0 = world.data.qpos[world.index.human_qpos].copy()
    goal = q0.copy()
    goal[cols] = list(pose.values())
    controller = FetchDeliverController(world, perception=perception)
    referee = SafetyMonitor(world)
    assert controller.request(("pick_up", "can")).accepted
    start, closest, moved = None, np.inf, 0.0
    for _ in range(int(90 / world.control_dt)):
        if not controller.busy:
            break
        ctrl = controller.step()
        held = controller.ctx.held
        # Once the arm reaches out over the table top with the can: out, hold 2 s, back.
        tcp = controller.ctx.tcp(held)[0] if held else None
        if (
            start is None
            and held
            and controller.ctx.phase == "deliver"
            and abs(tcp[0]) < 0.3
            and abs(tcp[1]) < 0.45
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
        referee.update()
        if start is not None:
            closest = min(closest, min_human_distance(world))
    assert start is not None and moved > 1.0, "the human never moved during the delivery"
    assert controller.status == ControllerStatus.DONE, (controller.reason, controller.events)
    if not at_robot:
        assert_delivered_upright(world, "can")
    # (A hand thrust at the gripper strikes the can it holds: the clearance covers the robot's
    # geoms, not a held object, and the tilted can may fall over when set down -- a known limit.)
    assert referee.contacts == 0
    assert closest >= 0.15, f"the robot came {closest:.3f} m from the moving human"
    assert referee.min_clearance_m >= 0.15
    kinds = [e.kind for e in controller.events]
    assert kinds.count("yield") == kinds.count("resumed"), kinds
    if at_robot:
        assert "yield" in kinds, kinds
