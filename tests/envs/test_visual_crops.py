"""The entities' crops in the observation (HOIAssistEnv(visual_crops=True)), teleport double."""

import warnings

import numpy as np
import pytest

from hoi_assist_env.data.record import CropCamera
from hoi_assist_env.envs import NO_REQUEST, HOIAssistEnv
from hoi_assist_env.envs.config import AssistConfig
from hoi_assist_env.envs.policy import PredictorPolicy, frame_from_observation
from hoi_assist_env.evaluation.assistance import make_env
from hoi_assist_env.perception.crops import N_ENTITIES, VISUAL_STRIDE
from hoi_assist_env.predictors import make_predictor
from tests.envs.doubles import TINY_TWO_LEVEL_GCN, teleport_factory


def _env(**kw):
    kw.setdefault("max_episode_seconds", 3.0)
    return HOIAssistEnv(subject=1, controller_factory=teleport_factory, object_appearance=False, **kw)


def test_a_crop_set_every_15_control_steps_held_in_between():
    env = _env(visual_crops=True)
    obs, info = env.reset(seed=2)
    assert info["visual_crops"] and obs["visual_crops"].shape == (N_ENTITIES, 16, 16, 3)
    camera = CropCamera(env.session.world, (640, 480))
    held = None
    for t in range(2 * VISUAL_STRIDE + 1):
        assert env.observation_space.contains(obs)
        new = bool(obs["visual_crops_new"][0])
        assert new == (t % VISUAL_STRIDE == 0)
        frame = frame_from_observation(obs)
        if new:  # the set of this frame's boxes, in this frame's scene
            np.testing.assert_array_equal(obs["visual_crops"], camera.crops(env.session.frame))
            np.testing.assert_array_equal(frame.visual_crops, obs["visual_crops"])
            held = obs["visual_crops"].copy()
        else:
            np.testing.assert_array_equal(obs["visual_crops"], held)
            assert frame.visual_crops is None  # as a recorded episode's frames between sets
        obs, *_ = env.step(NO_REQUEST)
    assert held[0].any(), "the human is in the observer's view"
    camera.close()
    env.close()
    plain, _ = _env().reset(seed=2)
    assert "visual_crops" not in plain and "visual_crops" not in _env().observation_space.spaces


def test_check_env_passes_with_the_crops():
    from gymnasium.utils.env_checker import check_env

    env = _env(visual_crops=True, max_episode_seconds=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)  # includes the same seed giving the same crops
    env.close()


@pytest.fixture(scope="module")
def visual_episodes(tmp_path_factory):
    from hoi_assist_env.data import generate_dataset, load_dataset

    out = tmp_path_factory.mktemp("visual_env") / "ds"
    generate_dataset(
        out, subjects=2, episodes_per_subject=1, seed=3, n_activities=2, progress=False, visual=True
    )
    return load_dataset(out).episodes


def test_a_visual_gcn_row_gets_an_env_with_crops(visual_episodes):
    predictor = make_predictor("gcn", **TINY_TWO_LEVEL_GCN, visual=True, visual_dim=4)
    predictor.fit(visual_episodes)
    observe, with_crops = predictor.observe, []
    predictor.observe = lambda frame: (with_crops.append(frame.visual_crops is not None), observe(frame))[1]
    policy = PredictorPolicy(predictor)
    env = make_env(
        AssistConfig(scenario="v1", max_episode_seconds=2.0), policy, controller_factory=teleport_factory
    )
    blind = make_env(
        AssistConfig(scenario="v1"),
        PredictorPolicy(make_predictor("prior")),
        controller_factory=teleport_factory,
    )
    assert env.visual_crops and not blind.visual_crops  # only a row that reads them renders them
    blind.close()
    obs, info = env.reset(seed=0)
    policy.reset(info)
    while True:
        obs, _, terminated, truncated, info = env.step(policy.act(obs, info))
        if terminated or truncated:
            break
    assert len(with_crops) > 2 * VISUAL_STRIDE  # every frame, a set on every 15th from the first
    assert [i for i, c in enumerate(with_crops) if c] == list(range(0, len(with_crops), VISUAL_STRIDE))
    env.close()
