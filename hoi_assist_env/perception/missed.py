"""Non-finite perception values read as missed detections, so that one bad frame never poisons
a predictor's state (a NaN skeleton frame used to make the recogniser answer ``idle`` for the rest
of the episode).

- a skeleton joint (3D or 2D) that is not finite is a joint not detected in this frame: it keeps
  its last finite position in the episode (the torso origin, zeros, before any);
- an object whose box or position is not finite, or whose flag is not a plain yes, is not seen in
  this frame: ``visible`` False, NaN box and position (the stream's own "not seen");
- ``held`` entries outside the vocabulary's object indices are an empty hand (-1);
- a non-finite appearance row is "not seen" already (NaN rows) and stays as it is;
- a human box with any non-finite value is not seen: all NaN.

A frame whose clock is not finite is refused: the time is what blind predictors read.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from hoi_assist_env.perception.frame import Frame


class MissedDetections:
    """Per-episode cleaner of frames (see the module docstring); :meth:`reset` between episodes."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._joints_3d: np.ndarray | None = None
        self._joints_2d: np.ndarray | None = None
        self._time = -np.inf

    def __call__(self, frame: Frame) -> Frame:
        """``frame`` itself when every value is finite and in range, else a cleaned copy."""
        if not np.isfinite(frame.time):
            raise ValueError(f"a frame's time must be a finite number of seconds, got {frame.time}")
        if frame.time < self._time:  # a new episode started without a reset
            self.reset()
        self._time = float(frame.time)
        s3, s2 = np.asarray(frame.skeleton_3d), np.asarray(frame.skeleton_2d)
        boxes, positions = np.asarray(frame.object_boxes), np.asarray(frame.object_positions)
        visible, held = np.asarray(frame.object_visible), np.asarray(frame.held)
        seen = visible.astype(bool) & np.isfinite(boxes).all(axis=1) & np.isfinite(positions).all(axis=1)
        n_objects = visible.shape[0]
        held_ok = (held >= -1) & (held < n_objects)
        bad_3d, bad_2d = ~np.isfinite(s3), ~np.isfinite(s2)
        box = frame.human_box
        box_bad = box is not None and not np.isfinite(box).all() and not np.isnan(box).all()
        clean = (
            not bad_3d.any()
            and not bad_2d.any()
            and np.array_equal(seen, visible)
            and held_ok.all()
            and not box_bad
        )
        self._joints_3d = _held(s3, bad_3d, self._joints_3d)
        self._joints_2d = _held(s2, bad_2d, self._joints_2d)
        if clean:
            return frame
        return replace(
            frame,
            skeleton_3d=self._joints_3d.copy(),
            skeleton_2d=self._joints_2d.copy(),
            object_boxes=np.where(seen[:, None], boxes, np.nan),
            object_positions=np.where(seen[:, None], positions, np.nan),
            object_visible=seen,
            held=np.where(held_ok, held, -1),
            human_box=np.full(4, np.nan, dtype=np.float32) if box_bad else box,
        )


def _held(values: np.ndarray, bad: np.ndarray, last: np.ndarray | None) -> np.ndarray:
    """``values`` with the ``bad`` entries from ``last`` (zeros before any finite value)."""
    if not bad.any():
        return np.array(values, dtype=np.float64)
    previous = np.zeros(values.shape) if last is None else last
    return np.where(bad, previous, values).astype(np.float64)
