"""Record episodes: world + scripted human + perception stream, without rendering.

Every episode is reproducible from ``(dataset seed, subject id, episode index)``: a NumPy
``SeedSequence`` of the three spawns independent generators for the world (layout jitter and
robot start), the script, the motion noise and the perception noise.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from hoi_assist_env.data.episode import Episode
from hoi_assist_env.human.driver import HumanDriver
from hoi_assist_env.human.grammar import ACTIVITY_SETS, sample_script
from hoi_assist_env.human.kinematics import AvatarIK
from hoi_assist_env.human.routines import V1_ACTIVITIES, routine_of, sample_routine_script
from hoi_assist_env.human.subjects import SubjectProfile, subject_profile
from hoi_assist_env.perception.appearance import appearance_features
from hoi_assist_env.perception.crops import VISUAL_IMAGE_SIZE, VISUAL_STRIDE, crop_entities, entity_boxes
from hoi_assist_env.perception.frame import Truth
from hoi_assist_env.perception.noise import NoiseModel
from hoi_assist_env.perception.stream import PerceptionStream
from hoi_assist_env.timing import CONTROL_HZ
from hoi_assist_env.world.builder import World, build_world
from hoi_assist_env.world.layout import table_layout

#: Upper bound on an episode's length per scenario; a script that has not finished by then is
#: cut there (v1's routine scripts with long activities run up to ~10 minutes in the lab set).
MAX_EPISODE_SECONDS = 300.0
MAX_EPISODE_SECONDS_BY_SCENARIO: dict[str, float] = {"v0": MAX_EPISODE_SECONDS, "v1": 900.0}


def episode_generators(
    seed: int, subject_id: int, index: int
) -> tuple[int, np.random.Generator, np.random.Generator, np.random.Generator]:
    """(world seed, script rng, motion rng, noise rng) for one episode."""
    children = np.random.SeedSequence([int(seed), int(subject_id), int(index)]).spawn(4)
    world_seed = int(children[0].generate_state(1)[0])
    return world_seed, *(np.random.default_rng(c) for c in children[1:])


def record_episode(
    subject: int | SubjectProfile,
    index: int,
    seed: int,
    activity_set: str = "daily",
    n_activities: int | None = None,
    noise: NoiseModel | None = None,
    on_frame: Callable[[World, int], None] | None = None,
    ik: AvatarIK | None = None,
    scenario: str = "v0",
    visual: bool = False,
) -> Episode:
    """Simulate one episode and return its arrays.

    Args:
        subject: subject id (1..6) or profile.
        index: episode number within the subject (part of the seed).
        seed: the dataset seed.
        activity_set: ``"daily"`` (first paper) or ``"lab"`` (second paper's SPHOI set).
        n_activities: activities in the script; None: 4 (``v0``), drawn from 4..8 (``v1``, as the
            environment does).
        noise: perception noise (default: ``NoiseModel.default()``).
        on_frame: called as ``on_frame(world, label)`` after every frame (e.g. to render video).
        ik: an :class:`AvatarIK` for this subject's body, to reuse across episodes.
        scenario: ``"v0"`` (scripts from the subjects' start weights, the datasets' default) or
            ``"v1"`` (the subjects' routines with long activities, on the v1 tables: what
            ``HOIAssist-v1`` plays, everything within reach).
        visual: also record the entities' crops of the observer image every
            ``perception.crops.VISUAL_STRIDE`` frames (rendered off-screen; the episode's
            ``visual_crops`` and ``visual_frames``); every other array is the same either way.
    """
    if activity_set not in ACTIVITY_SETS:
        raise ValueError(f"unknown activity set {activity_set!r}; valid: {list(ACTIVITY_SETS)}")
    if scenario not in MAX_EPISODE_SECONDS_BY_SCENARIO:
        raise ValueError(f"unknown scenario {scenario!r}; valid: {list(MAX_EPISODE_SECONDS_BY_SCENARIO)}")
    profile = subject_profile(subject)
    world_seed, script_rng, motion_rng, noise_rng = episode_generators(seed, profile.subject_id, index)
    world = build_world(profile.body, layout=table_layout(activity_set, scenario), seed=world_seed % (2**31))
    script, hold_s = _episode_script(profile, activity_set, scenario, n_activities, script_rng)
    driver = HumanDriver(world, profile, script, motion_rng, ik=ik, hold_s=hold_s)
    stream = PerceptionStream(world, noise if noise is not None else NoiseModel.default(), noise_rng)

    appearance = observe_appearance(world)
    max_frames = int(MAX_EPISODE_SECONDS_BY_SCENARIO[scenario] * CONTROL_HZ)
    frames = []
    labels = []
    crops = VisualRecorder(world, (stream.camera.width, stream.camera.height)) if visual else None
    try:
        while not driver.done and len(labels) < max_frames:
            label = driver.step()
            world.step()
            held = (driver.hands.held["r"], driver.hands.held["l"])
            frames.append(
                stream.observe(len(labels) * world.control_dt, Truth(label, driver.waiting_for), held)
            )
            if crops is not None:
                crops.observe(len(labels), frames[-1])
            labels.append(label)
            if on_frame is not None:
                on_frame(world, label)
    finally:
        if crops is not None:
            crops.close()
    if world.physics_warnings():
        raise RuntimeError(f"physics warnings while recording: {world.physics_warnings()}")
    episode = _episode(profile.subject_id, index, seed, activity_set, frames, labels, script, appearance)
    if crops is not None:
        episode.visual_frames, episode.visual_crops = crops.arrays()
    return episode


class CropCamera:
    """The entities' crops of the observer camera: renders it at ``VISUAL_IMAGE_SIZE`` and cuts
    the human's and each object's crop (``perception.crops``) at the boxes a frame reports, in
    the pixels of a ``frame_size`` (width, height) image. Used by :class:`VisualRecorder` and by
    the environment (``visual_crops=True``)."""

    def __init__(self, world: World, frame_size: tuple[int, int]) -> None:
        from hoi_assist_env.viz.render import SceneRenderer

        self.world = world
        self._renderer = SceneRenderer(world, *VISUAL_IMAGE_SIZE)
        self._frame_size = frame_size

    def crops(self, frame) -> np.ndarray:
        """(E, CROP_PX, CROP_PX, 3) uint8 crops of the world now at ``frame``'s boxes (a
        :class:`~hoi_assist_env.perception.frame.Frame`); zeros for an entity not seen."""
        boxes = entity_boxes(frame.human_box, frame.object_boxes, frame.object_visible)
        crops, _ = crop_entities(self._renderer.rgb("observer"), boxes, self._frame_size)
        return crops

    def close(self) -> None:
        self._renderer.close()


class VisualRecorder:
    """Keeps the :class:`CropCamera` crops of every ``VISUAL_STRIDE``-th frame of an episode."""

    def __init__(self, world: World, frame_size: tuple[int, int]) -> None:
        self._camera = CropCamera(world, frame_size)
        self._frames: list[int] = []
        self._crops: list[np.ndarray] = []

    def observe(self, index: int, frame) -> None:
        """Crop frame number ``index`` (a :class:`~hoi_assist_env.perception.frame.Frame`) if it
        falls on the stride."""
        if index % VISUAL_STRIDE:
            return
        self._frames.append(index)
        self._crops.append(self._camera.crops(frame))

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """((N,) int32 frame indices, (N, E, CROP_PX, CROP_PX, 3) uint8 crops)."""
        return np.array(self._frames, dtype=np.int32), np.stack(self._crops)

    def close(self) -> None:
        self._camera.close()


def _episode_script(
    profile: SubjectProfile,
    activity_set: str,
    scenario: str,
    n_activities: int | None,
    script_rng: np.random.Generator,
) -> tuple[list[int], dict | None]:
    """The episode's script (label ids) and, in ``v1``, its routine's hold times (else None)."""
    if scenario == "v1":
        routine = routine_of(profile.subject_id, activity_set)
        lo, hi = V1_ACTIVITIES
        n = int(script_rng.integers(lo, hi + 1)) if n_activities is None else int(n_activities)
        return sample_routine_script(script_rng, profile, routine, n), dict(routine.hold_s)
    script = sample_script(
        script_rng, profile.habits, activity_set, 4 if n_activities is None else n_activities
    )
    return script, None


def _episode(
    subject_id: int,
    index: int,
    seed: int,
    activity_set: str,
    frames: list,
    labels: list[int],
    script: list[int],
    appearance: np.ndarray,
) -> Episode:
    """The :class:`Episode` of the recorded ``frames`` (one per control step) and ``labels``."""
    stack = lambda name: np.stack([getattr(f, name) for f in frames])  # noqa: E731
    return Episode(
        subject_id=subject_id,
        index=int(index),
        seed=int(seed),
        activity_set=activity_set,
        time=np.array([f.time for f in frames], dtype=np.float32),
        skeleton_3d=stack("skeleton_3d"),
        skeleton_2d=stack("skeleton_2d"),
        object_boxes=stack("object_boxes"),
        object_positions=stack("object_positions"),
        object_visible=stack("object_visible"),
        held=stack("held").astype(np.int8),
        labels=np.array(labels, dtype=np.int16),
        script=np.array(script, dtype=np.int16),
        object_appearance=appearance,
        human_box=stack("human_box").astype(np.float32)
        if all(f.human_box is not None for f in frames)
        else None,
    )


def observe_appearance(world: World, width: int = 320, height: int = 240, renderer=None) -> np.ndarray:
    """Appearance features of every object in one observer image of the current state.

    ``renderer``: a :class:`~hoi_assist_env.viz.render.SceneRenderer` of ``world`` to draw with
    (callers that observe often keep one: creating it costs ~150 ms); by default one of
    ``width`` x ``height`` is made and closed.
    """
    from hoi_assist_env.viz.render import SceneRenderer

    if renderer is not None and renderer.world is not world:
        raise ValueError("observe_appearance: the renderer draws another world")
    mujoco.mj_forward(world.model, world.data)
    own = renderer is None
    renderer = SceneRenderer(world, width, height) if own else renderer
    try:
        rgb = renderer.rgb("observer")
        mask = renderer.object_segmentation("observer")
    finally:
        if own:
            renderer.close()
    return appearance_features(rgb, mask, world.index.object_names)
