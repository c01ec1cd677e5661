"""The stochastic activity grammar: a subject's habits as a segment-level automaton.

An episode's *script* is the planned sequence of segment labels, sampled up front from the
subject's :class:`~hoi_assist_env.human.subjects.Habits` with a seeded generator. The grammar
has real bifurcations -- after ``pick_up can`` the subject drinks *or* pours; after pouring they
usually pick up the mug and drink; after lifting the bottle they pour into the cup *or* the tube
-- so the next segment is predictable from the current one and the subject, but not certain.

``wait`` never appears in a script: the driver inserts it at run time, while a segment's object
is out of reach.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from hoi_assist_env.human.subjects import Habits
from hoi_assist_env.vocabulary import label_id

ActivitySet = Literal["daily", "lab"]
ACTIVITY_SETS: tuple[str, ...] = ("daily", "lab")

IDLE = label_id("idle", None)
_L = label_id

#: The first segment of each activity, keyed by Habits.start_weights' keys, per set.
START_LABELS: dict[str, dict[str, int]] = {
    "daily": {
        "mug": _L("pick_up", "mug"),
        "phone": _L("pick_up", "phone"),
        "biscuit_box": _L("pick_up", "biscuit_box"),
        "can": _L("pick_up", "can"),
    },
    "lab": {
        "bottle": _L("approach", "bottle"),
        "test_tube": _L("approach", "test_tube"),
        "laptop": _L("work", "laptop"),
    },
}

#: Objects each set's scripts use (they must be on the table within reach, or be brought).
SET_OBJECTS: dict[str, tuple[str, ...]] = {
    "daily": ("mug", "can", "biscuit_box", "phone"),
    "lab": ("bottle", "cup", "test_tube", "laptop", "notebook"),
}


def successors(label: int, habits: Habits, activity_set: ActivitySet) -> list[tuple[int, float]]:
    """The possible next segments after ``label`` with their probabilities (summing to 1)."""
    h = habits
    if label == IDLE:
        starts = START_LABELS[activity_set]
        weights = np.array([h.start_weights.get(k, 0.0) for k in starts], dtype=float)
        if weights.sum() <= 0:
            raise ValueError(f"habits give no start weight to any {activity_set!r} activity: {list(starts)}")
        weights /= weights.sum()
        return [(lab, float(w)) for lab, w in zip(starts.values(), weights) if w > 0]
    table: dict[int, list[tuple[int, float]]] = {
        _L("pick_up", "mug"): [(_L("drink", "mug"), 1.0)],
        _L("drink", "mug"): [(IDLE, 1.0)],
        _L("pick_up", "phone"): [(_L("talk", "phone"), 1.0)],
        _L("talk", "phone"): [(IDLE, 1.0)],
        _L("pick_up", "biscuit_box"): [(_L("eat", "biscuit_box"), 1.0)],
        _L("eat", "biscuit_box"): [(_L("pick_up", "biscuit_box"), h.eat_again), (IDLE, 1.0 - h.eat_again)],
        _L("pick_up", "can"): [
            (_L("drink", "can"), h.can_drink),
            (_L("pour_into_mug", "can"), 1.0 - h.can_drink),
        ],
        _L("drink", "can"): [(IDLE, 1.0)],
        _L("pour_into_mug", "can"): [(_L("pick_up", "mug"), h.pour_then_mug), (IDLE, 1.0 - h.pour_then_mug)],
        _L("approach", "bottle"): [(_L("lift", "bottle"), 1.0)],
        _L("lift", "bottle"): [
            (_L("pour_into_cup", "bottle"), h.bottle_to_cup),
            (_L("pour_into_tube", "bottle"), 1.0 - h.bottle_to_cup),
        ],
        _L("pour_into_cup", "bottle"): [(_L("place", "bottle"), 1.0)],
        _L("pour_into_tube", "bottle"): [(_L("place", "bottle"), 1.0)],
        _L("place", "bottle"): [(_L("retreat", "bottle"), 1.0)],
        _L("retreat", "bottle"): [(IDLE, 1.0)],
        _L("approach", "test_tube"): [(_L("lift", "test_tube"), 1.0)],
        _L("lift", "test_tube"): [(_L("check", "test_tube"), 1.0)],
        _L("check", "test_tube"): [(_L("place", "test_tube"), 1.0)],
        _L("place", "test_tube"): [(_L("retreat", "test_tube"), 1.0)],
        _L("retreat", "test_tube"): [(IDLE, 1.0)],
        _L("work", "laptop"): [(_L("solve", "notebook"), h.work_then_solve), (IDLE, 1.0 - h.work_then_solve)],
        _L("solve", "notebook"): [(_L("work", "laptop"), h.solve_then_work), (IDLE, 1.0 - h.solve_then_work)],
    }
    if label not in table:
        raise ValueError(f"label {label} has no successors in the {activity_set!r} grammar")
    return [(lab, p) for lab, p in table[label] if p > 0]


def sample_script(
    rng: np.random.Generator,
    habits: Habits,
    activity_set: ActivitySet = "daily",
    n_activities: int = 4,
) -> list[int]:
    """A script of segment labels: ``n_activities`` activities, each followed by ``idle``.

    The script starts with a short ``idle`` and ends after the last activity's final segment
    (the trailing ``idle`` is dropped). Chains such as pour -> pick up mug -> drink count as
    one activity.
    """
    if activity_set not in ACTIVITY_SETS:
        raise ValueError(f"unknown activity set {activity_set!r}; valid: {list(ACTIVITY_SETS)}")
    if n_activities < 1:
        raise ValueError(f"n_activities must be >= 1, got {n_activities}")
    script = [IDLE]
    done = 0
    label = IDLE
    while done < n_activities:
        options = successors(label, habits, activity_set)
        labels = [lab for lab, _ in options]
        probs = np.array([p for _, p in options])
        label = int(labels[rng.choice(len(labels), p=probs / probs.sum())])
        script.append(label)
        if label == IDLE:
            done += 1
    return script[:-1]
