"""The on-disk dataset format: one ``.npz`` per episode, metadata in JSON.

Layout of a dataset directory::

    DIR/metadata.json                  format, version, vocabulary, subjects, camera, episodes
    DIR/episodes/s<subject>_e<index>.npz   the arrays of one episode (see data.episode)
    DIR/videos/s<subject>_e<index>.mp4     optional, with --video

``metadata.json`` carries: ``format`` ("hoi-assist-dataset"), ``format_version``, the package
version, the dataset ``seed``, ``frame_rate`` (30), the ``activity_set``, the ``noise`` setting
and its figures, the ``vocabulary`` (labels as [action, object] in id order, objects), the
``skeleton_joints``, the observer ``camera`` (intrinsics, pose, conventions), the ``subjects``
(body and motion figures, habits), an ``arrays`` table (shape, dtype, meaning) and the list of
``episodes`` (file, subject, index, frames, duration, script).

:func:`load_dataset` checks all of it and raises :class:`DatasetError` -- naming the problem --
for a missing, foreign or corrupt directory, a vocabulary this package does not share, an empty
episode list, an episode listed twice, an entry whose file lies outside ``episodes/`` or is not
the one its subject and index name (swapped or relabelled), an entry whose frame count or script
differ from its file's, or an episode file whose arrays are missing, malformed or hold values a
recorder cannot write (no frames; non-finite time, skeletons, or boxes and positions of visible
objects; time not increasing; held indices outside the objects; infinite appearance features;
a human box row partly NaN; visual crops without their frame indices or the other way round,
indices not increasing or outside the episode). The optional arrays
(``data.episode.OPTIONAL_ARRAY_SPECS``: the human box; ``VISUAL_ARRAY_SPECS``: the entity crops,
recorded with ``--visual``) may be absent -- datasets written before or without them load, with
None in their place.
"""

from __future__ import annotations

import json
import os
import shutil
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from hoi_assist_env import __version__
from hoi_assist_env.data.episode import ARRAY_SPECS, OPTIONAL_ARRAY_SPECS, VISUAL_ARRAY_SPECS, Episode
from hoi_assist_env.perception.appearance import N_APPEARANCE
from hoi_assist_env.skeleton import SKELETON_JOINTS
from hoi_assist_env.timing import CONTROL_HZ
from hoi_assist_env.vocabulary import LABELS, OBJECTS

FORMAT = "hoi-assist-dataset"
FORMAT_VERSION = 2

ARRAY_DOCS = {
    "time": "(T,) seconds since the episode start",
    "skeleton_3d": "(T, K, 3) joints in the torso frame (x right, y up, z away from the camera), metres",
    "skeleton_2d": "(T, K, 2) joints in observer pixels (u right, v down)",
    "object_boxes": "(T, O, 4) x_min, y_min, x_max, y_max in pixels; NaN when not visible",
    "object_positions": "(T, O, 3) object centres in the torso frame, metres; NaN when not visible",
    "object_visible": "(T, O) detection flags",
    "held": "(T, 2) vocabulary object index in the right / left hand, -1 empty",
    "labels": "(T,) ground-truth label id per frame (predictors must not read it)",
    "script": "(S,) planned segment labels, without the waits inserted at run time",
    "object_appearance": "(O, 17) colour and shape features of each object's crop in the observer image at the start; NaN when not in view",
    "human_box": "(T, 4) the human's box x_min, y_min, x_max, y_max in pixels; NaN when not in view (absent in datasets written before it)",
    "visual_frames": "(N,) the frames the entity crops were taken at (every 15th; only with --visual)",
    "visual_crops": "(N, E, 16, 16, 3) uint8 the human's and each object's crop of a 160 x 120 observer rendering at those frames; zeros for an entity not seen (only with --visual)",
}


class DatasetError(ValueError):
    """A dataset directory that cannot be read, with the reason."""


@dataclass
class Dataset:
    """A loaded dataset: its metadata and episodes."""

    path: Path
    metadata: dict
    episodes: list[Episode]

    @property
    def subjects(self) -> list[int]:
        return sorted({e.subject_id for e in self.episodes})


def vocabulary_metadata() -> dict:
    return {"labels": [list(label) for label in LABELS], "objects": list(OBJECTS)}


def episode_filename(subject_id: int, index: int) -> str:
    return f"s{subject_id}_e{index:04d}.npz"


def check_target(path: Path, overwrite: bool) -> None:
    """Refuse ``path`` as a dataset's destination before any work: a file, a non-empty directory
    without ``overwrite``, or with it one that is not a hoi-assist dataset or holds anything the
    dataset did not write (a user's file is never deleted)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise DatasetError(f"{path} exists and is not a directory")
    if not (path.exists() and any(path.iterdir())):
        return
    if not overwrite:
        raise DatasetError(f"{path} is not empty; choose another --out or pass --overwrite")
    meta = path / "metadata.json"
    if not meta.is_file() or _read_json(meta).get("format") != FORMAT:
        raise DatasetError(f"refusing to overwrite {path}: it is not a hoi-assist dataset")
    foreign = sorted(str(p.relative_to(path)) for p in path.rglob("*") if p not in _written_by(path))
    if foreign:
        raise DatasetError(
            f"refusing to overwrite {path}: it holds files the dataset did not write "
            f"({', '.join(foreign[:3])}{' ...' if len(foreign) > 3 else ''}); move them first"
        )


def _written_by(path: Path) -> set[Path]:
    """The files and folders a dataset in ``path`` wrote (by its metadata.json)."""
    meta = _read_json(path / "metadata.json")
    out = {path / "metadata.json", path / "episodes", path / "videos"}
    for entry in meta.get("episodes", []) if isinstance(meta.get("episodes"), list) else []:
        if isinstance(entry, dict) and isinstance(entry.get("file"), str):
            file = path / entry["file"]
            out |= {file, path / "videos" / file.with_suffix(".mp4").name}
    return out


def staging_directory(path: Path) -> Path:
    """A fresh directory beside ``path`` to build a dataset in (``episodes/`` made)."""
    path = Path(path)
    staging = path.parent / f".{path.name}.partial-{os.getpid()}"
    shutil.rmtree(staging, ignore_errors=True)
    (staging / "episodes").mkdir(parents=True)
    return staging


def replace_dataset(staging: Path, path: Path) -> None:
    """Move the dataset built in ``staging`` to ``path``; a dataset there (checked by
    :func:`check_target`) is swapped out first and its files deleted only then, so an interruption
    leaves the old dataset or the new one, never neither."""
    path = Path(path)
    if path.is_dir() and any(path.iterdir()):
        old = path.parent / f".{path.name}.old-{os.getpid()}"
        os.replace(path, old)
        os.replace(staging, path)
        for p in sorted(_written_by(old), key=lambda p: len(p.parts), reverse=True):
            if p.is_file():
                p.unlink()
            elif p.is_dir() and not any(p.iterdir()):
                p.rmdir()
        old.rmdir()
    else:
        if path.is_dir():
            path.rmdir()
        os.replace(staging, path)


def save_episode(path: Path, episode: Episode) -> Path:
    """Write one episode's arrays (compressed) into ``path/episodes``."""
    target = Path(path) / "episodes" / episode_filename(episode.subject_id, episode.index)
    np.savez_compressed(target, **episode.arrays())
    return target


def write_metadata(path: Path, episodes: list[Episode], extra: dict) -> Path:
    """Write ``metadata.json`` for the episodes saved in ``path``."""
    meta = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "package_version": __version__,
        "frame_rate": CONTROL_HZ,
        "vocabulary": vocabulary_metadata(),
        "skeleton_joints": list(SKELETON_JOINTS),
        "arrays": {
            name: ARRAY_DOCS[name]
            for name in (
                *ARRAY_SPECS,
                "script",
                "object_appearance",
                *OPTIONAL_ARRAY_SPECS,
                *VISUAL_ARRAY_SPECS,
            )
            if name not in {**OPTIONAL_ARRAY_SPECS, **VISUAL_ARRAY_SPECS}
            or all(getattr(e, name) is not None for e in episodes)
        },
        **extra,
        "episodes": [
            {
                "file": f"episodes/{episode_filename(e.subject_id, e.index)}",
                "subject": e.subject_id,
                "index": e.index,
                "n_frames": e.n_frames,
                "duration_s": round(e.duration_s, 4),
                "script": [int(x) for x in e.script],
            }
            for e in episodes
        ],
    }
    target = Path(path) / "metadata.json"
    tmp = target.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(meta, indent=1))
    tmp.replace(target)
    return target


def _read_json(path: Path) -> dict:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise DatasetError(f"corrupt metadata file {path}: {err}") from None


def load_dataset(path: str | Path) -> Dataset:
    """Read a dataset directory written by ``hoi-assist dataset``."""
    path = Path(path)
    if not path.is_dir():
        raise DatasetError(f"no dataset at {path}: the directory does not exist")
    meta_path = path / "metadata.json"
    if not meta_path.is_file():
        raise DatasetError(f"{path} is not a hoi-assist dataset: it has no metadata.json")
    meta = _read_json(meta_path)
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise DatasetError(
            f"{path} is not a hoi-assist dataset: metadata.json has format {meta.get('format')!r}"
            if isinstance(meta, dict)
            else f"{meta_path} is not a JSON object"
        )
    if meta.get("format_version") != FORMAT_VERSION:
        raise DatasetError(
            f"dataset format version {meta.get('format_version')} is not supported (this package reads {FORMAT_VERSION})"
        )
    if meta.get("vocabulary") != vocabulary_metadata():
        raise DatasetError(
            "the dataset's vocabulary differs from this package's; regenerate it with this version"
        )
    entries = meta.get("episodes")
    if not isinstance(entries, list) or not entries:
        raise DatasetError(f"{meta_path} lists no episodes (its 'episodes' entry is missing or empty)")
    episodes, seen = [], {}
    for entry in entries:
        episode = _load_episode(path, entry, meta.get("activity_set", "daily"), int(meta.get("seed", 0)))
        key = (episode.subject_id, episode.index)
        if key in seen:
            raise DatasetError(
                f"{meta_path} lists subject {key[0]} episode {key[1]} twice ({seen[key]} and {entry['file']})"
            )
        seen[key] = entry["file"]
        episodes.append(episode)
    return Dataset(path, meta, episodes)


def _load_episode(root: Path, entry: dict, activity_set: str, seed: int) -> Episode:
    try:
        file = root / entry["file"]
        subject, index = int(entry["subject"]), int(entry["index"])
        n_listed, script_listed = int(entry["n_frames"]), [int(x) for x in entry["script"]]
    except (KeyError, TypeError, ValueError) as err:
        raise DatasetError(f"malformed episode entry in metadata.json: {entry!r} ({err})") from None
    if not file.resolve().is_relative_to((root / "episodes").resolve()):
        raise DatasetError(f"episode entry {entry['file']!r} points outside {root / 'episodes'}")
    if file.name != episode_filename(subject, index):
        raise DatasetError(
            f"episode entry {entry['file']!r} is listed as subject {subject} episode {index}, whose file "
            f"is {episode_filename(subject, index)} (files swapped or relabelled?)"
        )
    if not file.is_file():
        raise DatasetError(f"episode file {file} listed in metadata.json is missing")
    try:
        with np.load(file, allow_pickle=False) as npz:
            arrays = {name: npz[name] for name in (*ARRAY_SPECS, "script", "object_appearance")}
            optional = (*OPTIONAL_ARRAY_SPECS, *VISUAL_ARRAY_SPECS)
            arrays.update({name: npz[name] for name in optional if name in npz.files})
    except KeyError as err:
        raise DatasetError(f"episode file {file} lacks array {err}") from None
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as err:
        raise DatasetError(f"episode file {file} is corrupt: {err}") from None
    n = arrays["labels"].shape[0] if arrays["labels"].ndim == 1 else -1
    for name, (dtype, trailing) in {**ARRAY_SPECS, **OPTIONAL_ARRAY_SPECS}.items():
        if name not in arrays:
            continue
        a = arrays[name]
        if a.dtype != np.dtype(dtype) or a.shape != (n, *trailing):
            raise DatasetError(
                f"episode file {file}: array {name!r} has shape {a.shape} {a.dtype}, expected ({n}, {', '.join(map(str, trailing))}) {dtype}"
            )
    _check_visual(file, arrays, n)
    if arrays["object_appearance"].shape != (len(OBJECTS), N_APPEARANCE):
        raise DatasetError(
            f"episode file {file}: object_appearance has shape {arrays['object_appearance'].shape}"
        )
    if np.any((arrays["labels"] < 0) | (arrays["labels"] >= len(LABELS))):
        raise DatasetError(f"episode file {file}: labels outside the vocabulary")
    _check_values(file, arrays)
    if n != n_listed or arrays["script"].astype(int).tolist() != script_listed:
        raise DatasetError(
            f"episode file {file} does not match its metadata.json entry: {n} frames and script "
            f"{arrays['script'].astype(int).tolist()}, listed {n_listed} and {script_listed}"
        )
    return Episode(subject_id=subject, index=index, seed=seed, activity_set=activity_set, **arrays)


def _check_visual(file: Path, arrays: dict[str, np.ndarray], n_frames: int) -> None:
    """Refuse entity crops without their frame indices (or the other way round), of the wrong
    form, or at indices that do not increase within the episode."""
    present = [name for name in VISUAL_ARRAY_SPECS if name in arrays]
    if not present:
        return
    if len(present) != len(VISUAL_ARRAY_SPECS):
        raise DatasetError(
            f"episode file {file}: {present[0]} without {set(VISUAL_ARRAY_SPECS) - set(present)}"
        )
    frames = arrays["visual_frames"]
    for name, (dtype, trailing) in VISUAL_ARRAY_SPECS.items():
        a = arrays[name]
        if a.dtype != np.dtype(dtype) or a.shape != (len(frames), *trailing):
            raise DatasetError(
                f"episode file {file}: array {name!r} has shape {a.shape} {a.dtype}, expected "
                f"({len(frames)}, {', '.join(map(str, trailing))}) {dtype}"
            )
    if len(frames) and (np.any(np.diff(frames) <= 0) or frames[0] < 0 or frames[-1] >= n_frames):
        raise DatasetError(f"episode file {file}: visual_frames must increase within 0..{n_frames - 1}")


def _check_values(file: Path, arrays: dict[str, np.ndarray]) -> None:
    """Refuse an episode whose values a recorder cannot have written (see the module docstring)."""
    n = arrays["labels"].shape[0]
    if n == 0:
        raise DatasetError(f"episode file {file} has no frames")
    for name in ("time", "skeleton_3d", "skeleton_2d"):
        if not np.isfinite(arrays[name]).all():
            raise DatasetError(f"episode file {file}: {name} holds NaN or infinite values")
    if np.any(np.diff(arrays["time"]) <= 0):
        raise DatasetError(f"episode file {file}: time does not increase frame by frame")
    visible = arrays["object_visible"]
    for name in ("object_boxes", "object_positions"):
        if not np.isfinite(arrays[name][visible]).all():
            raise DatasetError(
                f"episode file {file}: {name} of a visible object holds NaN or infinite values"
            )
    n_objects = visible.shape[1]
    if np.any((arrays["held"] < -1) | (arrays["held"] >= n_objects)):
        raise DatasetError(f"episode file {file}: held holds object indices outside -1..{n_objects - 1}")
    if np.isinf(arrays["object_appearance"]).any():
        raise DatasetError(f"episode file {file}: object_appearance holds infinite values")
    box = arrays.get("human_box")
    if box is not None and not np.all(np.isfinite(box).all(axis=1) | np.isnan(box).all(axis=1)):
        raise DatasetError(f"episode file {file}: human_box rows must be all finite or all NaN")


def subject_metadata(profile) -> dict:
    """JSON-ready figures of a subject profile."""
    return {
        "id": profile.subject_id,
        "body": {k: v for k, v in asdict(profile.body).items() if k != "shirt_rgba"},
        "speed": profile.speed,
        "amplitude": profile.amplitude,
        "timing_noise": profile.timing_noise,
        "motion_noise_m": profile.motion_noise_m,
        "pause_s": list(profile.pause_s),
        "habits": asdict(profile.habits),
    }
