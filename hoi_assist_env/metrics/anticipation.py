"""Anticipation: lead time per segment boundary, its summary, and the false-commit rate.

Definitions (``design/metrics.md``): for each true boundary at frame ``b`` -- the start of
segment n+1, whose label is ``L`` -- the *lead time* is ``(b - c) / fps`` where ``c`` is the
earliest frame such that the predicted next tuple equals ``L`` at every frame in ``[c, b)``.
When the prediction at frame ``b - 1`` is not ``L`` the boundary is *missed*: lead time 0,
counted in the miss rate. Conventions here: the summary's median and mean include missed
boundaries as 0 s; boundaries into or out of ignored (-1) frames are skipped.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from hoi_assist_env.metrics.segmental import IGNORE, segments_of
from hoi_assist_env.timing import FPS


def next_segment_labels(true_seq: np.ndarray) -> np.ndarray:
    """Per frame, the label of the segment after the current one; -1 in the last segment.

    This is the prediction target: the second paper's labels shifted one segment ahead.
    """
    true_seq = np.asarray(true_seq)
    out = np.full(true_seq.shape, IGNORE, dtype=np.int64)
    segs = segments_of(true_seq)
    for (_, start, end), (label, _, _) in zip(segs[:-1], segs[1:]):
        out[start:end] = label
    return out


def lead_times(true_seq: np.ndarray, predicted_next_seq: np.ndarray, fps: float = FPS) -> np.ndarray:
    """Lead time (s) of every boundary of ``true_seq``, in order; 0 for missed boundaries."""
    true_seq = np.asarray(true_seq)
    pred = np.asarray(predicted_next_seq)
    if true_seq.shape != pred.shape:
        raise ValueError(f"sequences differ in length: {true_seq.shape} vs {pred.shape}")
    if fps <= 0:
        raise ValueError(f"fps must be positive, got {fps}")
    leads = []
    segs = segments_of(true_seq)
    for (prev_label, _, _), (label, boundary, _) in zip(segs[:-1], segs[1:]):
        if label == IGNORE or prev_label == IGNORE:
            continue
        run = 0
        while boundary - run - 1 >= 0 and pred[boundary - run - 1] == label:
            run += 1
        leads.append(run / fps)
    return np.array(leads, dtype=float)


@dataclass(frozen=True)
class LeadTimeSummary:
    """Summary of lead times over boundaries, with bootstrap 95% intervals ``[lo, hi]``."""

    boundaries: int
    median_s: float
    median_ci: tuple[float, float]
    mean_s: float
    mean_ci: tuple[float, float]
    miss_rate: float
    miss_rate_ci: tuple[float, float]
    share_ge_0_5s: float
    share_ge_1_0s: float

    def as_dict(self) -> dict:
        return asdict(self)


def summarise_lead_times(leads: np.ndarray, n_boot: int = 1000, seed: int = 0) -> LeadTimeSummary:
    """Median, mean, miss rate and shares >= 0.5 s and >= 1.0 s of ``leads`` (s).

    Intervals: percentile bootstrap over boundaries, ``n_boot`` resamples, seeded.
    """
    leads = np.asarray(leads, dtype=float)
    if leads.size == 0:
        nan = float("nan")
        return LeadTimeSummary(0, nan, (nan, nan), nan, (nan, nan), nan, (nan, nan), nan, nan)
    rng = np.random.default_rng(seed)
    samples = leads[rng.integers(0, leads.size, size=(n_boot, leads.size))]

    def ci(values: np.ndarray) -> tuple[float, float]:
        lo, hi = np.percentile(values, [2.5, 97.5])
        return float(lo), float(hi)

    return LeadTimeSummary(
        boundaries=int(leads.size),
        median_s=float(np.median(leads)),
        median_ci=ci(np.median(samples, axis=1)),
        mean_s=float(leads.mean()),
        mean_ci=ci(samples.mean(axis=1)),
        miss_rate=float(np.mean(leads == 0.0)),
        miss_rate_ci=ci(np.mean(samples == 0.0, axis=1)),
        share_ge_0_5s=float(np.mean(leads >= 0.5)),
        share_ge_1_0s=float(np.mean(leads >= 1.0)),
    )


def false_commit_rate(
    true_next_seqs: Sequence[np.ndarray],
    pred_next_seqs: Sequence[np.ndarray],
    confidences: Sequence[np.ndarray],
    threshold: float,
) -> float:
    """Share of frames whose predicted next tuple is wrong with confidence above ``threshold``.

    Frames whose true next tuple is -1 (last segment) are left out; a -1 prediction ("no
    prediction") is never a commit.
    """
    wrong = total = 0
    for true, pred, conf in zip(true_next_seqs, pred_next_seqs, confidences, strict=True):
        true, pred, conf = np.asarray(true), np.asarray(pred), np.asarray(conf)
        keep = true != IGNORE
        committed = (conf > threshold) & (pred != IGNORE)
        wrong += int(np.sum(keep & committed & (pred != true)))
        total += int(keep.sum())
    return wrong / total if total else 0.0
