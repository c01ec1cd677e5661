"""The frame rate: the one owner of the 30 Hz at which the world is controlled and observed.

One control step is ``1 / CONTROL_HZ`` s: the robot's controller, the human driver and the
perception stream run once per step, every recorded dataset frame is one step, and every
predictor, metric and figure that turns frames into seconds divides by :data:`FPS`. The physics
runs 16 substeps per control step (``world/builder.py``). MuJoCo-free, so predictors and metrics
import it.
"""

from __future__ import annotations

#: Control steps per second (Hz): controller, human driver, perception, dataset frames.
CONTROL_HZ: int = 30

#: The same rate as a float, frames per second: seconds = frames / FPS.
FPS: float = float(CONTROL_HZ)


def steps_per_update(rate_hz: float, name: str = "rate") -> int:
    """Control steps between updates of something run at ``rate_hz`` (e.g. the robot's IK); a
    ``ValueError`` naming ``name`` and the valid rates unless ``rate_hz`` is :data:`CONTROL_HZ`
    divided by a whole number (30, 15, 10, 7.5, 6, 5, ...)."""
    if isinstance(rate_hz, bool) or not isinstance(rate_hz, (int, float)) or not rate_hz > 0:
        raise ValueError(f"{name} must be a positive number (Hz), got {rate_hz!r}")
    period = round(CONTROL_HZ / rate_hz)
    if period < 1 or abs(CONTROL_HZ / rate_hz - period) > 1e-6:
        valid = ", ".join(f"{CONTROL_HZ / n:g}" for n in range(1, 7))
        raise ValueError(
            f"{name} must be the control rate ({CONTROL_HZ} Hz) divided by a whole number ({valid}, ...), "
            f"got {rate_hz!r}"
        )
    return period


__all__ = ["CONTROL_HZ", "FPS", "steps_per_update"]
