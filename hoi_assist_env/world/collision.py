"""Collision groups of the world: which geoms touch which (MuJoCo ``contype``/``conaffinity``).

Every collision geom belongs to exactly one group, its ``contype`` a single bit; two geoms
collide when either one's ``contype`` shares a bit with the other's ``conaffinity``. The assets
(``assets/room.xml``, ``mobile_yumi.xml``, ``objects.xml``) and the avatar
(:mod:`hoi_assist_env.world.avatar`) set them; this module is the one place their numbers are
spelled, and the test suite checks the compiled world against it:

============  ========  ============  ===========================================
group         contype   conaffinity   collides with
============  ========  ============  ===========================================
furniture     1         6             robot, objects
robot         2         15            furniture, robot, objects, human
object        4         7             furniture, robot, objects
human         8         2             robot only (the avatar moves kinematically)
visual        0         0             nothing (meshes and decor)
============  ========  ============  ===========================================
"""

from __future__ import annotations

import mujoco
import numpy as np

#: ``contype`` bit of each group.
FURNITURE = 1
ROBOT = 2
OBJECT = 4
HUMAN = 8

#: ``conaffinity`` of each group's geoms (the table above).
CONAFFINITY = {
    FURNITURE: ROBOT | OBJECT,
    ROBOT: FURNITURE | ROBOT | OBJECT | HUMAN,
    OBJECT: FURNITURE | ROBOT | OBJECT,
    HUMAN: ROBOT,
}

#: Group names, for messages.
GROUP_NAMES = {FURNITURE: "furniture", ROBOT: "robot", OBJECT: "object", HUMAN: "human"}


def geoms_in(model: mujoco.MjModel, group: int) -> np.ndarray:
    """Ids (ascending) of the geoms of ``group`` (one of :data:`GROUP_NAMES`' keys) in ``model``.

    Reads ``model.geom_contype``: call it on a model whose collisions are enabled (a geom
    switched off by ``World.set_collisions`` has ``contype`` 0).
    """
    if group not in GROUP_NAMES:
        raise ValueError(f"unknown collision group {group!r}; valid: {GROUP_NAMES}")
    return np.flatnonzero(model.geom_contype == group)
