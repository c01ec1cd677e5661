"""The entities' crops in the observation (``HOIAssistEnv(visual_crops=True)``).

What ``hoi-assist dataset --visual`` records, the environment shows live: every
``VISUAL_STRIDE``-th control step from the reset (frames 0, 15, 30, ...: 2 Hz) the observer
camera is rendered at ``VISUAL_IMAGE_SIZE`` and the human's and each object's crop cut at the
boxes that frame reports (:class:`~hoi_assist_env.data.record.CropCamera`). Two observation keys:

- ``visual_crops`` (E, 16, 16, 3) uint8, E = 1 + 9 entities (the human, then the objects in
  :data:`~hoi_assist_env.vocabulary.OBJECTS` order): the newest crop set; zeros for an entity
  not seen.
- ``visual_crops_new`` (1,) MultiBinary: 1 on the frame the set was taken, 0 while it is held.

:func:`~hoi_assist_env.envs.policy.frame_from_observation` puts the set into
``Frame.visual_crops`` on the frames it was taken, as a recorded episode's frames carry it.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from hoi_assist_env.data.record import CropCamera
from hoi_assist_env.perception.crops import CROP_PX, N_ENTITIES, VISUAL_STRIDE
from hoi_assist_env.perception.frame import Frame
from hoi_assist_env.world.builder import World

#: The observation keys this module adds, and their spaces.
VISUAL_SPACES: dict[str, spaces.Space] = {
    "visual_crops": spaces.Box(0, 255, (N_ENTITIES, CROP_PX, CROP_PX, 3), np.uint8),
    "visual_crops_new": spaces.MultiBinary(1),
}


class VisualCrops:
    """The crop sets of one environment's episodes: :meth:`start` at reset, :meth:`advance` after
    each control step, :meth:`add` to an observation. The renderer is kept across resets of the
    same world."""

    def __init__(self) -> None:
        self._camera: CropCamera | None = None
        self._index = 0
        self._held = np.zeros(VISUAL_SPACES["visual_crops"].shape, dtype=np.uint8)
        self._new = False

    def start(self, world: World, frame: Frame, frame_size: tuple[int, int]) -> None:
        """A new episode in ``world``, its first frame ``frame`` (its boxes in the pixels of a
        ``frame_size`` (width, height) image: the perception stream's camera): the first set is
        taken."""
        if self._camera is not None and self._camera.world is not world:
            self.close()
        if self._camera is None:
            self._camera = CropCamera(world, frame_size)
        self._index = -1
        self.advance(frame)

    def advance(self, frame: Frame) -> None:
        """The next control step's ``frame``: a new set on the stride, else the held one."""
        self._index += 1
        self._new = self._index % VISUAL_STRIDE == 0
        if self._new:
            self._held = self._camera.crops(frame)

    def add(self, observation: dict) -> dict:
        """``observation`` with ``visual_crops`` (a copy of the held set) and ``visual_crops_new``."""
        observation["visual_crops"] = self._held.copy()
        observation["visual_crops_new"] = np.array([self._new], dtype=np.int8)
        return observation

    def close(self) -> None:
        if self._camera is not None:
            self._camera.close()
            self._camera = None
