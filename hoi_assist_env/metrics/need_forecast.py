"""Scores of a need forecast: average precision, Brier score and need lead time.

Definitions (``design/metrics.md``, "Need forecasts"). ``tau[t, k]`` is the seconds from frame
``t`` to the next need of ``FETCHABLE_OBJECTS[k]`` (:func:`~hoi_assist_env.metrics.needs.need_targets`);
for horizon ``h`` the target is ``y = tau <= h``, and a frame whose remaining episode is shorter
than ``h`` with no need in it is censored (left out for that horizon: its truth is unknown).

- ``AP(k, h)``: average precision of the forecast ``p[t, k, h]`` against ``y`` over the evaluated
  frames, scikit-learn's step-wise definition ``sum_n (R_n - R_{n-1}) P_n`` over the distinct
  scores in decreasing order (ties form one step); NaN when no frame is positive.
- ``Brier(k, h)``: mean of ``(p - y)^2`` over the evaluated frames.
- need lead time: per need event -- object ``k`` needed from frame ``t_n`` after a period
  without it (a need at frame 0 has no such period and is not an event) -- ``(t_n - t_c) / fps``
  where ``t_c`` is the earliest frame of that period such that ``within[t, k] >= threshold`` on
  every frame of ``[t_c, t_n)``; 0 (missed) when frame ``t_n - 1`` is below the threshold.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hoi_assist_env.metrics.needs import LABEL_NEEDS
from hoi_assist_env.metrics.segmental import IGNORE
from hoi_assist_env.timing import FPS


def average_precision(scores: np.ndarray, targets: np.ndarray) -> float:
    """Step-wise average precision of ``scores`` (N,) against bool ``targets`` (N,); NaN without
    positives. Equal scores are one threshold (as scikit-learn's ``average_precision_score``)."""
    scores = np.asarray(scores, dtype=np.float64).ravel()
    targets = np.asarray(targets, dtype=bool).ravel()
    if scores.shape != targets.shape:
        raise ValueError(f"scores and targets differ in size: {scores.size} vs {targets.size}")
    positives = int(targets.sum())
    if positives == 0:
        return float("nan")
    order = np.argsort(-scores, kind="stable")
    s, y = scores[order], targets[order]
    last_of_tie = np.r_[np.flatnonzero(np.diff(s) != 0), s.size - 1]
    tp = np.cumsum(y)[last_of_tie]
    precision = tp / (last_of_tie + 1)
    recall = tp / positives
    return float(np.sum(np.diff(np.r_[0.0, recall]) * precision))


def evaluated_targets(tau: np.ndarray, horizon_s: float, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """``(y, evaluated)`` for one horizon: both (T, K) bool.

    ``tau``: (T, K) seconds to the next need (inf: none). ``y = tau <= horizon_s``; a frame is
    evaluated unless its remaining episode, ``(T - t) / fps`` seconds, is shorter than the
    horizon and shows no need (censored).
    """
    tau = np.asarray(tau, dtype=np.float64)
    remaining = (tau.shape[0] - np.arange(tau.shape[0])) / fps
    y = tau <= horizon_s
    return y, y | (remaining >= horizon_s)[:, None]


def need_forecast_scores(
    taus: Sequence[np.ndarray], probs: Sequence[np.ndarray], horizons_s: Sequence[float], fps: float = FPS
) -> dict[str, np.ndarray]:
    """AP, Brier score and counts per object and horizon, pooled over episodes.

    ``taus``: per episode (T, K) seconds to the next need; ``probs``: per episode the forecasts
    (T, K, H) for ``horizons_s`` (H,). Returns ``{"ap", "brier", "positives", "evaluated"}``,
    each (K, H) (``ap`` NaN where no frame is positive, ``brier`` NaN where none is evaluated).
    """
    if len(taus) != len(probs):
        raise ValueError(f"{len(taus)} target sequences for {len(probs)} forecast sequences")
    n_obj, n_h = (probs[0].shape[1], len(horizons_s)) if probs else (0, len(horizons_s))
    ap, brier = np.full((n_obj, n_h), np.nan), np.full((n_obj, n_h), np.nan)
    positives, evaluated = np.zeros((n_obj, n_h), np.int64), np.zeros((n_obj, n_h), np.int64)
    for j, h in enumerate(horizons_s):
        ys, ps, keeps = [], [], []
        for tau, p in zip(taus, probs, strict=True):
            if p.shape != (*tau.shape, n_h):
                raise ValueError(
                    f"forecast of shape {p.shape} for targets of shape {tau.shape}, {n_h} horizons"
                )
            y, keep = evaluated_targets(tau, h, fps)
            ys.append(y), ps.append(p[:, :, j]), keeps.append(keep)
        y, p, keep = np.concatenate(ys), np.concatenate(ps), np.concatenate(keeps)
        for k in range(n_obj):
            yk, pk = y[keep[:, k], k], p[keep[:, k], k]
            positives[k, j], evaluated[k, j] = int(yk.sum()), int(yk.size)
            ap[k, j] = average_precision(pk, yk)
            if yk.size:
                brier[k, j] = float(np.mean((pk - yk) ** 2))
    return {"ap": ap, "brier": brier, "positives": positives, "evaluated": evaluated}


def need_events(labels: np.ndarray) -> list[tuple[int, int, int]]:
    """``(k, t_n, period_start)`` per need event of ``labels`` (T,), in frame order per object:
    object ``k`` needed from frame ``t_n``, not needed on frames ``[period_start, t_n)``."""
    labels = np.asarray(labels)
    needs = np.zeros((labels.size, LABEL_NEEDS.shape[1]), dtype=bool)
    valid = labels != IGNORE
    needs[valid] = LABEL_NEEDS[labels[valid]]
    events = []
    for k in range(needs.shape[1]):
        col = needs[:, k]
        starts = np.flatnonzero(col[1:] & ~col[:-1]) + 1
        ends = np.flatnonzero(~col[1:] & col[:-1]) + 1  # first frame after each need
        for t_n in starts:
            before = ends[ends <= t_n]
            events.append((k, int(t_n), int(before[-1]) if before.size else 0))
    return events


def need_lead_times(labels: np.ndarray, within: np.ndarray, threshold: float, fps: float = FPS) -> np.ndarray:
    """Need lead time (s) of every need event of ``labels`` (T,), 0 for a missed one.

    ``within``: (T, K) forecast that each object is needed within the lead horizon
    (``need_within(obj, lead_s)`` per frame); ``threshold``: the commit threshold.
    """
    labels = np.asarray(labels)
    within = np.asarray(within, dtype=np.float64)
    if within.shape != (labels.size, LABEL_NEEDS.shape[1]):
        raise ValueError(f"within must be ({labels.size}, {LABEL_NEEDS.shape[1]}), got {within.shape}")
    if fps <= 0:
        raise ValueError(f"fps must be positive, got {fps}")
    leads = []
    for k, t_n, start in need_events(labels):
        below = np.flatnonzero(within[start:t_n, k] < threshold)
        t_c = start + (int(below[-1]) + 1 if below.size else 0)
        leads.append((t_n - t_c) / fps)
    return np.array(leads, dtype=float)


def interpolate_within(probs: np.ndarray, horizons_s: Sequence[float], seconds: float) -> np.ndarray:
    """``need_within`` for every frame and object: ``probs`` (T, K, H) interpolated linearly at
    ``seconds`` between the horizons (from 0 at 0 s; beyond the last horizon its value) -> (T, K)."""
    if not seconds >= 0:
        raise ValueError(f"seconds must be >= 0, got {seconds}")
    grid = np.array([0.0, *horizons_s])
    j = int(np.clip(np.searchsorted(grid, seconds, side="right") - 1, 0, grid.size - 2))
    padded = np.concatenate([np.zeros((*probs.shape[:2], 1)), probs], axis=2)
    w = min((seconds - grid[j]) / (grid[j + 1] - grid[j]), 1.0)
    return (1.0 - w) * padded[:, :, j] + w * padded[:, :, j + 1]
