"""What the robot knows of the human at each control step: the measurements its guard acts on.

:class:`HumanWatch` feeds a :class:`~hoi_assist_env.robot.human_model.PerceivedHuman` every
control step and measures, against the robot as it stands (its joint state: proprioception):

- ``clearance``: the smallest robot-to-body distance (m) and its direction (``normal``, from the
  human toward the robot), computed on the IK model's copy of the robot and the perceived
  capsules (:meth:`~hoi_assist_env.robot.ik.WholeBodyIK.human_clearance`);
- ``speed_near``: the fastest body capsule within 0.5 m of the robot (m/s);
- ``approach_speed``: how fast the nearest capsule moves toward the robot (m/s).

Sources, by perception mode: ``"camera"`` -- the observer camera's skeleton, from the frame the
environment hands the controller, or, where it hands none (the fetch benchmark, tests), from the
watch's own :class:`~hoi_assist_env.perception.stream.PerceptionStream` of the same camera with
the default noise; ``"oracle"`` -- the avatar's true joints (**privileged**).
"""

from __future__ import annotations

import numpy as np

from hoi_assist_env.perception.camera import PinholeCamera
from hoi_assist_env.perception.modes import check_perception_mode
from hoi_assist_env.perception.stream import PerceptionStream
from hoi_assist_env.robot.human_model import PerceivedHuman
from hoi_assist_env.world.builder import World

#: Capsules this near the robot's bounding spheres count for ``speed_near`` (m).
NEAR_M = 0.5
#: The observer camera whose skeleton the robot reads.
OBSERVER = "observer"


class HumanWatch:
    """The robot's measurements of the human (see the module docstring).

    Args:
        world: the world (its observer camera's calibration; the avatar's joints for the oracle).
        ik: the :class:`~hoi_assist_env.robot.ik.WholeBodyIK` that keeps clear of the body (it is
            handed the perceived capsules every step and measures the clearance).
        perception: ``"camera"`` or ``"oracle"`` (privileged).
        seed: seeds the watch's own perception stream (camera mode without frames).
    """

    def __init__(self, world: World, ik, perception: str = "camera", seed: int = 0) -> None:
        self.world, self.ik = world, ik
        self.mode = check_perception_mode(perception)
        camera = PinholeCamera.from_world(world, OBSERVER)
        sensor_axes = camera.rotation * np.array([1.0, 1.0, -1.0])
        self.human = PerceivedHuman(camera.position, sensor_axes, world.control_dt)
        self._seed = int(seed)
        #: the watch's own view of the observer camera, for steps without a frame (camera mode)
        self._stream = PerceptionStream(world) if self.mode == "camera" else None
        self.reset()

    def reset(self) -> None:
        """Forget the human and look once (call after ``world.reset()``)."""
        self.human.reset()
        if self._stream is not None:  # the same noise every episode from the same seed
            self._stream.rng = np.random.default_rng([self._seed, 0x4855])
        self.clearance = np.inf
        self.normal = np.zeros(3)
        self.min_clearance = np.inf
        self.speed_near = 0.0
        self.approach_speed = 0.0
        self.observe(None)

    def observe(self, frame=None) -> None:
        """Take this step's view of the human (``frame``: the environment's perception frame)."""
        if self.mode == "oracle":  # privileged: the avatar's own joints
            sites = self.world.index.skeleton_sites
            self.human.observe_truth(self.world.data.site_xpos[sites])
        elif frame is not None and getattr(frame, "torso_camera", None) is not None:
            self.human.observe(frame.skeleton_3d, frame.torso_camera)
        else:
            self.human.observe(*self._stream.observe_skeleton())
        ends, _ = self.human.capsules()
        self.ik.set_human(ends)

    def measure(self, limit: float) -> None:
        """Update ``clearance``, ``normal``, ``speed_near`` and ``approach_speed`` (distances
        capped at ``limit`` m)."""
        dist, nearest, normal, gaps = self.ik.human_clearance(limit)
        self.clearance, self.normal = dist, normal
        self.min_clearance = min(self.min_clearance, dist)
        speeds = np.linalg.norm(self.human.capsule_velocities(), axis=1)
        near = gaps < NEAR_M
        self.speed_near = float(speeds[near].max()) if near.any() else 0.0
        self.approach_speed = 0.0
        if nearest >= 0:
            self.approach_speed = float(self.human.capsule_velocities()[nearest] @ normal)
