"""Perception: the observer camera model, the per-frame ``Frame`` stream and its noise model.

``Frame``, ``Truth`` and ``NoiseModel`` import without MuJoCo (predictors read them); the camera
and the stream, which render and read the simulator, load on first use.
"""

import importlib

from hoi_assist_env.perception.frame import Frame, Truth
from hoi_assist_env.perception.noise import NoiseModel

_NEEDS_MUJOCO = {
    "PinholeCamera": "hoi_assist_env.perception.camera",
    "PerceptionStream": "hoi_assist_env.perception.stream",
}

__all__ = ["Frame", "NoiseModel", "PerceptionStream", "PinholeCamera", "Truth"]


def __getattr__(name: str):
    if name in _NEEDS_MUJOCO:
        return getattr(importlib.import_module(_NEEDS_MUJOCO[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
