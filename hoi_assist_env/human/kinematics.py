"""Inverse kinematics of the avatar with mink, on an avatar-only model.

The avatar's joints are the same in the world and in this small model (built by the same
:func:`~hoi_assist_env.world.avatar.add_avatar` at the same pelvis position), so a solution
here is written unchanged into the world. Solving on 19 joints instead of the whole world keeps
one keyframe at ~5 ms.

Tasks: a frame task per hand on its ``human_grasp_<side>`` site (position cost 1, orientation
cost 0.2 by default: reaching the point matters more than the exact wrist angle), a posture task
toward a reference pose (cost 0.03 on the arms, 0.3 on the waist and neck) that keeps the
solution natural and unique, and mink's configuration limits (the avatar's joint ranges).
Differential IK is local: :meth:`AvatarIK.solve_robust` also starts from the reference pose
when the warm start ends more than 1 cm off, and keeps the better solution.
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from hoi_assist_env.world.anthropometry import BodyProfile
from hoi_assist_env.world.avatar import HUMAN_JOINTS, SIDES, add_avatar
from hoi_assist_env.world.builder import human_pelvis_position


@dataclass(frozen=True)
class HandTarget:
    """Where a hand's grasp site should be: world position (3,) m, optional rotation (3, 3)."""

    position: np.ndarray
    rotation: np.ndarray | None = None


class AvatarIK:
    """mink IK for one subject's avatar.

    Args:
        body: the subject's anthropometry (must match the world's avatar).
        position_cost, orientation_cost, posture_cost: task weights.
    """

    def __init__(
        self,
        body: BodyProfile,
        position_cost: float = 1.0,
        orientation_cost: float = 0.2,
        posture_cost: float = 0.03,
    ) -> None:
        spec = mujoco.MjSpec()
        spec.compiler.degree = False
        add_avatar(spec, body, human_pelvis_position(body))
        self.model = spec.compile()
        names = tuple(self.model.joint(j).name for j in range(self.model.njnt))
        if names != HUMAN_JOINTS:
            raise RuntimeError(f"avatar joint order {names} differs from HUMAN_JOINTS")
        self.configuration = mink.Configuration(self.model)
        self.hand_tasks = {
            s: mink.FrameTask(
                f"human_grasp_{s}", "site", position_cost=position_cost, orientation_cost=orientation_cost
            )
            for s in SIDES
        }
        self._orientation_cost = orientation_cost
        # People reach with their arms first and lean only when they must: the waist and neck
        # cost ten times more to move away from the reference posture than the arms.
        cost = np.full(self.model.nv, posture_cost)
        cost[:5] *= 10.0  # waist (3) and neck (2) come first in HUMAN_JOINTS
        self.posture = mink.PostureTask(self.model, cost=cost)
        self.limits = [mink.ConfigurationLimit(self.model)]
        self._lo, self._hi = self.model.jnt_range.T.copy()

    def clip(self, q: np.ndarray) -> np.ndarray:
        """``q`` clipped into the joint ranges."""
        return np.clip(q, self._lo, self._hi)

    def site_pose(self, q: np.ndarray, site: str) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) and rotation (3, 3) of ``site`` at joint angles ``q``."""
        self.configuration.update(q)
        data = self.configuration.data
        sid = self.model.site(site).id
        return data.site_xpos[sid].copy(), data.site_xmat[sid].reshape(3, 3).copy()

    def position_error(self, q: np.ndarray, targets: dict[str, HandTarget]) -> float:
        """Largest distance (m) between a hand's grasp site at ``q`` and its target."""
        errors = [
            np.linalg.norm(self.site_pose(q, f"human_grasp_{s}")[0] - t.position) for s, t in targets.items()
        ]
        return float(max(errors, default=0.0))

    def solve(
        self,
        q_start: np.ndarray,
        targets: dict[str, HandTarget],
        reference: np.ndarray,
        iterations: int = 40,
        dt: float = 0.05,
        orientation_cost: float | None = None,
    ) -> np.ndarray:
        """Joint angles (19,) that bring the given hands to their targets.

        Hands without a target are held where they are at ``q_start``. Iterates mink's
        differential IK from ``q_start``; the posture task pulls toward ``reference``.
        ``orientation_cost`` overrides the hands' orientation weight for this solve (e.g. 1.0
        to set an object down at the exact angle it was picked up).
        """
        self.configuration.update(self.clip(q_start))
        tasks = [self.posture]
        self.posture.set_target(reference)
        for side in SIDES:
            task = self.hand_tasks[side]
            task.set_orientation_cost(
                self._orientation_cost if orientation_cost is None else orientation_cost
            )
            target = targets.get(side)
            if target is None:
                current = self.configuration.get_transform_frame_to_world(f"human_grasp_{side}", "site")
                task.set_target(current)
            else:
                if target.rotation is None:
                    rotation = self.configuration.get_transform_frame_to_world(
                        f"human_grasp_{side}", "site"
                    ).rotation()
                else:
                    rotation = mink.SO3.from_matrix(np.asarray(target.rotation))
                task.set_target(mink.SE3.from_rotation_and_translation(rotation, np.asarray(target.position)))
            tasks.append(task)
        for _ in range(iterations):
            velocity = mink.solve_ik(self.configuration, tasks, dt, "daqp", damping=1e-3, limits=self.limits)
            self.configuration.integrate_inplace(velocity, dt)
            if np.linalg.norm(velocity) * dt < 1e-5:
                break
        return self.configuration.q.copy()

    def solve_robust(
        self,
        q_start: np.ndarray,
        targets: dict[str, HandTarget],
        reference: np.ndarray,
        orientation_cost: float | None = None,
        tolerance_m: float = 0.01,
    ) -> np.ndarray:
        """:meth:`solve` from ``q_start``; if a hand ends > ``tolerance_m`` off, also from
        ``reference``; returns the solution with the smaller position error."""
        q = self.solve(q_start, targets, reference, orientation_cost=orientation_cost)
        error = self.position_error(q, targets)
        if error <= tolerance_m:
            return q
        q_ref = self.solve(reference, targets, reference, orientation_cost=orientation_cost)
        return q_ref if self.position_error(q_ref, targets) < error else q
