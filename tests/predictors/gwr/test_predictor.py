"""The gwr predictor end to end on a small dataset: trains, predicts valid tuples, round-trips."""

import numpy as np
import pytest

from hoi_assist_env.evaluation.prediction import run_episode
from hoi_assist_env.predictors import make_predictor
from hoi_assist_env.predictors.gwr import GWR
from hoi_assist_env.predictors.gwr.objects import involved_object, involved_objects, label_every_unit
from hoi_assist_env.predictors.gwr.readouts import frames_to_boundary
from hoi_assist_env.vocabulary import LABELS


@pytest.fixture(scope="module")
def trained(small_dataset):
    predictor = make_predictor("gwr", epochs=1, stride=2)
    predictor.fit([e for e in small_dataset.episodes if e.subject_id != 1])
    return predictor


def test_hierarchy_is_built_and_bounded(trained):
    assert 2 <= trained.gwr_p.n_neurons <= 600 and 2 <= trained.gwr_m.n_neurons <= 600
    objects = trained.objects
    assert objects.net.n_neurons >= 2 and np.all(objects.object_of_unit[: objects.net.size] < 9)
    assert 2 <= trained.gwr_a.n_neurons <= 1000
    assert trained.components == 5  # window 15, lag 3: t, t-3, ..., t-12
    assert trained.gwr_a.dim == 2 * 33 * 5 + 9


def test_online_predictions_are_valid_and_beat_chance(trained, small_dataset):
    episode = [e for e in small_dataset.episodes if e.subject_id == 1][0]
    run = run_episode(trained, episode)
    assert np.all(run.current[:12] == -1), "no output before the window is full"
    valid = run.current[12:]
    assert np.all((valid >= -1) & (valid < len(LABELS)))
    assert np.mean(valid == episode.labels[12:]) > 0.25  # 30 labels: chance is a few percent
    assert np.all((run.confidence >= 0) & (run.confidence <= 1))


def test_save_load_gives_identical_predictions(trained, small_dataset, tmp_path):
    trained.save(tmp_path / "gwr.npz")
    restored = make_predictor("gwr")
    restored.load(tmp_path / "gwr.npz")
    assert restored.config() == trained.config()
    episode = small_dataset.episodes[0]
    a, b = run_episode(trained, episode), run_episode(restored, episode)
    np.testing.assert_array_equal(a.current, b.current)
    np.testing.assert_array_equal(a.next, b.next)


def test_a_checkpoint_without_the_newer_arrays_is_refused_clearly(trained, tmp_path):
    from hoi_assist_env.predictors.checkpoint import CheckpointError

    trained.save(tmp_path / "gwr.npz")
    arrays = dict(np.load(tmp_path / "gwr.npz"))
    del arrays["next_links"]
    np.savez(tmp_path / "gwr.npz", **arrays)
    with pytest.raises(CheckpointError, match="next_links"):
        make_predictor("gwr").load(tmp_path / "gwr.npz")


def test_involved_object_prefers_the_held_one(small_dataset):
    frames = list(small_dataset.episodes[0].frames())
    held = [f for f in frames if np.any(f.held >= 0)]
    assert held and involved_object(held[0]) == int(held[0].held[held[0].held >= 0][0])


def test_bad_options_are_refused():
    with pytest.raises(ValueError, match="window"):
        make_predictor("gwr", window=2, lag=3)
    with pytest.raises(ValueError, match="object_weight"):
        make_predictor("gwr", object_weight=0.0)
    with pytest.raises(ValueError, match="link_epochs"):
        make_predictor("gwr", epochs=3, link_epochs=4)
    with pytest.raises(ValueError, match="horizon_s"):
        make_predictor("gwr", horizon_s=0.0)
    with pytest.raises(RuntimeError, match="not trained"):
        make_predictor("gwr").observe(_any_frame())


def _any_frame():
    from hoi_assist_env.perception.frame import Frame

    return Frame(
        0.0,
        np.zeros((11, 3)),
        np.zeros((11, 2)),
        np.full((9, 4), np.nan),
        np.full((9, 3), np.nan),
        np.zeros(9, bool),
        np.array([-1, -1]),
    )


def test_generation_follows_the_chain_and_renders(trained, tmp_path):
    from hoi_assist_env.cli import main
    from hoi_assist_env.vocabulary import label_id

    poses, labels = trained.generate(label_id("pick_up", "can"))
    assert poses.ndim == 3 and poses.shape[1:] == (11, 3) and len(labels) == len(poses) >= 1
    assert labels[0] == label_id("pick_up", "can")
    assert np.all(np.isfinite(poses)) and np.abs(poses).max() < 1.5  # metres around the torso
    trained.save(tmp_path / "g.npz")

    def generate(out):
        return main(
            [
                "gwr",
                "generate",
                "--checkpoint",
                str(tmp_path / "g.npz"),
                "--start",
                "pick_up",
                "can",
                "--out",
                str(out),
            ]
        )

    assert generate(tmp_path / "g.png") == 0
    assert (tmp_path / "g.png").stat().st_size > 1000
    assert generate(tmp_path / "g.gif") == 2  # refused in one line: "--out must end in .mp4 or .png"


def test_beam_readout_table_is_a_distribution(trained):
    mass, _ = trained.beam_table()
    assert mass.shape == (trained.gwr_a.size, len(LABELS))
    assert np.all(mass >= 0) and np.all(mass.sum(axis=1) <= 1.0 + 1e-9)
    labels = [trained.gwr_a.label_of(u) for u in range(trained.gwr_a.size)]
    for u, lab in enumerate(labels):
        if lab >= 0:
            assert mass[u, lab] == 0.0, "the next label differs from the unit's own"


def test_every_readout_predicts_valid_tuples(trained, small_dataset):
    episode = [e for e in small_dataset.episodes if e.subject_id == 1][0]
    default = trained.options["readout"]
    try:
        for readout in ("strongest", "beam", "next_links"):
            trained.options["readout"] = readout  # read-outs share the trained networks
            run = run_episode(trained, episode)
            assert np.all((run.next >= -1) & (run.next < len(LABELS)))
            assert np.all(run.next[run.next >= 0] != run.current[run.next >= 0])
            assert np.any(run.next >= 0)
    finally:
        trained.options["readout"] = default
    with pytest.raises(ValueError, match="readout"):
        make_predictor("gwr", readout="psychic")


def test_next_links_are_normalised_label_links_of_the_next_segment(trained):
    links = trained.next_links
    assert links.shape == (trained.gwr_a.size, len(LABELS)) and np.all(links >= 0)
    assert links.sum() > 0
    assert np.all(trained.frames_to_next >= 0)


def test_frames_to_boundary_counts_down_within_each_segment():
    assert frames_to_boundary(np.array([0, 0, 0, 4, 4, 2])).tolist() == [3, 2, 1, 2, 1, 1]


def test_units_without_votes_take_their_nearest_voted_units_class():
    net = GWR(1)
    for x in (0.0, 1.0, 10.0, 11.0):
        net._add_neuron(np.array([x]))
    votes = np.zeros((4, 3))
    votes[0, 2] = 3.0  # unit at 0 -> class 2
    votes[3, 1] = 1.0  # unit at 11 -> class 1
    assert label_every_unit(net, votes).tolist() == [2, 2, 1, 1]


def test_label_ahead_follows_the_strongest_links(trained, small_dataset):
    trained.reset()
    assert trained.label_ahead() == -1  # nothing observed yet
    episode = [e for e in small_dataset.episodes if e.subject_id == 1][0]
    for frame in list(episode.frames())[:40]:
        trained.observe(frame)
    steps = trained.steps_for(0.5)
    assert steps == int(np.ceil(15 / trained.dwell))
    end = trained.gwr_a.follow(trained._unit, steps)[-1]
    assert trained.label_ahead(0.5) == trained.gwr_a.label_of(end)
    with pytest.raises(ValueError, match="horizon"):
        trained.steps_for(0.0)


def test_link_epochs_keep_only_the_last_epochs_links(small_dataset):
    train = [e for e in small_dataset.episodes if e.subject_id != 1]
    one = make_predictor("gwr", epochs=2, stride=8, link_epochs=1)
    one.fit(train)
    both = make_predictor("gwr", epochs=2, stride=8)
    both.fit(train)
    assert np.array_equal(one.gwr_a.weights, both.gwr_a.weights)  # same training of the neurons
    np.testing.assert_allclose(2 * one.gwr_a.label_counts, both.gwr_a.label_counts)


def test_batch_segments_are_what_the_online_path_sees(trained, small_dataset):
    episode = [e for e in small_dataset.episodes if e.subject_id == 1][0]
    batch = [involved_object(f) for f in episode.frames()]
    assert (
        batch
        == involved_objects(
            episode.held, episode.skeleton_3d, episode.object_positions, episode.object_visible
        ).tolist()
    )
    frames, data = trained._segments(episode)
    assert frames[0] == 12 and data.shape == (episode.n_frames - 12, trained.gwr_a.dim)
    trained.reset()
    online = []
    for frame in episode.frames():
        trained.observe(frame)
        online.append(trained._unit)
    assert online[12:] == trained.gwr_a.best_batch(data).tolist()


def test_the_papers_object_context_merges_the_objects_near_the_hands_without_held():
    from hoi_assist_env.predictors.gwr.network import GWRParams
    from hoi_assist_env.predictors.gwr.objects import NEAR_HAND_M, ObjectClasses, objects_near_hands
    from hoi_assist_env.skeleton import HAND_L, HAND_R

    skeleton = np.zeros((1, 11, 3))
    skeleton[0, HAND_R] = [0.0, 0.0, 1.0]
    skeleton[0, HAND_L] = [5.0, 0.0, 1.0]
    positions = np.full((1, 9, 3), 10.0)
    positions[0, 2] = [0.1, 0.0, 1.0]  # in the right hand's reach
    positions[0, 4] = [5.0, 0.5 * NEAR_HAND_M, 1.0]  # near the left hand
    positions[0, 6] = [0.05, 0.0, 1.0]  # near, but not visible
    visible = np.ones((1, 9), dtype=bool)
    visible[0, 6] = False
    near = objects_near_hands(skeleton, positions, visible)
    assert near.tolist() == [[k in (2, 4) for k in range(9)]]
    classes = np.array([0, 1, 7, 3, 5, 5, 6, 7, 8])  # what GWR_o recognises each object as
    merged = ObjectClasses._encode(near, classes)
    assert np.flatnonzero(merged[0]).tolist() == [5, 7], "both near objects' classes, merged"
    held = ObjectClasses(GWRParams(), 10, "held")
    rows = held._context_rows(np.array([[4, -1]]), skeleton, positions, visible)
    assert np.flatnonzero(rows[0]).tolist() == [4], "the held context: the object in the hand alone"
    paper = ObjectClasses(GWRParams(), 10, "near_hands")
    rows = paper._context_rows(np.array([[-1, -1]]), skeleton, positions, visible)
    assert np.flatnonzero(rows[0]).tolist() == [2, 4], "near_hands reads no held state"
    with pytest.raises(ValueError, match="object_context must be one of"):
        make_predictor("gwr", object_context="nearest")


def test_merged_contexts_are_told_apart_by_their_set(small_dataset):
    from hoi_assist_env.predictors.gwr.associative import AssociativeGWR

    sets = AssociativeGWR(12, 3, 3, object_sets=True)
    parts = np.array([[1.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.9, 0.6, 0.2]])
    assert sets.object_identity(parts).tolist() == [5, 1, -1, 3]
    single = AssociativeGWR(12, 3, 3)
    assert single.object_identity(parts).tolist() == [0, 0, -1, 0], "one-hot contexts: the largest entry"
    predictor = make_predictor("gwr", epochs=1, stride=4, object_context="near_hands")
    predictor.fit([e for e in small_dataset.episodes if e.subject_id != 1])
    episode = [e for e in small_dataset.episodes if e.subject_id == 1][0]
    _, data = predictor._segments(episode)
    contexts = data[:, -9:]
    assert contexts.sum(axis=1).max() >= 1 and set(np.unique(contexts)) <= {0.0, 1.0}
    run = run_episode(predictor, episode)
    assert np.all((run.current[12:] >= -1) & (run.current[12:] < len(LABELS)))
