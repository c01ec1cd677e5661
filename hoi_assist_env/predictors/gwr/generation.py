"""What GWR_a's chain produces when it is followed without observing: label rollouts (the
long-term protocol) and pose sequences (the first paper's motion generation, Fig. 7).

Both follow the strongest outgoing temporal link, self-links skipped
(:meth:`~hoi_assist_env.predictors.gwr.associative.AssociativeGWR.next_unit`); a unit's label is
Eq. 6's. A pose is read from a unit's weights: its newest pose component, scaled back to metres.
"""

from __future__ import annotations

import numpy as np

from hoi_assist_env.predictors.base import NO_PREDICTION
from hoi_assist_env.predictors.gwr.associative import AssociativeGWR


def unit_dwell(gwr_a: AssociativeGWR, unit: int, stride: int) -> int:
    """Frames the chain stays on ``unit``: ``stride / (1 - self-link share)``, rounded, at least 1
    (a unit that keeps winning for several strides has a strong self-link)."""
    row = gwr_a.temporal[unit, : gwr_a.size]
    total = float(row.sum())
    stay = float(row[unit]) / total if total > 0 else 0.0
    return max(1, int(round(stride / max(1.0 - stay, 1e-3))))


def chain_rollout(gwr_a: AssociativeGWR, unit: int, n_frames: int, stride: int) -> np.ndarray:
    """(n_frames,) labels along the chain from ``unit``: each unit held for its dwell time
    (:func:`unit_dwell`), loops followed round, a chain's end held;
    all -1 when ``unit`` is -1 (nothing recognised yet)."""
    out = np.full(n_frames, NO_PREDICTION, dtype=np.int64)
    if unit < 0:
        return out
    t = 0
    while t < n_frames:
        length = unit_dwell(gwr_a, unit, stride)
        out[t : t + length] = gwr_a.label_of(unit)
        t += length
        nxt = gwr_a.next_unit(unit)
        if nxt < 0:
            out[t:] = gwr_a.label_of(unit)
            break
        unit = nxt
    return out


def strongest_unit(gwr_a: AssociativeGWR, label: int) -> int:
    """The living GWR_a unit that most strongly carries ``label`` (Eq. 6 weights); ValueError
    when none does."""
    column = gwr_a.normalised[: gwr_a.size, label].copy()
    column[~gwr_a.alive[: gwr_a.size]] = 0.0
    if column.max() <= 0:
        raise ValueError(f"no unit of the trained network carries label {label}")
    return int(np.argmax(column))


def decode_pose(gwr_a: AssociativeGWR, unit: int, pose_scale: float, pose_mean: np.ndarray) -> np.ndarray:
    """(11, 3) pose in the torso frame (m) stored in ``unit`` (its newest pose component, times
    GWR_p's input scale ``pose_scale``, plus the training mean ``pose_mean`` (33,))."""
    return (gwr_a.weights[unit, :33] * pose_scale + pose_mean).reshape(11, 3)


def generate(
    gwr_a: AssociativeGWR,
    start_label: int,
    pose_scale: float,
    pose_mean: np.ndarray,
    prefer_label: int | None = None,
    max_steps: int = 900,
) -> tuple[np.ndarray, list[int]]:
    """Poses along the chain from the unit that best carries ``start_label`` until a unit without
    outgoing links, a loop or ``max_steps``, taking at a bifurcation the link whose target
    carries ``prefer_label`` when given. Returns the (steps, 11, 3) poses (torso frame, m) and
    the Eq. 6 label of every unit."""
    unit = strongest_unit(gwr_a, start_label)
    path, seen = [unit], {unit}
    while len(path) < max_steps:
        nxt = gwr_a.next_unit(path[-1], prefer_label=prefer_label)
        if nxt < 0 or nxt in seen:
            break
        path.append(nxt)
        seen.add(nxt)
    poses = np.stack([decode_pose(gwr_a, u, pose_scale, pose_mean) for u in path])
    return poses, [gwr_a.label_of(u) for u in path]


def follow_plan(gwr_a: AssociativeGWR, unit: int, plan: list[int], max_steps: int = 900) -> list[int]:
    """GWR_a units from ``unit`` along the chain, label-guided by ``plan`` (the segment labels the
    sequence should go through, in order), until a unit without outgoing links, a unit already
    visited or ``max_steps`` units.

    The first paper's rule at a bifurcation: "among the outgoing temporal connections of the
    current action-object segment, we choose the one leading to the neuron with the specified
    action label". The label asked for is the plan's label after the current unit's (its first
    label while the chain has not reached any of them).
    """
    path, seen = [unit], {unit}
    reached = -1  # index in plan of the last label the chain carried
    while len(path) < max_steps:
        label = gwr_a.label_of(path[-1])
        ahead = [i for i in range(reached + 1, len(plan)) if plan[i] == label]
        if ahead:
            reached = ahead[0]
        prefer = plan[reached + 1] if reached + 1 < len(plan) else None
        nxt = gwr_a.next_unit(path[-1], prefer_label=prefer)
        if nxt < 0 or nxt in seen:
            break
        path.append(nxt)
        seen.add(nxt)
    return path


def motion_frames(
    gwr_a: AssociativeGWR, path: list[int], stride: int, pose_scale: float, pose_mean: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The chain ``path`` at the frame rate: (T, 11, 3) poses (torso frame, m) and (T,) labels,
    each unit's pose and Eq. 6 label held for its :func:`unit_dwell`."""
    repeats = [unit_dwell(gwr_a, u, stride) for u in path]
    poses = np.stack([decode_pose(gwr_a, u, pose_scale, pose_mean) for u in path])
    labels = np.array([gwr_a.label_of(u) for u in path], dtype=np.int64)
    return np.repeat(poses, repeats, axis=0), np.repeat(labels, repeats)
