"""Routines: a subject's habits *across* activities (scenario ``v1``).

In the ``v0`` scenario every activity of a script is drawn afresh from the subject's start
weights (:class:`~hoi_assist_env.human.subjects.Habits`), so what comes after an activity is
hardly more predictable than how often it occurs. Real people have routines with variations:
one who has talked on the phone usually takes a drink afterwards, another eats before pouring.
A :class:`Routine` is that structure: a first-order chain over *activities* (named by the
object their first segment uses, the keys of :data:`~hoi_assist_env.human.grammar.START_LABELS`)
plus how long the subject's long activities last. Inside an activity the segments still follow
the subject's :class:`Habits` (drink or pour after picking up the can, eat again or not, ...).

Long activities need nothing the robot fetches -- talking on the phone (``daily``), working on
the laptop and solving on the notebook (``lab``) -- and last 15-90 s, subject-dependent, so
that the objects the robot fetches are needed anywhere from seconds to minutes into an episode.

:func:`routine_entropy` measures the structure: the entropy of the next needed fetchable
object given the current activity, against its marginal entropy.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from hoi_assist_env.human.grammar import IDLE, START_LABELS, successors
from hoi_assist_env.human.subjects import SubjectProfile
from hoi_assist_env.vocabulary import FETCHABLE_OBJECTS, required_in_reach

#: Actions whose duration a routine sets (the held part: talking, typing, writing), per set.
LONG_ACTIONS: dict[str, tuple[str, ...]] = {"daily": ("talk",), "lab": ("work", "solve")}

#: The number of activities of a v1 script: drawn uniformly from this range (inclusive).
V1_ACTIVITIES: tuple[int, int] = (4, 8)


@dataclass(frozen=True)
class Routine:
    """One subject's routine in one activity set.

    Attributes:
        activity_set: ``"daily"`` or ``"lab"``.
        first: relative weight of each activity as the script's first (keys of
            ``START_LABELS[activity_set]``).
        after: ``after[a][b]``: relative weight of activity ``b`` following activity ``a``.
        hold_s: ``(min, max)`` seconds of each long action's held part (``LONG_ACTIONS``), before
            the subject's speed factor; drawn uniformly per segment.
    """

    activity_set: str
    first: Mapping[str, float]
    after: Mapping[str, Mapping[str, float]]
    hold_s: Mapping[str, tuple[float, float]]

    def __post_init__(self) -> None:
        if self.activity_set not in START_LABELS:
            raise ValueError(f"unknown activity set {self.activity_set!r}; valid: {list(START_LABELS)}")
        keys = set(START_LABELS[self.activity_set])
        for name, weights in [("first", self.first), *((f"after[{a!r}]", w) for a, w in self.after.items())]:
            unknown = sorted(set(weights) - keys)
            if unknown:
                raise ValueError(f"Routine.{name} names unknown activities {unknown}; valid: {sorted(keys)}")
            if any(w < 0 for w in weights.values()) or sum(weights.values()) <= 0:
                raise ValueError(f"Routine.{name} weights must be non-negative and not all zero")
        missing = sorted(keys - set(self.after))
        if missing:
            raise ValueError(f"Routine.after has no successors for activities {missing}")
        if set(self.hold_s) != set(LONG_ACTIONS[self.activity_set]):
            raise ValueError(
                f"Routine.hold_s must give {list(LONG_ACTIONS[self.activity_set])}, got {sorted(self.hold_s)}"
            )
        for action, (lo, hi) in self.hold_s.items():
            if not 0 < lo <= hi:
                raise ValueError(f"Routine.hold_s[{action!r}] must satisfy 0 < min <= max, got {(lo, hi)}")

    def next_activity(self, rng: np.random.Generator, previous: str | None) -> str:
        """Draw the activity after ``previous`` (None: the first of the script)."""
        weights = self.first if previous is None else self.after[previous]
        keys = [k for k, w in weights.items() if w > 0]
        p = np.array([weights[k] for k in keys], dtype=float)
        return keys[int(rng.choice(len(keys), p=p / p.sum()))]


def _daily(first, after, talk_s) -> Routine:
    return Routine("daily", first, after, {"talk": talk_s})


def _lab(first, after, work_s, solve_s) -> Routine:
    return Routine("lab", first, after, {"work": work_s, "solve": solve_s})


# Daily activities: mug (drink from the mug), phone (talk: long), biscuit_box (eat),
# can (drink from the can, or pour it into the mug and maybe drink that). Each subject has a
# main cycle through the activities and a few variations.
_DAILY = (
    # 1: a call, then a drink from the mug, then biscuits
    _daily(
        {"phone": 0.8, "mug": 0.2},
        {
            "phone": {"mug": 0.85, "can": 0.15},
            "mug": {"biscuit_box": 0.8, "phone": 0.2},
            "biscuit_box": {"phone": 0.9, "can": 0.1},
            "can": {"phone": 1.0},
        },
        (40.0, 90.0),
    ),
    # 2: eats before pouring, then a call
    _daily(
        {"biscuit_box": 0.4, "phone": 0.6},
        {
            "biscuit_box": {"can": 0.85, "phone": 0.15},
            "can": {"phone": 0.85, "mug": 0.15},
            "phone": {"biscuit_box": 0.85, "mug": 0.15},
            "mug": {"phone": 1.0},
        },
        (20.0, 60.0),
    ),
    # 3: a call, then the can (often poured into the mug), then the mug
    _daily(
        {"phone": 0.8, "can": 0.2},
        {
            "phone": {"can": 0.85, "biscuit_box": 0.15},
            "can": {"mug": 0.8, "phone": 0.2},
            "mug": {"phone": 0.9, "biscuit_box": 0.1},
            "biscuit_box": {"phone": 1.0},
        },
        (30.0, 80.0),
    ),
    # 4: a snacker: biscuits after every call, coffee after the biscuits
    _daily(
        {"phone": 0.6, "biscuit_box": 0.4},
        {
            "phone": {"biscuit_box": 0.85, "can": 0.15},
            "biscuit_box": {"mug": 0.8, "phone": 0.2},
            "mug": {"phone": 0.9, "can": 0.1},
            "can": {"phone": 1.0},
        },
        (25.0, 70.0),
    ),
    # 5: the can after a call, biscuits after the can
    _daily(
        {"phone": 0.9, "mug": 0.1},
        {
            "phone": {"can": 0.85, "mug": 0.15},
            "can": {"biscuit_box": 0.75, "phone": 0.25},
            "biscuit_box": {"phone": 0.9, "mug": 0.1},
            "mug": {"phone": 1.0},
        },
        (30.0, 90.0),
    ),
    # 6: mug, call, can, biscuits, and round again
    _daily(
        {"mug": 0.3, "phone": 0.7},
        {
            "mug": {"phone": 0.85, "biscuit_box": 0.15},
            "phone": {"can": 0.85, "mug": 0.15},
            "can": {"biscuit_box": 0.8, "phone": 0.2},
            "biscuit_box": {"mug": 0.85, "phone": 0.15},
        },
        (20.0, 90.0),
    ),
)

# Lab activities: bottle (pour into the cup or the tube), test_tube (check it), laptop (work,
# maybe then solve on the notebook: both long).
_LAB = (
    # 1: work, pour, check the tube, work again
    _lab(
        {"laptop": 0.8, "bottle": 0.2},
        {
            "laptop": {"bottle": 0.9, "test_tube": 0.1},
            "bottle": {"test_tube": 0.9, "laptop": 0.1},
            "test_tube": {"laptop": 1.0},
        },
        (30.0, 70.0),
        (15.0, 40.0),
    ),
    # 2: checks the tube first, then works, then pours
    _lab(
        {"test_tube": 0.6, "laptop": 0.4},
        {
            "test_tube": {"laptop": 0.9, "bottle": 0.1},
            "laptop": {"bottle": 0.9, "test_tube": 0.1},
            "bottle": {"test_tube": 0.9, "laptop": 0.1},
        },
        (20.0, 45.0),
        (15.0, 30.0),
    ),
    # 3: work, then the tube, then the bottle
    _lab(
        {"laptop": 0.7, "test_tube": 0.3},
        {
            "laptop": {"test_tube": 0.9, "bottle": 0.1},
            "test_tube": {"bottle": 0.9, "laptop": 0.1},
            "bottle": {"laptop": 1.0},
        },
        (25.0, 60.0),
        (15.0, 40.0),
    ),
    # 4: the bottle after work, the tube after the bottle, then back to work
    _lab(
        {"laptop": 0.6, "bottle": 0.4},
        {
            "laptop": {"bottle": 0.9, "test_tube": 0.1},
            "bottle": {"laptop": 0.1, "test_tube": 0.9},
            "test_tube": {"laptop": 0.95, "bottle": 0.05},
        },
        (20.0, 60.0),
        (15.0, 35.0),
    ),
    # 5: long work sessions, each followed by the tube
    _lab(
        {"laptop": 0.9, "bottle": 0.1},
        {
            "laptop": {"test_tube": 0.9, "bottle": 0.1},
            "test_tube": {"laptop": 0.1, "bottle": 0.9},
            "bottle": {"laptop": 1.0},
        },
        (30.0, 75.0),
        (20.0, 45.0),
    ),
    # 6: pours first, then works, then checks
    _lab(
        {"bottle": 0.5, "laptop": 0.5},
        {
            "bottle": {"laptop": 0.9, "test_tube": 0.1},
            "laptop": {"test_tube": 0.9, "bottle": 0.1},
            "test_tube": {"bottle": 0.9, "laptop": 0.1},
        },
        (15.0, 90.0),
        (15.0, 40.0),
    ),
)

#: Every default subject's routine, per activity set (index = subject id - 1).
ROUTINES: dict[str, tuple[Routine, ...]] = {"daily": _DAILY, "lab": _LAB}


def routine_of(subject_id: int, activity_set: str) -> Routine:
    """The default routine of subject ``subject_id`` (1..6) in ``activity_set``."""
    if activity_set not in ROUTINES:
        raise ValueError(f"unknown activity set {activity_set!r}; valid: {list(ROUTINES)}")
    routines = ROUTINES[activity_set]
    if not 1 <= subject_id <= len(routines):
        raise ValueError(f"unknown subject {subject_id!r}; valid subject ids: 1..{len(routines)}")
    return routines[subject_id - 1]


def sample_routine_script(
    rng: np.random.Generator, profile: SubjectProfile, routine: Routine, n_activities: int
) -> list[int]:
    """A script of ``n_activities`` activities, each chosen by the routine from the previous one.

    Segments inside an activity follow the subject's :class:`Habits`; like
    :func:`~hoi_assist_env.human.grammar.sample_script`, the script starts with a short
    ``idle``, each activity ends at an ``idle`` and the trailing one is dropped.
    """
    if n_activities < 1:
        raise ValueError(f"n_activities must be >= 1, got {n_activities}")
    starts = START_LABELS[routine.activity_set]
    script = [IDLE]
    activity: str | None = None
    for _ in range(n_activities):
        activity = routine.next_activity(rng, activity)
        label = starts[activity]
        while label != IDLE:
            script.append(label)
            options = successors(label, profile.habits, routine.activity_set)
            p = np.array([q for _, q in options])
            label = int(options[int(rng.choice(len(options), p=p / p.sum()))][0])
        script.append(IDLE)
    return script[:-1]


def activities_of(script: Sequence[int], activity_set: str) -> list[tuple[str, list[int]]]:
    """Split a script at its ``idle`` segments: ``(activity key, its labels)`` in order.

    The key is the activity's first segment's key in ``START_LABELS[activity_set]``.
    """
    key_of = {label: key for key, label in START_LABELS[activity_set].items()}
    out: list[tuple[str, list[int]]] = []
    current: list[int] = []
    for label in [*script, IDLE]:
        if label != IDLE:
            current.append(int(label))
        elif current:
            out.append((key_of[current[0]], current))
            current = []
    return out


def _entropy(values: Sequence[str]) -> float:
    _, counts = np.unique(np.asarray(values), return_counts=True)
    p = counts / counts.sum()
    return float(-(p * np.log2(p)).sum())


def routine_entropy(scripts: Sequence[Sequence[int]], activity_set: str) -> dict[str, float]:
    """Entropy (bits) of the next needed fetchable object, given the current activity and marginal.

    For every activity of every script that some later activity follows with a need for a
    fetchable object (:data:`FETCHABLE_OBJECTS`, :func:`required_in_reach`), the *next needed
    object* is the first fetchable object a later activity needs. Returns ``conditional``
    (H(next | current activity)), ``marginal`` (H(next)), their ``ratio`` and the number of
    ``pairs`` counted.
    """
    pairs: list[tuple[str, str]] = []
    for script in scripts:
        acts = activities_of(script, activity_set)
        needs = [
            [o for label in labels for o in required_in_reach(label) if o in FETCHABLE_OBJECTS]
            for _, labels in acts
        ]
        for k, (key, _) in enumerate(acts):
            following = next((n[0] for n in needs[k + 1 :] if n), None)
            if following is not None:
                pairs.append((key, following))
    if not pairs:
        return {"conditional": math.nan, "marginal": math.nan, "ratio": math.nan, "pairs": 0}
    marginal = _entropy([b for _, b in pairs])
    conditional = 0.0
    for key in sorted({a for a, _ in pairs}):
        given = [b for a, b in pairs if a == key]
        conditional += len(given) / len(pairs) * _entropy(given)
    ratio = conditional / marginal if marginal > 0 else math.nan
    return {"conditional": conditional, "marginal": marginal, "ratio": ratio, "pairs": len(pairs)}
