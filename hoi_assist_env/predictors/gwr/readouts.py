"""The ``gwr`` predictor's read-outs of the next segment from GWR_a's best unit.

Each returns ``(label, steps, confidence)``: the predicted next label (-1: none), the chain steps
to it (one step lasts the mean best-unit run, ``dwell`` frames) and its share of the read-out's
mass. ``current`` is the recognised label, which the next one must differ from.

- :func:`next_along_chain` (``"strongest"``, the paper's rule): the strongest outgoing temporal
  link, self-links skipped, until a unit whose Eq. 6 label differs;
- :func:`beam_table` / :func:`next_from_table` (``"beam"``): the same over the ``branches``
  strongest links per unit with a beam of paths, precomputed per unit;
- :func:`next_label_links` / :func:`next_from_links` (``"next_links"``): Eq. 5's label links
  learned for the label of the *next* segment (one pass over the training segments, after
  training, activity-weighted, normalised like Eq. 6's by inverse label frequency and inverse
  activation count); the time to the next segment is the unit's mean over the training frames it
  won. The ``gwr`` predictor's default.

Why the default is not the chain: units are shared between a pick-up and the put-down at the
end of the use that follows it (same poses, same object in the hand) and Eq. 6's inverse class
frequency labels those units with the rarer pick-up label, so from inside "drink mug" the chain
reaches a "pick_up mug" unit first and predicts the segment that came *before*; a first-order
chain over shared units cannot see which way it runs. The next-segment label links learn what
followed each unit in training instead.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hoi_assist_env.metrics import next_segment_labels, segments_of
from hoi_assist_env.predictors.base import NO_PREDICTION
from hoi_assist_env.predictors.gwr.associative import AssociativeGWR
from hoi_assist_env.vocabulary import LABELS

N_LABELS = len(LABELS)


def frames_to_boundary(labels: np.ndarray) -> np.ndarray:
    """(T,) frames from each frame to the end of its segment (1 on a segment's last frame)."""
    out = np.zeros(len(labels))
    for _, start, end in segments_of(np.asarray(labels)):
        out[start:end] = np.arange(end - start, 0, -1)
    return out


def next_label_links(
    net: AssociativeGWR, sequences: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]]
) -> tuple[np.ndarray, np.ndarray, float]:
    """The ``next_links`` read-out's tables from the training ``sequences`` (frames (T',),
    segments (T', dim), the episode's labels (T,)) on the trained ``net``.

    Returns ``next_links`` (size, labels): Eq. 5's label links for the label of the *next*
    segment, normalised as Eq. 6's are (by the inverse frequency of that label and the inverse
    activation count of the unit); ``frames_to_next`` (size,): each unit's mean frames to the end
    of its segment over the training frames it won; ``dwell``: the mean length (frames) of
    best-unit runs.
    """
    n = net.size
    runs = []
    next_links, next_counts = np.zeros((n, N_LABELS)), np.zeros(N_LABELS)
    to_boundary, wins = np.zeros(n), np.zeros(n)
    for frames, data, labels in sequences:
        if not len(frames):
            continue
        units = net.best_batch(data)
        changes = np.flatnonzero(np.diff(units)) + 1
        runs.append(np.diff(np.concatenate([[0], changes, [len(units)]])))
        diff = data - net.weights[units]
        activity = np.exp(-np.sqrt((diff * diff) @ net.feature_weights))
        nxt, remaining = next_segment_labels(labels)[frames], frames_to_boundary(labels)[frames]
        has = nxt >= 0
        np.add.at(next_links, (units[has], nxt[has]), net.gamma * activity[has])
        np.add.at(next_counts, nxt[has], 1.0)
        np.add.at(to_boundary, units, remaining)
        np.add.at(wins, units, 1.0)
    dwell = float(np.mean(np.concatenate(runs))) if runs else 1.0
    per_win = np.where(wins > 0, wins, 1.0)
    links = next_links / np.where(next_counts > 0, next_counts, 1.0)[None, :] / per_win[:, None]
    return links, to_boundary / per_win, dwell


def _strongest_other(weights: np.ndarray, current: int) -> tuple[int, float]:
    """The label of ``weights`` (labels,) with the most weight other than ``current``, and its
    share of that weight; (-1, 0.0) when no other label has any."""
    row = weights.copy()
    if current >= 0:
        row[current] = 0.0
    total = row.sum()
    if total <= 0:
        return NO_PREDICTION, 0.0
    label = int(np.argmax(row))
    return label, float(row[label] / total)


def next_from_links(
    next_links: np.ndarray, frames_to_next: np.ndarray, dwell: float, unit: int, current: int
) -> tuple[int, int, float]:
    """(label, steps, confidence) from the next-segment label links of ``unit``."""
    label, share = _strongest_other(next_links[unit], current)
    if label < 0:
        return NO_PREDICTION, 0, 0.0
    return label, int(round(frames_to_next[unit] / dwell)), share


def beam_table(
    net: AssociativeGWR, depth: int = 40, beam: int = 8, branches: int = 3
) -> tuple[np.ndarray, np.ndarray]:
    """Per unit (size, labels): probability mass and mass-weighted steps of each *next* label.

    A beam search over the temporal links (``branches`` strongest links per unit, the ``beam``
    most probable partial paths, up to ``depth`` steps; link probabilities are the normalised
    outgoing weights, self-links skipped) stops a path at the first unit whose label differs
    from the start unit's and adds the path's probability to that label.
    """
    n = net.size
    labels = np.array([net.label_of(u) if net.alive[u] else -1 for u in range(n)])
    temporal = net.temporal[:n, :n].copy()
    np.fill_diagonal(temporal, 0.0)
    temporal[:, ~net.alive[:n]] = 0.0
    totals = temporal.sum(axis=1)
    next_mass = np.zeros((n, N_LABELS))
    next_steps = np.zeros((n, N_LABELS))
    for unit in np.flatnonzero(net.alive[:n]):
        start = labels[unit]
        paths = [(int(unit), 1.0)]
        for step in range(1, depth + 1):
            grown = []
            for node, prob in paths:
                if totals[node] <= 0:
                    continue
                row = temporal[node]
                top = np.argpartition(row, -branches)[-branches:] if n > branches else np.arange(n)
                for t in top:
                    if row[t] <= 0:
                        continue
                    p = prob * row[t] / totals[node]
                    if labels[t] >= 0 and labels[t] != start:
                        next_mass[unit, labels[t]] += p
                        next_steps[unit, labels[t]] += p * step
                    else:
                        grown.append((int(t), p))
            if not grown:
                break
            grown.sort(key=lambda item: -item[1])
            paths = grown[:beam]
    return next_mass, next_steps


def next_from_table(table: tuple[np.ndarray, np.ndarray], unit: int, current: int) -> tuple[int, int, float]:
    """(label, steps, confidence) from the precomputed next-label mass of ``unit``
    (:func:`beam_table`)."""
    mass, steps = table
    label, share = _strongest_other(mass[unit], current)
    if label < 0:
        return NO_PREDICTION, 0, 0.0
    return label, int(round(steps[unit, label] / mass[unit, label])), share


def next_along_chain(net: AssociativeGWR, unit: int, current: int, max_chain: int) -> tuple[int, int, float]:
    """(label, steps, confidence) of the first unit along the strongest-link chain from ``unit``
    (at most ``max_chain`` steps, no unit twice) whose label differs from ``current``."""
    confidence, visited = 1.0, {unit}
    for step in range(1, max_chain + 1):
        row = net.temporal[unit, : net.size].copy()
        row[unit] = 0.0
        total = row.sum()
        nxt = net.next_unit(unit)
        if nxt < 0 or nxt in visited:
            return NO_PREDICTION, 0, 0.0
        confidence *= row[nxt] / total
        label = net.label_of(nxt)
        if label >= 0 and label != current:
            return label, step, float(confidence)
        visited.add(nxt)
        unit = nxt
    return NO_PREDICTION, 0, 0.0
