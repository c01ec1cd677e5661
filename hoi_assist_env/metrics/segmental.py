"""Segmental and frame-wise scores, exactly as ``design/metrics.md`` defines them.

Sequences are integer label arrays, one label per frame; frames whose *true* label is -1
(ignore) are dropped from both sequences before scoring. A segment is a maximal run of equal
labels ``(label, start, end)``, ``end`` exclusive. Predicted frames labelled -1 ("no
prediction") form segments that never match a true segment.

F1@k follows the MS-TCN evaluation script: each predicted segment is matched to the true
segment of the same label with the largest IoU; it is a true positive if that IoU >= k and the
true segment is not already matched, otherwise a false positive; unmatched true segments are
false negatives. Two aggregations:

- ``average="pooled"``: tp, fp, fn summed over all sequences, then one F1 (MS-TCN);
- ``average="sequence"``: F1 per sequence, then the mean over sequences (2G-GCN's code).

Both return percentages in [0, 100]. F1 is 0 where precision and recall are both 0 or
undefined; a sequence with no true and no predicted segments (everything ignored) is skipped.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

IGNORE = -1


def segments_of(labels: np.ndarray) -> list[tuple[int, int, int]]:
    """Maximal runs ``(label, start, end)`` of ``labels`` (end exclusive)."""
    labels = np.asarray(labels)
    if labels.size == 0:
        return []
    change = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [labels.size]])
    return [(int(labels[s]), int(s), int(e)) for s, e in zip(starts, ends)]


def _drop_ignored(true: np.ndarray, pred: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    true, pred = np.asarray(true), np.asarray(pred)
    if true.shape != pred.shape:
        raise ValueError(f"true and predicted sequences differ in length: {true.shape} vs {pred.shape}")
    keep = true != IGNORE
    return true[keep], pred[keep]


def _counts(true: np.ndarray, pred: np.ndarray, overlap: float) -> tuple[int, int, int]:
    true_segs = segments_of(true)
    pred_segs = segments_of(pred)
    if not true_segs:
        return 0, len(pred_segs), 0
    t_label = np.array([s[0] for s in true_segs])
    t_start = np.array([s[1] for s in true_segs])
    t_end = np.array([s[2] for s in true_segs])
    used = np.zeros(len(true_segs), dtype=bool)
    tp = fp = 0
    for label, start, end in pred_segs:
        inter = np.minimum(end, t_end) - np.maximum(start, t_start)
        union = np.maximum(end, t_end) - np.minimum(start, t_start)
        iou = np.where(t_label == label, np.clip(inter, 0, None) / union, 0.0)
        j = int(np.argmax(iou))
        if iou[j] >= overlap and not used[j]:
            tp += 1
            used[j] = True
        else:
            fp += 1
    return tp, fp, len(true_segs) - int(used.sum())


def _f1(tp: int, fp: int, fn: int) -> float:
    precision = tp / (tp + fp) if tp + fp else 0.0
    recall = tp / (tp + fn) if tp + fn else 0.0
    return 2.0 * precision * recall / (precision + recall) if precision + recall else 0.0


def f1_at_k(
    true_seqs: Sequence[np.ndarray],
    pred_seqs: Sequence[np.ndarray],
    overlap: float,
    average: str = "pooled",
) -> float:
    """Segmental F1 at IoU threshold ``overlap`` (e.g. 0.1, 0.25, 0.5), in [0, 100]."""
    if average not in ("pooled", "sequence"):
        raise ValueError(f"average must be 'pooled' or 'sequence', got {average!r}")
    if not 0.0 < overlap <= 1.0:
        raise ValueError(f"overlap must be in (0, 1], got {overlap}")
    if len(true_seqs) != len(pred_seqs):
        raise ValueError(f"{len(true_seqs)} true sequences but {len(pred_seqs)} predicted ones")
    totals = np.zeros(3, dtype=np.int64)
    per_sequence = []
    for true, pred in zip(true_seqs, pred_seqs):
        true, pred = _drop_ignored(true, pred)
        if true.size == 0:
            continue
        counts = _counts(true, pred, overlap)
        totals += counts
        per_sequence.append(_f1(*counts))
    if average == "pooled":
        return 100.0 * _f1(*totals)
    return 100.0 * float(np.mean(per_sequence)) if per_sequence else 0.0


def _levenshtein(a: list[int], b: list[int]) -> int:
    previous = np.arange(len(b) + 1)
    for i, x in enumerate(a, start=1):
        current = np.empty_like(previous)
        current[0] = i
        for j, y in enumerate(b, start=1):
            current[j] = min(previous[j] + 1, current[j - 1] + 1, previous[j - 1] + (x != y))
        previous = current
    return int(previous[-1])


def edit_score(true_seqs: Sequence[np.ndarray], pred_seqs: Sequence[np.ndarray]) -> float:
    """Mean over sequences of ``(1 - Levenshtein(segment labels) / max(len P, len T)) * 100``."""
    scores = []
    for true, pred in zip(true_seqs, pred_seqs, strict=True):
        true, pred = _drop_ignored(true, pred)
        if true.size == 0:
            continue
        t = [s[0] for s in segments_of(true)]
        p = [s[0] for s in segments_of(pred)]
        scores.append((1.0 - _levenshtein(p, t) / max(len(p), len(t))) * 100.0)
    return float(np.mean(scores)) if scores else 0.0


def frame_accuracy(true_seqs: Sequence[np.ndarray], pred_seqs: Sequence[np.ndarray]) -> float:
    """Share of non-ignored frames labelled correctly, pooled over sequences, in [0, 100]."""
    correct = total = 0
    for true, pred in zip(true_seqs, pred_seqs, strict=True):
        true, pred = _drop_ignored(true, pred)
        correct += int(np.sum(true == pred))
        total += true.size
    return 100.0 * correct / total if total else 0.0


def confusion_matrix(true_seqs, pred_seqs, n_labels: int, normalise: bool = True) -> np.ndarray:
    """(n_labels, n_labels) counts of (true, predicted) frame labels; rows normalised to 1.

    Predicted -1 ("no prediction") frames count in no column, so a row may sum below 1.
    Rows of labels that never occur are zero.
    """
    counts = np.zeros((n_labels, n_labels), dtype=np.float64)
    for true, pred in zip(true_seqs, pred_seqs, strict=True):
        true, pred = _drop_ignored(true, pred)
        valid = (pred >= 0) & (pred < n_labels)
        np.add.at(counts, (true[valid], pred[valid]), 1.0)
    if not normalise:
        return counts
    totals = np.zeros(n_labels)
    for true, _ in zip(true_seqs, pred_seqs, strict=True):
        t = np.asarray(true)
        t = t[t != IGNORE]
        np.add.at(totals, t, 1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(totals[:, None] > 0, counts / np.maximum(totals[:, None], 1.0), 0.0)


def per_class_scores(true_seqs, pred_seqs, n_labels: int) -> dict[str, np.ndarray]:
    """Frame-wise precision, recall, F1 (each (n_labels,), in [0, 1]) and support per label."""
    counts = confusion_matrix(true_seqs, pred_seqs, n_labels, normalise=False)
    tp = np.diag(counts)
    predicted = counts.sum(axis=0)
    support = np.zeros(n_labels)
    for true in true_seqs:
        t = np.asarray(true)
        np.add.at(support, t[t != IGNORE], 1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        precision = np.where(predicted > 0, tp / predicted, 0.0)
        recall = np.where(support > 0, tp / support, 0.0)
        f1 = np.where(precision + recall > 0, 2 * precision * recall / (precision + recall), 0.0)
    return {"precision": precision, "recall": recall, "f1": f1, "support": support}
