"""Video overlays: the caption band and the need-forecast bars."""

import numpy as np
import pytest

from hoi_assist_env.viz.overlay import caption, forecast_bars


def test_forecast_bars_fill_in_proportion_and_refuse_non_probabilities():
    frame = np.full((240, 320, 3), 128, dtype=np.uint8)
    drawn = forecast_bars(frame, {"mug": 1.0, "can": 0.0, "cup": 0.25}, threshold=0.5)
    assert drawn.shape == frame.shape and np.array_equal(frame[:100], drawn[:100])  # top untouched
    green = np.all(drawn == (80, 200, 120), axis=-1)
    amber = np.all(drawn == (200, 170, 60), axis=-1)
    assert green.sum() > 0 and amber.sum() > 0  # above and below the threshold
    assert 3.0 < green.sum() / amber.sum() < 5.0  # 1.0 against 0.25 (tick and outline aside)
    for bad in ({"mug": float("nan")}, {"mug": 1.5}):
        with pytest.raises(ValueError, match=r"probabilities in \[0, 1\]"):
            forecast_bars(frame, bad, threshold=0.5)


def test_caption_writes_a_band_at_the_top():
    frame = np.full((120, 200, 3), 128, dtype=np.uint8)
    out = caption(frame, ["a", "b"])
    assert np.all(out[-50:] == 128) and (out[:30] != 128).any()


def test_the_demo_draws_the_policy_s_forecast_when_it_has_one():
    from types import SimpleNamespace

    from hoi_assist_env.cli_demo import forecast_panel
    from hoi_assist_env.predictors import NEED_HORIZONS_S, Prediction
    from hoi_assist_env.vocabulary import FETCHABLE_OBJECTS

    frame = np.full((240, 320, 3), 128, dtype=np.uint8)
    probs = np.tile(np.linspace(0.1, 0.9, len(NEED_HORIZONS_S)), (len(FETCHABLE_OBJECTS), 1)).astype(
        np.float32
    )
    policy = SimpleNamespace(
        last_prediction=Prediction(0, -1, 0.0, need_probs=probs), lead_s=30.0, commit_threshold=0.5
    )
    assert not np.array_equal(forecast_panel(frame, policy), frame)
    policy.last_prediction = Prediction(0, 1, 0.9)  # no forecast (the oracle's, the next-segment rule)
    assert forecast_panel(frame, policy) is frame
