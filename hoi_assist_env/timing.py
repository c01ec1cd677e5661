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

__all__ = ["CONTROL_HZ", "FPS"]
