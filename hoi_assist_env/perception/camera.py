"""A pinhole model of a MuJoCo camera: world points to pixels.

MuJoCo cameras look along their -z axis with +y up and ``fovy`` the vertical field of view.
Pixels: u to the right, v down, origin at the image's top-left corner, in an image of
``width`` x ``height``. The model matches MuJoCo's renderer exactly (tested against depth).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class PinholeCamera:
    """Intrinsics and pose of one camera.

    Attributes:
        name: the camera's name in the model.
        width, height: image size, pixels.
        intrinsics: (3, 3) K matrix.
        position: (3,) optical centre, world frame, metres.
        rotation: (3, 3) camera axes (x right, y up, z backward) as columns, in world frame.
    """

    name: str
    width: int
    height: int
    intrinsics: np.ndarray
    position: np.ndarray
    rotation: np.ndarray

    @classmethod
    def from_world(cls, world, name: str, width: int = 640, height: int = 480) -> PinholeCamera:
        """The camera ``name`` of ``world`` at its current pose."""
        model, data = world.model, world.data
        cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
        if cam < 0:
            names = [model.camera(i).name for i in range(model.ncam)]
            raise ValueError(f"unknown camera {name!r}; valid cameras: {names}")
        f = 0.5 * height / np.tan(0.5 * np.deg2rad(model.cam_fovy[cam]))
        k = np.array([[f, 0.0, 0.5 * width], [0.0, f, 0.5 * height], [0.0, 0.0, 1.0]])
        return cls(name, width, height, k, data.cam_xpos[cam].copy(), data.cam_xmat[cam].reshape(3, 3).copy())

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (N, 2) and depth along the optical axis (N,) of world points (N, 3).

        Points behind the camera get depth <= 0 and pixels that must not be used.
        """
        local = (np.asarray(points, dtype=float) - self.position) @ self.rotation
        depth = -local[..., 2]
        safe = np.where(np.abs(depth) < 1e-9, 1e-9, depth)
        u = self.intrinsics[0, 0] * local[..., 0] / safe + self.intrinsics[0, 2]
        v = -self.intrinsics[1, 1] * local[..., 1] / safe + self.intrinsics[1, 2]
        return np.stack([u, v], axis=-1), depth

    def to_dict(self) -> dict:
        """JSON-ready description (for dataset metadata)."""
        return {
            "name": self.name,
            "width": self.width,
            "height": self.height,
            "intrinsics": self.intrinsics.tolist(),
            "position": self.position.tolist(),
            "rotation": self.rotation.tolist(),
            "convention": "pixels: u right, v down, origin top-left; camera axes as columns: x right, y up, z backward",
        }
