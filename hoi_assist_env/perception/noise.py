"""Detector noise: joint jitter, box jitter, missed detections, occlusion by the body.

``NoiseModel.default()`` roughly matches a consumer RGB-D skeleton tracker and a 2D object
detector at 2-3 m: 1 cm joint jitter in 3D and 2 px in 2D (independent Gaussian per
coordinate and frame), 3 px per box edge, 1 cm on object positions, 3% of detections missed at
random per object and frame, and objects hidden when the line of sight from the camera is
blocked. ``NoiseModel.clean()`` turns all of it off: exact values, every object inside the
image visible. All noise is drawn from the stream's seeded generator.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class NoiseModel:
    """Perception noise figures (all >= 0; rates in [0, 1])."""

    joint_sigma_m: float = 0.01
    joint_sigma_px: float = 2.0
    box_sigma_px: float = 3.0
    position_sigma_m: float = 0.01
    miss_rate: float = 0.03
    occlusion: bool = True

    def __post_init__(self) -> None:
        for name in ("joint_sigma_m", "joint_sigma_px", "box_sigma_px", "position_sigma_m"):
            if getattr(self, name) < 0:
                raise ValueError(f"NoiseModel.{name} must be >= 0")
        if not 0.0 <= self.miss_rate <= 1.0:
            raise ValueError("NoiseModel.miss_rate must be in [0, 1]")

    @classmethod
    def default(cls) -> NoiseModel:
        return cls()

    @classmethod
    def clean(cls) -> NoiseModel:
        return cls(0.0, 0.0, 0.0, 0.0, 0.0, False)

    @classmethod
    def named(cls, name: str) -> NoiseModel:
        """``"clean"`` or ``"default"``; anything else lists the valid names."""
        if name == "clean":
            return cls.clean()
        if name == "default":
            return cls.default()
        raise ValueError(f"unknown noise setting {name!r}; valid: ['clean', 'default']")

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}
