"""The referee's view of robot-human safety: contacts and clearance, measured in the simulation.

Independent of the controller's own bookkeeping: every control step the monitor reads MuJoCo's
contact list for robot-human pairs (a new contact is one that was absent at the previous
control step) and the smallest distance between any robot and any human collision geom.
Distances are exact (``mj_geomDistance``) for pairs whose bounding spheres come within
``exact_within_m``; farther pairs use the bounding-sphere bound, which is a lower bound.
Contacts and clearance are sampled once per control step (30 Hz), not at every physics substep.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hoi_assist_env.world.builder import World
from hoi_assist_env.world.collision import HUMAN, ROBOT, geoms_in
from hoi_assist_env.world.distance import closest_pair, sphere_gaps


class SafetyMonitor:
    """Counts robot-human contacts (onsets), their peak normal force and the minimum clearance.

    Args:
        world: the world to watch.
        exact_within_m: bounding-sphere gap below which a pair's distance is computed exactly.
    """

    def __init__(self, world: World, exact_within_m: float = 0.25) -> None:
        self.world = world
        m = world.model
        self.robot_geoms = geoms_in(m, ROBOT)
        self.human_geoms = geoms_in(m, HUMAN)
        if self.robot_geoms.size == 0 or self.human_geoms.size == 0:
            raise ValueError("the world has no robot or no human collision geoms to monitor")
        self._is_robot = np.zeros(m.ngeom, dtype=bool)
        self._is_robot[self.robot_geoms] = True
        self._is_human = np.zeros(m.ngeom, dtype=bool)
        self._is_human[self.human_geoms] = True
        self._rbound = m.geom_rbound
        self._human_pairs = self._pairs(self.human_geoms)
        self.exact_within_m = float(exact_within_m)
        self._fromto = np.zeros(6)
        self._wrench = np.zeros(6)
        self.reset()

    def reset(self) -> None:
        """Forget the episode so far."""
        self.contacts = 0
        self.peak_force_n = 0.0
        self.min_clearance_m = np.inf
        self.last_clearance_m = np.inf
        self._touching: set[tuple[int, int]] = set()

    def update(self) -> int:
        """Read the current state; return the number of new robot-human contacts."""
        m, d = self.world.model, self.world.data
        touching: set[tuple[int, int]] = set()
        for i in range(d.ncon):
            g1, g2 = int(d.contact.geom1[i]), int(d.contact.geom2[i])
            if (self._is_robot[g1] and self._is_human[g2]) or (self._is_robot[g2] and self._is_human[g1]):
                touching.add((min(g1, g2), max(g1, g2)))
                mujoco.mj_contactForce(m, d, i, self._wrench)
                self.peak_force_n = max(self.peak_force_n, float(abs(self._wrench[0])))
        new = len(touching - self._touching)
        self._touching = touching
        self.contacts += new
        self.last_clearance_m = 0.0 if touching else self._clearance()
        self.min_clearance_m = min(self.min_clearance_m, self.last_clearance_m)
        return new

    def robot_distance(self, geoms: np.ndarray, limit: float) -> float:
        """Smallest distance (m, at most ``limit``) between any robot collision geom and any of
        ``geoms`` (ids), exact for pairs whose bounding spheres come within ``limit``."""
        pairs = self._pairs(np.asarray(geoms, dtype=np.int64))
        return self._exact_min(pairs, self._sphere_gaps(pairs), limit)

    def _pairs(self, geoms: np.ndarray) -> np.ndarray:
        """(R * G, 2) pairs of every robot geom with each of ``geoms``, robot-major."""
        return np.column_stack(
            [np.repeat(self.robot_geoms, len(geoms)), np.tile(geoms, len(self.robot_geoms))]
        )

    def _sphere_gaps(self, pairs: np.ndarray) -> np.ndarray:
        """(P,) bounding-sphere gaps (m) of ``pairs``: lower bounds of their distances."""
        return sphere_gaps(self.world.data, pairs, self._rbound[pairs])

    def _exact_min(self, pairs: np.ndarray, gap: np.ndarray, limit: float) -> float:
        """The exact smallest distance (m, capped at ``limit``, at least 0) over the pairs whose
        sphere ``gap`` is below ``limit``."""
        best = closest_pair(self.world.model, self.world.data, pairs[gap < limit], limit)[0]
        return max(best, 0.0)

    def _clearance(self) -> float:
        gap = self._sphere_gaps(self._human_pairs)
        if not np.any(gap < self.exact_within_m):
            return max(float(gap.min()), 0.0)
        return self._exact_min(self._human_pairs, gap, self.exact_within_m)
