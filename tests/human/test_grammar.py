"""The activity grammar: valid scripts, real bifurcations, subject-specific habits."""

import numpy as np
import pytest

from hoi_assist_env.human.grammar import IDLE, sample_script, successors
from hoi_assist_env.human.subjects import DEFAULT_SUBJECTS, Habits, subject_profile
from hoi_assist_env.vocabulary import LABELS, label_id


@pytest.mark.parametrize("activity_set", ["daily", "lab"])
def test_successor_probabilities_sum_to_one(activity_set):
    habits = DEFAULT_SUBJECTS[0].habits
    frontier, seen = [IDLE], set()
    while frontier:
        label = frontier.pop()
        if label in seen:
            continue
        seen.add(label)
        options = successors(label, habits, activity_set)
        assert sum(p for _, p in options) == pytest.approx(1.0)
        frontier.extend(lab for lab, _ in options)
    assert len(seen) > 5


def test_scripts_are_valid_label_sequences():
    rng = np.random.default_rng(0)
    for subject in DEFAULT_SUBJECTS:
        for activity_set in ("daily", "lab"):
            script = sample_script(rng, subject.habits, activity_set, 5)
            assert script[0] == IDLE
            assert all(0 <= s < len(LABELS) for s in script)
            assert sum(1 for s in script if s == IDLE) == 5
            for a, b in zip(script[:-1], script[1:]):
                assert b in [lab for lab, _ in successors(a, subject.habits, activity_set)]


def test_bifurcation_frequencies_follow_the_habits():
    """After picking up the can, subjects drink with their own probability (binomial check)."""
    can, drink = label_id("pick_up", "can"), label_id("drink", "can")
    for subject in (DEFAULT_SUBJECTS[0], DEFAULT_SUBJECTS[1]):
        rng = np.random.default_rng(subject.subject_id)
        after = []
        for _ in range(300):
            script = sample_script(rng, subject.habits, "daily", 4)
            after += [b for a, b in zip(script[:-1], script[1:]) if a == can]
        share = np.mean(np.array(after) == drink)
        n = len(after)
        p = subject.habits.can_drink
        assert abs(share - p) < 4 * np.sqrt(p * (1 - p) / n)
    assert DEFAULT_SUBJECTS[0].habits.can_drink != DEFAULT_SUBJECTS[1].habits.can_drink


def test_errors():
    with pytest.raises(ValueError, match="valid subject ids"):
        subject_profile(0)
    with pytest.raises(ValueError, match="unknown activity set"):
        sample_script(np.random.default_rng(0), DEFAULT_SUBJECTS[0].habits, "garden")
    with pytest.raises(ValueError, match="probability"):
        Habits({"mug": 1.0}, 1.5, 0.5, 0.5, 0.5, 0.5, 0.5)
