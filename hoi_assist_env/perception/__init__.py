"""Perception: the observer camera model, the per-frame ``Frame`` stream and its noise model."""

from hoi_assist_env.perception.camera import PinholeCamera
from hoi_assist_env.perception.frame import Frame, Truth
from hoi_assist_env.perception.noise import NoiseModel
from hoi_assist_env.perception.stream import PerceptionStream

__all__ = ["Frame", "NoiseModel", "PerceptionStream", "PinholeCamera", "Truth"]
