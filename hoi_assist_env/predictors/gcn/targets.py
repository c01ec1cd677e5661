"""Training targets: labels split into ``<action, object>`` and shifted one segment ahead.

A label id is an ``(action, object)`` tuple (``vocabulary.LABELS``); the network has one output
branch for the action (``vocabulary.ACTIONS``) and one for the object (``vocabulary.OBJECTS``
plus a last class, ``none``, for labels without an object), as the second paper's Eqs. 4-5.

Detection targets are the frame's own tuple. Prediction targets are the *next segment's* tuple
(the paper's label shift, Fig. 3): every frame of segment n carries the labels of segment n + 1;
the frames of the last segment have no target and are masked (-1), as are ignored (-1) frames.
The horizon target is the time until the next segment starts, in seconds (NaN where masked).
The need targets generalise the shift from the next segment to each fetchable object's next
need: per horizon, whether it comes within that many seconds (:func:`need_targets_of`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hoi_assist_env.metrics.need_forecast import evaluated_targets
from hoi_assist_env.metrics.needs import need_targets
from hoi_assist_env.metrics.segmental import IGNORE, segments_of
from hoi_assist_env.predictors.base import NEED_HORIZONS_S
from hoi_assist_env.timing import FPS
from hoi_assist_env.vocabulary import ACTIONS, LABELS, OBJECTS

N_ACTIONS = len(ACTIONS)
#: object classes: the vocabulary's objects, then ``none``
N_OBJECT_CLASSES = len(OBJECTS) + 1
NO_OBJECT = len(OBJECTS)

#: (N_LABELS,) action index and object class of every label id.
ACTION_OF_LABEL = np.array([ACTIONS.index(a) for a, _ in LABELS], dtype=np.int64)
OBJECT_OF_LABEL = np.array([NO_OBJECT if o is None else OBJECTS.index(o) for _, o in LABELS], dtype=np.int64)


def split_labels(labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(action, object class) index arrays of label ids; -1 stays -1 in both."""
    labels = np.asarray(labels, dtype=np.int64)
    valid = labels >= 0
    safe = np.where(valid, labels, 0)
    return (
        np.where(valid, ACTION_OF_LABEL[safe], IGNORE),
        np.where(valid, OBJECT_OF_LABEL[safe], IGNORE),
    )


def next_segment_targets(labels: np.ndarray, fps: float = FPS) -> tuple[np.ndarray, np.ndarray]:
    """Per frame: the next segment's label id (-1 in the last segment) and seconds until it starts.

    Returns ``(next_labels, horizon_s)``, both (T,); ``horizon_s`` is NaN where the label is -1.
    A segment of ignored (-1) frames is neither a target nor given one.
    """
    labels = np.asarray(labels, dtype=np.int64)
    nxt = np.full(labels.shape, IGNORE, dtype=np.int64)
    horizon = np.full(labels.shape, np.nan)
    segs = segments_of(labels)
    for (label, start, end), (following, _, _) in zip(segs[:-1], segs[1:]):
        if label == IGNORE or following == IGNORE:
            continue
        nxt[start:end] = following
        horizon[start:end] = (end - np.arange(start, end)) / fps
    return nxt, horizon


@dataclass(frozen=True)
class Targets:
    """Every per-frame target of one episode, (T,) each; -1 (or NaN) where masked."""

    current_action: np.ndarray
    current_object: np.ndarray
    next_action: np.ndarray
    next_object: np.ndarray
    horizon_s: np.ndarray

    @classmethod
    def from_labels(cls, labels: np.ndarray, fps: float = FPS) -> Targets:
        ca, co = split_labels(labels)
        nxt, horizon = next_segment_targets(labels, fps)
        na, no = split_labels(nxt)
        return cls(ca, co, na, no, horizon)


def need_targets_of(labels: np.ndarray, fps: float = FPS) -> np.ndarray:
    """(T, K, J) float32 need-head targets: 1 where the object is needed within the horizon
    (:data:`~hoi_assist_env.predictors.base.NEED_HORIZONS_S`), 0 where not, NaN where censored
    (the episode ends sooner without a need: ``metrics.need_forecast.evaluated_targets``)."""
    tau = need_targets(labels, fps)
    out = np.full((*tau.shape, len(NEED_HORIZONS_S)), np.nan, dtype=np.float32)
    for j, h in enumerate(NEED_HORIZONS_S):
        y, evaluated = evaluated_targets(tau, h, fps)
        out[:, :, j] = np.where(evaluated, y, np.nan)
    return out
