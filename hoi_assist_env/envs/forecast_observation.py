"""``ForecastObservation``: a predictor's need forecast added to the observation, so that an agent
can learn when to request on top of any predictor."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hoi_assist_env.envs.policy import check_every_frame, check_visual_crops, frames_of_step
from hoi_assist_env.predictors import NEED_HORIZONS_S, BasePredictor
from hoi_assist_env.vocabulary import FETCHABLE_OBJECTS


class ForecastObservation(gym.Wrapper):
    """Adds ``need_probs`` to every observation: the predictor's forecast for the frame the
    observation encodes (float32 (len(FETCHABLE_OBJECTS), len(NEED_HORIZONS_S)): entry ``[k, j]`` is
    the probability that ``FETCHABLE_OBJECTS[k]`` is needed within reach within
    ``NEED_HORIZONS_S[j]`` seconds).

    The predictor sees what a real robot could: the observation's perception (never ``info``), and
    the observer image's appearance features at reset for one with ``uses_appearance``. It is reset
    with every episode; fit it beforehand (``predictor.fit(episodes)``).

    Args:
        env: a HOIAssist env (its observation a ``Dict`` with the perception keys).
        predictor: a predictor whose predictions carry a need forecast (``forecasts_needs``); a
            privileged one (the oracle reads the script) is refused.
    """

    def __init__(self, env: gym.Env, predictor: BasePredictor) -> None:
        super().__init__(env)
        if getattr(predictor, "privileged", False):
            raise ValueError(
                f"predictor {predictor.name!r} is privileged (it reads the script): an agent's "
                "observation holds only what a real robot could sense"
            )
        if not getattr(predictor, "forecasts_needs", False):
            raise ValueError(
                f"predictor {getattr(predictor, 'name', predictor)!r} gives no need forecast "
                "(forecasts_needs is False); the forecasting predictors say forecasts_needs = True"
            )
        if not isinstance(env.observation_space, spaces.Dict):
            raise ValueError(
                f"ForecastObservation needs a Dict observation space, got {env.observation_space}"
            )
        self.predictor = predictor
        self._appearance = None
        shape = (len(FETCHABLE_OBJECTS), len(NEED_HORIZONS_S))
        self.observation_space = spaces.Dict(
            {**env.observation_space.spaces, "need_probs": spaces.Box(0.0, 1.0, shape, np.float32)}
        )

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        check_every_frame(info, f"ForecastObservation's predictor {self.predictor.name!r}")
        check_visual_crops(self.predictor, info, f"ForecastObservation's predictor {self.predictor.name!r}")
        self.predictor.reset()
        self._appearance = info.get("object_appearance")
        if getattr(self.predictor, "uses_appearance", False) and self._appearance is None:
            raise ValueError(
                f"predictor {self.predictor.name!r} reads object appearance: make the env with "
                "object_appearance=True (the default)"
            )
        return self._with_forecast(obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self._with_forecast(obs, info), reward, terminated, truncated, info

    def _with_forecast(self, obs: dict, info: dict | None = None) -> dict:
        for frame in frames_of_step(obs, info or {}, self._appearance):
            prediction = self.predictor.observe(frame)
        if prediction.need_probs is None:
            raise ValueError(f"predictor {self.predictor.name!r} returned no need forecast for this frame")
        return {**obs, "need_probs": np.asarray(prediction.need_probs, dtype=np.float32)}
