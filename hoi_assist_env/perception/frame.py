"""The per-frame perception record and its separate ground truth.

Frames: skeleton and object positions are in the *torso frame* -- the first paper's
representation: origin at the avatar's torso joint, axes those of the observer camera as a
depth sensor reports them (x right, y up, z away from the camera), metres. Pixels are in the
observer image (u right, v down). Objects appear in :data:`hoi_assist_env.vocabulary.OBJECTS`
order; an object that is not seen has ``visible`` False and NaN box and position.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np


@dataclass(frozen=True)
class Truth:
    """Ground truth of one frame; predictors never see it.

    Attributes:
        label: the current ``(action, object)`` label id.
        waiting_for: the object the human waits for, or None.
    """

    label: int
    waiting_for: str | None = None


@dataclass(frozen=True)
class Frame:
    """What the observer sees at one control step (30 Hz).

    Attributes:
        time: seconds since the episode start.
        skeleton_3d: (K, 3) upper-body joints, torso frame, metres (K = 11, SKELETON_SITES order).
        skeleton_2d: (K, 2) the same joints in observer pixels.
        object_boxes: (O, 4) x_min, y_min, x_max, y_max in pixels (NaN when not visible).
        object_positions: (O, 3) object centres, torso frame, metres (NaN when not visible).
        object_visible: (O,) detection flags.
        held: (2,) vocabulary object index in the right and left hand, -1 when empty.
        truth: ground truth, or None in frames handed to predictors.
        object_appearance: (O, 17) colour and shape features of each object's crop in the
            observer image (``perception.appearance``), NaN rows when not seen; None if absent.
        torso_camera: (3,) where the torso frame's origin lies in the observer's sensor frame
            (x right, y up, z away from the camera), metres: ``skeleton_3d + torso_camera`` is the
            skeleton as the sensor measured it, which the observer's calibrated pose takes to the
            world (the robot's view of the human). None in recorded datasets.
        human_box: (4,) the human's box x_min, y_min, x_max, y_max in pixels (a person
            detector's output), NaN when not in view; None where not recorded (datasets
            written before it).
        visual_crops: (E, 16, 16, 3) uint8 the human's and each object's crop of the observer
            image (``perception.crops``), on the frames they were taken at (every
            ``VISUAL_STRIDE``-th, when recorded or asked for); None on the others.
    """

    time: float
    skeleton_3d: np.ndarray
    skeleton_2d: np.ndarray
    object_boxes: np.ndarray
    object_positions: np.ndarray
    object_visible: np.ndarray
    held: np.ndarray
    truth: Truth | None = None
    object_appearance: np.ndarray | None = None
    torso_camera: np.ndarray | None = None
    human_box: np.ndarray | None = None
    visual_crops: np.ndarray | None = None

    def without_truth(self) -> Frame:
        """A copy with the ground truth removed (what a predictor may see)."""
        return replace(self, truth=None)
