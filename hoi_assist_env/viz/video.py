"""Write frames to an mp4 (H.264 via imageio-ffmpeg) or, for a single picture, a PNG."""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import numpy as np

from hoi_assist_env.timing import FPS


class VideoWriter:
    """Streams (H, W, 3) uint8 frames to ``path`` at ``fps`` frames per second.

    The parent folder is created; an existing file at ``path`` is replaced only once the
    first frame is written, never at construction.
    """

    def __init__(self, path: str | Path, fps: float = FPS) -> None:
        self.path = Path(path)
        if self.path.suffix.lower() != ".mp4":
            raise ValueError(f"video path must end in .mp4, got {str(path)!r}")
        self.fps = fps
        self._writer = None
        self.frames = 0

    def append(self, frame: np.ndarray) -> None:
        if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
            raise ValueError(f"frames must be (H, W, 3) uint8, got {frame.shape} {frame.dtype}")
        if self._writer is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._writer = imageio.get_writer(
                self.path, fps=self.fps, codec="libx264", quality=7, macro_block_size=8, pixelformat="yuv420p"
            )
        self._writer.append_data(frame)
        self.frames += 1

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_png(path: str | Path, image: np.ndarray) -> Path:
    """Write an (H, W, 3) uint8 or (H, W) image to ``path`` (must end in .png)."""
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise ValueError(f"image path must end in .png, got {str(path)!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    imageio.imwrite(path, image)
    return path


class CaptionedEpisodeVideo:
    """Renders an episode from the observer camera with the true tuple drawn on every frame.

    Use as the ``on_frame(world, label)`` callback of
    :func:`hoi_assist_env.data.record.record_episode`; call :meth:`close` at the end.
    """

    def __init__(self, path: str | Path, subject_id: int, width: int = 640, height: int = 480) -> None:
        self.writer = VideoWriter(path)
        self.subject_id = subject_id
        self.size = (width, height)
        self._renderer = None

    def __call__(self, world, label: int) -> None:
        from hoi_assist_env.viz.overlay import caption
        from hoi_assist_env.viz.render import SceneRenderer
        from hoi_assist_env.vocabulary import label_name

        if self._renderer is None:
            self._renderer = SceneRenderer(world, *self.size)
        frame = self._renderer.rgb("observer")
        lines = [f"subject {self.subject_id}   t = {world.data.time:6.2f} s", f"truth: {label_name(label)}"]
        self.writer.append(caption(frame, lines))

    def close(self) -> None:
        self.writer.close()
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
