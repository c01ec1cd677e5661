"""F1@k, edit and frame scores on hand-built sequences with known answers, plus properties."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hoi_assist_env.metrics import (
    confusion_matrix,
    edit_score,
    f1_at_k,
    frame_accuracy,
    per_class_scores,
    segments_of,
)

A, B, C = 1, 2, 3


def seq(*runs):
    return np.concatenate([np.full(n, lab) for lab, n in runs])


def test_segments_of():
    assert segments_of(seq((A, 3), (B, 2), (A, 1))) == [(A, 0, 3), (B, 3, 5), (A, 5, 6)]
    assert segments_of(np.array([], dtype=int)) == []


def test_identical_sequences_score_100():
    t = seq((A, 10), (B, 5), (C, 8))
    for k in (0.1, 0.25, 0.5):
        assert f1_at_k([t], [t], k, "pooled") == 100.0
        assert f1_at_k([t], [t], k, "sequence") == 100.0
    assert edit_score([t], [t]) == 100.0 and frame_accuracy([t], [t]) == 100.0


def test_all_wrong_and_empty_predictions_score_0():
    t = seq((A, 10), (B, 10))
    wrong = seq((C, 20))
    assert f1_at_k([t], [wrong], 0.1) == 0.0
    assert frame_accuracy([t], [wrong]) == 0.0
    nothing = np.full(20, -1)  # "no prediction" everywhere
    assert f1_at_k([t], [nothing], 0.1) == 0.0
    assert edit_score([t], [wrong]) == 0.0


def test_off_by_one_boundary_depends_on_the_threshold():
    t = seq((A, 10), (B, 10))
    p = seq((A, 9), (B, 11))  # boundary one frame early: IoU(A) = 9/10, IoU(B) = 10/11
    assert f1_at_k([t], [p], 0.5) == 100.0
    assert f1_at_k([t], [p], 0.95) == 0.0


def test_hand_computed_partial_match():
    # true: A(0-10) B(10-20); pred: A(0-4) C(4-6) A(6-10) B(10-20)
    t = seq((A, 10), (B, 10))
    p = seq((A, 4), (C, 2), (A, 4), (B, 10))
    # k = 0.1: A(0-4) IoU 0.4 tp; C fp; A(6-10) IoU 0.4 but A used -> fp; B tp. tp=2 fp=2 fn=0
    # precision 0.5 recall 1 -> F1 = 2/3
    assert f1_at_k([t], [p], 0.1) == pytest.approx(200.0 / 3.0)
    # k = 0.5: A segments IoU 0.4 < 0.5 -> fp, fp; C fp; B tp: tp=1 fp=3 fn=1 -> P .25 R .5 F1 1/3
    assert f1_at_k([t], [p], 0.5) == pytest.approx(100.0 / 3.0)
    # edit: P labels A C A B vs T A B: Levenshtein 2, max len 4 -> 50
    assert edit_score([t], [p]) == pytest.approx(50.0)


def test_ignored_frames_are_dropped():
    t = np.array([A, A, -1, -1, B, B])
    p = np.array([A, A, C, C, B, B])
    assert f1_at_k([t], [p], 0.5) == 100.0
    assert frame_accuracy([t], [p]) == 100.0


def test_the_two_averages_disagree():
    good = seq((A, 10), (B, 10))
    bad_true = seq((A, 10), (B, 10), (C, 10), (A, 10))
    bad_pred = seq((C, 40))
    pooled = f1_at_k([good, bad_true], [good, bad_pred], 0.5, "pooled")
    mean = f1_at_k([good, bad_true], [good, bad_pred], 0.5, "sequence")
    # pooled: tp 2, fp 1, fn 4 -> P 2/3 R 1/3 -> F1 4/9; per sequence: (100 + 0) / 2
    assert pooled == pytest.approx(100 * 4 / 9)
    assert mean == pytest.approx(50.0)


def test_confusion_and_per_class():
    t = seq((A, 4), (B, 4))
    p = seq((A, 3), (B, 5))
    cm = confusion_matrix([t], [p], 4)
    np.testing.assert_allclose(cm[A], [0, 0.75, 0.25, 0])
    np.testing.assert_allclose(cm[B], [0, 0, 1.0, 0])
    scores = per_class_scores([t], [p], 4)
    assert scores["precision"][B] == pytest.approx(4 / 5) and scores["recall"][A] == pytest.approx(0.75)


def test_bad_arguments():
    with pytest.raises(ValueError, match="average"):
        f1_at_k([np.zeros(3)], [np.zeros(3)], 0.5, "mean")
    with pytest.raises(ValueError, match="length"):
        f1_at_k([np.zeros(3)], [np.zeros(4)], 0.5)


labels = st.lists(st.integers(0, 3), min_size=1, max_size=60).map(np.array)


@settings(max_examples=80, deadline=None, derandomize=True)
@given(labels, labels, st.permutations([0, 1, 2, 3]))
def test_f1_properties(a, b, relabel):
    """Bounded; 100 on identical input; the averages agree for one sequence; invariant under
    renaming the labels. (F1 is *not* symmetric in true vs predicted: matching is greedy.)"""
    n = min(len(a), len(b))
    a, b = a[:n], b[:n]
    perm = np.array(relabel)
    for k in (0.1, 0.25, 0.5):
        for avg in ("pooled", "sequence"):
            assert 0.0 <= f1_at_k([a], [b], k, avg) <= 100.0
        assert f1_at_k([a], [a], k) == 100.0
        assert f1_at_k([a], [b], k, "pooled") == pytest.approx(f1_at_k([a], [b], k, "sequence"))
        assert f1_at_k([perm[a]], [perm[b]], k) == pytest.approx(f1_at_k([a], [b], k))
    assert 0.0 <= edit_score([a], [b]) <= 100.0
    assert edit_score([perm[a]], [perm[b]]) == pytest.approx(edit_score([a], [b]))
