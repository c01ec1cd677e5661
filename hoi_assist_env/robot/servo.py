"""Turn position targets into the velocity commands the robot's servos take.

Every arm and gripper actuator is an integrated-velocity servo: ``ctrl`` is the rate of its
position setpoint (``data.act``), bounded by the published velocity limit. The base takes
world-frame planar velocities. These helpers give commands that reach a target as fast as
the limits allow without overshoot, so scripted motion and IK share one path to the motors.
"""

from __future__ import annotations

import numpy as np


def setpoint_velocity(target: np.ndarray, setpoint: np.ndarray, limit: np.ndarray, dt: float) -> np.ndarray:
    """Setpoint rate that moves ``setpoint`` to ``target`` within one step of ``dt`` seconds.

    Args:
        target, setpoint: (n,) positions (rad or m).
        limit: (n,) or scalar velocity bound (rad/s or m/s).
        dt: control period, seconds (> 0).

    Returns:
        (n,) command ``clip((target - setpoint) / dt, -limit, limit)``.
    """
    if dt <= 0:
        raise ValueError(f"dt must be positive, got {dt}")
    return np.clip((np.asarray(target) - np.asarray(setpoint)) / dt, -limit, limit)


def base_velocity(
    target: np.ndarray,
    position: np.ndarray,
    velocity: np.ndarray,
    v_limit: np.ndarray,
    a_limit: np.ndarray,
    dt: float,
    gain: float = 2.0,
) -> np.ndarray:
    """World-frame base velocity (vx, vy, wz) toward ``target`` (x, y, yaw).

    A proportional law on the pose error (yaw wrapped to [-pi, pi)), capped by the velocity
    limits, by the speed from which the base can still stop in the remaining distance
    (``sqrt(2 a d)``), and by the acceleration limits relative to the current ``velocity``.
    """
    error = np.asarray(target, dtype=float) - np.asarray(position, dtype=float)
    error[2] = (error[2] + np.pi) % (2.0 * np.pi) - np.pi
    stopping = np.sqrt(2.0 * a_limit * np.abs(error))
    desired = np.clip(gain * error, -np.minimum(v_limit, stopping), np.minimum(v_limit, stopping))
    step = a_limit * dt
    return np.clip(desired, velocity - step, velocity + step)
