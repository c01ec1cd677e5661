"""Off-screen rendering of the world from its named cameras: RGB, depth and segmentation.

Set ``MUJOCO_GL=egl`` before MuJoCo is first imported (``hoi_assist_env.viz.gl`` does it when
imported first; the CLI and benchmarks do). Software EGL (Mesa) is slow with shadows and
multisampling, so the room turns both off (``quality shadowsize=0 offsamples=0``, lights
``castshadow=false``); see ``benchmarks/render_speed.py`` for the measured frame rates.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hoi_assist_env.gl_fork import before_context
from hoi_assist_env.world.builder import World

CAMERAS: tuple[str, ...] = ("observer", "robot_head", "overview")


class SceneRenderer:
    """Renders one world at a fixed resolution.

    Args:
        world: the world to draw (its current ``data``).
        width, height: image size in pixels (at most the model's offscreen buffer, 1280 x 960).
    """

    def __init__(self, world: World, width: int = 640, height: int = 480) -> None:
        max_w, max_h = world.model.vis.global_.offwidth, world.model.vis.global_.offheight
        if not (0 < width <= max_w and 0 < height <= max_h):
            raise ValueError(f"image size {width}x{height} must be within 1x1..{max_w}x{max_h}")
        self.world = world
        self.width, self.height = width, height
        before_context()  # a clear error, not a hang, in a process forked after its parent rendered
        self._renderer = mujoco.Renderer(world.model, height=height, width=width)
        self._option = mujoco.MjvOption()
        self._option.sitegroup[:] = 0  # sites are markers for code, not for pictures
        self._option.geomgroup[:4] = 1  # human 0, furniture 1, robot 2, objects 3

    def close(self) -> None:
        self._renderer.close()

    def __enter__(self) -> SceneRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _camera_id(self, camera: str) -> int:
        cam = mujoco.mj_name2id(self.world.model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if cam < 0:
            names = [self.world.model.camera(i).name for i in range(self.world.model.ncam)]
            raise ValueError(f"unknown camera {camera!r}; valid cameras: {names}")
        return cam

    def _update(self, camera: str) -> None:
        self._renderer.update_scene(
            self.world.data, camera=self._camera_id(camera), scene_option=self._option
        )

    def rgb(self, camera: str) -> np.ndarray:
        """(H, W, 3) uint8 colour image from ``camera``."""
        self._update(camera)
        return self._renderer.render()

    def depth(self, camera: str) -> np.ndarray:
        """(H, W) float32 depth in metres along the camera's optical axis.

        Pixels that see nothing within the far plane (20 m) read 0, as on a real depth camera
        reporting no return.
        """
        self._renderer.enable_depth_rendering()
        try:
            self._update(camera)
            depth = self._renderer.render().astype(np.float32)
        finally:
            self._renderer.disable_depth_rendering()
        model = self.world.model
        far = model.vis.map.zfar * model.stat.extent
        depth[depth >= 0.999 * far] = 0.0
        return depth

    def segmentation(self, camera: str) -> np.ndarray:
        """(H, W) int32 geom id per pixel; -1 where no geom is seen."""
        self._renderer.enable_segmentation_rendering()
        try:
            self._update(camera)
            seg = self._renderer.render()
        finally:
            self._renderer.disable_segmentation_rendering()
        ids = seg[..., 0].astype(np.int32)
        ids[seg[..., 1] != int(mujoco.mjtObj.mjOBJ_GEOM)] = -1
        return ids

    def object_segmentation(self, camera: str) -> np.ndarray:
        """(H, W) int32 index into ``world.index.object_names`` per pixel; -1 elsewhere."""
        geoms = self.segmentation(camera)
        out = np.full(geoms.shape, -1, dtype=np.int32)
        seen = geoms >= 0
        out[seen] = self.world.index.geom_object[geoms[seen]]
        return out


def camera_intrinsics(world: World, camera: str, width: int, height: int) -> np.ndarray:
    """(3, 3) pinhole intrinsics of ``camera`` at ``width`` x ``height`` pixels.

    MuJoCo cameras look along their -z axis with y up; ``fovy`` is the vertical field of view.
    Pixel (u, v) has u to the right and v down, origin at the top-left corner.
    """
    cam = mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    if cam < 0:
        raise ValueError(f"unknown camera {camera!r}")
    fovy = np.deg2rad(world.model.cam_fovy[cam])
    f = 0.5 * height / np.tan(0.5 * fovy)
    return np.array([[f, 0.0, 0.5 * width], [0.0, f, 0.5 * height], [0.0, 0.0, 1.0]])
