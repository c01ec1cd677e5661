"""A dataset is checked against itself when loaded: foreign, duplicated, swapped, inconsistent or
non-finite content is refused naming the problem, never counted or trained on."""

import json
import shutil

import numpy as np
import pytest

from hoi_assist_env.data import load_dataset
from hoi_assist_env.data.episode import ARRAY_SPECS, OPTIONAL_ARRAY_SPECS
from hoi_assist_env.data.storage import DatasetError


@pytest.fixture
def copy(small_dataset, tmp_path):
    out = tmp_path / "ds"
    shutil.copytree(small_dataset.path, out)
    return out


def _meta(path):
    return json.loads((path / "metadata.json").read_text())


def _write_meta(path, meta):
    (path / "metadata.json").write_text(json.dumps(meta))


def _edit_arrays(path, file, **changes):
    with np.load(path / file) as npz:
        arrays = {k: npz[k] for k in npz.files}
    for name, change in changes.items():
        arrays[name] = change(arrays[name])
    np.savez(path / file, **arrays)


def test_the_intact_copy_loads(copy, small_dataset):
    assert len(load_dataset(copy).episodes) == len(small_dataset.episodes)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda m: {**m, "episodes": m["episodes"] + m["episodes"][:1]}, "twice"),
        (lambda m: {**m, "episodes": []}, "lists no episodes"),
        (lambda m: {k: v for k, v in m.items() if k != "episodes"}, "lists no episodes"),
        (
            lambda m: {**m, "episodes": [{**m["episodes"][0], "file": "../elsewhere/s1_e0000.npz"}]},
            "points outside",
        ),
        (lambda m: {**m, "episodes": [{**m["episodes"][0], "subject": 5}]}, "files swapped or relabelled"),
        (
            lambda m: {**m, "episodes": [{**m["episodes"][0], "file": m["episodes"][1]["file"]}]},
            "files swapped",
        ),
        (
            lambda m: {**m, "episodes": [{**m["episodes"][0], "n_frames": 7}]},
            "does not match its metadata.json",
        ),
        (
            lambda m: {**m, "episodes": [{**m["episodes"][0], "script": [0]}]},
            "does not match its metadata.json",
        ),
    ],
)
def test_metadata_that_contradicts_the_files_is_refused(copy, edit, message):
    _write_meta(copy, edit(_meta(copy)))
    with pytest.raises(DatasetError, match=message):
        load_dataset(copy)


def _nan_at(index):
    def change(a):
        a = a.copy()
        a[index] = np.nan
        return a

    return change


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"skeleton_3d": _nan_at((5, 2, 1))}, "skeleton_3d holds NaN"),
        (
            {"skeleton_2d": lambda a: np.where(a > 0, np.inf, a).astype(a.dtype)},
            "skeleton_2d holds NaN or infinite",
        ),
        ({"time": _nan_at(3)}, "time holds NaN"),
        ({"time": lambda a: a[::-1].copy()}, "time does not increase"),
        ({"held": lambda a: np.full_like(a, 40)}, "held holds object indices"),
        ({"object_appearance": lambda a: np.full_like(a, np.inf)}, "object_appearance holds infinite"),
    ],
)
def test_values_no_recorder_writes_are_refused(copy, changes, message):
    file = _meta(copy)["episodes"][0]["file"]
    _edit_arrays(copy, file, **changes)
    with pytest.raises(DatasetError, match=message):
        load_dataset(copy)


def test_a_visible_object_without_a_finite_box_and_a_zero_frame_episode_are_refused(copy):
    meta = _meta(copy)
    file = meta["episodes"][0]["file"]
    with np.load(copy / file) as npz:
        visible = npz["object_visible"]
    frame, obj = map(int, np.argwhere(visible)[0])
    _edit_arrays(copy, file, object_boxes=_nan_at((frame, obj, 0)))
    with pytest.raises(DatasetError, match="object_boxes of a visible object"):
        load_dataset(copy)
    empty = {name: (lambda a: a[:0]) for name in (*ARRAY_SPECS, *OPTIONAL_ARRAY_SPECS)}
    _edit_arrays(copy, file, **empty)
    meta["episodes"][0]["n_frames"] = 0
    _write_meta(copy, meta)
    with pytest.raises(DatasetError, match="has no frames"):
        load_dataset(copy)
