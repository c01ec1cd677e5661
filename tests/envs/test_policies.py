"""The blind fetch_all policy and PredictorPolicy's forecast rule, in HOIAssist-v1 with the teleport double."""

import numpy as np
import pytest

from hoi_assist_env.envs import HOIAssistEnv
from hoi_assist_env.envs.hoi_assist import CONTROL_DT_S
from hoi_assist_env.envs.policy import FetchAllPolicy, PredictorPolicy
from hoi_assist_env.predictors import NEED_HORIZONS_S, make_predictor
from hoi_assist_env.predictors.base import BasePredictor, Prediction
from hoi_assist_env.vocabulary import FETCHABLE_OBJECTS
from hoi_assist_env.world.objects import BRINGS
from tests.envs.doubles import TINY_TWO_LEVEL_GCN, teleport_factory


def _run(env, policy, seed):
    obs, info = env.reset(seed=seed)
    policy.reset(info)
    requests, truth = [], info["truth"]
    while True:
        obs, _, terminated, truncated, info = env.step(policy.act(obs, info))
        requests += [e for e in info["events"] if e["kind"] == "request" and e.get("by") == "agent"]
        if terminated or truncated:
            return truth, requests, info["scores"]


def _env(**kw):
    return HOIAssistEnv(
        privileged_info=True,  # the oracle rows read the script; the tests read what was away
        subject=kw.pop("subject", 2),
        scenario="v1",
        controller_factory=teleport_factory,
        object_appearance=False,
        max_episode_seconds=kw.pop("max_episode_seconds", 120.0),
        decision_interval_s=kw.pop("decision_interval_s", CONTROL_DT_S),  # the predictors read every frame
        **kw,
    )


def test_fetch_all_requests_everything_in_order_and_pays_for_the_distractors():
    env = _env()
    policy = FetchAllPolicy()
    truth, requests, scores = _run(env, policy, seed=3)
    asked = [e["object"] for e in requests]
    assert asked == sorted(asked, key=policy.order.index), "one pass in the episode's order"
    assert set(asked) == set(FETCHABLE_OBJECTS), "every fetchable object asked for once"
    away = {BRINGS.get(b, b) for b in truth["away"]}
    accepted = {e["object"] for e in requests if e["accepted"]}
    assert accepted == away & set(FETCHABLE_OBJECTS)
    refused = {e["object"] for e in requests if not e["accepted"]}
    assert all(e.get("within_reach") for e in requests if not e["accepted"]) and refused.isdisjoint(away)
    assert scores["wrong_fetches"] == len(truth["distractors"]) >= 2
    env.close()


def test_fetch_all_orders_are_drawn_per_episode_and_reproducible():
    def order(policy, episode_seed):
        policy.reset({"episode_seed": episode_seed})
        return policy.order

    orders = {order(FetchAllPolicy(), s) for s in range(20)}
    assert all(sorted(o) == sorted(FETCHABLE_OBJECTS) for o in orders) and len(orders) > 10
    assert order(FetchAllPolicy(), 7) == order(FetchAllPolicy(), 7), "same episode, same order"
    assert order(FetchAllPolicy(seed=1), 7) != order(FetchAllPolicy(), 7)
    fixed = FetchAllPolicy(order=["cup", "mug"])
    assert order(fixed, 1) == order(fixed, 2) == ("cup", "mug")
    assert FetchAllPolicy().config() == {"order": None, "retry_after_s": 5.0, "seed": 0}
    with pytest.raises(ValueError, match="episode_seed"):
        FetchAllPolicy().reset({})


class FixedForecast(BasePredictor):
    """Forecasts the same need probabilities at every frame."""

    name = "fixed_forecast"

    def __init__(self, probs: dict[str, float], commit_threshold: float = 0.5) -> None:
        super().__init__(commit_threshold)
        self.probs = np.zeros((len(FETCHABLE_OBJECTS), len(NEED_HORIZONS_S)), dtype=np.float32)
        for obj, p in probs.items():
            self.probs[FETCHABLE_OBJECTS.index(obj)] = p

    def _observe(self, frame):
        return Prediction(-1, -1, 0.0, need_probs=self.probs)


def test_the_forecast_rule_requests_the_likeliest_need_one_fetch_at_a_time():
    env = _env()
    policy = PredictorPolicy(FixedForecast({"mug": 0.9, "can": 0.7, "bottle": 0.4}))
    truth, requests, _ = _run(env, policy, seed=3)
    asked = [e["object"] for e in requests]
    # the likeliest first; the bottle (0.4 < 0.5) never; within-reach refusals move it on
    assert asked[:2] == ["mug", "can"] and "bottle" not in asked
    times = [e["time_s"] for e in requests]
    assert times[1] > times[0], "one fetch in flight"
    env.close()


def test_policy_options_and_malformed_forecasts_are_refused():
    with pytest.raises(ValueError, match="unknown rule"):
        PredictorPolicy(make_predictor("prior"), rule="soon")
    with pytest.raises(ValueError, match="lead_s"):
        PredictorPolicy(make_predictor("prior"), lead_s=0.0)
    with pytest.raises(ValueError, match="make the env with visual_crops=True"):
        PredictorPolicy(make_predictor("gcn", variant="2g_gcn", visual=True)).reset({"scenario": "v1"})
    with pytest.raises(ValueError, match="order must list fetchable objects"):
        FetchAllPolicy(order=["laptop"])
    with pytest.raises(ValueError, match="order must list fetchable objects"):
        FetchAllPolicy(order="mug")
    bad = FixedForecast({"mug": 0.9})
    bad.probs[0, 3] = 0.1  # decreasing along the horizons
    env = _env(max_episode_seconds=1.0)
    obs, info = env.reset(seed=0)
    policy = PredictorPolicy(bad)
    policy.reset(info)
    with pytest.raises(ValueError, match="predictor 'fixed_forecast': need_probs must not decrease"):
        policy.act(obs, info)
    with pytest.raises(ValueError, match="gives no need forecast"):
        PredictorPolicy(make_predictor("oracle"), rule="forecast")._forecast(Prediction(1, 2, 1.0), obs, 0.0)
    env.close()


def test_the_two_level_gcn_reads_the_human_box_from_the_env(small_dataset):
    """The two-level gcn needs every frame's human box: the env's observations carry it."""
    predictor = make_predictor("gcn", **TINY_TWO_LEVEL_GCN)
    predictor.fit(small_dataset.episodes[:2])
    observe, boxed = predictor.observe, []
    predictor.observe = lambda frame: (boxed.append(frame.human_box is not None), observe(frame))[1]
    env = _env(max_episode_seconds=2.0)
    _run(env, PredictorPolicy(predictor), seed=0)
    assert len(boxed) >= 60 and all(boxed)  # every control step's frame, each with its box
    env.close()
