"""Scores of a generated pose sequence against the recorded one it continues (motion generation).

The first paper evaluates its generated trajectories only by eye (its Fig. 7: "human motion
synthesis is highly non-deterministic and its plausibility is hard to evaluate in a quantitative
manner"); these are the three figures this benchmark reports beside the pictures:

- ``joint_errors``: per frame and joint, the distance between the generated and the recorded
  pose over the frames both have (aligned at the start, no warping);
- ``dtw_distance``: the dynamic-time-warping distance between the two pose sequences, the mean
  per-joint distance along the cheapest monotone alignment (so a right motion at a wrong pace
  scores well where ``joint_errors`` does not);
- ``labels_reached``: the share of the recorded segments' labels that the generated labels pass
  through in the same order (longest common subsequence of the two segment-label sequences).
"""

from __future__ import annotations

import numpy as np


def joint_errors(generated: np.ndarray, recorded: np.ndarray) -> np.ndarray:
    """(T, K) distance (m) between ``generated`` (T1, K, 3) and ``recorded`` (T2, K, 3) poses at
    each of the first T = min(T1, T2) frames, per joint; NaN where the recorded joint is missing."""
    generated, recorded = np.asarray(generated, dtype=float), np.asarray(recorded, dtype=float)
    if generated.ndim != 3 or recorded.ndim != 3 or generated.shape[1:] != recorded.shape[1:]:
        raise ValueError(f"poses must be (T, K, 3) of one K, got {generated.shape} and {recorded.shape}")
    n = min(len(generated), len(recorded))
    return np.linalg.norm(generated[:n] - recorded[:n], axis=2)


def dtw_distance(generated: np.ndarray, recorded: np.ndarray) -> float:
    """Dynamic-time-warping distance (m) between (N, K, 3) and (M, K, 3) pose sequences.

    The local cost of frames i, j is the mean over joints of their distance (joints missing in
    either frame left out; a frame with none costs the sequence's mean cost); the result is the
    cost of the cheapest monotone path from (0, 0) to (N-1, M-1) (steps (1, 0), (0, 1), (1, 1))
    divided by its number of steps. Both sequences must have at least one frame.
    """
    a, b = np.asarray(generated, dtype=float), np.asarray(recorded, dtype=float)
    if a.ndim != 3 or b.ndim != 3 or a.shape[1:] != b.shape[1:] or len(a) == 0 or len(b) == 0:
        raise ValueError(f"poses must be non-empty (T, K, 3) of one K, got {a.shape} and {b.shape}")
    cost = np.nanmean(np.linalg.norm(a[:, None] - b[None], axis=3), axis=2)  # (N, M)
    cost = np.where(np.isfinite(cost), cost, np.nanmean(cost))
    n, m = cost.shape
    # Cheapest path cost and its number of steps to each cell, filled one anti-diagonal
    # (i + j = d) at a time: a cell's predecessors lie on the two diagonals before it.
    total = np.full((n + 1, m + 1), np.inf)  # padded: row 0 and column 0 are "before the start"
    steps = np.zeros((n + 1, m + 1))
    total[0, 0] = 0.0
    for d in range(2, n + m + 1):
        i = np.arange(max(1, d - m), min(n, d - 1) + 1)
        j = d - i
        candidates = np.stack([total[i - 1, j - 1], total[i - 1, j], total[i, j - 1]])
        counts = np.stack([steps[i - 1, j - 1], steps[i - 1, j], steps[i, j - 1]])
        pick = np.argmin(candidates, axis=0)  # ties: the diagonal step first
        cols = np.arange(len(i))
        total[i, j] = candidates[pick, cols] + cost[i - 1, j - 1]
        steps[i, j] = counts[pick, cols] + 1
    return float(total[n, m] / steps[n, m])


def segment_labels(frame_labels: np.ndarray) -> list[int]:
    """The label of each run of equal frame labels, in order (-1, no label, left out)."""
    labels = [int(v) for v in np.asarray(frame_labels).reshape(-1)]
    runs = [v for i, v in enumerate(labels) if i == 0 or v != labels[i - 1]]
    return [v for v in runs if v >= 0]


def labels_reached(generated_labels: list[int], recorded_labels: list[int]) -> float:
    """Share of ``recorded_labels`` (segment labels, in order) that ``generated_labels`` pass
    through in the same order: their longest common subsequence over ``len(recorded_labels)``
    (NaN when nothing was recorded)."""
    g, r = list(generated_labels), list(recorded_labels)
    if not r:
        return float("nan")
    lcs = np.zeros((len(g) + 1, len(r) + 1), dtype=int)
    for i, x in enumerate(g, 1):
        for j, y in enumerate(r, 1):
            lcs[i, j] = lcs[i - 1, j - 1] + 1 if x == y else max(lcs[i - 1, j], lcs[i, j - 1])
    return float(lcs[-1, -1] / len(r))
