"""HOIAssist-v0 with a teleporting controller double (the env's contract and bookkeeping).

The physical controller's end-to-end episodes are in ``test_assist_physical.py``.
"""

import re
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import hoi_assist_env  # noqa: F401 - registers the env
from hoi_assist_env.envs import NO_FETCH, NO_REQUEST, HOIAssistEnv, encode_fetch, encode_request
from hoi_assist_env.envs.hoi_assist import CONTROL_DT_S, DECISION_INTERVAL_S
from hoi_assist_env.envs.policy import PredictorPolicy
from hoi_assist_env.predictors import make_predictor
from hoi_assist_env.vocabulary import LABELS, label_id
from tests.envs.doubles import teleport_factory


def _env(**kw):
    kw.setdefault("subject", 1)
    kw.setdefault("controller_factory", teleport_factory)
    kw.setdefault("privileged_info", True)  # the tests read the script and what was away
    return HOIAssistEnv(**kw)


def _episode(env, policy, seed):
    obs, info = env.reset(seed=seed)
    policy.reset(info)
    total = 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy.act(obs, info))
        total += reward
        if terminated or truncated:
            return total, info


def test_registered_and_made_by_id():
    env = gym.make(
        "hoi_assist_env/HOIAssist-v0", subject=2, controller_factory=teleport_factory, privileged_info=True
    )
    obs, info = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    assert info["subject"] == 2 and info["truth"]["away"]
    env.close()


def test_the_truth_is_in_info_only_when_asked_for():
    """By default ``info`` carries no truth (a wrapper feeding ``info`` to an agent cannot leak the
    script); the oracle policy, which reads it, says what to turn on."""
    env = gym.make("hoi_assist_env/HOIAssist-v1", subject=2, controller_factory=teleport_factory)
    obs, info = env.reset(seed=1)
    assert "truth" not in info
    obs, _, _, _, info = env.step(NO_FETCH)
    assert "truth" not in info
    oracle = PredictorPolicy(make_predictor("oracle"))
    oracle.reset(info)
    with pytest.raises(ValueError, match="privileged_info=True"):
        oracle.act(obs, info)
    env.close()


def test_check_env_passes_without_warnings():
    env = gym.make(
        "hoi_assist_env/HOIAssist-v0",
        render_mode="rgb_array",
        subject=1,
        width=160,
        height=120,
        controller_factory=teleport_factory,
    ).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=False)
    env.close()


def test_same_seed_same_episode():
    rng = np.random.default_rng(0)
    actions = [env_action for env_action in (NO_REQUEST,) * 40] + [
        encode_request(label_id("pick_up", "can"))
    ] * 5
    runs = []
    for _ in range(2):
        env = _env(subject=None)
        obs, info = env.reset(seed=7)
        trace = [obs["skeleton_3d"].copy()]
        for action in actions:
            obs, reward, *_ = env.step(action)
            trace.append(np.concatenate([obs["skeleton_3d"].ravel(), obs["robot_qpos"], [reward]]))
        runs.append((info["subject"], info["episode_seed"], trace))
    assert runs[0][:2] == runs[1][:2]
    for a, b in zip(runs[0][2], runs[1][2]):
        np.testing.assert_array_equal(a, b)
    del rng


@pytest.mark.parametrize(
    "action",
    [
        np.array([0, 0, 0]),
        np.array([99, 0]),
        np.array([-1, 0]),
        np.array([np.nan, 0.0]),
        np.array([1.5, 0.0]),
        "x",
    ],
)
def test_bad_actions_raise_value_error(action):
    env = _env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(action)


def test_non_label_request_is_refused_not_fatal():
    env = _env()
    env.reset(seed=0)
    # (talk, can) is no vocabulary label: refused in info, the episode goes on
    _, _, _, _, info = env.step(np.array([1 + 4, 1 + 1]))
    assert info["events"][0]["accepted"] is False and "not a vocabulary label" in info["events"][0]["reason"]


def test_oracle_waits_less_than_reactive_and_human_asks(small_dataset):
    env = _env(subject=3)
    oracle = PredictorPolicy(make_predictor("oracle"))
    recogniser = make_predictor("reactive", iterations=50)
    recogniser.fit(small_dataset.episodes)
    reactive = PredictorPolicy(recogniser)
    for seed in (0, 1):
        r_oracle, i_oracle = _episode(env, oracle, seed)
        r_react, i_react = _episode(env, reactive, seed)
        s_o, s_r = i_oracle["scores"], i_react["scores"]
        assert s_r["human_wait_s"] > s_o["human_wait_s"] + 2.0
        assert s_o["human_wait_s"] < 0.5 and s_o["human_asks"] == 0
        assert s_r["human_asks"] >= 1 and s_r["deliveries"] >= 1
        assert all(m < 0 for m in s_r["delivery_margins_s"])  # reactive: the human always waited
        assert all(m >= 0 for m in s_o["delivery_margins_s"])
        assert r_react == pytest.approx(-s_r["human_wait_s"], abs=1e-6)  # no wrong fetch, no contact


def test_wrong_fetch_is_penalised():
    env = _env(subject=1)
    env.reset(seed=0)  # a daily script never needs the bottle (it stands on the shelf)
    bottle_label = next(i for i, (a, o) in enumerate(LABELS) if o == "bottle")
    env.step(encode_request(bottle_label))
    delivered = []
    for _ in range(120):
        _, reward, _, _, info = env.step(NO_REQUEST)
        delivered += [(reward, e) for e in info["events"] if e["kind"] == "delivered"]
    assert len(delivered) == 1 and delivered[0][1]["wrong"] is True
    assert delivered[0][0] <= -5.0
    assert info["scores"]["wrong_fetches"] == 1


def test_request_for_an_object_within_reach_is_refused():
    env = _env(subject=1)
    _, info = env.reset(seed=0)
    world = env.session.world
    in_reach = next(
        o for o in ("mug", "can", "biscuit_box") if world.reach_zone.contains(world.object_position(o))
    )
    _, _, _, _, info = env.step(encode_request(label_id("pick_up", in_reach)))
    assert info["events"][0]["accepted"] is False and "within reach" in info["events"][0]["reason"]


def test_object_appearance_only_when_asked():
    from hoi_assist_env.data.record import observe_appearance
    from hoi_assist_env.perception.appearance import OBJECTS

    _, info = _env().reset(seed=3)
    features = info["object_appearance"]
    assert features.shape == (len(OBJECTS), 17)
    assert np.isfinite(features).any(axis=1).sum() >= 3  # several objects seen by the observer
    env = _env()  # the observer renderer is kept across resets: the same features as a fresh one
    for seed in (3, 4):
        _, info = env.reset(seed=seed)
        fresh = observe_appearance(env.session.world)
        np.testing.assert_array_equal(info["object_appearance"], fresh)
    env.close()
    _, info = _env(object_appearance=False).reset(seed=3)
    assert info["object_appearance"] is None
    assert make_predictor("gwr").uses_appearance and not make_predictor("markov").uses_appearance


def test_observations_carry_the_human_box_that_frames_restore():
    from hoi_assist_env.envs.policy import frame_from_observation

    env = _env(max_episode_seconds=2.0)
    obs, _ = env.reset(seed=3)
    seen = 0
    for _ in range(20):
        truth = env.session.frame.human_box
        frame = frame_from_observation(obs)
        if np.all(np.isfinite(truth)):
            seen += 1
            assert obs["human_visible"][0] == 1
            np.testing.assert_allclose(frame.human_box, truth, atol=1e-3)  # pixels, float32 round trip
        else:
            assert obs["human_visible"][0] == 0 and not obs["human_box"].any()
            assert np.isnan(frame.human_box).all()
        obs, *_ = env.step(NO_REQUEST)
    assert seen > 0
    env.close()
    old_obs = {k: v for k, v in obs.items() if not k.startswith("human_")}  # made before the keys
    assert frame_from_observation(old_obs).human_box is None


def test_stable_baselines3_check_env_warns_only_about_the_2d_keys():
    """SB3's checker (the `rl` extra) passes; its only warnings are the four documented ones: 2-D
    Box keys, which its MultiInputPolicy flattens."""
    sb3_checker = pytest.importorskip(
        "stable_baselines3.common.env_checker", reason="the rl extra is not installed"
    )
    env = _env(scenario="v1", max_episode_seconds=2.0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_checker.check_env(env, warn=True)
    keys = sorted(
        re.search(r"observation (\w+) has an unconventional shape", str(w.message)).group(1) for w in caught
    )
    assert keys == ["object_boxes", "object_positions", "skeleton_2d", "skeleton_3d"]


def test_v1_actions_name_the_object_to_fetch():
    """v1: Discrete(1 + 6), 0 no request, k fetches FETCHABLE_OBJECTS[k - 1] (every action a valid
    request); v0 keeps its label action."""
    from gymnasium import spaces

    from hoi_assist_env.vocabulary import FETCHABLE_OBJECTS

    env = _env(scenario="v1", subject=1)
    assert env.action_space == spaces.Discrete(1 + len(FETCHABLE_OBJECTS))
    assert isinstance(_env().action_space, spaces.MultiDiscrete)
    assert [int(encode_fetch(o)) for o in FETCHABLE_OBJECTS] == list(range(1, 7))
    _, info = env.reset(seed=0)
    assert info["scenario"] == "v1"
    _, _, _, _, info = env.step(encode_fetch("bottle"))  # a daily distractor, on the shelf
    request = info["events"][0]
    assert request["kind"] == "request" and request["by"] == "agent" and request["object"] == "bottle"
    assert request["accepted"] is True
    with pytest.raises(ValueError, match=r"out of range 0\.\.6 \(0 = no request, 1 = mug"):
        env.step(7)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.array([1, 2]))
    with pytest.raises(ValueError, match="not a fetchable object"):
        encode_fetch("laptop")


def test_a_decision_spans_the_interval_with_its_rewards_summed():
    """v1 decides every 0.5 s: one step is 15 control steps, the request sent in the first, the
    rewards summed, the events of all of them in info; the same episode as 15 one-step decisions."""
    assert DECISION_INTERVAL_S == {"v0": CONTROL_DT_S, "v1": 0.5}
    coarse = _env(scenario="v1", subject=2)
    fine = _env(scenario="v1", subject=2, decision_interval_s=CONTROL_DT_S)
    assert coarse.control_steps_per_decision == 15 and fine.control_steps_per_decision == 1
    _, info_c = coarse.reset(seed=4)
    _, info_f = fine.reset(seed=4)
    assert info_c["decision_interval_s"] == 0.5
    for action in (encode_fetch("bottle"), NO_FETCH, NO_FETCH):
        obs_c, reward_c, _, _, step_c = coarse.step(action)
        rewards, events = 0.0, []
        for k in range(15):
            obs_f, reward_f, _, _, step_f = fine.step(action if k == 0 else NO_FETCH)
            rewards += reward_f
            events += step_f["events"]
        assert reward_c == pytest.approx(rewards, abs=1e-12)
        assert step_c["events"] == events
        for key in obs_c:
            np.testing.assert_array_equal(obs_c[key], obs_f[key])


@pytest.mark.parametrize("interval", [0.0, -0.5, 0.05, float("nan")])
def test_a_bad_decision_interval_names_the_control_step(interval):
    with pytest.raises(ValueError, match="multiple of the control step"):
        _env(scenario="v1", decision_interval_s=interval)


def test_step_observations_hold_every_control_step_for_frame_readers():
    env = _env(scenario="v1", subject=1, step_observations=True)
    _, info = env.reset(seed=0)
    assert info["step_observations"] is True
    obs, _, _, _, info = env.step(NO_FETCH)
    steps = info["step_observations"]
    assert len(steps) == 15
    np.testing.assert_array_equal(steps[-1]["time_s"], obs["time_s"])
    times = [float(o["time_s"][0]) for o in steps]
    assert np.allclose(np.diff(times), CONTROL_DT_S)
    # a predictor that reads every frame refuses an env that skips them
    from hoi_assist_env.envs import ForecastObservation

    skipping = ForecastObservation(_env(scenario="v1", subject=1), make_predictor("prior"))
    with pytest.raises(ValueError, match="step_observations=True"):
        skipping.reset(seed=0)
    policy = PredictorPolicy(make_predictor("prior"))
    _, info = _env(scenario="v1", subject=1).reset(seed=0)
    with pytest.raises(ValueError, match="decision_interval_s=1/30"):
        policy.reset(info)


def test_step_limit_of_gym_make_matches_the_longest_default_episode_and_says_so():
    from hoi_assist_env.envs.config import SCENARIO_DEFAULTS

    for version in ("v0", "v1"):
        spec = gym.spec(f"hoi_assist_env/HOIAssist-{version}")
        longest = max(SCENARIO_DEFAULTS[version]["max_episode_seconds"].values())
        assert spec.max_episode_steps == round(longest / DECISION_INTERVAL_S[version])
    with pytest.warns(UserWarning, match="max_episode_steps=3 steps of 0.5 s end episodes at 1.5 s"):
        env = gym.make(
            "hoi_assist_env/HOIAssist-v1", subject=1, controller_factory=teleport_factory, max_episode_steps=3
        )
    env.reset(seed=0)
    for _ in range(3):
        _, _, terminated, truncated, info = env.step(NO_FETCH)
    assert truncated and not terminated
    assert info["truncation_reason"] == "step limit (3 steps: max_episode_steps of gym.make)"
    env.close()
    # the env's own limit, in simulated seconds, names itself
    env = gym.make(
        "hoi_assist_env/HOIAssist-v1", subject=1, controller_factory=teleport_factory, max_episode_seconds=1.0
    )
    env.reset(seed=0)
    _, _, _, truncated, info = env.step(NO_FETCH)
    _, _, _, truncated, info = env.step(NO_FETCH)
    assert truncated and info["truncation_reason"] == "time limit (1 s)"
    env.close()
    with pytest.warns(UserWarning, match="max_episode_steps=1800 steps of 0.1 s end episodes at 180 s"):
        gym.make(
            "hoi_assist_env/HOIAssist-v1",
            subject=1,
            controller_factory=teleport_factory,
            decision_interval_s=0.1,
        )
