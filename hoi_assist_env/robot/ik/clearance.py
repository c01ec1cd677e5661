"""Distance queries on the IK model: the robot as measured against the perceived human, and the
robot against the furniture at base poses along a straight leg (:class:`IKClearance`)."""

from __future__ import annotations

import mink
import mujoco
import numpy as np

from hoi_assist_env.robot.ik.model import IKModel
from hoi_assist_env.robot.ik.scene import IKScene
from hoi_assist_env.world.builder import World
from hoi_assist_env.world.distance import closest_pair, sphere_gaps


class IKClearance:
    """Robot-human and robot-furniture distances (m) on the IK model.

    Args:
        km: the IK model.
        scene: its obstacles (the perceived human's capsules).
        world: the world whose joint state is the measured robot.
        human_pairs: (P, 2) robot-human geom pairs (robot geom, human capsule geom).
        furniture_pairs: (F, 2) robot-furniture geom pairs swept by :meth:`furniture`.
        furniture_cap: the distance (m) the furniture sweep is capped at.
    """

    def __init__(
        self,
        km: IKModel,
        scene: IKScene,
        world: World,
        human_pairs: np.ndarray,
        furniture_pairs: np.ndarray,
        furniture_cap: float,
    ) -> None:
        self.km, self.scene, self.world = km, scene, world
        self._measured = mujoco.MjData(km.model)  # the robot as measured
        self.human_pairs = np.asarray(human_pairs, dtype=np.int64).reshape(-1, 2)
        capsule_of = {int(g): k for k, g in enumerate(km.human_geoms)}
        #: per human pair, the index of its capsule in BODY_CAPSULES order
        self.pair_capsule = np.array([capsule_of[int(h)] for _, h in self.human_pairs], dtype=np.int64)
        self.furniture_pairs = np.asarray(furniture_pairs, dtype=np.int64).reshape(-1, 2)
        self.furniture_cap = float(furniture_cap)

    def human(self, limit: float = 1.0) -> tuple[float, int, np.ndarray, np.ndarray]:
        """Smallest distance between the robot as measured now (the world's joint state:
        proprioception) and the perceived human's capsules (m, capped at ``limit``).

        Returns (distance, capsule index or -1, unit normal (3,) from the human toward the robot,
        per capsule the smallest bounding-sphere gap to the robot (C,) m). Pairs whose bounding
        spheres are ``limit`` apart are skipped.
        """
        km, d, wd = self.km, self._measured, self.world.data
        m = km.model
        d.qpos[km.ik_qpos] = wd.qpos[km.world_qpos]
        self.scene.pose_human(d)
        mujoco.mj_kinematics(m, d)
        pairs = self.human_pairs
        # The capsules' own bounding radii (the model keeps larger ones for mink's cache).
        capsule_bound = m.geom_size[km.human_geoms, 0] + m.geom_size[km.human_geoms, 1]
        radii = np.column_stack([m.geom_rbound[pairs[:, 0]], capsule_bound[self.pair_capsule]])
        gap = sphere_gaps(d, pairs, radii)
        per_capsule = np.full(len(km.human_geoms), np.inf)
        np.minimum.at(per_capsule, self.pair_capsule, gap)
        near = np.flatnonzero(gap < limit)
        best, k, fromto = closest_pair(m, d, pairs[near], limit)
        if k < 0:
            return best, -1, np.zeros(3), per_capsule
        n = fromto[:3] - fromto[3:]
        norm = np.linalg.norm(n)
        return best, int(self.pair_capsule[near[k]]), (n / norm if norm > 1e-9 else np.zeros(3)), per_capsule

    def human_now(self, data: mujoco.MjData, limit: float = 1.0) -> float:
        """Smallest robot-human distance (m, capped at ``limit``) in the IK model's ``data``."""
        m = self.km.model
        radii = np.column_stack(
            [m.geom_rbound[self.human_pairs[:, 0]], m.geom_rbound[self.human_pairs[:, 1]]]
        )
        near = sphere_gaps(data, self.human_pairs, radii) < limit
        return closest_pair(m, data, self.human_pairs[near], limit)[0]

    def furniture(self, configuration: mink.Configuration, base_poses: np.ndarray) -> np.ndarray:
        """Per base pose, the smallest robot-furniture distance (m, capped at the sweep's cap,
        negative where geoms overlap), the arms as in ``configuration``; it is restored.

        ``base_poses``: (N, 3) world x, y (m), yaw (rad). Returns (N,).
        """
        poses = np.asarray(base_poses, dtype=float)
        if poses.ndim != 2 or poses.shape[1] != 3 or not np.all(np.isfinite(poses)):
            raise ValueError(
                f"base_poses must be a finite (N, 3) array of x, y, yaw, got shape {poses.shape}"
            )
        km, cap, pairs = self.km, self.furniture_cap, self.furniture_pairs
        m, d = km.model, configuration.data
        radii = m.geom_rbound[pairs]
        q0 = configuration.q.copy()
        out = np.full(len(poses), cap)
        try:
            for k, pose in enumerate(poses):
                d.qpos[:] = q0
                d.qpos[km.ik_qpos[:3]] = pose
                mujoco.mj_kinematics(m, d)
                near = sphere_gaps(d, pairs, radii) <= cap
                out[k] = min(out[k], closest_pair(m, d, pairs[near], cap)[0])
        finally:
            configuration.update(q0)
        return out
