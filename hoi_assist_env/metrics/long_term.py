"""Long-term anticipation (Abu Farha et al., CVPR 2018): observe the first ``alpha`` of an
episode, predict the labels of the next ``beta`` of it, score the mean over classes of the
frame accuracy in that window (``design/metrics.md``).

Per class ``c`` the accuracy is the share of the window's frames of true class ``c`` that were
predicted ``c``; the mean is over the classes present. Counts are pooled over the test episodes
before the mean (:func:`class_counts` per window, summed; :func:`mean_over_classes` of the sums).
"""

from __future__ import annotations

import numpy as np

from hoi_assist_env.metrics.segmental import IGNORE

#: Observed and predicted shares of an episode, the protocol's grid.
OBSERVED = (0.2, 0.3)
PREDICTED = (0.1, 0.2, 0.3, 0.5)


def windows(n_frames: int, observed: float, predicted: float) -> tuple[int, int]:
    """``(start, stop)`` frames of the predicted window of an ``n_frames`` episode: from the end
    of the observed ``observed`` share, ``predicted`` of the episode long (cut at its end)."""
    if not (0.0 < observed < 1.0 and predicted > 0.0):
        raise ValueError(f"need 0 < observed < 1 and predicted > 0, got {observed}, {predicted}")
    start = int(round(observed * n_frames))
    return start, min(n_frames, start + int(round(predicted * n_frames)))


def class_counts(true: np.ndarray, predicted: np.ndarray, n_labels: int) -> np.ndarray:
    """(2, n_labels) int64: per true class, frames predicted right and frames in all (``-1``
    true frames left out)."""
    true, predicted = np.asarray(true), np.asarray(predicted)
    if true.shape != predicted.shape:
        raise ValueError(f"sequences differ in length: {true.shape} vs {predicted.shape}")
    keep = true != IGNORE
    t, p = true[keep].astype(np.int64), predicted[keep]
    return np.stack([np.bincount(t[p == t], minlength=n_labels), np.bincount(t, minlength=n_labels)])


def mean_over_classes(counts: np.ndarray) -> float:
    """Mean over the classes present of their frame accuracy, percent (NaN: no frame)."""
    right, total = np.asarray(counts)
    present = total > 0
    if not present.any():
        return float("nan")
    return float(100.0 * np.mean(right[present] / total[present]))
