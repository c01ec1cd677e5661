"""Generate a dataset: episodes for each subject, written in the documented format."""

from __future__ import annotations

import shutil
from pathlib import Path

from tqdm import tqdm

from hoi_assist_env.data.record import MAX_EPISODE_SECONDS_BY_SCENARIO, record_episode
from hoi_assist_env.data.storage import (
    check_target,
    replace_dataset,
    save_episode,
    staging_directory,
    subject_metadata,
    write_metadata,
)
from hoi_assist_env.human.grammar import ACTIVITY_SETS
from hoi_assist_env.human.kinematics import AvatarIK
from hoi_assist_env.human.subjects import DEFAULT_SUBJECTS
from hoi_assist_env.perception.camera import PinholeCamera
from hoi_assist_env.perception.noise import NoiseModel
from hoi_assist_env.world.builder import build_world


def check_dataset_request(
    out: str | Path,
    subjects: int = 6,
    episodes_per_subject: int = 4,
    seed: int = 0,
    noise: str = "default",
    activity_set: str = "daily",
    n_activities: int | None = 4,
    overwrite: bool = False,
    scenario: str = "v0",
) -> int | None:
    """Refuse (``ValueError``) what :func:`generate_dataset` cannot do, before any recording;
    returns ``n_activities`` resolved (None on v1: drawn per script). Writes nothing."""
    if not 1 <= subjects <= len(DEFAULT_SUBJECTS):
        raise ValueError(f"subjects must be within 1..{len(DEFAULT_SUBJECTS)}, got {subjects}")
    if episodes_per_subject < 1:
        raise ValueError(f"episodes_per_subject must be >= 1, got {episodes_per_subject}")
    if seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed}")
    if activity_set not in ACTIVITY_SETS:
        raise ValueError(f"unknown activity set {activity_set!r}; valid: {list(ACTIVITY_SETS)}")
    if scenario not in MAX_EPISODE_SECONDS_BY_SCENARIO:
        raise ValueError(f"unknown scenario {scenario!r}; valid: {list(MAX_EPISODE_SECONDS_BY_SCENARIO)}")
    if n_activities is None and scenario == "v0":
        n_activities = 4
    if n_activities is not None and (
        isinstance(n_activities, bool) or int(n_activities) != n_activities or n_activities < 1
    ):
        raise ValueError(f"n_activities must be a positive integer, got {n_activities!r}")
    NoiseModel.named(noise)
    check_target(Path(out), overwrite)  # ``out`` itself is touched only at the end
    return n_activities


def generate_dataset(
    out: str | Path,
    subjects: int = 6,
    episodes_per_subject: int = 4,
    seed: int = 0,
    noise: str = "default",
    activity_set: str = "daily",
    n_activities: int | None = 4,
    video: bool = False,
    overwrite: bool = False,
    progress: bool = True,
    scenario: str = "v0",
    visual: bool = False,
) -> Path:
    """Record ``subjects`` x ``episodes_per_subject`` episodes into ``out``; returns ``out``.

    Subjects are the first ``subjects`` default subjects (1..6). ``video`` also renders each
    episode off-screen (observer camera, 640 x 480) with the true tuple drawn on the frames.
    ``scenario`` ``"v1"`` records the subjects' routines with long activities on the v1 tables
    (``HOIAssist-v1``'s scripts, everything within reach); ``n_activities`` None draws 4..8 there.
    ``visual`` also records the entity crops of the observer image (``perception.crops``: 2 Hz,
    rendered off-screen), which the two-level ``gcn``'s visual stream reads; every other array is
    the same either way.
    """
    n_activities = check_dataset_request(
        out, subjects, episodes_per_subject, seed, noise, activity_set, n_activities, overwrite, scenario
    )
    noise_model = NoiseModel.named(noise)
    out = Path(out)
    staging = staging_directory(out)
    try:
        _record_into(
            staging,
            subjects,
            episodes_per_subject,
            seed,
            noise,
            noise_model,
            activity_set,
            n_activities,
            video,
            progress,
            scenario,
            visual,
        )
    except BaseException:  # an interrupted or failed run leaves nothing behind, and ``out`` as it was
        shutil.rmtree(staging, ignore_errors=True)
        raise
    replace_dataset(staging, out)
    return out


def _record_into(
    out: Path,
    subjects: int,
    episodes_per_subject: int,
    seed: int,
    noise: str,
    noise_model,
    activity_set: str,
    n_activities: int | None,
    video: bool,
    progress: bool,
    scenario: str,
    visual: bool = False,
) -> None:
    """Record the episodes and write the metadata into ``out`` (the staging directory)."""
    profiles = DEFAULT_SUBJECTS[:subjects]
    episodes = []
    bar = tqdm(total=subjects * episodes_per_subject, desc="episodes", unit="ep", disable=not progress)
    for profile in profiles:
        ik = AvatarIK(profile.body)
        for index in range(episodes_per_subject):
            video_writer = None
            if video:
                from hoi_assist_env.viz.video import CaptionedEpisodeVideo

                video_writer = CaptionedEpisodeVideo(
                    out / "videos" / f"s{profile.subject_id}_e{index:04d}.mp4", profile.subject_id
                )
            try:
                episode = record_episode(
                    profile,
                    index,
                    seed,
                    activity_set,
                    n_activities,
                    noise_model,
                    video_writer,
                    ik,
                    scenario,
                    visual,
                )
            finally:
                if video_writer is not None:
                    video_writer.close()
            save_episode(out, episode)
            episodes.append(episode)
            bar.update(1)
            bar.set_postfix(subject=profile.subject_id, seconds=f"{episode.duration_s:.0f}")
    bar.close()
    camera = PinholeCamera.from_world(build_world(1, randomize=False), "observer", 640, 480)
    write_metadata(
        out,
        episodes,
        {
            "seed": seed,
            "activity_set": activity_set,
            "scenario": scenario,
            "n_activities": n_activities,
            "noise": {"name": noise, **noise_model.as_dict()},
            "camera": camera.to_dict(),
            "subjects": [subject_metadata(p) for p in profiles],
        },
    )
