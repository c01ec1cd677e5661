"""``gwr``'s need forecast along GWR_a's chain: exact on a known chain, valid on a trained network."""

import numpy as np
import pytest

from hoi_assist_env.evaluation.anticipation import run_forecasts
from hoi_assist_env.predictors import NEED_HORIZONS_S, check_need_probs, make_predictor
from hoi_assist_env.predictors.gwr.needs import ChainNeeds, matrix_power, step_matrix
from hoi_assist_env.vocabulary import FETCHABLE_OBJECTS, LABELS, label_id

MUG = FETCHABLE_OBJECTS.index("mug")
IDLE, PICK_MUG = label_id("idle", None), label_id("pick_up", "mug")


def _two_units(steps_per_s: int) -> ChainNeeds:
    """Unit 0 (idle) leaves for unit 1 (pick up the mug) with probability 0.1 per step; unit 1 stays."""
    temporal = np.array([[9.0, 1.0], [0.0, 5.0]])
    labels = np.zeros((2, len(LABELS)))
    labels[0, IDLE], labels[1, PICK_MUG] = 1.0, 2.0  # Eq. 6 weights: only their row shares matter
    return ChainNeeds(temporal, np.array([True, True]), labels, steps_per_s, NEED_HORIZONS_S)


@pytest.mark.parametrize("steps_per_s", [1, 2, 5])
def test_the_forecast_is_exact_on_a_known_chain(steps_per_s):
    chain = _two_units(steps_per_s)
    h = np.asarray(NEED_HORIZONS_S)
    np.testing.assert_allclose(chain.forecast(0, IDLE)[MUG], 1.0 - 0.9 ** (steps_per_s * h), rtol=1e-5)
    assert np.all(chain.forecast(0, IDLE)[np.arange(len(FETCHABLE_OBJECTS)) != MUG] == 0.0)
    # Seen from inside "pick up the mug", that need is not the next one; seen from idle it is.
    assert np.all(chain.forecast(1, PICK_MUG) == 0.0)
    assert np.all(chain.forecast(1, IDLE)[MUG] == 1.0)
    check_need_probs(chain.forecast(0, IDLE), "chain")
    # read from the next segment's label (the next_links read-out) nothing is left out
    temporal, labels = np.array([[9.0, 1.0], [0.0, 5.0]]), np.zeros((2, len(LABELS)))
    labels[0, IDLE], labels[1, PICK_MUG] = 1.0, 2.0
    nxt = ChainNeeds(
        temporal, np.array([True, True]), labels, steps_per_s, NEED_HORIZONS_S, exclude_current=False
    )
    assert np.all(nxt.forecast(1, PICK_MUG)[MUG] == 1.0)


def test_the_step_matrix_keeps_self_links_and_ends_chains_in_place():
    temporal = np.array([[1.0, 3.0, 0.0], [0.0, 0.0, 0.0], [2.0, 0.0, 2.0]])
    alive = np.array([True, True, False])
    step = step_matrix(temporal, alive)
    np.testing.assert_allclose(step, [[0.25, 0.75, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(matrix_power(step, 5), np.linalg.matrix_power(step, 5))
    with pytest.raises(ValueError, match="exponent"):
        matrix_power(step, 0)
    with pytest.raises(ValueError, match="whole positive seconds"):
        ChainNeeds(temporal, alive, np.zeros((3, len(LABELS))), 1, (2.5,))


def test_a_trained_network_forecasts_every_frame_validly(small_dataset):
    predictor = make_predictor("gwr", epochs=1, stride=2)
    predictor.fit([e for e in small_dataset.episodes if e.subject_id != 1])
    run = run_forecasts(predictor, small_dataset.episodes[0])  # checks every frame's forecast
    assert run.probs.shape == (
        small_dataset.episodes[0].n_frames,
        len(FETCHABLE_OBJECTS),
        len(NEED_HORIZONS_S),
    )
    assert run.probs.max() > 0.0 and np.all(np.diff(run.probs, axis=2) >= 0)
    rolled = predictor.rollout(20.0)  # from the episode's last frame
    assert rolled.shape == (600,) and np.all((rolled >= -1) & (rolled < len(LABELS)))
    assert rolled[0] == predictor.gwr_a.label_of(predictor._unit)
    assert run.long_term is not None and run.long_term.sum() > 0


def test_the_next_links_read_out_chains_validly_and_is_an_option(small_dataset):
    train = [e for e in small_dataset.episodes if e.subject_id != 1]
    chained = make_predictor("gwr", epochs=1, stride=2, need_readout="next_links")
    chained.fit(train)
    run = run_forecasts(chained, small_dataset.episodes[0])  # checks every frame's forecast
    default = make_predictor("gwr", epochs=1, stride=2)
    default.fit(train)
    own = run_forecasts(default, small_dataset.episodes[0])
    assert run.probs.max() > 0.0 and not np.array_equal(run.probs, own.probs)
    assert chained.config()["need_readout"] == "next_links" and default.config()["need_readout"] == "labels"
    with pytest.raises(ValueError, match=r"need_readout must be one of \['labels', 'next_links'\]"):
        make_predictor("gwr", need_readout="strongest")
