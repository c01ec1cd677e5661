"""Distances between collision geoms: a bounding-sphere broadphase, then MuJoCo's exact
``mj_geomDistance`` for the pairs that survive it.

Every distance query of the project (the IK's clearance of the perceived human and of the
furniture along a straight base leg, the referee's robot-human clearance) is these two steps.
"""

from __future__ import annotations

import mujoco
import numpy as np


def sphere_gaps(data: mujoco.MjData, pairs: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Bounding-sphere gaps (P,) m of geom ``pairs`` (P, 2): the distance between the geoms'
    centres less both radii (``radii`` (P, 2) m). A lower bound of each pair's distance."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    centres = np.linalg.norm(data.geom_xpos[pairs[:, 0]] - data.geom_xpos[pairs[:, 1]], axis=1)
    return centres - radii[:, 0] - radii[:, 1]


def closest_pair(
    model: mujoco.MjModel, data: mujoco.MjData, pairs: np.ndarray, limit: float
) -> tuple[float, int, np.ndarray]:
    """The smallest exact distance over geom ``pairs`` (P, 2), capped at ``limit`` (m).

    Returns (distance, index of the closest pair in ``pairs`` or -1 when none is nearer than
    ``limit``, that pair's ``fromto`` (6,): the nearest points on its first and second geom,
    world m). Negative distances are penetrations.
    """
    best, best_index, best_fromto = float(limit), -1, np.zeros(6)
    fromto = np.zeros(6)
    for k, (g1, g2) in enumerate(np.asarray(pairs, dtype=np.int64).reshape(-1, 2)):
        dist = mujoco.mj_geomDistance(model, data, int(g1), int(g2), limit, fromto)
        if dist < best:
            best, best_index = float(dist), k
            best_fromto[:] = fromto
    return best, best_index, best_fromto
