"""End to end with the physical fetch-and-deliver controller (slow: about a minute of simulation).

Subject 1, reset seed 4: the can starts on the counter and is first needed after the mug
activity (about 8 s in); everything else is within reach.
"""

import pytest

from hoi_assist_env.envs import HOIAssistEnv
from hoi_assist_env.envs.policy import PredictorPolicy
from hoi_assist_env.predictors import make_predictor


def _run(env, policy, seed):
    obs, info = env.reset(seed=seed)
    policy.reset(info)
    while True:
        obs, _, terminated, truncated, info = env.step(policy.act(obs, info))
        if terminated or truncated:
            return info


@pytest.mark.slow
def test_oracle_fetch_shortens_the_wait_against_reactive(small_dataset):
    env = HOIAssistEnv(subject=1, max_episode_seconds=120, privileged_info=True)
    oracle = _run(env, PredictorPolicy(make_predictor("oracle")), seed=4)
    assert oracle["truth"]["away"] == ["can"]
    s = oracle["scores"]
    assert s["deliveries"] == 1 and s["wrong_fetches"] == 0 and s["terminated"]
    assert s["human_contacts"] == 0  # (the clearance target is the controller's tests' business)

    recogniser = make_predictor("reactive", iterations=50)
    recogniser.fit(small_dataset.episodes)
    reactive = _run(env, PredictorPolicy(recogniser), seed=4)["scores"]
    assert reactive["human_asks"] >= 1 and reactive["deliveries"] == 1
    # anticipation pays: the oracle's request at t = 0 saves the ask and most of the fetch
    assert reactive["human_wait_s"] > s["human_wait_s"] + 5.0
    assert reactive["human_contacts"] == 0


@pytest.mark.slow
def test_check_env_with_the_physical_controller():
    import warnings

    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env

    import hoi_assist_env  # noqa: F401

    env = gym.make("hoi_assist_env/HOIAssist-v0", subject=1, render_mode="rgb_array", width=160, height=120)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.close()
