"""A scripted tour of the robot: both arms, both grippers and the base, for the demo video.

The tour is a list of :class:`Waypoint` s; between waypoints the arm and gripper targets follow
minimum-jerk profiles, which :func:`hoi_assist_env.robot.servo.setpoint_velocity` turns into
servo commands, while the base drives to each waypoint's pose under its velocity and
acceleration limits. Nothing here plans or avoids collisions: the waypoints are chosen to be
collision free in the default room.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hoi_assist_env.robot.servo import base_velocity, setpoint_velocity
from hoi_assist_env.world.builder import World
from hoi_assist_env.world.geometry import min_jerk
from hoi_assist_env.world.yumi import (
    ARM_VELOCITY_LIMITS,
    BASE_ACCELERATION_LIMITS,
    BASE_VELOCITY_LIMITS,
    GRIPPER_OPEN_M,
    GRIPPER_SPEED_MPS,
    HOME_POSE,
    MIRROR_SIGNS,
    SIDES,
)


@dataclass(frozen=True)
class Waypoint:
    """A pose reached ``duration_s`` seconds after the previous waypoint.

    Attributes:
        duration_s: time to get here from the previous waypoint, seconds.
        arm_r, arm_l: (7,) joint targets, kinematic order, radians.
        gripper_r, gripper_l: finger opening targets, metres (0 closed .. 0.025 open).
        base: (x, y, yaw) base target in the world, metres and radians; None holds the pose.
    """

    duration_s: float
    arm_r: np.ndarray
    arm_l: np.ndarray
    gripper_r: float = GRIPPER_OPEN_M
    gripper_l: float = GRIPPER_OPEN_M
    base: tuple[float, float, float] | None = None


def _mirror(q: np.ndarray) -> np.ndarray:
    """The left-arm pose mirroring a right-arm pose (joints 1, 7, 4 and 6 change sign)."""
    return MIRROR_SIGNS * np.asarray(q)


_REACH_R = np.array([0.9, -1.1, -1.2, 0.2, 1.2, 0.4, 0.5])
_UP_R = np.array([0.2, -1.6, -0.6, -0.4, 1.0, 1.0, 0.0])


def default_tour() -> list[Waypoint]:
    """About 14 s: arms reach and wave, grippers close and open, the base drives a loop."""
    home_r, home_l = HOME_POSE["r"], HOME_POSE["l"]
    return [
        Waypoint(1.0, home_r, home_l),
        Waypoint(1.5, _REACH_R, home_l, gripper_r=0.0),
        Waypoint(1.5, home_r, _mirror(_REACH_R), gripper_l=0.0),
        Waypoint(1.5, _UP_R, _mirror(_UP_R)),
        Waypoint(1.0, home_r, home_l, gripper_r=0.01, gripper_l=0.01),
        Waypoint(3.0, home_r, home_l, base=(1.2, -0.9, 2.6)),
        Waypoint(2.5, home_r, home_l, base=(2.2, -1.6, 0.8)),
        Waypoint(2.0, home_r, home_l, base=(1.8, -1.4, 2.3)),
    ]


def run_tour(
    world: World,
    tour: list[Waypoint] | None = None,
    on_step: Callable[[World, float], None] | None = None,
) -> int:
    """Drive ``world`` through ``tour`` at the control rate; returns the control steps run.

    ``on_step(world, t)`` is called after every control step (e.g. to render a frame).
    """
    tour = default_tour() if tour is None else tour
    model, data, index = world.model, world.data, world.index
    dt = world.control_dt
    ctrl = np.zeros(model.nu)
    arm_act = {s: model.actuator_actadr[index.arm_actuators[s]] for s in SIDES}
    grip_act = {s: model.actuator_actadr[index.gripper_actuator[s]] for s in SIDES}
    start = {s: data.act[arm_act[s]].copy() for s in SIDES}
    start_grip = {s: float(data.act[grip_act[s]]) for s in SIDES}
    base_goal = data.qpos[index.base_qpos].copy()
    steps, t = 0, 0.0
    for wp in tour:
        goal = {"r": np.asarray(wp.arm_r), "l": np.asarray(wp.arm_l)}
        goal_grip = {"r": wp.gripper_r, "l": wp.gripper_l}
        if wp.base is not None:
            base_goal = np.asarray(wp.base, dtype=float)
        n = max(1, int(round(wp.duration_s / dt)))
        for k in range(1, n + 1):
            s = float(min_jerk(k / n))
            for side in SIDES:
                target = start[side] + s * (goal[side] - start[side])
                ctrl[index.arm_actuators[side]] = setpoint_velocity(
                    target, data.act[arm_act[side]], ARM_VELOCITY_LIMITS, dt
                )
                grip = start_grip[side] + s * (goal_grip[side] - start_grip[side])
                ctrl[index.gripper_actuator[side]] = setpoint_velocity(
                    np.array([grip]), np.array([data.act[grip_act[side]]]), GRIPPER_SPEED_MPS, dt
                )[0]
            ctrl[index.base_actuators] = base_velocity(
                base_goal,
                data.qpos[index.base_qpos],
                data.qvel[index.base_dof],
                BASE_VELOCITY_LIMITS,
                BASE_ACCELERATION_LIMITS,
                dt,
            )
            world.step(ctrl)
            steps += 1
            t += dt
            if on_step is not None:
                on_step(world, t)
        start = {s: goal[s].copy() for s in SIDES}
        start_grip = dict(goal_grip)
    return steps
