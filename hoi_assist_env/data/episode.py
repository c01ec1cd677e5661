"""One recorded episode: the perception stream, the ground truth and the script, as arrays.

Shapes (T frames at 30 Hz, K = 11 skeleton joints, O = 9 vocabulary objects):

=================  ===========  =======  ==================================================
array              shape        dtype    meaning
=================  ===========  =======  ==================================================
time               (T,)         float32  seconds since the episode start
skeleton_3d        (T, K, 3)    float32  joints, torso frame (x right, y up, z away), m
skeleton_2d        (T, K, 2)    float32  joints, observer pixels (u right, v down)
object_boxes       (T, O, 4)    float32  x_min, y_min, x_max, y_max, pixels; NaN if unseen
object_positions   (T, O, 3)    float32  object centres, torso frame, m; NaN if unseen
object_visible     (T, O)       bool     detection flags
held               (T, 2)       int8     object index in the right / left hand, -1 empty
labels             (T,)         int16    ground-truth label id per frame
script             (S,)         int16    the planned segment labels (no waits)
object_appearance  (O, 17)      float32  appearance features of each object in the observer
                                         image at the start (perception.appearance); NaN
                                         rows for objects not in view
human_box          (T, 4)       float32  the human's box x_min, y_min, x_max, y_max, pixels;
                                         NaN when not in view; None in datasets written
                                         before it (optional: see OPTIONAL_ARRAY_SPECS)
visual_frames      (N,)         int32    frames whose entity crops were taken (every
                                         perception.crops.VISUAL_STRIDE-th); None unless
                                         recorded with ``visual``
visual_crops       (N, E, 16,   uint8    the human's and each object's crop of the observer
                   16, 3)                image at those frames (perception.crops), zeros for
                                         an entity not seen; None unless recorded
=================  ===========  =======  ==================================================
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from hoi_assist_env.metrics.segmental import segments_of
from hoi_assist_env.perception.crops import CROP_PX, N_ENTITIES
from hoi_assist_env.perception.frame import Frame, Truth
from hoi_assist_env.timing import FPS

#: name -> (dtype, trailing shape) of every per-episode array.
ARRAY_SPECS: dict[str, tuple[str, tuple[int, ...] | None]] = {
    "time": ("float32", ()),
    "skeleton_3d": ("float32", (11, 3)),
    "skeleton_2d": ("float32", (11, 2)),
    "object_boxes": ("float32", (9, 4)),
    "object_positions": ("float32", (9, 3)),
    "object_visible": ("bool", (9,)),
    "held": ("int8", (2,)),
    "labels": ("int16", ()),
}
#: per-episode arrays a dataset may lack (written by later versions), same form as ARRAY_SPECS.
OPTIONAL_ARRAY_SPECS: dict[str, tuple[str, tuple[int, ...]]] = {"human_box": ("float32", (4,))}
#: optional arrays of the frames crops were taken at (N of them, not T), recorded with ``visual``.
VISUAL_ARRAY_SPECS: dict[str, tuple[str, tuple[int, ...]]] = {
    "visual_frames": ("int32", ()),
    "visual_crops": ("uint8", (N_ENTITIES, CROP_PX, CROP_PX, 3)),
}


def segments(labels: np.ndarray) -> list[tuple[int, int, int]]:
    """Maximal runs of equal labels as ``(label, start, end)`` with ``end`` exclusive."""
    return segments_of(labels)


@dataclass
class Episode:
    """A recorded episode (see the module docstring for the arrays)."""

    subject_id: int
    index: int
    seed: int
    activity_set: str
    time: np.ndarray
    skeleton_3d: np.ndarray
    skeleton_2d: np.ndarray
    object_boxes: np.ndarray
    object_positions: np.ndarray
    object_visible: np.ndarray
    held: np.ndarray
    labels: np.ndarray
    script: np.ndarray
    object_appearance: np.ndarray
    human_box: np.ndarray | None = None
    visual_frames: np.ndarray | None = None
    visual_crops: np.ndarray | None = None

    @property
    def n_frames(self) -> int:
        return int(self.labels.shape[0])

    @property
    def duration_s(self) -> float:
        return self.n_frames / FPS

    def segments(self) -> list[tuple[int, int, int]]:
        """Ground-truth segments ``(label, start, end)``."""
        return segments(self.labels)

    def frames(self, with_truth: bool = False) -> Iterator[Frame]:
        """The episode as :class:`Frame` s; ``with_truth`` attaches the ground-truth label; the
        frames the entity crops were taken at carry them (``visual_crops``)."""
        sample = np.full(self.n_frames, -1, dtype=np.int64)
        if self.visual_frames is not None:
            sample[self.visual_frames] = np.arange(len(self.visual_frames))
        for t in range(self.n_frames):
            yield Frame(
                time=float(self.time[t]),
                skeleton_3d=self.skeleton_3d[t],
                skeleton_2d=self.skeleton_2d[t],
                object_boxes=self.object_boxes[t],
                object_positions=self.object_positions[t],
                object_visible=self.object_visible[t],
                held=self.held[t].astype(np.int64),
                truth=Truth(int(self.labels[t])) if with_truth else None,
                object_appearance=self.object_appearance,
                human_box=None if self.human_box is None else self.human_box[t],
                visual_crops=None if sample[t] < 0 else self.visual_crops[sample[t]],
            )

    def arrays(self) -> dict[str, np.ndarray]:
        """The per-episode arrays by name, with their on-disk dtypes."""
        out = {
            name: np.asarray(getattr(self, name)).astype(dtype) for name, (dtype, _) in ARRAY_SPECS.items()
        }
        out["script"] = np.asarray(self.script).astype("int16")
        out["object_appearance"] = np.asarray(self.object_appearance).astype("float32")
        for name, (dtype, _) in {**OPTIONAL_ARRAY_SPECS, **VISUAL_ARRAY_SPECS}.items():
            if getattr(self, name) is not None:
                out[name] = np.asarray(getattr(self, name)).astype(dtype)
        return out
