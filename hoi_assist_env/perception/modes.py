"""How the robot perceives the world: the perception modes, and the one check of a mode's name.

``"camera"``: the robot localises objects in its head camera's depth and segmentation images
(noisy, occluded, latent); ``"oracle"``: it reads the simulator's exact poses -- privileged, for
upper bounds only. No dependencies (command lines and configs check a mode without MuJoCo).
"""

from __future__ import annotations

#: The modes, the honest one first.
PERCEPTION_MODES: tuple[str, ...] = ("camera", "oracle")


def check_perception_mode(mode: str) -> str:
    """``mode`` if it names a perception mode, else ``ValueError`` listing the valid ones."""
    if mode not in PERCEPTION_MODES:
        raise ValueError(f"unknown perception mode {mode!r}; valid: {list(PERCEPTION_MODES)}")
    return mode
