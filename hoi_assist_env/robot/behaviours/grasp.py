"""Grasping with one arm, as a subtree of small behaviours (the tree's ``GraspObject``).

```
Grasp<arm>              Sequence
  ChooseArm             the arm; the other arm first lets the first go home (recovery "other_arm")
  Rehome                (other arm only) both arms tucked (25-60 steps)
  ParkOtherArm          (other arm only) Sequence: OtherArmParksHere | DriveToOtherArmPose
                        (a Selector), then look again at full resolution
  RetryAfterMiss        a miss at the object -> back out, look again, once more (GRASP_RETRIES)
    GraspAttempt        Selector
      Reach             Sequence: PlanGrasp -> PreGrasp -> Hover -> Insert -> Close
      BackOut           after a miss: the open hand straight up, then retry or fail
  Lift                  lift; the object is held
```

A behaviour's ``update`` does one step of its motion and decides its status. Where the step that
ends one stage must not also start the next, the behaviour reports its end one tick late
(``StageLeaf.finish``, no work on that tick), and the next behaviour starts in it.
``RetryAfterMiss`` is a ``RestartWhenAsked`` on the attempt's ``retry_pending``.
:class:`~hoi_assist_env.robot.behaviours.grasp_attempt.GraspAttempt` is the state the arm's
behaviours share (passed in, not looked up).
"""

from __future__ import annotations

import numpy as np
import py_trees
from py_trees.common import Status

from hoi_assist_env.robot.behaviours.base import RestartWhenAsked
from hoi_assist_env.robot.behaviours.drive import DriveToTarget, OtherArmParksHere
from hoi_assist_env.robot.behaviours.grasp_attempt import GraspAttempt, GraspStep
from hoi_assist_env.robot.behaviours.look import Localise
from hoi_assist_env.robot.grasp import grasp_plan, surface_of
from hoi_assist_env.world.geometry import rot_z
from hoi_assist_env.world.objects import OBJECTS
from hoi_assist_env.world.yumi import GRIPPER_OPEN_M

#: Posture weight of the base (relative to the arms) while reaching: it moves where that helps.
BASE_COST = 10.0
#: A lift that stalls this near its pose (m) once its time is up carries the object on: failing
#: there opened the fingers over the shelf edge and dropped the object out of reach (on the
#: floor, where nothing picks it up: the episode was lost). 25 mm let a cup lifted by the left
#: arm at the low shelf's right end, 26 mm short, fall to the floor.
LIFT_STALL_OK_M = 0.05
#: Retries of one arm after a miss at the object (re-localised each time).
GRASP_RETRIES = 1


class ChooseArm(GraspStep):
    def run(self) -> Status:
        ctx, a = self.ctx, self.attempt
        a.restart()
        a.side = ctx.first_arm if a.which == "first" else ("l" if ctx.first_arm == "r" else "r")
        a.other = "l" if a.side == "r" else "r"
        ctx.tried.append(a.side)
        if a.which == "first":
            return Status.SUCCESS
        ctx.recoveries["other_arm"] += 1
        ctx.event("recovery", "other_arm")
        ctx.cart.clear()
        return self.finish(Status.SUCCESS)  # the first arm goes home first (Rehome)


#: Rehome ends once both TCPs are this near their tuck poses (m), after 25 control steps at least
#: and :data:`REHOME_MAX_STEPS` at most.
REHOME_TUCKED_M = 0.03
REHOME_MAX_STEPS = 60


class Rehome(GraspStep):
    """Let the first arm go home (both arms tucked). The look again comes after, from where the
    other arm works (``ParkOtherArm``): looked for 25 steps after a failed reach, a cup on the low
    shelf was still hidden by the first arm on its way home, and the fetch failed ``not_found``."""

    def run(self) -> Status:
        worst = self.ctx.tuck()
        if self.k < 25 or (worst > REHOME_TUCKED_M and self.k < REHOME_MAX_STEPS):
            return Status.RUNNING
        return Status.SUCCESS


class PlanGrasp(GraspStep):
    """The first candidate grasp both poses of which the arm reaches (dry runs)."""

    def run(self) -> Status:
        ctx, a = self.ctx, self.attempt
        self.keep_other_tucked()
        surface = surface_of(ctx.world, ctx.pose.position)
        plans = grasp_plan(
            ctx.world,
            ctx.target,
            ctx.pose.position,
            ctx.pose.yaw,
            a.side,
            surface,
            ctx.base_pose,
            reference=ctx.tcp(a.side)[1],
        )
        if not plans:
            ctx.event("failed", f"no grasp of {ctx.target} fits on {surface}")
            return self.fail("unreachable")
        causes = []
        a.plan = None
        a.anchor = ctx.base_pose if ctx.hold is None else ctx.hold
        for candidate in plans:
            ctx.ik.sync(ctx.arm_setpoints())
            ok_pre, cause = ctx.ik.reachable(
                {a.side: (candidate.pre, candidate.rotation)}, base_cost=BASE_COST, base_anchor=a.anchor
            )
            if ok_pre:
                ctx.ik.sync(ctx.arm_setpoints())
                ok, cause = ctx.ik.reachable(
                    {a.side: (candidate.grasp, candidate.rotation)},
                    ignore_objects=ctx.target_objects,
                    base_cost=BASE_COST,
                    base_anchor=a.anchor,
                )
                if ok:
                    a.plan = candidate
                    break
            causes.append(cause)
        if a.plan is None:
            ctx.event("failed", f"{a.side} arm: {', '.join(sorted(set(causes)))}")
            return self.fail("unreachable")
        ctx.plan = a.plan
        return Status.SUCCESS


class PreGrasp(GraspStep):
    """Whole-body reach to the pre-grasp pose, settled (the fingers clear a 45 mm object by 2.5 mm).

    The other arm (empty: nothing is held before the grasp) keeps the pose relative to the base it
    has when the reach starts (reachable wherever the base goes), not its tuck pose: after a
    delivery had left that arm at its joint limits 13 cm short of the tuck pose, chasing that
    target, which moves with the base, dragged the base 0.5 m at its speed limit and the reach
    failed (HOIAssist-v1 `daily`, seed 33: the biscuit box after the mug). With no target at all,
    the posture task moved that arm during every reach and fetches took 1.5 s longer."""

    def initialise(self) -> None:
        super().initialise()
        #: the other arm's TCP in the base frame when the reach started: position (3,) m, rotation (3, 3)
        self.other_in_base: tuple[np.ndarray, np.ndarray] | None = None

    def keep_other_in_place(self) -> None:
        ctx, other = self.ctx, self.attempt.other
        if self.other_in_base is None:
            pos, rot = ctx.tcp(other)
            self.other_in_base = (ctx.world_to_base(pos), ctx.base_rot().T @ rot)
        local, local_rot = self.other_in_base
        # handed the end pose (world_fixed=False): it moves with the base, no straight line
        ctx.move(other, ctx.base_to_world(local), ctx.base_rot() @ local_rot, world_fixed=False)

    def run(self) -> Status:
        ctx, a, p = self.ctx, self.attempt, self.attempt.plan
        self.keep_other_in_place()
        if ctx.hold is not None:
            a.anchor = ctx.hold
        ctx.hold = None  # whole-body reaching: the IK may move the base
        ctx.motion.base_velocity = None
        ctx.motion.base_cost = BASE_COST
        ctx.motion.base_anchor = a.anchor
        k = self.k - 1  # it starts in the control step its plan was made
        err = ctx.move(a.side, p.pre, p.rotation, speed=0.5)
        rot_err = ctx.rotation_error(a.side, p.rotation)
        if (err < 0.003 and rot_err < 0.03) or (k > 60 and err < 0.006 and rot_err < 0.05):
            return self.finish(Status.SUCCESS)
        if k > 200:
            ctx.event("failed", f"{a.side} arm: pre-grasp not reached ({err * 1e3:.0f} mm off)")
            return self.fail("unreachable")
        return Status.RUNNING


class Hover(GraspStep):
    """Fingertips ~1.5 cm short of the object, settled sideways to 1.5 mm (an integral correction
    of the lateral tracking error the posture task and the limits leave at a far reach)."""

    def run(self) -> Status:
        ctx, a, p = self.ctx, self.attempt, self.attempt.plan
        self.hold_base()
        hover = p.grasp - 0.045 * p.rotation[:, 2]
        if self.k > 15:
            lateral = self.correct_lateral(hover)
        else:
            e = hover - ctx.tcp(a.side)[0]
            lateral = float(np.linalg.norm(e - (e @ p.rotation[:, 2]) * p.rotation[:, 2]))
        ctx.move(a.side, hover + a.bias, p.rotation, speed=0.12)
        err = float(np.linalg.norm(hover - ctx.tcp(a.side)[0]))
        if err < 0.01 and (lateral < 0.0015 or (self.k > 45 and lateral < 0.003) or self.k > 90):
            return self.finish(Status.SUCCESS)
        if self.k > 150:
            ctx.event("failed", f"{a.side} arm: hover pose not reached ({err * 1e3:.0f} mm off)")
            return self.fail("unreachable")
        return Status.RUNNING


class Insert(GraspStep):
    """In slowly to the grasp pose, the lateral correction of :class:`Hover` going on; stalled on
    the object's top (< 2 mm in 0.5 s) is a miss.

    Without the correction the tracking error across the approach grew from 0.4 to 2.6 mm on the
    way down, more than the 2 mm a 46 mm cup leaves each open finger: a pad landed flat on the
    cup's rim, stalled, and dragged the cup 2 cm toward the counter's edge."""

    def run(self) -> Status:
        ctx, a, p = self.ctx, self.attempt, self.attempt.plan
        self.hold_base()
        self.correct_lateral(p.grasp)
        ctx.move(a.side, p.grasp + a.bias, p.rotation, speed=0.05)
        tcp = ctx.tcp(a.side)[0]
        err = float(np.linalg.norm(p.grasp - tcp))
        a.insert_track.append(float(tcp @ p.rotation[:, 2]))
        progress = a.insert_track[-1] - a.insert_track[-9] if len(a.insert_track) > 8 else 1.0
        if err < 0.004:
            return self.finish(Status.SUCCESS)
        if (self.k > 10 and progress < 0.001 and err > 0.008) or self.k > 150:
            return self.miss("unreachable", f"{a.side} arm: grasp pose not reached ({err * 1e3:.0f} mm off)")
        return Status.RUNNING


class Close(GraspStep):
    """Close the fingers; closed on nothing is a miss."""

    def run(self) -> Status:
        ctx, a, p = self.ctx, self.attempt, self.attempt.plan
        self.hold_base()
        ctx.move(a.side, p.grasp, p.rotation, speed=0.05)
        ctx.motion.gripper[a.side] = 0.0
        width = OBJECTS[ctx.target].grasp_width_m
        if self.k > 15 and (self.k > 50 or ctx.opening(a.side) < 0.5 * width + 0.0005):
            if ctx.opening(a.side) < 0.5 * width - 0.004:
                ctx.motion.gripper[a.side] = GRIPPER_OPEN_M
                return self.miss("slipped", f"{a.side} arm: fingers closed on nothing (missed the grasp)")
            if self.k > 60:
                return self.finish(Status.SUCCESS)
        return Status.RUNNING


class BackOut(GraspStep):
    """After a miss: the open hand straight up out of the object (going home from there swung it
    through the object), then look again at full resolution: retry, or fail with the miss."""

    def run(self) -> Status:
        ctx, a = self.ctx, self.attempt
        if a.miss is None:  # the reach failed otherwise: its cause stands
            return Status.FAILURE
        self.hold_base()
        p = a.plan
        ctx.motion.gripper[a.side] = GRIPPER_OPEN_M
        err = ctx.move(a.side, a.retract_to, p.rotation, speed=0.15)
        if err > 0.01 and self.k <= 45:
            return Status.RUNNING
        cause, detail = a.miss
        pose = ctx.perception.locate(ctx.target, fine=True) if a.retries < GRASP_RETRIES else None
        if pose is None or surface_of(ctx.world, pose.position) is None:
            ctx.event("failed", detail)
            return self.fail(cause)
        a.retries += 1
        ctx.event("retry", f"{detail}; looked again, trying once more")
        ctx.pose = pose
        a.bias = np.zeros(3)
        a.miss = None
        ctx.cart.clear()
        a.retry_pending = True
        return Status.FAILURE


class Lift(GraspStep):
    """Lift to the plan's lift pose; the object is then held (a slip on the way fails)."""

    def run(self) -> Status:
        ctx, a, p = self.ctx, self.attempt, self.attempt.plan
        self.hold_base()
        side = a.side
        ctx.motion.gripper[side] = ctx.squeeze(side)
        err = ctx.move(side, p.lift, p.rotation, speed=0.15)
        width = OBJECTS[ctx.target].grasp_width_m
        if ctx.opening(side) < 0.5 * width - 0.004:
            ctx.motion.gripper[side] = GRIPPER_OPEN_M
            ctx.event("dropped", "slipped while lifting")
            return self.fail("slipped")
        if err < 0.01 or (self.k > 120 and err < LIFT_STALL_OK_M):
            ctx.held = side
            _, rot = ctx.tcp(side)
            ctx.carry_rot = ctx.base_rot().T @ rot
            # Where the grasp point sits relative to the object's origin, in the base frame.
            ctx.grasp_offset = ctx.base_rot().T @ (p.grasp - ctx.pose.position)
            if ctx.grasp_offset[0] > 0.02:
                # Held off its centre with the body toward the robot (a mug by a handle that
                # pointed away): carried turned by pi about the TCP's vertical axis, body out
                # ahead of the hand, where it clears the arm's own links.
                flip = rot_z(np.pi)
                ctx.carry_rot = flip @ ctx.carry_rot
                ctx.grasp_offset = flip @ ctx.grasp_offset
            ctx.event("grasped", f"{side} arm, {p.kind} grasp")
            return Status.SUCCESS
        if self.k > 120:
            ctx.event("failed", f"{side} arm: lift pose not reached ({err * 1e3:.0f} mm off)")
            return self.fail("unreachable")
        return Status.RUNNING


def grasp_with(name: str, ctx, which: str) -> py_trees.behaviour.Behaviour:
    """The subtree grasping the target with the ``which`` ("first" or "other") arm."""
    attempt = GraspAttempt(which)
    reach = py_trees.composites.Sequence(
        "Reach",
        memory=True,
        children=[
            PlanGrasp("PlanGrasp", ctx, attempt),
            PreGrasp("PreGrasp", ctx, attempt),
            Hover("Hover", ctx, attempt),
            Insert("Insert", ctx, attempt),
            Close("Close", ctx, attempt),
        ],
    )
    attempt_once = py_trees.composites.Selector(
        "GraspAttempt", memory=True, children=[reach, BackOut("BackOut", ctx, attempt)]
    )
    first = [ChooseArm("ChooseArm", ctx, attempt)]
    if which == "other":
        repark = py_trees.composites.Selector(
            "WhereTheOtherArmWorks",
            memory=True,
            children=[
                OtherArmParksHere("OtherArmParksHere", ctx),
                DriveToTarget("DriveToOtherArmPose", ctx, arm="other"),
            ],
        )
        first += [
            Rehome("Rehome", ctx, attempt),
            py_trees.composites.Sequence(
                "ParkOtherArm",
                memory=True,
                children=[repark, Localise("LocaliseForOtherArm", ctx, fine=True)],
            ),
        ]
    return py_trees.composites.Sequence(
        name,
        memory=True,
        children=[
            *first,
            RestartWhenAsked("RetryAfterMiss", attempt_once, attempt, "retry_pending"),
            Lift("Lift", ctx, attempt),
        ],
    )
