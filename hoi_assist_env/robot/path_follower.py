"""The base's motion along a path: :class:`PathFollower` drives waypoints with the base's
velocity and acceleration limits and slows near the human; :func:`approach` stops on a pose
without overshoot; :func:`wrap` keeps an angle in [-pi, pi).
"""

from __future__ import annotations

import numpy as np

from hoi_assist_env.robot.navigation import ROBOT_RADIUS_M, OccupancyGrid
from hoi_assist_env.world.yumi import BASE_ACCELERATION_LIMITS, BASE_VELOCITY_LIMITS


def approach(
    target: np.ndarray,
    pose: np.ndarray,
    command: np.ndarray,
    v_limit: np.ndarray,
    dt: float,
    gain: float = 2.0,
) -> np.ndarray:
    """Base velocity (3,) toward ``target`` (x, y, yaw) that stops on it without overshoot.

    Like :func:`hoi_assist_env.robot.servo.base_velocity`, but the stopping speed assumes half
    the acceleration limit while the rate limit (relative to the previous ``command``) allows
    all of it, so braking starts early enough for the velocity servo's lag.
    """
    error = np.asarray(target, dtype=float) - np.asarray(pose, dtype=float)
    error[2] = wrap(error[2])
    stopping = np.sqrt(2.0 * 0.5 * BASE_ACCELERATION_LIMITS * np.maximum(np.abs(error) - 0.002, 0.0))
    cap = np.minimum(v_limit, stopping)
    desired = np.clip(gain * error, -cap, cap)
    step = BASE_ACCELERATION_LIMITS * dt
    return np.clip(desired, command - step, command + step)


def wrap(angle: float) -> float:
    return float((angle + np.pi) % (2.0 * np.pi) - np.pi)


class PathFollower:
    """Drives the base along waypoints (x, y) and finally to a pose (x, y, yaw).

    The heading is held at the start's yaw until the last waypoint's approach, where it turns to
    the goal yaw; speeds are capped by ``speed_scale`` (reduced near the human) and by the
    acceleration limits.
    """

    def __init__(
        self,
        waypoints: list[np.ndarray],
        goal_yaw: float,
        tolerance_m: float = 0.01,
        tolerance_rad: float = 0.01,
        grid: OccupancyGrid | None = None,
        stop_at_stage: bool = True,
    ) -> None:
        self.grid = grid
        self.stop_at_stage = stop_at_stage and len(waypoints) > 2
        self.waypoints = [np.asarray(w, dtype=float) for w in waypoints]
        self.goal_yaw = float(goal_yaw)
        self.index = 0
        self.tolerance_m = tolerance_m
        self.tolerance_rad = tolerance_rad

    @property
    def goal(self) -> np.ndarray:
        return np.array([*self.waypoints[-1], self.goal_yaw])

    def command(
        self, pose: np.ndarray, velocity: np.ndarray, dt: float, speed_scale: float = 1.0
    ) -> np.ndarray:
        """World-frame base velocity (3,) for this control step.

        ``velocity`` is the previous step's *command*: acceleration limits apply to commands.
        """
        last = len(self.waypoints) - 1
        while self.index < last:
            dist = np.linalg.norm(self.waypoints[self.index] - pose[:2])
            if self.index == last - 1 and self.stop_at_stage:
                # The staging point: stop on it, so the straight last leg starts on its line.
                if dist < 0.02 and np.linalg.norm(velocity[:2]) < 0.05:
                    self.index += 1
                    continue
                target = self.waypoints[self.index]
                v_stage = BASE_VELOCITY_LIMITS * np.array([speed_scale, speed_scale, 1.0])
                return approach(np.array([*target, pose[2]]), pose, velocity, v_stage, dt)
            if dist >= 0.15:
                break
            self.index += 1
        target = self.waypoints[self.index]
        v_limit = BASE_VELOCITY_LIMITS * np.array([speed_scale, speed_scale, 1.0])
        if self.index < last:
            # Intermediate waypoint: aim through it at cruise speed, keep turning toward the goal.
            direction = target - pose[:2]
            dist = np.linalg.norm(direction)
            speed = min(v_limit[0], 1.5 * dist + 0.3)
            turn = 2.0 * wrap(self.goal_yaw - pose[2])
            if self.grid is not None and not self.grid.free(pose[:2], ROBOT_RADIUS_M):
                turn = 0.0  # inside the furniture margin: translate only
            desired = np.array([*(direction / max(dist, 1e-9) * speed), turn])
            desired[2] = np.clip(desired[2], -v_limit[2], v_limit[2])
            step = BASE_ACCELERATION_LIMITS * dt
            return np.clip(desired, velocity - step, velocity + step)
        if len(self.waypoints) > 1 and abs(wrap(self.goal_yaw - pose[2])) > 0.08:
            target = pose[:2]  # final leg (into the furniture margin): turn on the spot first
        return approach(np.array([*target, self.goal_yaw]), pose, velocity, v_limit, dt)

    def on_last_leg(self, pose: np.ndarray, velocity: np.ndarray) -> bool:
        """Whether the base stands at the start of the last leg: past every other waypoint,
        turned to the goal's yaw (within 0.08 rad, where the leg's translation begins) and
        moving slower than 0.05 m/s, more than ``tolerance_m`` from the goal."""
        return bool(
            len(self.waypoints) > 1
            and self.index == len(self.waypoints) - 1
            and abs(wrap(self.goal_yaw - pose[2])) <= 0.08
            and np.linalg.norm(velocity[:2]) < 0.05
            and np.linalg.norm(self.waypoints[-1] - pose[:2]) > self.tolerance_m
        )

    def arrived(self, pose: np.ndarray, velocity: np.ndarray) -> bool:
        return bool(
            self.index == len(self.waypoints) - 1
            and np.linalg.norm(self.waypoints[-1] - pose[:2]) < self.tolerance_m
            and abs(wrap(self.goal_yaw - pose[2])) < self.tolerance_rad
            and np.linalg.norm(velocity[:2]) < 0.05
        )
