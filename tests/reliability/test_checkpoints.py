"""Checkpoints are checked when loaded: forged configurations and arrays that do not fit are
refused with a CheckpointError, and a failed load leaves the predictor as it was."""

import json

import numpy as np
import pytest

from hoi_assist_env.predictors import CheckpointError, make_predictor


@pytest.fixture(scope="module")
def markov(small_dataset):
    p = make_predictor("markov", iterations=30)
    p.fit(small_dataset.episodes)
    return p


def _saved(predictor, tmp_path):
    predictor.save(tmp_path / "m")
    return tmp_path / "m.npz", tmp_path / "m.json"


def _rewrite(npz_path, **changes):
    with np.load(npz_path) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays.update(changes)
    np.savez(npz_path, **arrays)


def _predictions(predictor, episode):
    predictor.reset()
    return [(p.current, p.next, p.confidence) for p in map(predictor.observe, list(episode.frames())[:120])]


@pytest.mark.parametrize(
    ("arrays", "message"),
    [
        ({"recogniser_weights": lambda a: np.full_like(a, np.nan)}, "recogniser_weights must be .* finite"),
        ({"recogniser_bias": lambda a: a[:5]}, "recogniser_bias must be"),
        ({"transitions": lambda a: a[:5, :5]}, "transitions"),
    ],
)
def test_arrays_that_do_not_fit_are_refused_and_the_predictor_is_unchanged(
    markov, small_dataset, tmp_path, arrays, message
):
    npz_path, _ = _saved(markov, tmp_path)
    with np.load(npz_path) as npz:
        _rewrite(npz_path, **{k: change(npz[k]) for k, change in arrays.items()})
    before = _predictions(markov, small_dataset.episodes[0])
    with pytest.raises(CheckpointError, match=message):
        markov.load(npz_path)
    assert _predictions(markov, small_dataset.episodes[0]) == before


@pytest.mark.parametrize(
    ("config", "message"),
    [
        ({"crystal_ball": True}, "configuration does not fit 'markov'.*crystal_ball"),
        ({"commit_threshold": 7.0}, "configuration does not fit 'markov'.*commit_threshold"),
    ],
)
def test_a_forged_configuration_is_refused(markov, tmp_path, config, message):
    npz_path, json_path = _saved(markov, tmp_path)
    meta = json.loads(json_path.read_text())
    json_path.write_text(json.dumps({**meta, "config": {**meta["config"], **config}}))
    fresh = make_predictor("markov")
    with pytest.raises(CheckpointError, match=message):
        fresh.load(npz_path)
    assert fresh.commit_threshold == 0.5 and not fresh.recogniser.fitted


def test_a_good_checkpoint_still_loads(markov, small_dataset, tmp_path):
    npz_path, _ = _saved(markov, tmp_path)
    again = make_predictor("markov")
    again.load(npz_path)
    assert _predictions(again, small_dataset.episodes[0]) == _predictions(markov, small_dataset.episodes[0])
