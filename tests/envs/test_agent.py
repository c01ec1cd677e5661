"""The learned baseline's env (``envs/agent``) and its policy in the benchmark loop (``envs/ppo_policy``)."""

import numpy as np
import pytest

import hoi_assist_env  # noqa: F401 - registers the envs
from hoi_assist_env.envs import NO_FETCH, encode_fetch
from hoi_assist_env.envs.agent import AgentSetup, make_agent_env
from hoi_assist_env.envs.config import AssistConfig
from hoi_assist_env.envs.hoi_assist import HOIAssistEnv
from hoi_assist_env.envs.policy import robot_free
from hoi_assist_env.predictors import make_predictor
from hoi_assist_env.vocabulary import FETCHABLE_OBJECTS
from tests.envs.doubles import teleport_factory


def test_a_request_reaches_the_robot_only_while_it_is_free():
    env = make_agent_env(AgentSetup(), controller_factory=teleport_factory, subject=1, privileged_info=True)
    obs, info = env.reset(seed=0)
    first = next(o for o in FETCHABLE_OBJECTS if o in info["truth"]["away"])
    obs, _, _, _, info = env.step(encode_fetch(first))
    assert info["request_dropped"] is False and not robot_free(obs)  # the double takes 3 s
    assert any(e["kind"] == "request" and e["accepted"] for e in info["events"])
    other = next(o for o in FETCHABLE_OBJECTS if o != first)
    obs, _, _, _, info = env.step(encode_fetch(other))
    assert info["request_dropped"] is True
    assert not any(e["kind"] == "request" for e in info["events"])  # nothing reached the robot
    _, _, _, _, info = env.step(NO_FETCH)
    assert info["request_dropped"] is False  # no request is not a dropped one


def test_time_is_scaled_to_the_episode_limit_and_the_forecast_added():
    setup = AgentSetup(forecast="random")
    assert setup.time_scale_s == 600.0 and AgentSetup(activity_set="lab").time_scale_s == 900.0
    env = make_agent_env(setup, make_predictor("random"), controller_factory=teleport_factory, subject=2)
    obs, _ = env.reset(seed=1)
    for _ in range(4):
        obs, *_ = env.step(NO_FETCH)
    assert env.observation_space.contains(obs)
    assert obs["time_s"][0] == pytest.approx(2.0 / 600.0, rel=1e-5)
    assert env.observation_space["time_s"].high[0] == pytest.approx(1.0)
    assert obs["need_probs"].shape == (6, 6)


def test_the_setup_and_the_predictor_must_agree():
    with pytest.raises(ValueError, match="forecast is None"):
        make_agent_env(AgentSetup(), make_predictor("random"))
    with pytest.raises(ValueError, match="forecast is 'markov'"):
        make_agent_env(AgentSetup(forecast="markov"))
    with pytest.raises(ValueError, match="unknown activity set 'kitchen'"):
        AgentSetup(activity_set="kitchen")
    with pytest.raises(ValueError, match="time_scale_s"):
        AgentSetup(time_scale_s=0.0)


def _untrained_agent(folder, setup):
    """An agent as train_ppo saves one, with the network's initial weights."""
    sb3 = pytest.importorskip("stable_baselines3", reason="the rl extra is not installed")
    from hoi_assist_env.envs.ppo_policy import FORECAST_CHECKPOINT
    from hoi_assist_env.evaluation.ppo_records import save_agent

    predictor = None
    if setup.forecast is not None:
        predictor = make_predictor(setup.forecast)
        predictor.save(folder / FORECAST_CHECKPOINT)
    env = make_agent_env(setup, predictor, subject=1, max_episode_seconds=30.0)
    model = sb3.PPO("MultiInputPolicy", env, seed=3, n_steps=16, batch_size=16, device="cpu")
    save_agent(folder, model, setup)
    return model


@pytest.mark.slow
@pytest.mark.parametrize("forecast", [None, "random"])
def test_the_policy_replays_the_agent_in_the_benchmark_loop(tmp_path, forecast):
    """PPOPolicy in an env deciding every 1/30 s sends the requests the agent sends in its own
    0.5 s env, at the same control steps: the same episode, step for step (physical robot)."""
    from hoi_assist_env.envs.ppo_policy import PPOPolicy
    from hoi_assist_env.evaluation.assistance import make_env

    setup = AgentSetup(forecast=forecast)
    model = _untrained_agent(tmp_path, setup)
    decisions = 40  # 20 s
    predictor = None
    if forecast is not None:
        predictor = make_predictor(forecast)
        predictor.load(tmp_path / "forecast")
    agent_env = make_agent_env(setup, predictor, max_episode_seconds=30.0)
    obs, _ = agent_env.reset(seed=5, options={"subject": 3})
    sent = []
    for _ in range(decisions):
        action = int(model.predict(obs, deterministic=True)[0])
        free = robot_free(obs)
        obs, _, _, _, info = agent_env.step(action)
        sent.append(action if free else NO_FETCH)
        assert info["request_dropped"] == (action != NO_FETCH and not free)
    assert any(a != NO_FETCH for a in sent), "the untrained agent should request something"

    policy = PPOPolicy(tmp_path)
    bench = make_env(AssistConfig(scenario="v1", max_episode_seconds=30.0), policy)
    assert isinstance(bench, HOIAssistEnv) and bench.control_steps_per_decision == 1
    bench_obs, info = bench.reset(seed=5, options={"subject": 3})
    policy.reset(info)
    played = []
    for k in range(decisions * 15):
        action = policy.act(bench_obs, info)
        if k % 15 == 0:
            played.append(action)
        else:
            assert action == NO_FETCH
        bench_obs, _, _, _, info = bench.step(action)
    assert played == sent
    np.testing.assert_array_equal(bench_obs["robot_qpos"], obs["robot_qpos"])
    if forecast is not None:
        assert policy.last_prediction is not None and policy.last_prediction.need_probs.shape == (6, 6)


def test_a_checkpoint_that_is_not_an_agent_is_refused(tmp_path):
    from hoi_assist_env.envs.ppo_policy import PPOPolicy

    with pytest.raises(ValueError, match=r"holds no trained PPO agent \(missing ppo.zip, ppo.json\)"):
        PPOPolicy(tmp_path)
    (tmp_path / "model.pt").write_bytes(b"")
    with pytest.raises(ValueError, match="a folder or its ppo.zip"):
        PPOPolicy(tmp_path / "model.pt")


def test_the_policy_refuses_an_env_it_did_not_learn_on(tmp_path):
    from hoi_assist_env.envs.ppo_policy import PPOPolicy

    _untrained_agent(tmp_path, AgentSetup())
    policy = PPOPolicy(tmp_path / "ppo.zip")
    with pytest.raises(ValueError, match="learned on HOIAssist-v1 'daily'"):
        policy.check_env_config("v1", "lab")
    with pytest.raises(ValueError, match="decides every 0.5 s; the env decides every 0.2 s"):
        policy.reset({"scenario": "v1", "decision_interval_s": 0.2})
    with pytest.raises(ValueError, match="not scenario 'v0'"):
        policy.reset({"scenario": "v0"})
    with pytest.raises(ValueError, match="deterministic must be true or false"):
        PPOPolicy(tmp_path, deterministic="yes")


def test_an_agent_that_learned_without_the_human_box_still_plays(tmp_path):
    """Agents saved before the observation had ``human_box`` / ``human_visible`` are fed the keys
    they learned on."""
    gym = pytest.importorskip("gymnasium")
    sb3 = pytest.importorskip("stable_baselines3", reason="the rl extra is not installed")
    from hoi_assist_env.envs.ppo_policy import PPOPolicy
    from hoi_assist_env.evaluation.ppo_records import save_agent

    class WithoutHumanBox(gym.ObservationWrapper):
        def __init__(self, env):
            super().__init__(env)
            keep = {k: v for k, v in env.observation_space.spaces.items() if not k.startswith("human_")}
            self.observation_space = gym.spaces.Dict(keep)

        def observation(self, observation):
            return {k: observation[k] for k in self.observation_space.spaces}

    setup = AgentSetup()
    env = WithoutHumanBox(make_agent_env(setup, None, subject=1, max_episode_seconds=30.0))
    save_agent(
        tmp_path, sb3.PPO("MultiInputPolicy", env, seed=3, n_steps=16, batch_size=16, device="cpu"), setup
    )
    policy = PPOPolicy(tmp_path)
    bench = HOIAssistEnv(
        scenario="v1", subject=1, controller_factory=teleport_factory, max_episode_seconds=2.0
    )
    obs, info = bench.reset(seed=0)
    policy.reset(info)
    assert "human_box" in obs and "human_box" not in policy.model.observation_space.spaces
    assert 0 <= policy.act(obs, info) <= len(FETCHABLE_OBJECTS)
    bench.close()
