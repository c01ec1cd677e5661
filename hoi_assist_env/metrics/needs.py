"""Need targets: per frame and fetchable object, the seconds until the object is next needed.

Definition (``design/metrics.md``, "Need forecasts"): for frame ``t`` and fetchable object ``o``,
``tau(t, o)`` is the time from ``t`` to the start of the next segment that needs ``o`` within
reach (:func:`~hoi_assist_env.vocabulary.required_in_reach`), ``inf`` when none follows. A
segment starting at frame ``t`` itself gives 0; one that started before ``t`` is not "next".
"""

from __future__ import annotations

import numpy as np

from hoi_assist_env.metrics.segmental import IGNORE, segments_of
from hoi_assist_env.timing import FPS
from hoi_assist_env.vocabulary import FETCHABLE_OBJECTS, LABELS, required_in_reach

#: ``LABEL_NEEDS[label, k]``: whether label id ``label`` needs ``FETCHABLE_OBJECTS[k]`` within reach,
#: (len(LABELS), len(FETCHABLE_OBJECTS)) bool: the need rule (``required_in_reach``) as a table.
LABEL_NEEDS = np.array(
    [[obj in required_in_reach(label) for obj in FETCHABLE_OBJECTS] for label in range(len(LABELS))],
    dtype=bool,
)


def need_targets(labels: np.ndarray, fps: float = FPS) -> np.ndarray:
    """(T, len(FETCHABLE_OBJECTS)) float64 seconds until each object's next need (inf: never).

    ``labels``: (T,) label ids per frame (``IGNORE`` frames need nothing). Columns follow
    :data:`~hoi_assist_env.vocabulary.FETCHABLE_OBJECTS`.
    """
    labels = np.asarray(labels)
    if labels.ndim != 1:
        raise ValueError(f"labels must be one-dimensional (T,), got shape {labels.shape}")
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    bad = (labels != IGNORE) & ((labels < 0) | (labels >= len(LABELS)))
    if bad.any():
        raise ValueError(f"labels hold ids outside 0..{len(LABELS) - 1} (and -1 for ignored frames)")
    frames = np.arange(labels.size)
    out = np.full((labels.size, len(FETCHABLE_OBJECTS)), np.inf)
    segs = [(label, start) for label, start, _ in segments_of(labels) if label != IGNORE]
    starts = np.array([start for _, start in segs], dtype=np.int64)
    needs = (
        LABEL_NEEDS[np.array([label for label, _ in segs], dtype=np.int64)]
        if segs
        else np.zeros((0, len(FETCHABLE_OBJECTS)), bool)
    )
    for k in range(len(FETCHABLE_OBJECTS)):
        need_starts = starts[needs[:, k]]
        if not need_starts.size:
            continue
        nxt = np.searchsorted(need_starts, frames, side="left")
        has = nxt < need_starts.size
        out[has, k] = (need_starts[nxt[has]] - frames[has]) / fps
    return out


def first_need_times(labels: np.ndarray, fps: float = FPS) -> np.ndarray:
    """(len(FETCHABLE_OBJECTS),) seconds from the first frame to each object's first need (inf: never)."""
    labels = np.asarray(labels)
    if labels.size == 0:
        return np.full(len(FETCHABLE_OBJECTS), np.inf)
    return need_targets(labels, fps)[0]
