"""Need-forecast scores: average precision, Brier, censoring, need events and need lead times."""

import numpy as np
import pytest

from hoi_assist_env.metrics import need_targets
from hoi_assist_env.metrics.need_forecast import (
    average_precision,
    evaluated_targets,
    interpolate_within,
    need_events,
    need_forecast_scores,
    need_lead_times,
)
from hoi_assist_env.predictors import NEED_HORIZONS_S, Prediction
from hoi_assist_env.vocabulary import FETCHABLE_OBJECTS, label_id

K, H = len(FETCHABLE_OBJECTS), len(NEED_HORIZONS_S)
MUG = FETCHABLE_OBJECTS.index("mug")
IDLE, PICK_MUG, DRINK_MUG = label_id("idle", None), label_id("pick_up", "mug"), label_id("drink", "mug")


def test_average_precision_is_the_step_wise_sum_with_ties_as_one_step():
    # ranks 1..4: P = 1, 1/2, 2/3, 2/4; recall rises at ranks 1 and 3 -> 0.5 * 1 + 0.5 * 2/3
    assert average_precision([0.9, 0.8, 0.7, 0.6], [1, 0, 1, 0]) == pytest.approx(0.5 + 0.5 * 2 / 3)
    assert average_precision([0.5, 0.5], [1, 0]) == pytest.approx(0.5)  # one threshold, not 1.0
    assert average_precision([0.2, 0.9], [1, 1]) == pytest.approx(1.0)
    assert np.isnan(average_precision([0.3, 0.1], [0, 0]))
    with pytest.raises(ValueError, match="differ in size"):
        average_precision([0.1, 0.2], [1])


def test_frames_too_near_the_end_without_a_need_are_censored():
    fps = 1.0
    tau = np.full((10, 1), np.inf)
    tau[8, 0] = 0.0  # needed at frame 8
    tau[:8, 0] = 8 - np.arange(8)
    y, keep = evaluated_targets(tau, 5.0, fps)
    assert y[:, 0].tolist() == [False, False, False, True, True, True, True, True, True, False]
    # Frames 6.. have < 5 s left: kept only where the need is seen (6, 7, 8); frame 9 censored.
    assert keep[:, 0].tolist() == [True] * 9 + [False]


def test_scores_of_a_perfect_and_a_constant_forecast():
    labels = np.array([IDLE] * 90 + [PICK_MUG] * 30 + [DRINK_MUG] * 60 + [IDLE] * 150)
    tau = need_targets(labels, 30.0)
    perfect = (tau[:, :, None] <= np.asarray(NEED_HORIZONS_S)).astype(np.float32)
    constant = np.full_like(perfect, 0.5)
    good = need_forecast_scores([tau], [perfect], NEED_HORIZONS_S)
    flat = need_forecast_scores([tau], [constant], NEED_HORIZONS_S)
    assert good["ap"][MUG].tolist() == [1.0] * H and good["brier"][MUG].tolist() == [0.0] * H
    # One threshold: the AP of a constant is the share of positive frames; Brier 0.25.
    base_rate = flat["positives"][MUG] / flat["evaluated"][MUG]
    assert flat["ap"][MUG] == pytest.approx(base_rate) and flat["brier"][MUG] == pytest.approx([0.25] * H)
    assert np.isnan(good["ap"][FETCHABLE_OBJECTS.index("can")]).all()  # the can is never needed
    assert good["positives"][MUG, 0] == 91  # frames 0..90: the need starts at frame 90 (3 s in)
    with pytest.raises(ValueError, match="forecast of shape"):
        need_forecast_scores([tau], [perfect[:, :, :3]], NEED_HORIZONS_S)


def test_need_events_and_lead_times():
    labels = np.array([PICK_MUG] * 10 + [IDLE] * 20 + [PICK_MUG] * 10 + [IDLE] * 30 + [PICK_MUG] * 5)
    assert need_events(labels) == [(MUG, 30, 10), (MUG, 70, 40)]  # the need at frame 0 is no event
    within = np.zeros((labels.size, K))
    within[22:30, MUG] = 0.8  # above 0.5 for the 8 frames before the first event
    within[50:55, MUG] = 0.9  # above, then below again before the second: missed
    leads = need_lead_times(labels, within, 0.5, fps=2.0)
    assert leads.tolist() == [4.0, 0.0]
    within[40:70, MUG] = 0.6  # the whole period without the mug: the lead is the period
    assert need_lead_times(labels, within, 0.5, fps=2.0).tolist() == [4.0, 15.0]
    with pytest.raises(ValueError, match="within must be"):
        need_lead_times(labels, within[:, :2], 0.5)


def test_interpolated_need_within_matches_the_prediction_s():
    rng = np.random.default_rng(0)
    probs = np.sort(rng.random((4, K, H)), axis=2).astype(np.float32)
    for seconds in (0.0, 2.5, 5.0, 17.0, 30.0, 119.0, 500.0):
        table = interpolate_within(probs, NEED_HORIZONS_S, seconds)
        for t in range(4):
            pred = Prediction(-1, -1, 0.0, need_probs=probs[t])
            expected = [pred.need_within(obj, seconds) for obj in FETCHABLE_OBJECTS]
            assert table[t] == pytest.approx(expected, abs=1e-6)
