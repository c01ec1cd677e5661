"""Vector envs, RecordVideo, rerun recordings and the dm_control twin (controller double)."""

import re
import subprocess
import sys
import unittest
from functools import partial
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from dm_env import test_utils

import hoi_assist_env  # noqa: F401 - registers the env
from hoi_assist_env.envs import NO_FETCH, NO_REQUEST, HOIAssistEnv
from hoi_assist_env.envs.dm_control_env import load
from hoi_assist_env.envs.policy import PredictorPolicy
from hoi_assist_env.evaluation.assistance import run_assist_episode
from hoi_assist_env.predictors import NEED_HORIZONS_S, BasePredictor, Prediction, make_predictor
from hoi_assist_env.vocabulary import FETCHABLE_OBJECTS
from tests.envs.doubles import teleport_factory


def _make(subject):
    return HOIAssistEnv(subject=subject, controller_factory=teleport_factory, max_episode_seconds=3.0)


@pytest.mark.parametrize(
    "vector",
    [gym.vector.SyncVectorEnv, partial(gym.vector.AsyncVectorEnv, context="spawn")],
    ids=["sync", "async"],
)
def test_vector_envs_step(vector):
    # AsyncVectorEnv needs the "spawn" context: an EGL context made before a fork hangs the child
    envs = vector([partial(_make, 1), partial(_make, 2)])
    obs, info = envs.reset(seed=3)
    assert obs["skeleton_3d"].shape == (2, 11, 3)
    for _ in range(5):
        obs, reward, terminated, truncated, info = envs.step(np.zeros((2, 2), dtype=np.int64))
    assert reward.shape == (2,) and not terminated.any()
    envs.close()


def test_record_video_writes_a_file(tmp_path):
    env = HOIAssistEnv(
        render_mode="rgb_array",
        subject=1,
        controller_factory=teleport_factory,
        width=160,
        height=120,
        max_episode_seconds=1.0,
    )
    folder = tmp_path / "videos"  # a new folder: RecordVideo warns when it overwrites an existing one
    env = gym.wrappers.RecordVideo(env, str(folder), episode_trigger=lambda i: True, disable_logger=True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(NO_REQUEST)
        done = terminated or truncated
    env.close()
    videos = list(folder.glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 1000


def test_rerun_recording_is_written(tmp_path):
    from hoi_assist_env.viz.rerun_log import AssistRecording

    env = HOIAssistEnv(
        subject=1, controller_factory=teleport_factory, max_episode_seconds=1.0, privileged_info=True
    )
    recording = AssistRecording(tmp_path / "episode.rrd", cameras=("overview",), image_size=(64, 48))
    run_assist_episode(env, PredictorPolicy(make_predictor("oracle")), seed=0, on_step=recording)
    recording.close()
    assert (tmp_path / "episode.rrd").stat().st_size > 10_000
    rerun_cli = Path(sys.executable).parent / "rerun"
    if rerun_cli.exists():  # one chunk per entity: written in columns, not row by row
        stats = subprocess.run(
            [str(rerun_cli), "rrd", "stats", str(tmp_path / "episode.rrd")], capture_output=True, text=True
        ).stdout
        chunks = int(re.search(r"num_chunks = ([\d ]+)", stats).group(1).replace(" ", ""))
        entities = int(re.search(r"num_entity_paths = ([\d ]+)", stats).group(1).replace(" ", ""))
        assert chunks <= entities + 2, stats
        for expected in ("/forecast/mug", "/world/bodies/mobile_base", "Capsules3D", "Boxes3D", "/events"):
            assert expected in stats, expected
    with pytest.raises(ValueError, match=".rrd"):
        AssistRecording(tmp_path / "episode.mp4")


class TestDmControlEnvironment(test_utils.EnvironmentTestMixin, unittest.TestCase):
    """dm_env's contract tests (reset, step, specs) on the dm_control twin."""

    def make_object_under_test(self):
        return load(subject=2, random=0, controller_factory=teleport_factory, max_episode_seconds=0.5)

    def make_action_sequence(self):
        for _ in range(40):  # 0.5 s = 15 steps: the sequence crosses an episode end
            yield self.make_action()


def test_dm_control_pixels_wrapper_works():
    from dm_control.suite.wrappers import pixels

    env = load(subject=1, random=1, controller_factory=teleport_factory, max_episode_seconds=1.0)
    wrapped = pixels.Wrapper(
        env, pixels_only=False, render_kwargs={"height": 48, "width": 64, "camera_id": "overview"}
    )
    step = wrapped.reset()
    assert step.observation["pixels"].shape == (48, 64, 3)
    step = wrapped.step(np.zeros(2, np.int64))
    assert step.reward == pytest.approx(0.0) and step.observation["robot_qpos"].shape == (19,)


class _ConstantHazard(BasePredictor):
    """Every object needed at a constant rate; counts its frames (the wrapper feeds it each step)."""

    name = "constant_hazard_test"
    forecasts_needs = True

    def reset(self) -> None:
        super().reset()
        self.frames = 0

    def _observe(self, frame):
        self.frames += 1
        within = 1.0 - np.exp(-np.asarray(NEED_HORIZONS_S) / 120.0)
        probs = np.tile(within, (len(FETCHABLE_OBJECTS), 1)).astype(np.float32)
        return Prediction(current=-1, next=-1, confidence=0.0, need_probs=probs)


def test_forecast_observation_adds_the_predictors_forecast():
    from hoi_assist_env.envs import ForecastObservation

    base = HOIAssistEnv(
        scenario="v1",
        subject=1,
        controller_factory=teleport_factory,
        max_episode_seconds=2.0,
        step_observations=True,  # the agent decides every 0.5 s, the predictor reads every frame
    )
    predictor = _ConstantHazard()
    env = ForecastObservation(base, predictor)
    assert env.observation_space["need_probs"].shape == (len(FETCHABLE_OBJECTS), len(NEED_HORIZONS_S))
    obs, info = env.reset(seed=0)
    assert "truth" not in info and env.observation_space.contains(obs)
    for _ in range(3):
        obs, *_ = env.step(NO_FETCH)
    assert env.observation_space.contains(obs) and predictor.frames == 1 + 3 * 15
    np.testing.assert_allclose(
        obs["need_probs"][0], 1.0 - np.exp(-np.asarray(NEED_HORIZONS_S) / 120.0), rtol=1e-6
    )
    with pytest.raises(ValueError, match="privileged"):
        ForecastObservation(base, make_predictor("oracle"))
    with pytest.raises(ValueError, match="no need forecast"):
        ForecastObservation(base, make_predictor("reactive"))
    with pytest.raises(ValueError, match="make the env with visual_crops=True"):
        ForecastObservation(base, make_predictor("gcn", variant="2g_gcn", visual=True)).reset(seed=0)
