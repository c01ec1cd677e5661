"""Test-only helpers: a damped-least-squares arm IK and servo driving loops.

The product's IK is mink's whole-body solver (robot layer); these few lines only stage
grasps in tests, on one arm, with the base fixed.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hoi_assist_env.robot.servo import setpoint_velocity
from hoi_assist_env.world import World
from hoi_assist_env.world.yumi import ARM_VELOCITY_LIMITS, GRIPPER_SPEED_MPS, HOME_POSE


def arm_ik(world: World, side: str, target_pos, target_mat, q_start=None, iters: int = 200) -> np.ndarray:
    """Arm joints (7,) that put the TCP of ``side`` at a world pose, from a copy of the data."""
    m, idx = world.model, world.index
    data = mujoco.MjData(m)
    data.qpos[:] = world.data.qpos
    adr, dof, site = idx.arm_qpos[side], idx.arm_dof[side], idx.tcp_site[side]
    if q_start is not None:
        data.qpos[adr] = q_start
    lo, hi = m.jnt_range[[m.joint(n).id for n in _arm_names(side)]].T
    jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    for _ in range(iters):
        mujoco.mj_kinematics(m, data)
        mujoco.mj_comPos(m, data)
        err_p = np.asarray(target_pos) - data.site_xpos[site]
        r = data.site_xmat[site].reshape(3, 3)
        err_r = 0.5 * (
            np.cross(r[:, 0], target_mat[:, 0])
            + np.cross(r[:, 1], target_mat[:, 1])
            + np.cross(r[:, 2], target_mat[:, 2])
        )
        err = np.concatenate([err_p, err_r])
        if np.linalg.norm(err_p) < 2e-4 and np.linalg.norm(err_r) < 2e-3:
            break
        mujoco.mj_jacSite(m, data, jacp, jacr, site)
        jac = np.vstack([jacp[:, dof], jacr[:, dof]])
        dq = jac.T @ np.linalg.solve(jac @ jac.T + 1e-4 * np.eye(6), err)
        data.qpos[adr] = np.clip(data.qpos[adr] + np.clip(dq, -0.2, 0.2), lo + 1e-3, hi - 1e-3)
    return data.qpos[adr].copy()


def arm_ik_away_from_limits(world: World, side: str, target_pos, target_mat, n_seeds: int = 12) -> np.ndarray:
    """Best of several seeded IK solutions: on target, then farthest from the joint limits.

    A solution with a joint on its limit leaves no room for the straight-line moves that follow.
    """
    m, d = world.model, world.data
    names = _arm_names(side)
    lo, hi = m.jnt_range[[m.joint(n).id for n in names]].T
    rng = np.random.default_rng(0)
    best, best_key = None, None
    for k in range(n_seeds):
        seed = HOME_POSE[side] if k == 0 else rng.uniform(0.7 * lo, 0.7 * hi)
        q = arm_ik(world, side, target_pos, target_mat, seed)
        data = mujoco.MjData(m)
        data.qpos[:] = d.qpos
        data.qpos[world.index.arm_qpos[side]] = q
        mujoco.mj_kinematics(m, data)
        err = np.linalg.norm(data.site_xpos[world.index.tcp_site[side]] - target_pos)
        margin = np.min(np.minimum(q - lo, hi - q) / (hi - lo))
        key = (err > 1e-3, -margin)
        if best_key is None or key < best_key:
            best, best_key = q, key
    return best


def _arm_names(side: str):
    from hoi_assist_env.world.yumi import ARM_JOINTS

    return ARM_JOINTS[side]


def hold_and_step(world: World, arm_targets: dict, gripper: dict, ctrl: np.ndarray, steps: int = 1) -> None:
    """Drive the given arm and gripper setpoints toward their targets for ``steps`` control steps."""
    m, d, idx = world.model, world.data, world.index
    for _ in range(steps):
        for side, target in arm_targets.items():
            act = d.act[m.actuator_actadr[idx.arm_actuators[side]]]
            ctrl[idx.arm_actuators[side]] = setpoint_velocity(
                target, act, ARM_VELOCITY_LIMITS, world.control_dt
            )
        for side, opening in gripper.items():
            act = np.array([d.act[m.actuator_actadr[idx.gripper_actuator[side]]]])
            ctrl[idx.gripper_actuator[side]] = setpoint_velocity(
                np.array([opening]), act, GRIPPER_SPEED_MPS, world.control_dt
            )[0]
        world.step(ctrl)


def move_arm(
    world: World,
    side: str,
    q_from: np.ndarray,
    q_to: np.ndarray,
    seconds: float,
    ctrl: np.ndarray,
    gripper=None,
) -> None:
    """Joint-space minimum-jerk move of one arm over ``seconds``."""
    n = max(1, int(round(seconds / world.control_dt)))
    for k in range(1, n + 1):
        s = k / n
        s = s**3 * (10 - 15 * s + 6 * s * s)
        hold_and_step(world, {side: q_from + s * (q_to - q_from)}, gripper or {}, ctrl)
