"""What the whole-body IK keeps clear of, posed in its model's data before every solve: the
objects where they stand in the world, the perceived human's capsules, and the stand-in of the
object in hand (:class:`IKScene`)."""

from __future__ import annotations

import mujoco
import numpy as np

from hoi_assist_env.robot.ik.model import HUMAN_CAPSULE_MAX_HALF_M, PARKED, IKModel
from hoi_assist_env.world.builder import World
from hoi_assist_env.world.yumi import SIDES


class IKScene:
    """The IK model's obstacles, from the world (objects, the held object) and perception (the human).

    Args:
        km: the IK model.
        world: the world the objects' poses are read from.
    """

    def __init__(self, km: IKModel, world: World) -> None:
        self.km, self.world = km, world
        #: the perceived body's capsules: ends (C, 2, 3) world metres (:meth:`set_human`)
        self.human_ends = np.tile(PARKED, (len(km.human_geoms), 2, 1))
        #: (side, object) the robot holds, or None (:meth:`hold`).
        self.held: tuple[str, str] | None = None

    def pose(self, d: mujoco.MjData) -> None:
        """Pose the held object's stand-in (in the model), the objects' and the human's mocap
        bodies (in ``d``) as they are now."""
        km, wd = self.km, self.world.data
        if self.held is not None:
            self._fit_held_proxy()
        d.mocap_pos[km.mirror_mocap] = wd.geom_xpos[km.mirrored]
        for i, g in zip(km.mirror_mocap, km.mirrored):
            mujoco.mju_mat2Quat(d.mocap_quat[i], wd.geom_xmat[g])
        self.pose_human(d)

    def set_human(self, ends: np.ndarray) -> None:
        """The perceived body from the next :meth:`sync` on: capsule ends (C, 2, 3) world metres,
        in :data:`BODY_CAPSULES` order (non-finite: that capsule is parked far away)."""
        ends = np.asarray(ends, dtype=float)
        if ends.shape != self.human_ends.shape:
            raise ValueError(f"human capsule ends must be {self.human_ends.shape}, got {ends.shape}")
        self.human_ends = np.where(np.isfinite(ends).all(axis=(1, 2))[:, None, None], ends, PARKED)
        m = self.km.model
        half = 0.5 * np.linalg.norm(self.human_ends[:, 1] - self.human_ends[:, 0], axis=1)
        # The bounding spheres and boxes stay those compiled for HUMAN_CAPSULE_MAX_HALF_M (the
        # broadphase caches them): conservative, never too small.
        m.geom_size[self.km.human_geoms, 1] = np.clip(half, 1e-4, HUMAN_CAPSULE_MAX_HALF_M)

    def pose_human(self, d: mujoco.MjData) -> None:
        """Pose the human capsules' mocap bodies in ``d``: at each capsule's middle, z along it."""
        a, b = self.human_ends[:, 0], self.human_ends[:, 1]
        d.mocap_pos[self.km.human_mocap] = 0.5 * (a + b)
        axis = b - a
        norm = np.linalg.norm(axis, axis=1)
        for i, (v, n) in zip(self.km.human_mocap, zip(axis, norm)):
            quat = d.mocap_quat[i]
            if n < 1e-9:
                quat[:] = (1.0, 0.0, 0.0, 0.0)
            else:
                mujoco.mju_quatZ2Vec(quat, v / n)

    def hold(self, side: str | None, obj: str | None) -> None:
        """Tell the IK that ``side`` holds ``obj`` (None, None: nothing held) from the next
        pose on: the held object then keeps ``HELD_CLEARANCE_M`` from the arms
        (:data:`~hoi_assist_env.robot.ik.model.HELD_CLEAR_OF`), the other arm and the base."""
        if side is None or obj is None:
            self.held = None
            return
        if side not in SIDES or obj not in self.km.held_geom:
            raise ValueError(
                f"hold needs a side in {SIDES} and an object in {list(self.km.held_geom)}, "
                f"got {side!r}, {obj!r}"
            )
        self.held = (side, obj)

    def _fit_held_proxy(self) -> None:
        """Give the holding gripper's stand-in the shape, size and pose (in the gripper's frame)
        of the held object's largest geom as it is in the world now; park the others."""
        side, obj = self.held
        wm, wd, m = self.world.model, self.world.data, self.km.model
        g = self.km.held_geom[obj]
        body = self.km.held_gripper[side]
        rot = wd.xmat[body].reshape(3, 3)
        for kind, proxy in self.km.held_proxy[side].items():
            if kind != int(wm.geom_type[g]):
                m.geom_pos[proxy] = PARKED
                continue
            m.geom_pos[proxy] = rot.T @ (wd.geom_xpos[g] - wd.xpos[body])
            mujoco.mju_mat2Quat(m.geom_quat[proxy], (rot.T @ wd.geom_xmat[g].reshape(3, 3)).reshape(9))
            m.geom_size[proxy] = wm.geom_size[
                g
            ]  # its bounding radius stays the largest (see ``build_ik_model``)
