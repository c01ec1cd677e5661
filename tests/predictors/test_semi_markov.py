"""The semi-Markov need forecast (``markov``'s ``need_probs``): exact on a known chain, agreeing
with a Monte Carlo of the process it was fitted on, and kept by checkpoints."""

import numpy as np
import pytest

from hoi_assist_env.predictors import NEED_HORIZONS_S, check_need_probs, make_predictor
from hoi_assist_env.predictors.checkpoint import CheckpointError
from hoi_assist_env.predictors.recogniser import N_LABELS
from hoi_assist_env.predictors.semi_markov import STEP_S, SemiMarkovNeeds
from hoi_assist_env.vocabulary import FETCHABLE_OBJECTS, label_id

FPS = 30
IDLE, TALK = label_id("idle", None), label_id("talk", "phone")
PICK_MUG, PICK_CAN = label_id("pick_up", "mug"), label_id("pick_up", "can")
MUG, CAN = FETCHABLE_OBJECTS.index("mug"), FETCHABLE_OBJECTS.index("can")


def _sequence(segments: list[tuple[int, float]]) -> np.ndarray:
    return np.concatenate([np.full(int(round(s * FPS)), label) for label, s in segments])


def test_a_deterministic_chain_is_forecast_exactly():
    # idle 10 s -> pick up mug 3 s -> talk 40 s -> pick up mug 3 s
    seq = _sequence([(IDLE, 10), (PICK_MUG, 3), (TALK, 40), (PICK_MUG, 3)])
    model = SemiMarkovNeeds(N_LABELS, NEED_HORIZONS_S, smoothing_s=0.0)
    model.fit([seq] * 3, FPS)
    # horizons 5, 10, 20, 30, 60, 120 s
    assert model.forecast(IDLE, 4.0)[MUG].tolist() == [0, 1, 1, 1, 1, 1]  # needed in 6 s
    assert model.forecast(IDLE, 9.6)[MUG].tolist() == [1, 1, 1, 1, 1, 1]
    assert model.forecast(TALK, 25.0)[MUG].tolist() == [0, 0, 1, 1, 1, 1]  # in 15 s
    # the current segment is not "next": picking up the mug, the next need of it is 43 s on
    assert model.forecast(PICK_MUG, 0.0)[MUG].tolist() == [0, 0, 0, 0, 1, 1]
    assert model.forecast(IDLE, 0.0)[CAN].tolist() == [0] * 6  # never needed
    # in a segment longer than any seen (talk lasted 40 s), it ends at once: the mug comes next
    assert model.forecast(TALK, 50.0)[MUG].tolist() == [1, 1, 1, 1, 1, 1]


def _sample(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """idle (4-20 s) -> pick up the mug (p 0.4, 3 s) or talk (p 0.6, 10-40 s) -> pick up the can (2 s)."""
    out = []
    for _ in range(n):
        segs = [(IDLE, rng.uniform(4, 20))]
        segs.append((PICK_MUG, 3.0) if rng.random() < 0.4 else (TALK, rng.uniform(10, 40)))
        segs.append((PICK_CAN, 2.0))
        out.append(_sequence(segs))
    return out


def _monte_carlo(rng: np.random.Generator, elapsed: float, n: int = 20000) -> np.ndarray:
    """P(mug needed within h), P(can needed within h) for idle having lasted ``elapsed`` s."""
    idle = rng.uniform(4, 20, size=4 * n)
    rest = idle[idle > elapsed][:n] - elapsed
    mug = rng.random(rest.size) < 0.4
    t_mug = np.where(mug, rest, np.inf)
    t_can = rest + np.where(mug, 3.0, rng.uniform(10, 40, rest.size))
    h = np.asarray(NEED_HORIZONS_S)
    return np.stack([(t_mug[:, None] <= h).mean(axis=0), (t_can[:, None] <= h).mean(axis=0)])


@pytest.mark.parametrize("elapsed", [0.0, 8.0])
def test_the_forecast_agrees_with_a_monte_carlo_of_the_fitted_process(elapsed):
    rng = np.random.default_rng(0)
    model = SemiMarkovNeeds(N_LABELS, NEED_HORIZONS_S, smoothing_s=0.5)
    model.fit(_sample(rng, 2000), FPS)
    forecast = model.forecast(IDLE, elapsed)
    truth = _monte_carlo(rng, elapsed)
    assert np.abs(forecast[[MUG, CAN]] - truth).max() < 0.04, (forecast[[MUG, CAN]], truth)
    assert np.all(np.diff(forecast, axis=1) >= 0) and forecast.max() <= 1.0


def test_restore_refuses_malformed_state():
    model = SemiMarkovNeeds(N_LABELS, NEED_HORIZONS_S)
    good_p, good_d = np.zeros((N_LABELS, N_LABELS)), np.zeros((N_LABELS, model.steps + 1))
    with pytest.raises(ValueError, match="must be"):
        model.restore(good_p[:5], good_d)
    bad = good_d.copy()
    bad[0, 1] = np.nan
    with pytest.raises(ValueError, match="finite"):
        model.restore(good_p, bad)
    bad = good_p.copy()
    bad[0] = 0.9
    with pytest.raises(ValueError, match="sums past 1"):
        model.restore(bad, good_d)
    with pytest.raises(ValueError, match="increasing"):
        SemiMarkovNeeds(N_LABELS, (10.0, 5.0))
    assert STEP_S == 0.5


def test_markov_forecasts_needs_and_its_checkpoint_keeps_them(small_dataset, tmp_path):
    markov = make_predictor("markov")
    markov.fit(small_dataset.episodes[1:])
    markov.save(tmp_path / "m.npz")
    again = make_predictor("markov")
    again.load(tmp_path / "m.npz")
    episode = small_dataset.episodes[0]
    forecasts = []
    for predictor in (markov, again):
        predictor.reset()
        forecasts.append(
            np.stack([predictor.observe(f).need_probs for f in list(episode.frames())[:: 3 * FPS]])
        )
    assert np.array_equal(forecasts[0], forecasts[1])
    for probs in forecasts[0]:
        check_need_probs(probs, "markov")
    assert forecasts[0].max() > 0.5, "some need is forecast with confidence"
    # a checkpoint from before the forecast (no duration model) is refused, naming the problem
    arrays = dict(np.load(tmp_path / "m.npz"))
    del arrays["durations"]
    np.savez(tmp_path / "m.npz", **arrays)
    with pytest.raises(CheckpointError, match="durations"):
        make_predictor("markov").load(tmp_path / "m.npz")
