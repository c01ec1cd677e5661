"""The whole-body IK's collision limits: mink's collision-avoidance limit passing the QP only its
active rows, and a variant that also restores the minimum distance of a pair already inside it
(the human moves kinematically and can move into the robot).

Both act on geom pairs of the IK's robot-only model (:mod:`hoi_assist_env.robot.ik`); a row is
``G dq <= h`` in the model's tangent space (m/s along the pair's normal per unit joint rate).
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np
from mink.limits.collision_avoidance_limit import compute_contact_normal_jacobian
from mink.limits.limit import Constraint

from hoi_assist_env.robot.human_model import MOVING_CAPSULES
from hoi_assist_env.robot.ik.model import HUMAN_MARGIN_M, IKModel
from hoi_assist_env.world.yumi import SIDES

#: Separation speed (m/s) the IK demands of a robot-human pair closer than the clearance (the
#: human moves kinematically and can move into the robot; see :class:`SeparatingLimit`).
HUMAN_PUSH_SPEED_MPS = 0.5
#: Distance (m) a held object keeps from the robot bodies of
#: :data:`~hoi_assist_env.robot.ik.model.HELD_CLEAR_OF` (``WholeBodyIK.hold``).
HELD_CLEARANCE_M = 0.01


class _CollisionRows:
    """What the IK's collision limits share: only rows of pairs within the detection distance
    reach the QP. mink returns one row per geom pair (the robot-human limit alone has 714),
    ``h = inf`` for the far ones, which can never bind; the QP without them has the same solution
    (bit for bit over two whole episodes) at a fraction of the cost."""

    @staticmethod
    def _finish(constraint: Constraint) -> Constraint:
        keep = np.isfinite(constraint.h)
        if not keep.any():
            return Constraint()
        return Constraint(G=constraint.G[keep], h=constraint.h[keep])


class ActiveRowsCollisionLimit(_CollisionRows, mink.CollisionAvoidanceLimit):
    """mink's collision-avoidance limit passing only its active rows (see :class:`_CollisionRows`)."""

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float) -> Constraint:
        return self._finish(super().compute_qp_inequalities(configuration, dt))


class SeparatingLimit(_CollisionRows, mink.CollisionAvoidanceLimit):
    """mink's collision-avoidance limit that also *restores* the minimum distance.

    mink's limit only forbids closing in on a pair that is already nearer than
    ``minimum_distance_from_collisions``; a human who moves into the robot then stays inside the
    clearance. Here such a pair must separate by half the violation per step, at most
    ``push_speed`` m/s (QP row: ``n . J dq >= min(0.5 (d_min - d), push_speed dt)``). With
    ``push_speed = 0`` it is mink's limit. The solver may find the demand infeasible (the arm is
    cornered); :meth:`hoi_assist_env.robot.ik.WholeBodyIK.solve` then retries without it.
    """

    push_speed: float = HUMAN_PUSH_SPEED_MPS
    #: Per pair, extra distance (m) on top of the minimum (fingers the IK model holds closed).
    pair_extra: np.ndarray | None = None

    def __init__(self, model: mujoco.MjModel, geom_pairs, **kwargs) -> None:
        super().__init__(model, geom_pairs, **kwargs)
        pairs = np.asarray(self.geom_id_pairs, dtype=np.int64).reshape(-1, 2)
        self._g1, self._g2 = pairs[:, 0], pairs[:, 1]
        #: per pair, the bounding spheres' radii summed (the geoms' bounds when built: keep them
        #: conservative, as for the human's capsules)
        self._reach = model.geom_rbound[self._g1] + model.geom_rbound[self._g2]
        self._buffers = (np.zeros(6), np.zeros(3), np.zeros((3, model.nv)), np.zeros((3, model.nv)))

    def _near_pairs(self, data: mujoco.MjData) -> np.ndarray:
        """The pairs whose bounding spheres come within the detection distance (the rest
        cannot bind); every pair of this limit is bounded (no planes)."""
        diff = data.geom_xpos[self._g1] - data.geom_xpos[self._g2]
        reach = self._reach + self.collision_detection_distance
        return np.flatnonzero(np.einsum("ij,ij->i", diff, diff) <= reach * reach)

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float) -> Constraint:
        model, data = self.model, configuration.data
        upper = np.full((self.max_num_contacts,), np.inf)
        coefficients = np.zeros((self.max_num_contacts, model.nv))
        distmax, min_dist = self.collision_detection_distance, self.minimum_distance_from_collisions
        fromto, normal, jac1, jac2 = self._buffers
        for idx in self._near_pairs(data):
            g1, g2 = self.geom_id_pairs[idx]
            dist = mujoco.mj_geomDistance(model, data, g1, g2, distmax, fromto)
            if abs(dist - distmax) < 1e-12:
                continue
            row = compute_contact_normal_jacobian(model, data, g1, g2, fromto, normal, jac1, jac2)
            need = min_dist if self.pair_extra is None else min_dist + self.pair_extra[idx]
            if dist > need:
                upper[idx] = self.gain * (dist - need) / dt + self.bound_relaxation
            else:
                upper[idx] = -min(0.5 * (need - dist), self.push_speed * dt)
            coefficients[idx] = (-1.0 if dist >= 0 else 1.0) * row
        return self._finish(Constraint(G=coefficients, h=upper))


@dataclass
class CollisionLimits:
    """The IK's collision limits over one IK model.

    Attributes:
        held: per side, the held object's stand-in against the other robot bodies.
        human: every robot geom against the perceived human's capsules (restoring).
        finger_pairs: per side, a mask over ``human``'s pairs: that gripper's fingers against the
            human's arms and head (they get the fingers' opening as extra distance).
        furniture: the arms (no pads), chassis and torso against the furniture.
        arms: the arms against each other and against the chassis and torso.
    """

    held: dict[str, ActiveRowsCollisionLimit]
    human: SeparatingLimit
    finger_pairs: dict[str, np.ndarray]
    furniture: ActiveRowsCollisionLimit
    arms: ActiveRowsCollisionLimit


def build_collision_limits(km: IKModel, clearance_m: float) -> CollisionLimits:
    """The limits of :class:`CollisionLimits` on ``km``, keeping ``clearance_m`` (m) from the human."""
    m = km.model
    robot_all, base_geoms, human = km.robot_geoms, km.base_geoms, km.human_geoms.tolist()
    held = {
        s: ActiveRowsCollisionLimit(
            m,
            [(list(km.held_proxy[s].values()), km.held_clear[s])],
            minimum_distance_from_collisions=HELD_CLEARANCE_M,
            collision_detection_distance=0.06,
        )
        for s in SIDES
    }
    # The velocity damper acts on a linearised distance: a margin and a gentler gain keep the true
    # distance above the clearance (tested).
    human_limit = SeparatingLimit(
        m,
        [(robot_all, human)],
        gain=0.5,
        minimum_distance_from_collisions=clearance_m + HUMAN_MARGIN_M,
        collision_detection_distance=clearance_m + 0.15,
    )
    # The IK model's fingers are fixed closed; the real ones stand open by the gripper's opening
    # (up to 25 mm each, more around a held object): pairs of a finger and the human's arms or
    # head (what moves toward the robot) keep that much more distance.
    moving = {int(km.human_geoms[k]) for k in MOVING_CAPSULES}
    finger_pairs = {
        s: np.array(
            [
                f"gripper_{s}_finger" in km.body_name(g1) and g2 in moving
                for g1, g2 in human_limit.geom_id_pairs
            ],
            dtype=bool,
        )
        for s in SIDES
    }
    human_limit.pair_extra = np.zeros(len(human_limit.geom_id_pairs))
    furniture = ActiveRowsCollisionLimit(
        m,
        [(km.arm_no_pads["r"] + km.arm_no_pads["l"] + base_geoms, km.furniture_geoms)],
        minimum_distance_from_collisions=0.01,
        collision_detection_distance=0.08,
    )
    arms = ActiveRowsCollisionLimit(
        m,
        [(km.arm_geoms["r"], km.arm_geoms["l"]), (km.arm_geoms["r"] + km.arm_geoms["l"], base_geoms)],
        minimum_distance_from_collisions=0.01,
        collision_detection_distance=0.06,
    )
    return CollisionLimits(held, human_limit, finger_pairs, furniture, arms)
