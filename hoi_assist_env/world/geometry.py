"""Geometry shared by the layers above the world: rotations about the axes, the minimum-jerk
time profile, object extents from their geoms in the object's body frame."""

from __future__ import annotations

import mujoco
import numpy as np

_CORNERS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)


def rot_z(angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` (rad) about z: world-from-turned for a yaw."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_x(angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` (rad) about x."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` (rad) about y."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def min_jerk(s: np.ndarray | float) -> np.ndarray | float:
    """Minimum-jerk profile 10 s^3 - 15 s^4 + 6 s^5 of the progress ``s``, clipped to [0, 1]."""
    s = np.clip(s, 0.0, 1.0)
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


def geom_corners_in_body(model: mujoco.MjModel, geoms: np.ndarray) -> np.ndarray:
    """(8 * len(geoms), 3) corners of the geoms' local bounding boxes, in their body frame, m."""
    out = []
    for g in geoms:
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, model.geom_quat[g])
        local = model.geom_aabb[g, :3] + _CORNERS * model.geom_aabb[g, 3:]
        out.append(model.geom_pos[g] + local @ rot.reshape(3, 3).T)
    return np.concatenate(out) if out else np.zeros((0, 3))
