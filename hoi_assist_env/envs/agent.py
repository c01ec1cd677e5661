"""What the learned baseline's agent sees and does on ``HOIAssist-v1``: its env and two wrappers.

The PPO baseline (``benchmarks/train_ppo.py``, :class:`~hoi_assist_env.envs.ppo_policy.PPOPolicy`)
learns on ``gym.make("hoi_assist_env/HOIAssist-v1")`` -- one decision every 0.5 s, no
``info["truth"]`` -- wrapped, outermost last, by

1. :class:`~hoi_assist_env.envs.forecast_observation.ForecastObservation` (optional): a fitted,
   non-privileged predictor's need forecast ``need_probs`` in the observation;
2. :class:`RequestWhenFree`: the agent's request reaches the robot only while it is free (the
   observation's ``controller_status`` is idle, done or failed), so one fetch is in flight at a
   time, the rule :class:`~hoi_assist_env.envs.policy.PredictorPolicy` follows too; a request
   while the robot is busy is dropped (it would pre-empt or queue a fetch);
3. :class:`ScaledTime`: ``time_s`` divided by a fixed ``time_scale_s`` (the scenario's default
   episode limit), so every input of the policy network is of order 1.

The same rules, in the same order, turn a benchmark observation into the agent's in
:class:`~hoi_assist_env.envs.ppo_policy.PPOPolicy` (:func:`scaled_time`, :func:`robot_free`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hoi_assist_env.envs.config import SCENARIO_DEFAULTS
from hoi_assist_env.envs.forecast_observation import ForecastObservation
from hoi_assist_env.envs.policy import robot_free
from hoi_assist_env.envs.spaces import NO_FETCH

#: The env id the agents learn on.
AGENT_ENV_ID = "hoi_assist_env/HOIAssist-v1"
ACTIVITY_SETS: tuple[str, ...] = ("daily", "lab")


@dataclass(frozen=True)
class AgentSetup:
    """How an agent's env is built (saved with a trained agent, ``ppo.json``).

    Attributes:
        activity_set: ``"daily"`` or ``"lab"``.
        forecast: the name of the predictor whose need forecast is in the observation
            (:class:`ForecastObservation`), or None: the agent sees the perception stream and
            the robot's state only.
        decision_interval_s: seconds between decisions (a multiple of 1/30 s).
        time_scale_s: ``time_s`` is divided by this (:class:`ScaledTime`); None: the
            scenario's default episode limit for the activity set (600 s daily, 900 s lab).
        max_episode_seconds: the training episodes' time limit (None: the scenario's default);
            ``time_scale_s`` does not follow it, so an agent sees the same scale in any episode.
    """

    activity_set: str = "daily"
    forecast: str | None = None
    decision_interval_s: float = 0.5
    time_scale_s: float | None = None
    max_episode_seconds: float | None = None

    def __post_init__(self) -> None:
        if self.activity_set not in ACTIVITY_SETS:
            raise ValueError(f"unknown activity set {self.activity_set!r}; valid: {list(ACTIVITY_SETS)}")
        if self.time_scale_s is None:
            limits = SCENARIO_DEFAULTS["v1"]["max_episode_seconds"]
            object.__setattr__(self, "time_scale_s", float(limits[self.activity_set]))
        if not (np.isfinite(self.time_scale_s) and self.time_scale_s > 0):
            raise ValueError(f"time_scale_s must be a positive number of seconds, got {self.time_scale_s}")
        limit = self.max_episode_seconds
        if limit is not None and not (np.isfinite(limit) and limit > 0):
            raise ValueError(f"max_episode_seconds must be a positive number of seconds, got {limit}")

    def as_dict(self) -> dict:
        return asdict(self)


def scaled_time(obs: dict, time_scale_s: float) -> dict:
    """``obs`` with ``time_s`` divided by ``time_scale_s`` (float32 (1,), >= 0)."""
    return {**obs, "time_s": (np.asarray(obs["time_s"], dtype=np.float32) / np.float32(time_scale_s))}


class ScaledTime(gym.ObservationWrapper):
    """``time_s`` in units of ``time_scale_s`` (see the module docstring); bounds scaled alike."""

    def __init__(self, env: gym.Env, time_scale_s: float) -> None:
        super().__init__(env)
        if not (np.isfinite(time_scale_s) and time_scale_s > 0):
            raise ValueError(f"time_scale_s must be a positive number of seconds, got {time_scale_s}")
        self.time_scale_s = float(time_scale_s)
        time_space = env.observation_space["time_s"]
        scaled = spaces.Box(0.0, float(time_space.high[0]) / self.time_scale_s, time_space.shape, np.float32)
        self.observation_space = spaces.Dict({**env.observation_space.spaces, "time_s": scaled})

    def observation(self, observation: dict) -> dict:
        return scaled_time(observation, self.time_scale_s)


class RequestWhenFree(gym.Wrapper):
    """Passes a request on only while the robot is free (see the module docstring).

    ``info["request_dropped"]`` is True for a step whose request was dropped because the robot
    was busy.
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        if not isinstance(env.action_space, spaces.Discrete):
            raise ValueError(
                f"RequestWhenFree wraps v1's Discrete action (the object to fetch), got {env.action_space}"
            )
        self._obs: dict | None = None

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._obs = obs
        return obs, info

    def step(self, action):
        dropped = self._obs is not None and int(action) != NO_FETCH and not robot_free(self._obs)
        obs, reward, terminated, truncated, info = self.env.step(NO_FETCH if dropped else action)
        self._obs = obs
        info["request_dropped"] = bool(dropped)
        return obs, reward, terminated, truncated, info


def make_agent_env(setup: AgentSetup, predictor=None, **env_kwargs) -> gym.Env:
    """The agent's env (see the module docstring): ``gym.make`` of :data:`AGENT_ENV_ID` with
    ``setup``, no privileged info, and ``predictor`` (fitted; its name must be
    ``setup.forecast``) feeding :class:`ForecastObservation` when the setup has a forecast.
    ``env_kwargs`` go to ``gym.make`` (``subject``, ``render_mode``, ...)."""
    if (predictor is None) != (setup.forecast is None):
        raise ValueError(
            f"the setup's forecast is {setup.forecast!r} but the predictor given is "
            f"{getattr(predictor, 'name', None)!r}: pass the fitted forecast predictor exactly when "
            "the setup names one"
        )
    if predictor is not None and predictor.name != setup.forecast:
        raise ValueError(f"the setup's forecast is {setup.forecast!r}, the predictor is {predictor.name!r}")
    env_kwargs.setdefault("privileged_info", False)
    env_kwargs.setdefault("max_episode_seconds", setup.max_episode_seconds)
    env = gym.make(
        AGENT_ENV_ID,
        activity_set=setup.activity_set,
        decision_interval_s=setup.decision_interval_s,
        step_observations=predictor is not None,
        object_appearance=bool(getattr(predictor, "uses_appearance", False)),
        visual_crops=bool(getattr(predictor, "uses_visual", False)),
        **env_kwargs,
    )
    if predictor is not None:
        env = ForecastObservation(env, predictor)
    env = RequestWhenFree(env)
    return ScaledTime(env, setup.time_scale_s)
