"""Hand frames the planner aims the avatar's hands with, and where a hand holds each object.

Each frame is a rotation whose columns are the hand's x, y, z axes in world axes (the avatar
faces +x): the fingers point along the hand's -z; the palm's normal is +y for the right hand
and -y for the left.
"""

from __future__ import annotations

import numpy as np

from hoi_assist_env.world.geometry import rot_z


def _columns(x, y, z) -> np.ndarray:
    return np.array([x, y, z], dtype=float).T


SIDE_GRASP = _columns((0, 0, 1), (0, 1, 0), (-1, 0, 0))  # fingers forward, palm inward
FINGERS_UP = _columns((-1, 0, 0), (0, 1, 0), (0, 0, -1))  # phone at the ear
TOP_PINCH = {"r": _columns((0, 1, 0), (-1, 0, 0), (0, 0, 1)), "l": _columns((0, -1, 0), (1, 0, 0), (0, 0, 1))}
FACING_MOUTH = {"r": rot_z(np.pi / 2) @ FINGERS_UP, "l": rot_z(-np.pi / 2) @ FINGERS_UP}  # palm to the face
PALM_DOWN = {
    "r": _columns((0, 1, 0), (0, 0, -1), (-1, 0, 0)),
    "l": _columns((0, -1, 0), (0, 0, 1), (-1, 0, 0)),
}

#: Fraction of an object's height where the hand holds it.
GRASP_HEIGHT = {"mug": 0.5, "can": 0.45, "phone": 0.55, "bottle": 0.4, "cup": 0.5, "test_tube": 0.8}
#: Sideways direction of each hand (world y sign: the right hand toward -y).
SIDE_SIGN = {"r": -1.0, "l": 1.0}
