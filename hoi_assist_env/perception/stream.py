"""Build one :class:`Frame` per control step from the simulation, with seeded noise.

Object boxes are the image bounds of the projected corners of each object's geom bounding
boxes (precomputed in the body frame, so a frame costs one vectorised transform). Visibility:
inside the image, and -- with occlusion on -- a ray from the camera to the object's centre or
top reaches the object before any other geom (the avatar's arms are what usually block it).
The human's box -- what a person detector gives -- is built the same way from every geom of
the avatar (never occluded, never missed), with the box noise drawn from a generator of its own
(spawned from the stream's, so that adding it left every other value's draws as they were).
"""

from __future__ import annotations

import mujoco
import numpy as np

from hoi_assist_env.perception.camera import PinholeCamera
from hoi_assist_env.perception.frame import Frame, Truth
from hoi_assist_env.perception.noise import NoiseModel
from hoi_assist_env.vocabulary import OBJECTS
from hoi_assist_env.world.builder import World
from hoi_assist_env.world.geometry import geom_corners_in_body


class PerceptionStream:
    """Observes a world through its ``observer`` camera.

    Args:
        world: the world to observe.
        noise: the :class:`NoiseModel` (default: ``NoiseModel.default()``).
        rng: generator for the noise (seed it for reproducible datasets).
        width, height: the observer image size the pixels refer to.
        camera: the camera name.
    """

    def __init__(
        self,
        world: World,
        noise: NoiseModel | None = None,
        rng: np.random.Generator | None = None,
        width: int = 640,
        height: int = 480,
        camera: str = "observer",
    ) -> None:
        self.world = world
        self.noise = NoiseModel.default() if noise is None else noise
        self.rng = np.random.default_rng(0) if rng is None else rng
        self.camera = PinholeCamera.from_world(world, camera, width, height)
        m, idx = world.model, world.index
        # Sensor axes (x right, y up, z away from the camera) as columns in world frame.
        self.sensor_axes = self.camera.rotation * np.array([1.0, 1.0, -1.0])
        self.torso_site = idx.site("human_torso")
        present = [name for name in OBJECTS if name in idx.object_body]
        self.object_slots = np.array([OBJECTS.index(n) for n in present], dtype=np.int64)
        self.object_bodies = np.array([idx.object_body[n] for n in present], dtype=np.int64)
        corners = [geom_corners_in_body(m, idx.object_geoms(n)) for n in present]
        self._corner_owner = np.concatenate([np.full(len(c), i) for i, c in enumerate(corners)]).astype(
            np.int64
        )
        self._corners = np.concatenate(corners) if corners else np.zeros((0, 3))
        # Each object's corners are contiguous: its boxes reduce over [start_i, start_i+1).
        self._corner_start = np.cumsum([0] + [len(c) for c in corners[:-1]]).astype(np.int64)
        self._centre_local = (
            np.array([0.5 * (c.min(0) + c.max(0)) for c in corners]) if corners else np.zeros((0, 3))
        )
        self._top_local = (
            np.array(
                [
                    [
                        0.5 * (c[:, 0].min() + c[:, 0].max()),
                        0.5 * (c[:, 1].min() + c[:, 1].max()),
                        0.95 * c[:, 2].max(),
                    ]
                    for c in corners
                ]
            )
            if corners
            else np.zeros((0, 3))
        )
        self._object_geom_sets = [set(idx.object_geoms(n).tolist()) for n in present]
        human_geoms = idx.human_geoms()
        self._human_corners = geom_corners_in_body(m, human_geoms)
        self._human_corner_body = np.repeat(m.geom_bodyid[human_geoms], 8).astype(np.int64)
        self._human_rng = _spawned(self.rng)
        self._n = len(OBJECTS)
        self._ray_geom = np.zeros(1, dtype=np.int32)

    def _observe_human_box(self) -> np.ndarray:
        """(4,) the avatar's box x_min, y_min, x_max, y_max in pixels (clipped to the image, with
        the box noise), NaN when it is not in view."""
        d = self.world.data
        rot = d.xmat[self._human_corner_body].reshape(-1, 3, 3)
        corners = np.einsum("nij,nj->ni", rot, self._human_corners) + d.xpos[self._human_corner_body]
        pix, depth = self.camera.project(corners)
        size = np.array([self.camera.width, self.camera.height], dtype=np.float64)
        lo, hi = np.clip(pix.min(axis=0), 0.0, size), np.clip(pix.max(axis=0), 0.0, size)
        if not np.all(depth > 0.05) or np.any(hi - lo < 1.0):
            return np.full(4, np.nan)
        box = np.concatenate([lo, hi])
        if self.noise.box_sigma_px:
            box = box + self._human_rng.normal(0.0, self.noise.box_sigma_px, 4)
        return box

    def _line_of_sight(self, target: np.ndarray, slot: int) -> bool:
        m, d = self.world.model, self.world.data
        origin = self.camera.position
        direction = target - origin
        dist = mujoco.mj_ray(m, d, origin, direction, None, 1, -1, self._ray_geom)
        return dist < 0 or int(self._ray_geom[0]) in self._object_geom_sets[slot] or dist > 1.0

    def observe_skeleton(self) -> tuple[np.ndarray, np.ndarray]:
        """The skeleton alone, as :meth:`observe` gives it: ``(skeleton_3d, torso_camera)``,
        (K, 3) torso frame with the joint noise and (3,) sensor frame, metres (for a consumer
        of the human's pose only: the robot's view of the human without a frame)."""
        d = self.world.data
        sites = d.site_xpos[self.world.index.skeleton_sites]
        torso = d.site_xpos[self.torso_site]
        skeleton_3d = (sites - torso) @ self.sensor_axes
        if self.noise.joint_sigma_m:
            skeleton_3d = skeleton_3d + self.rng.normal(0.0, self.noise.joint_sigma_m, skeleton_3d.shape)
        return skeleton_3d, (torso - self.camera.position) @ self.sensor_axes

    def _observe_objects(self, torso: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The objects' part of a frame: boxes (O, 4) pixels, centres (O, 3) torso frame (metres,
        from ``torso`` (3,) world), NaN where not seen, and the (O,) visibility flags; projected
        corners, occlusion rays and the default noise, drawn from the stream's generator."""
        d, noise, rng = self.world.data, self.noise, self.rng
        boxes = np.full((self._n, 4), np.nan)
        positions = np.full((self._n, 3), np.nan)
        visible = np.zeros(self._n, dtype=bool)
        if len(self.object_bodies):
            rot = d.xmat[self.object_bodies].reshape(-1, 3, 3)
            pos = d.xpos[self.object_bodies]
            world_corners = (
                np.einsum("nij,nj->ni", rot[self._corner_owner], self._corners) + pos[self._corner_owner]
            )
            pix, depth = self.camera.project(world_corners)
            n_obj = len(self.object_bodies)
            start = self._corner_start
            lo = np.minimum.reduceat(pix, start, axis=0)
            hi = np.maximum.reduceat(pix, start, axis=0)
            in_front = np.logical_and.reduceat(depth > 0.05, start)
            w, h = self.camera.width, self.camera.height
            lo_c = np.clip(lo, 0.0, [w, h])
            hi_c = np.clip(hi, 0.0, [w, h])
            seen = in_front & (hi_c[:, 0] - lo_c[:, 0] >= 1.0) & (hi_c[:, 1] - lo_c[:, 1] >= 1.0)
            centres = np.einsum("nij,nj->ni", rot, self._centre_local) + pos
            if noise.occlusion:
                tops = np.einsum("nij,nj->ni", rot, self._top_local) + pos
                for i in np.flatnonzero(seen):
                    seen[i] = self._line_of_sight(centres[i], i) or self._line_of_sight(tops[i], i)
            if noise.miss_rate:
                seen &= rng.random(n_obj) >= noise.miss_rate
            box = np.concatenate([lo_c, hi_c], axis=1)
            if noise.box_sigma_px:
                box = box + rng.normal(0.0, noise.box_sigma_px, box.shape)
            centre_torso = (centres - torso) @ self.sensor_axes
            if noise.position_sigma_m:
                centre_torso = centre_torso + rng.normal(0.0, noise.position_sigma_m, centre_torso.shape)
            slots = self.object_slots[seen]
            boxes[slots] = box[seen]
            positions[slots] = centre_torso[seen]
            visible[slots] = True
        return boxes, positions, visible

    def observe(
        self, time: float, truth: Truth | None = None, held: tuple[str | None, str | None] = (None, None)
    ) -> Frame:
        """The frame for the current simulation state.

        Args:
            time: the frame's time stamp, seconds.
            truth: ground truth to attach (kept apart from the observation).
            held: names of the objects in the right and left hand (or None).
        """
        d, noise, rng = self.world.data, self.noise, self.rng
        sites = d.site_xpos[self.world.index.skeleton_sites]
        torso = d.site_xpos[self.torso_site]
        skeleton_3d = (sites - torso) @ self.sensor_axes
        skeleton_2d, _ = self.camera.project(sites)
        if noise.joint_sigma_m:
            skeleton_3d = skeleton_3d + rng.normal(0.0, noise.joint_sigma_m, skeleton_3d.shape)
        if noise.joint_sigma_px:
            skeleton_2d = skeleton_2d + rng.normal(0.0, noise.joint_sigma_px, skeleton_2d.shape)

        boxes, positions, visible = self._observe_objects(torso)
        held_ids = np.array([OBJECTS.index(h) if h in OBJECTS else -1 for h in held], dtype=np.int64)
        return Frame(
            time=float(time),
            skeleton_3d=skeleton_3d.astype(np.float32),
            skeleton_2d=skeleton_2d.astype(np.float32),
            object_boxes=boxes.astype(np.float32),
            object_positions=positions.astype(np.float32),
            object_visible=visible,
            held=held_ids,
            truth=truth,
            torso_camera=((torso - self.camera.position) @ self.sensor_axes).astype(np.float32),
            human_box=self._observe_human_box().astype(np.float32),
        )


def _spawned(rng: np.random.Generator) -> np.random.Generator:
    """An independent child of ``rng`` that leaves ``rng``'s own draws unchanged (a generator
    without a seed sequence to spawn from gets a fixed-seed child)."""
    try:
        return rng.spawn(1)[0]
    except (TypeError, ValueError, AttributeError):
        return np.random.default_rng(0)
