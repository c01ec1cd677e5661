"""Where the robot sees things: object poses from its head camera, or from the simulator.

``camera`` mode renders the ``robot_head`` RGB-D camera off-screen -- depth and segmentation
only -- and localises an object from its pixels: the pixels' depths are back-projected to world
points; the object's top face (points within 6 mm of the highest) gives its centre, since a
camera looking down sees the whole top; principal axes of the top points give its yaw where the
shape has one (biscuit box, tube rack); the mug's handle pixels (their own geoms) give the
handle's direction. The origin's height is the top's height minus the object's known height.
Nothing is read from the simulator's object state. An object with fewer than
:data:`MIN_PIXELS` pixels in view is *not found* (which is what triggers the spin search).

``oracle`` mode returns the true pose from ``world.data``, but only of an object inside the
camera's field of view, so the search behaviour stays the same.

The free-spot search for delivery uses the same split: occupancy of the reach zone comes from
the depth image (camera) or from the objects' true poses (oracle).

What the robot knows of an object between looks is its last sighting (:meth:`Perception.
last_seen`: where and when :meth:`Perception.locate` last found it), which the request rules read
(:mod:`hoi_assist_env.robot.requests`) -- never the simulator's object state.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from hoi_assist_env.perception.camera import PinholeCamera
from hoi_assist_env.perception.modes import check_perception_mode
from hoi_assist_env.perception.rgbd import DepthSegmentationRenderer
from hoi_assist_env.world.builder import World
from hoi_assist_env.world.collision import HUMAN, ROBOT, geoms_in
from hoi_assist_env.world.geometry import geom_corners_in_body, rot_z

CAMERA = "robot_head"
#: Fewest object pixels (at the localisation resolution) that count as a detection.
MIN_PIXELS = 12
#: Objects whose yaw the camera estimates from the top face's principal axis (mod pi).
_ELONGATED = ("biscuit_box", "tube_rack", "laptop", "notebook", "phone_stand")


@dataclass(frozen=True)
class ObjectPose:
    """An object's estimated pose: origin (3,) world metres, yaw (rad) about world z.

    ``pixels`` is the number of object pixels it came from (0 for the oracle). ``lowest_z``: the
    height of the lowest object point seen (world metres; None for the oracle). The origin, at the
    object's base, lies between ``position[2]`` (the top seen, less the object's height: too low
    when the image cuts the top off) and ``lowest_z``.
    """

    position: np.ndarray
    yaw: float
    pixels: int = 0
    lowest_z: float | None = None

    def matrix(self) -> np.ndarray:
        """(4, 4) world-from-object transform (upright object)."""
        t = np.eye(4)
        t[:3, :3] = rot_z(self.yaw)
        t[:3, 3] = self.position
        return t


def _yaw_of(mat: np.ndarray) -> float:
    return float(np.arctan2(mat[1, 0], mat[0, 0]))


class Perception:
    """Localises objects and the human for the controller.

    Args:
        world: the world.
        mode: ``"camera"`` or ``"oracle"``.
        width, height: localisation image size in pixels.
    """

    def __init__(self, world: World, mode: str = "camera", width: int = 320, height: int = 240) -> None:
        check_perception_mode(mode)
        self.world = world
        self.mode = mode
        self.width, self.height = width, height
        #: One off-screen renderer per resolution (coarse and ``fine`` localisation alternate;
        #: creating a renderer costs ~150 ms, fifteen renders).
        self._renderers: dict[tuple[int, int], DepthSegmentationRenderer] = {}
        m = world.model
        self._cam = world.index.camera(CAMERA)
        self._option = mujoco.MjvOption()
        self._option.sitegroup[:] = 0
        self._option.geomgroup[:4] = 1
        self._human_geoms = geoms_in(m, HUMAN)
        # Object heights (m) and geoms, from the model.
        self.heights: dict[str, float] = {}
        #: Half length and half width (m) of each object's top layer (geoms within 6 mm of its top).
        self.top_half: dict[str, np.ndarray] = {}
        #: Lower and upper corners (3,) of each object's bounding box in its body frame.
        self._box: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for name in world.index.object_names:
            corners = geom_corners_in_body(m, world.index.object_geoms(name))
            self.heights[name] = float(corners[:, 2].max())
            top = corners[corners[:, 2] >= corners[:, 2].max() - 0.006]
            self.top_half[name] = np.abs(top[:, :2]).max(axis=0)
            self._box[name] = (corners.min(axis=0), corners.max(axis=0))
        self.renders = 0
        self._sightings: dict[str, tuple[np.ndarray, float]] = {}

    def forget(self) -> None:
        """Forget every sighting (a new episode)."""
        self._sightings.clear()

    def map_home(self) -> None:
        """Start the episode with the map of the home: every object where it lies now, as a
        household robot knows its home's places from surveying it before work. The one read of
        the simulator's object state outside oracle mode -- at the episode's start only, and
        exact where a survey would carry a few millimetres of error; every later change the
        robot learns only by looking (:meth:`locate`)."""
        now = float(self.world.data.time)
        for name, body in self.world.index.object_body.items():
            self._sightings[name] = (self.world.data.xpos[body].copy(), now)

    def last_seen(self, name: str) -> tuple[np.ndarray, float] | None:
        """Where (origin (3,), world metres) and when (simulated s) :meth:`locate` last found
        object ``name``; ``None`` if it has not been seen since :meth:`forget`."""
        seen = self._sightings.get(name)
        return None if seen is None else (seen[0].copy(), seen[1])

    def close(self) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()

    # ---------------------------------------------------------------- camera
    def camera_model(self, width: int | None = None, height: int | None = None) -> PinholeCamera:
        return PinholeCamera.from_world(self.world, CAMERA, width or self.width, height or self.height)

    def render(self, width: int | None = None, height: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Depth (H, W) float32 metres (0 = no return) and geom ids (H, W) int32 (-1 = none)."""
        w, h = width or self.width, height or self.height
        r = self._renderers.get((w, h))
        if r is None:
            r = self._renderers[(w, h)] = DepthSegmentationRenderer(self.world.model, w, h)
        depth, ids = r.render(self.world.data, self._cam, self._option)  # one pass for both
        self.renders += 1
        model = self.world.model
        depth[depth >= 0.999 * model.vis.map.zfar * model.stat.extent] = 0.0
        return depth, ids

    def back_project(self, cam: PinholeCamera, depth: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """World points (N, 3) of the pixels in ``mask`` with a depth return."""
        v, u = np.nonzero(mask & (depth > 0))
        z = depth[v, u].astype(float)
        k = cam.intrinsics
        local = np.stack([(u + 0.5 - k[0, 2]) / k[0, 0] * z, -(v + 0.5 - k[1, 2]) / k[1, 1] * z, -z], axis=-1)
        return cam.position + local @ cam.rotation.T

    def in_view(self, point: np.ndarray, margin_px: float = 2.0) -> bool:
        """Whether a world point projects inside the head camera's image, in front of it."""
        cam = self.camera_model()
        px, depth = cam.project(np.asarray(point, dtype=float)[None])
        u, v = px[0]
        return bool(
            depth[0] > 0.05
            and margin_px <= u <= cam.width - margin_px
            and margin_px <= v <= cam.height - margin_px
        )

    # --------------------------------------------------------------- objects
    def locate(self, name: str, fine: bool = False) -> ObjectPose | None:
        """The pose of object ``name`` if the head camera sees it, else ``None`` (a pose found
        is kept as its last sighting, :meth:`last_seen`).

        ``fine`` localises at twice the resolution (for the final grasp pose).
        """
        pose = self._locate(name, fine)
        if pose is not None:
            self._sightings[name] = (pose.position.copy(), float(self.world.data.time))
        return pose

    def _locate(self, name: str, fine: bool) -> ObjectPose | None:
        idx = self.world.index
        if name not in idx.object_body:
            raise KeyError(f"object {name!r} is not in this world; present: {list(idx.object_names)}")
        if self.mode == "oracle":
            body = idx.object_body[name]
            pos = self.world.data.xpos[body]
            top = pos + np.array([0.0, 0.0, self.heights[name]])
            if not (self.in_view(pos) or self.in_view(top)):
                return None
            return ObjectPose(pos.copy(), _yaw_of(self.world.data.xmat[body].reshape(3, 3)))
        scale = 2 if fine else 1
        w, h = self.width * scale, self.height * scale
        depth, geoms = self.render(w, h)
        obj = np.full(geoms.shape, -1, dtype=np.int64)
        seen = geoms >= 0
        obj[seen] = idx.geom_object[geoms[seen]]
        mask = obj == idx.object_names.index(name)
        n = int(mask.sum())
        if n < MIN_PIXELS * scale * scale:
            return None
        cam = self.camera_model(w, h)
        points = self.back_project(cam, depth, mask)
        if len(points) < MIN_PIXELS:
            return None
        top_z = float(np.percentile(points[:, 2], 98))
        top = points[points[:, 2] >= top_z - 0.006]
        centre = top[:, :2].mean(axis=0)
        yaw = 0.0
        if name in _ELONGATED and len(top) >= 5:
            xy = top[:, :2] - centre
            evals, evecs = np.linalg.eigh(xy.T @ xy)
            axis = evecs[:, int(np.argmax(evals))]
            axis = self._refine_axis(top[:, :2], axis)
            yaw = float(np.arctan2(axis[1], axis[0]))
            centre = self._fit_footprint(name, top[:, :2], centre, axis, cam.position[:2])
        elif name == "mug":
            handle = np.isin(
                geoms, [g for g in idx.object_geoms(name) if "handle" in (self.world.model.geom(g).name)]
            )
            hp = self.back_project(cam, depth, handle)
            if len(hp) >= 3:
                d = hp[:, :2].mean(axis=0) - centre
                yaw = float(np.arctan2(d[1], d[0]))
            else:  # the handle is hidden behind the body: it points away from the camera
                d = centre - cam.position[:2]
                yaw = float(np.arctan2(d[1], d[0]))
            # The handle pixels are about 5 cm out from the axis; the rim's centroid is the axis.
        position = np.array([centre[0], centre[1], top_z - self.heights[name]])
        return ObjectPose(position, yaw, n, float(np.percentile(points[:, 2], 2)))

    @staticmethod
    def _refine_axis(xy: np.ndarray, axis: np.ndarray) -> np.ndarray:
        """The long axis (2,) of a rectangle's seen pixels: the turn (within 6 degrees of the
        principal axis ``axis``, 0.2 degree steps) across which the pixels are narrowest.

        The principal axis of a partly hidden rectangle is biased; its narrowest width is not.
        """
        base = float(np.arctan2(axis[1], axis[0]))
        angles = base + np.deg2rad(np.arange(-6.0, 6.0001, 0.2))
        across = np.stack([-np.sin(angles), np.cos(angles)], axis=1)  # (A, 2)
        proj = xy @ across.T  # (N, A)
        width = proj.max(axis=0) - proj.min(axis=0)
        best = angles[int(np.argmin(width))]
        return np.array([np.cos(best), np.sin(best)])

    def _fit_footprint(
        self, name: str, xy: np.ndarray, centre: np.ndarray, axis: np.ndarray, camera_xy: np.ndarray
    ) -> np.ndarray:
        """Centre (2,) of an elongated object's known top rectangle fitted to its seen top pixels.

        The centroid of what is seen is biased where part of the top is hidden (the test tube
        standing in its rack hides the rails behind it). Along the principal ``axis`` and across
        it: where the seen extent spans the known length (within 1 cm) its midpoint is the centre;
        otherwise the edge nearer the camera (which nothing stands in front of) is taken as the
        true edge and the centre lies the known half length behind it.
        """
        half = self.top_half[name]
        out = centre.copy()
        for direction, h in ((axis, half[0]), (np.array([-axis[1], axis[0]]), half[1])):
            proj = (xy - centre) @ direction
            lo, hi = float(proj.min()), float(proj.max())
            if hi - lo >= 2.0 * h - 0.01:
                shift = 0.5 * (lo + hi)
            elif (camera_xy - centre) @ direction < 0.5 * (lo + hi):
                shift = lo + h
            else:
                shift = hi - h
            out = out + shift * direction
        return out

    # ------------------------------------------------------------ neighbours
    def object_points(self, exclude: tuple[str, ...], near: np.ndarray, radius_m: float = 0.8) -> np.ndarray:
        """Seen points (N, 3), world metres, of objects other than ``exclude`` whose points lie
        within ``radius_m`` (horizontally) of ``near`` (xy): what parking must keep clear of.

        Camera: one head-camera image; the back-projected pixels of every other object's geoms
        (what is hidden is not seen). Oracle: a 1 cm grid over the faces of each other object's
        bounding box, for objects in the camera's view.
        """
        idx = self.world.index
        near = np.asarray(near, dtype=float)[:2]
        skip = [idx.object_names.index(n) for n in exclude]
        if self.mode == "oracle":
            d = self.world.data
            chunks = []
            for k, name in enumerate(idx.object_names):
                body = idx.object_body[name]
                if k in skip or not self.in_view(d.xpos[body]):
                    continue
                local = _box_surface_grid(self._box[name])
                chunks.append(local @ d.xmat[body].reshape(3, 3).T + d.xpos[body])
            points = np.concatenate(chunks) if chunks else np.zeros((0, 3))
        else:
            depth, geoms = self.render()
            obj = np.full(geoms.shape, -1, dtype=np.int64)
            seen = geoms >= 0
            obj[seen] = idx.geom_object[geoms[seen]]
            mask = (obj >= 0) & ~np.isin(obj, skip)
            points = self.back_project(self.camera_model(), depth, mask)
        return points[np.linalg.norm(points[:, :2] - near, axis=1) <= radius_m]

    # ----------------------------------------------------------------- human
    def locate_human(self) -> np.ndarray | None:
        """World position (3,) of the human's torso if it is in view (camera) / always (oracle)."""
        if self.mode == "oracle":
            site = self.world.index.site("human_torso")
            return self.world.data.site_xpos[site].copy()
        depth, geoms = self.render()
        mask = np.isin(geoms, self._human_geoms)
        if int(mask.sum()) < MIN_PIXELS:
            return None
        points = self.back_project(self.camera_model(), depth, mask)
        return np.median(points, axis=0) if len(points) else None

    # ------------------------------------------------------------ free spots
    def _over_table(self, points: np.ndarray) -> np.ndarray:
        site = self.world.index.site("surface_table")
        centre, half = self.world.data.site_xpos[site], self.world.model.site_size[site][:2] + 0.02
        p = np.atleast_2d(points)
        inside = np.all(np.abs(p[:, :2] - centre[:2]) <= half, axis=1)
        return inside if np.ndim(points) == 2 else bool(inside[0])

    def table_clutter_top(self, exclude: str | None = None) -> float:
        """World z (m) of the highest object standing on the table (its top), other than ``exclude``.

        The table top's height when nothing stands on it. Camera: the highest depth point over
        the table's footprint that belongs to an object (not the robot, not the human; what is
        hidden is not seen). Oracle: the top of every object resting on the table.
        """
        top = float(self.world.reach_zone.centre[2])
        idx = self.world.index
        if self.mode == "oracle":
            d = self.world.data
            best = top
            for name in idx.object_names:
                pos = d.xpos[idx.object_body[name]]
                if name == exclude or not (top - 0.02 < pos[2] < top + 0.05) or not self._over_table(pos):
                    continue
                best = max(best, float(pos[2]) + self.heights[name])
            return best
        depth, geoms = self.render()
        points = self.back_project(self.camera_model(), depth, np.ones_like(depth, dtype=bool))
        g = geoms[depth > 0]
        obj = np.full(g.shape, -1, dtype=np.int64)
        obj[g >= 0] = idx.geom_object[g[g >= 0]]
        keep = (obj >= 0) & self._over_table(points) & (points[:, 2] < top + 0.4)
        if exclude is not None:
            keep &= obj != idx.object_names.index(exclude)
        return max(top, float(points[keep, 2].max())) if np.any(keep) else top

    def table_occupancy(self, exclude: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        """World xy of things standing on the table (N, 2) and of bare table seen (M, 2).

        Camera: depth points over the table's footprint, more than 1 cm above its top
        (occupied) or within 5 mm of it (bare); what the robot's own body hides is neither.
        Oracle: a grid over the bounding box of every object on the table except ``exclude``
        (occupied), and a 1 cm grid over the whole top (bare).
        """
        zone = self.world.reach_zone
        top = zone.centre[2]
        if self.mode == "oracle":
            out = []
            m, d, idx = self.world.model, self.world.data, self.world.index
            for name in idx.object_names:
                if name == exclude:
                    continue
                body = idx.object_body[name]
                if d.xpos[body][2] < top - 0.02 or d.xpos[body][2] > top + 0.05:
                    continue
                if not self._over_table(d.xpos[body]):
                    continue
                corners = geom_corners_in_body(m, idx.object_geoms(name))
                world = d.xpos[body] + corners @ d.xmat[body].reshape(3, 3).T
                lo, hi = world[:, :2].min(axis=0), world[:, :2].max(axis=0)
                gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], 6), np.linspace(lo[1], hi[1], 6))
                out.append(np.stack([gx.ravel(), gy.ravel()], axis=-1))
            site = idx.site("surface_table")
            c, half = d.site_xpos[site], m.site_size[site][:2]
            gx, gy = np.meshgrid(
                np.arange(c[0] - half[0], c[0] + half[0], 0.01),
                np.arange(c[1] - half[1], c[1] + half[1], 0.01),
            )
            bare = np.stack([gx.ravel(), gy.ravel()], axis=-1)
            return (np.concatenate(out) if out else np.zeros((0, 2))), bare
        depth, geoms = self.render()
        cam = self.camera_model()
        points = self.back_project(cam, depth, np.ones_like(depth, dtype=bool))
        over = self._over_table(points)
        on = (points[:, 2] > top + 0.01) & (points[:, 2] < top + 0.4) & over
        robot = np.isin(geoms[depth > 0], geoms_in(self.world.model, ROBOT))
        keep = on & ~robot
        if exclude is not None:
            held = np.isin(geoms[depth > 0], self.world.index.object_geoms(exclude))
            keep &= ~held
        bare = over & (np.abs(points[:, 2] - top) < 0.005) & ~robot
        return points[keep, :2], points[bare, :2]


def _box_surface_grid(box: tuple[np.ndarray, np.ndarray], step_m: float = 0.01) -> np.ndarray:
    """Points (N, 3) on the six faces of the box (lower, upper corners), about ``step_m`` apart."""
    lo, hi = box
    axes = [np.linspace(lo[k], hi[k], max(2, int(np.ceil((hi[k] - lo[k]) / step_m)) + 1)) for k in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    on_face = np.any(np.isclose(grid, lo) | np.isclose(grid, hi), axis=1)
    return grid[on_face]
