"""``markov``'s need forecast: the pause context and per-person chains, and their checkpoints."""

import json

import numpy as np
import pytest

from hoi_assist_env.predictors import CheckpointError, make_predictor
from hoi_assist_env.predictors.markov import EVERYONE


def _forecasts(model, episode, n=400):
    model.reset()
    return np.stack([model.observe(f).need_probs for f in list(episode.frames())[:n]])


def test_without_context_or_persons_the_forecast_is_the_label_chains(small_dataset):
    plain = make_predictor("markov", iterations=30, context=False, personal=False)
    plain.fit(small_dataset.episodes)
    assert list(plain.need_chains) == [EVERYONE] and plain.need_chains[EVERYONE] is plain.label_chain
    episode = small_dataset.episodes[0]
    plain.reset()
    for frame in list(episode.frames())[:300]:
        pred = plain.observe(frame)
        expected = plain.label_chain.forecast(plain._current, plain._elapsed / 30.0).astype(np.float32)
        assert np.array_equal(pred.need_probs, expected)


def test_each_enrolled_person_is_recognised_and_gets_their_chain(small_dataset):
    markov = make_predictor("markov", iterations=30)
    markov.fit(small_dataset.episodes)
    people = sorted({e.subject_id for e in small_dataset.episodes})
    assert sorted(markov.need_chains) == [EVERYONE, *people]
    for episode in small_dataset.episodes:
        _forecasts(markov, episode, 200)
        assert markov.person == episode.subject_id
    # the same next-segment prediction as without the options: the label chain's
    plain = make_predictor("markov", iterations=30, context=False, personal=False)
    plain.fit(small_dataset.episodes)
    episode = small_dataset.episodes[1]
    markov.reset(), plain.reset()
    for frame in list(episode.frames())[:300]:
        a, b = markov.observe(frame), plain.observe(frame)
        assert (a.current, a.next, a.confidence, a.horizon_s) == (
            b.current,
            b.next,
            b.confidence,
            b.horizon_s,
        )


def test_a_person_left_out_of_training_is_a_stranger(small_dataset):
    markov = make_predictor("markov", iterations=30)
    markov.fit([e for e in small_dataset.episodes if e.subject_id != 3])
    stranger = next(e for e in small_dataset.episodes if e.subject_id == 3)
    _forecasts(markov, stranger, 300)
    assert markov.person is None


def test_a_checkpoint_without_the_need_chains_is_refused(small_dataset, tmp_path):
    plain = make_predictor("markov", iterations=30, context=False, personal=False)
    plain.fit(small_dataset.episodes)
    plain.save(tmp_path / "old.npz")
    meta = tmp_path / "old.json"
    info = json.loads(meta.read_text())
    for key in ("context", "personal", "person_prior_weight"):  # as an older version wrote it
        info["config"].pop(key)
    meta.write_text(json.dumps(info))
    with pytest.raises(CheckpointError, match="lacks.*fit the predictor again"):
        make_predictor("markov").load(tmp_path / "old.npz")
    with pytest.raises(ValueError, match="person_prior_weight"):
        make_predictor("markov", person_prior_weight=0.0)
