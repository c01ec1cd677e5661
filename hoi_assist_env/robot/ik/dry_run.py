"""The IK's dry run: can the arms reach a target from where the robot stands, integrating the IK
on its own model only (the world is not touched)?"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from hoi_assist_env.robot.ik.model import HUMAN_MARGIN_M

if TYPE_CHECKING:
    from hoi_assist_env.robot.ik.solver import WholeBodyIK

#: A dry run (:func:`dry_run`) gives up once it has run this many iterations and
#: the last :data:`DRY_RUN_STALL_WINDOW` bettered neither its best position error by
#: :data:`DRY_RUN_STALL_M` nor its best rotation error by :data:`DRY_RUN_STALL_RAD`. Failing
#: runs settle within ~25 iterations and then sit still or circle (a collision or joint limit in
#: the way); running them to 150 iterations made a refused placement cost seconds of compute.
DRY_RUN_MIN_ITERATIONS = 30
DRY_RUN_STALL_WINDOW = 15
DRY_RUN_STALL_M = 0.001
DRY_RUN_STALL_RAD = 0.01


def _stalled(errors: list[tuple[float, float]]) -> bool:
    """Whether the last :data:`DRY_RUN_STALL_WINDOW` of ``errors`` ((position m, rotation rad)
    per iteration) bettered neither best-so-far error by the stall thresholds."""
    if len(errors) <= DRY_RUN_STALL_WINDOW:
        return False
    best = np.min(errors[:-DRY_RUN_STALL_WINDOW], axis=0)
    recent = np.min(errors[-DRY_RUN_STALL_WINDOW:], axis=0)
    return bool(best[0] - recent[0] < DRY_RUN_STALL_M and best[1] - recent[1] < DRY_RUN_STALL_RAD)


def _ik_velocity(ik: WholeBodyIK, result) -> np.ndarray:
    """A solve's base and arm velocities in the IK configuration's dof order."""
    v = np.concatenate([result.base_velocity, result.arm_velocity["r"], result.arm_velocity["l"]])
    return v[np.argsort(ik.ik_model.ik_dof)]


def _at_joint_limit(ik: WholeBodyIK) -> bool:
    """Whether an arm joint of the IK configuration is within 0.03 rad of its range."""
    km = ik.ik_model
    q = ik.configuration.q[km.ik_qpos[3:]]
    return bool(np.any(np.minimum(q - km.lo[3:], km.hi[3:] - q) < 0.03))


def dry_run(
    ik: WholeBodyIK,
    targets: dict[str, tuple[np.ndarray, np.ndarray]],
    iterations: int = 150,
    tolerance_m: float = 0.005,
    tolerance_rad: float = 0.05,
    ignore_objects: tuple[str, ...] = (),
    base_cost: float = np.inf,
    base_anchor: np.ndarray | None = None,
    posture_scale: float = 1.0,
) -> tuple[bool, str]:
    """Dry run from the last :meth:`WholeBodyIK.sync`: can the arms reach ``targets``?

    ``base_cost``, ``base_anchor``, ``posture_scale`` as in :meth:`WholeBodyIK.solve` (default: the base
    stays where it is).

    Integrates the IK for up to ``iterations`` steps on the IK model only (the world is not
    touched) and restores the configuration. Returns (ok, cause): cause is ``"reached"``,
    ``"joint_limit"`` (stuck with a joint within 0.03 rad of its range) or ``"out_of_reach"``.

    The dry run keeps the plain robot-human clearance (``clearance_m``), not a widened one
    (:meth:`WholeBodyIK.set_clearance`): the widening answers a human moving *now* (the arm waits or
    backs off while it lasts), whereas the dry run asks whether the pose is reachable next
    to the human where it is; vetted against the widened clearance, every spot near a human
    who was looking around was refused.
    """
    cfg = ik.configuration
    q0 = cfg.q.copy()
    saved = list(ik.solve_times)
    widened = ik.human_limit.minimum_distance_from_collisions
    ik.human_limit.minimum_distance_from_collisions = ik.clearance_m + HUMAN_MARGIN_M
    ok, cause = False, "out_of_reach"
    errors: list[tuple[float, float]] = []
    try:
        for k in range(iterations):
            r = ik.solve(
                targets,
                base_cost=base_cost,
                ignore_objects=ignore_objects,
                base_anchor=base_anchor,
                posture_scale=posture_scale,
            )
            if r.position_error_m < tolerance_m and r.rotation_error_rad < tolerance_rad:
                ok, cause = True, "reached"
                break
            if not r.feasible:
                break
            errors.append((r.position_error_m, r.rotation_error_rad))
            if k >= DRY_RUN_MIN_ITERATIONS and _stalled(errors):
                break
            cfg.integrate_inplace(_ik_velocity(ik, r), ik.dt)
        if not ok and _at_joint_limit(ik):
            cause = "joint_limit"
    finally:
        cfg.update(q0)
        ik.solve_times[:] = saved
        ik.human_limit.minimum_distance_from_collisions = widened
    return ok, cause
