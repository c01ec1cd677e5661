"""The robot's body: one control step's :class:`~hoi_assist_env.robot.context.Motion` in, the
actuator command vector out.

:class:`RobotBody` calls the whole-body IK for the arm joint rates (and the base's, when the
motion leaves the base to the IK), holds the base command within the acceleration limits (and,
with an object in hand, the carrying yaw limits) and turns finger targets into finger rates. It
owns the last base command, from which the limits apply.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hoi_assist_env.robot.context import Motion
from hoi_assist_env.robot.human_guard import HumanGuard
from hoi_assist_env.robot.ik import IKResult, WholeBodyIK
from hoi_assist_env.world.builder import World
from hoi_assist_env.world.yumi import BASE_ACCELERATION_LIMITS, GRIPPER_SPEED_MPS, HOME_POSE, SIDES

#: Base yaw rate (rad/s) and yaw acceleration (rad/s^2) limits while an object is in hand: the
#: held object is ~0.6 m from the turning axis, and turning at the base's 4 rad/s (or 25 rad/s^2)
#: flung a tube rack out of the pinch (9.6 m/s^2 centripetal); 1.5 rad/s and 5 rad/s^2 keep it
#: near 1.4 m/s^2 centripetal, 3 m/s^2 tangential.
CARRY_YAW_RATE = 1.5
CARRY_YAW_ACCEL = 5.0
#: The IK solve is skipped while both arms' setpoints are this close to home (rad) and nothing
#: asks them to move (see :meth:`RobotBody.arms_at_rest`).
REST_TOLERANCE_RAD = 1e-4
#: ... and the human is this much (m) beyond the IK's robot-human detection distance (the IK
#: model holds the fingers closed and integrates setpoints, not measured angles).
REST_HUMAN_MARGIN_M = 0.05


class RobotBody:
    """Motion -> actuator commands (arm joint rates, base velocity, finger rates).

    Args:
        world: the world whose robot actuators are commanded.
        ik: the whole-body IK; its ``dt`` must be ``ik_period_steps`` control steps.
        guard: the safety yield (arm speed near the human; the perceived clearance).
        ik_period_steps: control steps per IK solve (1: every step). With N > 1 a solve's joint
            and base rates are held for N control steps -- the servos' setpoints then move on
            straight lines between solves -- unless the motion changes kind first (other arms
            with targets, the base given or freed, another object gripped or ignored, the robot
            starting or ending a yield), which solves at once.
    """

    def __init__(self, world: World, ik: WholeBodyIK, guard: HumanGuard, ik_period_steps: int = 1) -> None:
        expected_dt = world.control_dt * ik_period_steps
        if abs(ik.dt - expected_dt) > 1e-12:
            raise ValueError(
                f"the IK's dt ({ik.dt} s) must be ik_period_steps ({ik_period_steps}) control steps "
                f"({expected_dt} s): its rates are held that long"
            )
        self.world, self.ik, self.guard = world, ik, guard
        self.ik_period_steps = int(ik_period_steps)
        m = world.model
        self._arm_act = {s: m.actuator_actadr[world.index.arm_actuators[s]] for s in SIDES}
        self._grip_act = {s: int(m.actuator_actadr[world.index.gripper_actuator[s]]) for s in SIDES}
        self.reset()

    def reset(self) -> None:
        """The last base command from the base's velocity now; the skip count to 0."""
        self.last_base_cmd = self.world.data.qvel[self.world.index.base_dof].copy()
        #: Control steps on which the IK solve was skipped (arms at rest, see :meth:`arms_at_rest`).
        self.ik_skipped = 0
        #: Control steps that reused the last solve's rates (``ik_period_steps`` > 1).
        self.ik_held = 0
        self._hold: _HeldSolve | None = None

    def arm_setpoints(self) -> dict[str, np.ndarray]:
        """The arms' joint setpoints now (the servos' integrated targets), per side (7,) rad."""
        return {s: self.world.data.act[self._arm_act[s]].copy() for s in SIDES}

    def grip_setpoints(self) -> dict[str, float]:
        """The fingers' opening setpoints now, per side (m)."""
        return {s: float(self.world.data.act[self._grip_act[s]]) for s in SIDES}

    def brake(self) -> np.ndarray:
        """The base command (3,) one step of maximal deceleration toward standstill."""
        v = self.last_base_cmd
        step = BASE_ACCELERATION_LIMITS * self.world.control_dt
        return np.clip(np.zeros(3), v - step, v + step)

    def arms_at_rest(self, motion: Motion, setpoints: dict[str, np.ndarray]) -> bool:
        """Whether this step's IK would only hold the arms at home: no TCP target, the base's
        velocity given (the IK would freeze it), both arms' setpoints within
        :data:`REST_TOLERANCE_RAD` of home and the human beyond the IK's collision detection
        distance plus :data:`REST_HUMAN_MARGIN_M` (so no separation row could act)."""
        if motion.arm_targets or motion.base_velocity is None:
            return False
        if self.guard.clearance < self.ik.human_limit.collision_detection_distance + REST_HUMAN_MARGIN_M:
            return False
        return all(np.max(np.abs(setpoints[s] - HOME_POSE[s])) < REST_TOLERANCE_RAD for s in SIDES)

    def limit_base(self, base: np.ndarray, carrying: bool) -> np.ndarray:
        """``base`` (3,) world-frame rates within the acceleration limits from the last command
        (and, ``carrying`` an object, the carrying yaw limits)."""
        step = BASE_ACCELERATION_LIMITS * self.world.control_dt
        if carrying:
            step = step.copy()
            step[2] = CARRY_YAW_ACCEL * self.world.control_dt
            base = base.copy()
            base[2] = np.clip(base[2], -CARRY_YAW_RATE, CARRY_YAW_RATE)
        return np.clip(base, self.last_base_cmd - step, self.last_base_cmd + step)

    def command(
        self, motion: Motion, carrying: bool, gripped: str | None, target: str | None, human_near: bool
    ) -> np.ndarray:
        """The (nu,) control vector for ``motion``.

        Args:
            motion: this step's motion.
            carrying: whether a side holds the target (the carrying yaw limits apply).
            gripped: the side whose fingers hold ``target`` (the IK carries it with the hand), or None.
            target: the fetch's target.
            human_near: the human's torso within 1.6 m of the base origin (slower base and arms).
        """
        world, idx = self.world, self.world.index
        ctrl = np.zeros(world.model.nu)
        setpoints = self.arm_setpoints()
        base_free = motion.base_velocity is None
        commanded = (
            None if base_free else self.limit_base(np.asarray(motion.base_velocity, dtype=float), carrying)
        )
        if self.arms_at_rest(motion, setpoints):
            # Driving or standing with the arms home and nobody near: the IK's answer is
            # zero arm velocity (posture error below tolerance, no active collision row);
            # skipping the solve saves ~1 ms (most of the step while the robot waits).
            self.ik_skipped += 1
            self._hold = None
            base = commanded
        else:
            result = self._ik_rates(motion, setpoints, gripped, target, human_near)
            for s in SIDES:
                ctrl[idx.arm_actuators[s]] = result.arm_velocity[s]
            base = self.limit_base(result.base_velocity, carrying) if base_free else commanded
        self.last_base_cmd = base.copy()
        ctrl[idx.base_actuators] = base
        grips = self.grip_setpoints()
        for s in SIDES:
            target_opening = motion.gripper.get(s, grips[s])
            rate = (target_opening - grips[s]) / world.control_dt
            ctrl[idx.gripper_actuator[s]] = float(np.clip(rate, -GRIPPER_SPEED_MPS, GRIPPER_SPEED_MPS))
        lo, hi = world.model.actuator_ctrlrange.T
        return np.clip(ctrl, lo, hi)

    def _ik_rates(
        self,
        motion: Motion,
        setpoints: dict[str, np.ndarray],
        gripped: str | None,
        target: str | None,
        human_near: bool,
    ) -> IKResult:
        """This step's IK answer: a new solve, or the held one while it lasts and the motion
        keeps its kind (see the class docstring)."""
        base_free = motion.base_velocity is None
        kind = (
            tuple(sorted(motion.arm_targets)),
            base_free,
            gripped,
            tuple(motion.ignore_objects),
            self.guard.yielding,
        )
        hold = self._hold
        if hold is not None and hold.steps_left > 0 and hold.kind == kind:
            hold.steps_left -= 1
            self.ik_held += 1
            return hold.result
        self.ik.hold(gripped, target if gripped is not None else None)
        self.ik.sync(setpoints)
        result = self.ik.solve(
            motion.arm_targets,
            base_cost=motion.base_cost if base_free else np.inf,
            base_speed_scale=0.3 if human_near else 1.0,
            ignore_objects=motion.ignore_objects,
            arm_speed_scale=1.0
            if self.guard.yielding
            else (0.5 if human_near else 1.0) * self.guard.margin_scale(),
            base_anchor=motion.base_anchor,
            posture_scale=motion.posture_scale,
        )
        self._hold = _HeldSolve(kind, result, self.ik_period_steps - 1) if self.ik_period_steps > 1 else None
        return result


@dataclass
class _HeldSolve:
    """An IK solve whose rates the next ``steps_left`` control steps reuse, and the motion's kind."""

    kind: tuple
    result: IKResult
    steps_left: int
