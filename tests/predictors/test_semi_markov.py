"""The semi-Markov need forecast (``markov``'s ``need_probs``): exact on a known chain, agreeing
with a Monte Carlo of the process it was fitted on, and kept by checkpoints."""

import numpy as np
import pytest

from hoi_assist_env.metrics.segmental import IGNORE
from hoi_assist_env.predictors import NEED_HORIZONS_S, check_need_probs, make_predictor
from hoi_assist_env.predictors.checkpoint import CheckpointError
from hoi_assist_env.predictors.recogniser import N_LABELS
from hoi_assist_env.predictors.semi_markov import STEP_S, PauseContext, SemiMarkovNeeds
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


EAT, PICK_BOX = label_id("eat", "biscuit_box"), label_id("pick_up", "biscuit_box")


def test_pause_context_online_states_equal_the_offline_ones():
    ctx = PauseContext(N_LABELS, IDLE)
    labels = _sequence([(IDLE, 1), (TALK, 2), (IDLE, 1), (PICK_MUG, 1), (IDLE, 1), (IDLE, 0), (TALK, 1)])
    labels[40:45] = IGNORE  # an unlabelled stretch inside the first talk
    offline = ctx.states_of(labels)
    ctx.reset()
    online = np.array([ctx.step(v) for v in labels])
    assert np.array_equal(online, offline)
    assert offline[0] == IDLE, "a pause before any activity is the plain pause"
    assert offline[int(3.5 * FPS)] == N_LABELS + TALK, "the pause after the call remembers it"
    assert offline[int(5.5 * FPS)] == N_LABELS + PICK_MUG
    needs = ctx.needs(np.ones((2, N_LABELS), bool))
    assert needs.shape == (2, 2 * N_LABELS) and not needs[:, N_LABELS:].any()


def _routine(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """talk -> idle -> pick up the mug, or eat -> idle -> pick up the can: what follows the
    pause depends on what came before it."""
    out = []
    for _ in range(n):
        first, then = (TALK, PICK_MUG) if rng.random() < 0.5 else (EAT, PICK_CAN)
        out.append(_sequence([(first, rng.uniform(5, 10)), (IDLE, 2.0), (then, 2.0)]))
    return out


def test_the_pause_context_tells_what_follows_the_pause():
    rng = np.random.default_rng(0)
    sequences = _routine(rng, 200)
    plain = SemiMarkovNeeds(N_LABELS, NEED_HORIZONS_S, smoothing_s=0.5)
    plain.fit(sequences, FPS)
    ctx = PauseContext(N_LABELS, IDLE)
    remembering = SemiMarkovNeeds(
        ctx.n_states, NEED_HORIZONS_S, smoothing_s=0.5, needs=ctx.needs(plain.needs)
    )
    remembering.fit([ctx.states_of(s) for s in sequences], FPS)
    assert plain.forecast(IDLE, 0.0)[MUG, 1] == pytest.approx(0.5, abs=0.1), "first order: a coin toss"
    after_talk = remembering.forecast(N_LABELS + TALK, 0.0)
    assert after_talk[MUG, 1] == pytest.approx(1.0) and after_talk[CAN, -1] == 0.0
    with pytest.raises(ValueError, match="needs must be"):
        SemiMarkovNeeds(N_LABELS, NEED_HORIZONS_S, needs=np.zeros((2, 3), bool))


def test_a_prior_chain_fills_what_a_person_never_did_and_is_outweighed_by_what_they_did():
    rng = np.random.default_rng(1)
    everyone = SemiMarkovNeeds(N_LABELS, NEED_HORIZONS_S, smoothing_s=0.0)
    everyone.fit(_routine(rng, 100), FPS)
    # this person only ever talks, then picks up the can
    own = [_sequence([(TALK, 6.0), (IDLE, 2.0), (PICK_CAN, 2.0)])] * 4
    person = SemiMarkovNeeds(N_LABELS, NEED_HORIZONS_S, smoothing_s=0.0)
    person.fit(own, FPS, prior=everyone, prior_weight=1.0)
    assert np.allclose(person.transitions[EAT], everyone.transitions[EAT]), "never seen: the prior's row"
    # idle followed by the can 4 times here, by mug/can about half and half in everyone's
    expected = (4 * 1.0 + everyone.transitions[IDLE, PICK_CAN]) / 5
    assert person.transitions[IDLE, PICK_CAN] == pytest.approx(expected)
    assert np.allclose(person.durations.sum(axis=1)[[TALK, EAT]], everyone.durations.sum(axis=1)[[TALK, EAT]])
    with pytest.raises(ValueError, match="prior_weight"):
        person.fit(own, FPS, prior=everyone, prior_weight=0.0)
