"""Dataset generation, the on-disk format, errors for bad directories, splits."""

import json

import numpy as np
import pytest

from hoi_assist_env.data import DatasetError, generate_dataset, leave_one_subject_out, load_dataset
from hoi_assist_env.data.episode import ARRAY_SPECS
from hoi_assist_env.data.storage import FORMAT
from hoi_assist_env.vocabulary import LABELS


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("ds") / "small"
    generate_dataset(out, subjects=2, episodes_per_subject=1, seed=4, n_activities=2, progress=False)
    return out


def test_format_and_metadata(dataset_dir):
    meta = json.loads((dataset_dir / "metadata.json").read_text())
    assert meta["format"] == FORMAT and meta["frame_rate"] == 30 and meta["seed"] == 4
    assert meta["vocabulary"]["labels"][1] == ["pick_up", "mug"]
    assert len(meta["subjects"]) == 2 and meta["camera"]["width"] == 640
    assert {"package_version", "noise", "skeleton_joints", "arrays", "episodes"} <= set(meta)
    dataset = load_dataset(dataset_dir)
    assert dataset.subjects == [1, 2]
    for ep in dataset.episodes:
        for name, (dtype, trailing) in ARRAY_SPECS.items():
            a = getattr(ep, name)
            assert a.dtype == np.dtype(dtype) and a.shape == (ep.n_frames, *trailing)
        assert np.all((ep.labels >= 0) & (ep.labels < len(LABELS)))
        frames = list(ep.frames())
        assert len(frames) == ep.n_frames and frames[0].truth is None


def test_same_seed_same_dataset_bit_for_bit(dataset_dir, tmp_path):
    again = generate_dataset(
        tmp_path / "again", subjects=2, episodes_per_subject=1, seed=4, n_activities=2, progress=False
    )
    a, b = load_dataset(dataset_dir), load_dataset(again)
    for ea, eb in zip(a.episodes, b.episodes):
        for name in (*ARRAY_SPECS, "script"):
            np.testing.assert_array_equal(getattr(ea, name), getattr(eb, name))
    other = generate_dataset(
        tmp_path / "other", subjects=1, episodes_per_subject=1, seed=5, n_activities=2, progress=False
    )
    assert not np.array_equal(
        load_dataset(other).episodes[0].skeleton_3d[:50], a.episodes[0].skeleton_3d[:50]
    )


def test_existing_directories_are_protected(dataset_dir, tmp_path):
    with pytest.raises(DatasetError, match="not empty"):
        generate_dataset(dataset_dir, subjects=1, episodes_per_subject=1, progress=False)
    foreign = tmp_path / "photos"
    foreign.mkdir()
    (foreign / "holiday.jpg").write_text("precious")
    with pytest.raises(DatasetError, match="not a hoi-assist dataset"):
        generate_dataset(foreign, subjects=1, episodes_per_subject=1, overwrite=True, progress=False)
    assert (foreign / "holiday.jpg").read_text() == "precious"


def test_bad_directories_get_clear_errors(dataset_dir, tmp_path):
    with pytest.raises(DatasetError, match="does not exist"):
        load_dataset(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetError, match="no metadata.json"):
        load_dataset(tmp_path / "empty")
    bad = tmp_path / "bad_json"
    bad.mkdir()
    (bad / "metadata.json").write_text("{ not json")
    with pytest.raises(DatasetError, match="corrupt metadata"):
        load_dataset(bad)
    (bad / "metadata.json").write_text(json.dumps({"format": "something-else"}))
    with pytest.raises(DatasetError, match="not a hoi-assist dataset"):
        load_dataset(bad)


def _copy(src, dst):
    import shutil

    shutil.copytree(src, dst)
    return dst


def test_corrupt_or_foreign_contents(dataset_dir, tmp_path):
    vocab = _copy(dataset_dir, tmp_path / "vocab")
    meta = json.loads((vocab / "metadata.json").read_text())
    meta["vocabulary"]["labels"][1] = ["pick_up", "spoon"]
    (vocab / "metadata.json").write_text(json.dumps(meta))
    with pytest.raises(DatasetError, match="vocabulary differs"):
        load_dataset(vocab)

    corrupt = _copy(dataset_dir, tmp_path / "corrupt")
    episode = sorted((corrupt / "episodes").glob("*.npz"))[0]
    episode.write_bytes(b"garbage")
    with pytest.raises(DatasetError, match="corrupt"):
        load_dataset(corrupt)

    missing = _copy(dataset_dir, tmp_path / "missing")
    episode = sorted((missing / "episodes").glob("*.npz"))[0]
    arrays = dict(np.load(episode))
    arrays.pop("labels")
    np.savez(episode, **arrays)
    with pytest.raises(DatasetError, match="lacks array"):
        load_dataset(missing)

    shapes = _copy(dataset_dir, tmp_path / "shapes")
    episode = sorted((shapes / "episodes").glob("*.npz"))[0]
    arrays = dict(np.load(episode))
    arrays["skeleton_3d"] = arrays["skeleton_3d"][:, :5]
    np.savez(episode, **arrays)
    with pytest.raises(DatasetError, match="skeleton_3d"):
        load_dataset(shapes)


def test_leave_one_subject_out(dataset_dir):
    dataset = load_dataset(dataset_dir)
    folds = leave_one_subject_out(dataset.episodes)
    assert [f.test_subject for f in folds] == [1, 2]
    for fold in folds:
        assert all(e.subject_id == fold.test_subject for e in fold.test)
        assert all(e.subject_id != fold.test_subject for e in fold.train)
        assert len(fold.train) + len(fold.test) == len(dataset.episodes)
    with pytest.raises(ValueError, match="at least 2 subjects"):
        leave_one_subject_out([e for e in dataset.episodes if e.subject_id == 1])


def test_bad_arguments():
    with pytest.raises(ValueError, match="subjects"):
        generate_dataset("/tmp/never", subjects=7, progress=False)
    with pytest.raises(ValueError, match="noise"):
        generate_dataset("/tmp/never", noise="loud", progress=False)


@pytest.mark.slow
def test_video_option_renders_each_episode_with_the_truth(tmp_path):
    import imageio.v2 as imageio

    out = generate_dataset(
        tmp_path / "video",
        subjects=1,
        episodes_per_subject=1,
        seed=1,
        n_activities=1,
        video=True,
        progress=False,
    )
    (video,) = (out / "videos").glob("*.mp4")
    episode = load_dataset(out).episodes[0]
    reader = imageio.get_reader(video)
    assert reader.count_frames() == episode.n_frames
    first = reader.get_data(0)
    assert first.shape == (480, 640, 3)
    assert first[:14].mean() < 60 and first[3:14, 6:200].max() > 200  # the caption band and its text


def test_the_human_box_is_recorded_and_optional(dataset_dir, tmp_path):
    meta = json.loads((dataset_dir / "metadata.json").read_text())
    assert "human_box" in meta["arrays"]
    episode = load_dataset(dataset_dir).episodes[0]
    box = episode.human_box
    assert box.shape == (episode.n_frames, 4) and box.dtype == np.float32
    assert np.all(box[:, 2:] > box[:, :2]), "x_max > x_min and y_max > y_min"
    assert next(episode.frames()).human_box.shape == (4,)

    older = _copy(dataset_dir, tmp_path / "older")  # as written before the box existed
    for file in (older / "episodes").glob("*.npz"):
        arrays = dict(np.load(file))
        arrays.pop("human_box")
        np.savez(file, **arrays)
    old = load_dataset(older).episodes[0]
    assert old.human_box is None and next(old.frames()).human_box is None
    np.testing.assert_array_equal(old.skeleton_2d, episode.skeleton_2d)

    partial = _copy(dataset_dir, tmp_path / "partial")
    file = sorted((partial / "episodes").glob("*.npz"))[0]
    arrays = dict(np.load(file))
    arrays["human_box"][3, 1] = np.nan
    np.savez(file, **arrays)
    with pytest.raises(DatasetError, match="human_box rows must be all finite or all NaN"):
        load_dataset(partial)


def test_visual_crops_are_recorded_on_request_and_leave_every_other_array_alone(dataset_dir, tmp_path):
    from hoi_assist_env.perception.crops import CROP_PX, N_ENTITIES, VISUAL_STRIDE

    visual = generate_dataset(
        tmp_path / "visual",
        subjects=2,
        episodes_per_subject=1,
        seed=4,
        n_activities=2,
        progress=False,
        visual=True,
    )
    plain = load_dataset(dataset_dir)
    for with_crops, without in zip(load_dataset(visual).episodes, plain.episodes):
        for name, a in without.arrays().items():
            np.testing.assert_array_equal(with_crops.arrays()[name], a, err_msg=name)
        assert without.visual_crops is None
        frames, crops = with_crops.visual_frames, with_crops.visual_crops
        np.testing.assert_array_equal(frames, np.arange(0, with_crops.n_frames, VISUAL_STRIDE))
        assert crops.shape == (len(frames), N_ENTITIES, CROP_PX, CROP_PX, 3) and crops.dtype == np.uint8
        assert crops[:, 0].any(axis=(1, 2, 3)).all(), "the human is in every crop set"
        carried = [f.visual_crops is not None for f in with_crops.frames()]
        assert np.flatnonzero(carried).tolist() == frames.tolist()

    broken = _copy(visual, tmp_path / "broken")
    file = sorted((broken / "episodes").glob("*.npz"))[0]
    arrays = dict(np.load(file))
    arrays["visual_frames"] = arrays["visual_frames"][::-1].copy()
    np.savez(file, **arrays)
    with pytest.raises(DatasetError, match="visual_frames must increase"):
        load_dataset(broken)
    arrays.pop("visual_frames")
    np.savez(file, **arrays)
    with pytest.raises(DatasetError, match="visual_crops without"):
        load_dataset(broken)
