"""Skeleton drawings of pose trajectories (front and side views), for generated motion."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

#: Bones between SKELETON_SITES indices (head, neck, torso, shoulder/elbow/hand l, r, hips).
BONES = ((0, 1), (1, 2), (1, 3), (3, 4), (4, 5), (1, 6), (6, 7), (7, 8), (2, 9), (2, 10), (9, 10))


def skeleton_frames(
    poses: np.ndarray, titles: list[str], size: tuple[int, int] = (640, 360)
) -> list[np.ndarray]:
    """(H, W, 3) uint8 images of poses (T, 11, 3) in the torso frame: front (x, y) and side (z, y)."""
    poses = np.asarray(poses)
    lo, hi = poses.reshape(-1, 3).min(axis=0) - 0.05, poses.reshape(-1, 3).max(axis=0) + 0.05
    fig, axes = plt.subplots(1, 2, figsize=(size[0] / 100, size[1] / 100), dpi=100)
    images = []
    for pose, title in zip(poses, titles):
        for ax, (u, name) in zip(axes, ((0, "front (x right)"), (2, "side (z away)"))):
            ax.clear()
            for a, b in BONES:
                ax.plot(
                    [pose[a, u], pose[b, u]], [pose[a, 1], pose[b, 1]], "-o", color="#4c72b0", markersize=3
                )
            ax.set_xlim(lo[u], hi[u])
            ax.set_ylim(lo[1], hi[1])
            ax.set_aspect("equal")
            ax.set_title(name, fontsize=8)
        fig.suptitle(title, fontsize=9)
        fig.canvas.draw()
        images.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
    plt.close(fig)
    return images
