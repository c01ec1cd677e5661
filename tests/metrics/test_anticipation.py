"""Lead times, their summary and the false-commit rate on hand-built sequences."""

import numpy as np
import pytest

from hoi_assist_env.metrics import false_commit_rate, lead_times, next_segment_labels, summarise_lead_times

A, B, C = 1, 2, 3


def test_next_segment_labels_shift_one_segment_ahead():
    t = np.array([A, A, B, B, B, C])
    np.testing.assert_array_equal(next_segment_labels(t), [B, B, C, C, C, -1])


def test_lead_time_counts_the_correct_run_before_the_boundary():
    t = np.array([A] * 10 + [B] * 10 + [C] * 5)
    pred = np.full(25, -1)
    pred[4:10] = B  # correct for the last 6 frames before the boundary at 10
    pred[12:14] = C  # correct early, then wrong: does not count
    pred[14:18] = A
    pred[18:20] = C  # correct for 2 frames before the boundary at 20
    np.testing.assert_allclose(lead_times(t, pred, fps=30), [6 / 30, 2 / 30])


def test_missed_and_perfect_boundaries():
    t = np.array([A] * 5 + [B] * 5)
    assert lead_times(t, np.full(10, A), fps=10)[0] == 0.0  # missed
    np.testing.assert_allclose(lead_times(t, np.full(10, B), fps=10), [0.5])  # the whole segment
    assert lead_times(np.array([A] * 8), np.full(8, B)).size == 0  # no boundary


def test_reactive_prediction_has_zero_lead():
    t = np.array([A] * 10 + [B] * 10 + [C] * 10)
    reactive = t.copy()  # predicts what it sees now: right only after the boundary
    assert np.all(lead_times(t, reactive) == 0.0)


def test_summary_and_intervals():
    leads = np.array([0.0, 0.0, 0.6, 1.2, 2.0])
    s = summarise_lead_times(leads, n_boot=500, seed=1)
    assert s.boundaries == 5 and s.median_s == pytest.approx(0.6) and s.mean_s == pytest.approx(0.76)
    assert (
        s.miss_rate == pytest.approx(0.4)
        and s.share_ge_0_5s == pytest.approx(0.6)
        and s.share_ge_1_0s == pytest.approx(0.4)
    )
    assert s.mean_ci[0] <= s.mean_s <= s.mean_ci[1]
    assert summarise_lead_times(np.array([]), 10).boundaries == 0


def test_false_commit_rate():
    true_next = [np.array([B, B, B, -1])]
    pred = [np.array([B, C, C, C])]
    conf = [np.array([0.9, 0.9, 0.1, 0.9])]
    # frame 1: confident and wrong; frame 2: wrong but not confident; frame 3: ignored
    assert false_commit_rate(true_next, pred, conf, 0.5) == pytest.approx(1 / 3)
