"""Depth and segmentation of one camera from a single off-screen pass.

``mujoco.Renderer`` draws the scene twice for a depth image and a segmentation image -- both
passes with the segmentation flags on (MuJoCo does so for accurate far depths), so both draw the
same picture. :class:`DepthSegmentationRenderer` draws it once and reads the colour buffer (geom
ids encoded as colours) and the depth buffer together: the same depth and ids, bit for bit
(tested against ``mujoco.Renderer``), at about half the cost -- on the software (Mesa) renderer
a 320x240 pass costs ~5 ms, most of the robot's head-camera cost.

Depth: metres along the optical axis, decoded from MuJoCo's reversed-Z buffer as
``mujoco.Renderer`` does (float32 constants, float64 arithmetic, float32 result). Ids: the geom
id per pixel, -1 where no geom (background or a non-geom decor element) was drawn.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hoi_assist_env.gl_fork import before_context


class _OwnedGLContext(mujoco.GLContext):
    """A GL context freed only by its renderer, after the renderer's ``MjrContext`` and with
    the context current (``mujoco.Renderer`` does the same): a renderer dropped without
    :meth:`DepthSegmentationRenderer.close` must not free them in the wrong order. Without the
    renderer's ``__del__``, a test run of seven fetches in one process (each controller's
    renderers dropped unclosed) made a later fetch's head camera see nothing."""

    def __del__(self) -> None:
        pass


class DepthSegmentationRenderer:
    """Renders ``(depth, geom ids)`` of a model's camera at a fixed size.

    Args:
        model: the model (its offscreen buffer bounds the size).
        width, height: image size in pixels.
        max_geom: capacity of the abstract scene.
    """

    def __init__(self, model: mujoco.MjModel, width: int, height: int, max_geom: int = 10000) -> None:
        max_w, max_h = model.vis.global_.offwidth, model.vis.global_.offheight
        if not (0 < width <= max_w and 0 < height <= max_h):
            raise ValueError(f"image size {width}x{height} must be within 1x1..{max_w}x{max_h}")
        self.model = model
        self.width, self.height = int(width), int(height)
        self._context = None
        before_context()  # a clear error, not a hang, in a process forked after its parent rendered
        self._gl = _OwnedGLContext(self.width, self.height)
        self._gl.make_current()
        self._scene = mujoco.MjvScene(model, maxgeom=max_geom)
        self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._context)
        self._context.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self._rect = mujoco.MjrRect(0, 0, self.width, self.height)
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._rgb = np.empty((self.height, self.width, 3), dtype=np.uint8)
        self._zbuffer = np.empty((self.height, self.width), dtype=np.float32)

    def close(self) -> None:
        """Free the MuJoCo render context, then the GL context (with it current)."""
        gl = getattr(self, "_gl", None)
        if gl is None:
            return
        if self._context is not None:
            gl.make_current()
            self._context.free()
            self._context = None
        gl.free()
        self._gl = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 - at interpreter exit EGL's display may already be gone
            pass

    def __enter__(self) -> DepthSegmentationRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def render(
        self, data: mujoco.MjData, camera_id: int, option: mujoco.MjvOption
    ) -> tuple[np.ndarray, np.ndarray]:
        """Depth (H, W) float32 metres and geom ids (H, W) int32 (-1: none) of camera ``camera_id``."""
        if self._context is None:
            raise RuntimeError("render called after close")
        if not 0 <= camera_id < self.model.ncam:
            raise ValueError(f"camera id {camera_id} is not in [0, {self.model.ncam})")
        self._gl.make_current()
        self._camera.fixedcamid = int(camera_id)
        scene = self._scene
        mujoco.mjv_updateScene(
            self.model, data, option, None, self._camera, mujoco.mjtCatBit.mjCAT_ALL.value, scene
        )
        flags = scene.flags.copy()
        scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = True
        scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = True
        try:
            mujoco.mjr_render(self._rect, scene, self._context)
            mujoco.mjr_readPixels(self._rgb, self._zbuffer, self._rect, self._context)
        finally:
            np.copyto(scene.flags, flags)
        return np.flipud(self._depth_m()), np.flipud(self._geom_ids())

    def _depth_m(self) -> np.ndarray:
        extent = self.model.stat.extent
        znear = np.float32(self.model.vis.map.znear * extent)
        zfar = np.float32(self.model.vis.map.zfar * extent)
        z = self._zbuffer.astype(np.float64)
        c = -(zfar + znear) / (zfar - znear)
        d = -(np.float32(2) * zfar * znear) / (zfar - znear)
        c = np.float32(-0.5) * c - np.float32(0.5)  # reversed-Z projection
        d = np.float32(-0.5) * d
        return (d / (z + c)).astype(np.float32)

    def _geom_ids(self) -> np.ndarray:
        rgb = self._rgb.astype(np.int64)
        segid = rgb[..., 0] + rgb[..., 1] * 256 + rgb[..., 2] * 65536  # 0: background
        scene = self._scene
        lookup = np.full(scene.ngeom + 2, -1, dtype=np.int32)
        for k in range(scene.ngeom):
            g = scene.geoms[k]
            if g.segid >= 0 and g.objtype == mujoco.mjtObj.mjOBJ_GEOM:
                lookup[g.segid + 1] = g.objid
        return lookup[np.minimum(segid, len(lookup) - 1)]
