"""Environments: ``HOIAssist-v1`` and ``-v0`` (Gymnasium), the dm_control twin, the predictor
policy and the ``ForecastObservation`` wrapper.

``import hoi_assist_env`` registers ``hoi_assist_env/HOIAssist-v1`` and ``-v0``.
"""

from hoi_assist_env.envs.config import AssistConfig
from hoi_assist_env.envs.forecast_observation import ForecastObservation
from hoi_assist_env.envs.hoi_assist import HOIAssistEnv
from hoi_assist_env.envs.scenario import Scenario, sample_scenario
from hoi_assist_env.envs.session import AssistSession, EpisodeScores
from hoi_assist_env.envs.spaces import (
    NO_FETCH,
    NO_REQUEST,
    action_space,
    decode_action,
    decode_fetch,
    encode_fetch,
    encode_request,
    no_request,
    request_action,
)

__all__ = [
    "NO_FETCH",
    "NO_REQUEST",
    "AssistConfig",
    "AssistSession",
    "EpisodeScores",
    "ForecastObservation",
    "HOIAssistEnv",
    "Scenario",
    "action_space",
    "decode_action",
    "decode_fetch",
    "encode_fetch",
    "encode_request",
    "no_request",
    "request_action",
    "sample_scenario",
]
