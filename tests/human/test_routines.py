import numpy as np
import pytest

from hoi_assist_env.human.grammar import IDLE, START_LABELS
from hoi_assist_env.human.routines import (
    ROUTINES,
    Routine,
    activities_of,
    routine_entropy,
    routine_of,
    sample_routine_script,
)
from hoi_assist_env.human.subjects import subject_profile


def _scripts(subject: int, activity_set: str, n: int = 600, seed: int = 0) -> list[list[int]]:
    rng = np.random.default_rng([seed, subject])
    routine = routine_of(subject, activity_set)
    return [
        sample_routine_script(rng, subject_profile(subject), routine, int(rng.integers(4, 9)))
        for _ in range(n)
    ]


@pytest.mark.parametrize("activity_set", ["daily", "lab"])
def test_routines_make_the_next_needed_object_predictable(activity_set):
    """The issue's target: H(next needed object | current activity) at most ~60% of H(next)."""
    for subject in range(1, 7):
        e = routine_entropy(_scripts(subject, activity_set), activity_set)
        assert e["pairs"] > 1000 and e["marginal"] > 0.8, e
        assert e["ratio"] <= 0.6, (subject, e)


def test_routines_differ_between_subjects_and_shape_the_script():
    daily = [activities_of(s, "daily") for s in _scripts(1, "daily", 200)]
    for acts in daily:
        assert 4 <= len(acts) <= 8
        assert all(key in START_LABELS["daily"] for key, _ in acts)
    follows = {}
    for subject in (1, 2):
        pairs = [
            (a[0], b[0])
            for s in _scripts(subject, "daily")
            for a, b in zip(activities_of(s, "daily"), activities_of(s, "daily")[1:])
        ]
        follows[subject] = sum(1 for a, b in pairs if (a, b) == ("phone", "mug")) / max(
            1, sum(a == "phone" for a, _ in pairs)
        )
    assert follows[1] > 0.7 and follows[2] < 0.3  # subject 1 drinks after a call; subject 2 eats


def test_a_script_is_reproducible_and_starts_idle():
    a = sample_routine_script(np.random.default_rng(3), subject_profile(4), routine_of(4, "lab"), 6)
    b = sample_routine_script(np.random.default_rng(3), subject_profile(4), routine_of(4, "lab"), 6)
    assert a == b and a[0] == IDLE and a[-1] != IDLE
    assert sum(1 for label in a if label == IDLE) == 6


def test_routines_are_validated():
    good = ROUTINES["daily"][0]
    with pytest.raises(ValueError, match="unknown activities"):
        Routine("daily", {"laptop": 1.0}, good.after, good.hold_s)
    with pytest.raises(ValueError, match="no successors"):
        Routine("daily", good.first, {"mug": {"phone": 1.0}}, good.hold_s)
    with pytest.raises(ValueError, match="hold_s must give"):
        Routine("daily", good.first, good.after, {"work": (1.0, 2.0)})
    with pytest.raises(ValueError, match="0 < min <= max"):
        Routine("daily", good.first, good.after, {"talk": (5.0, 2.0)})
    with pytest.raises(ValueError, match="unknown subject"):
        routine_of(7, "daily")
    with pytest.raises(ValueError, match="unknown activity set"):
        routine_of(1, "kitchen")
