"""The fetch-and-deliver controller: requests in, one ``ctrl`` vector per control step out.

:class:`FetchDeliverController` owns the behaviour tree (:mod:`hoi_assist_env.robot.bt`), the
whole-body IK (:mod:`~hoi_assist_env.robot.ik`), the occupancy grid
(:mod:`~hoi_assist_env.robot.navigation`) and the robot's perception
(:mod:`~hoi_assist_env.robot.perception`). The caller does::

    controller = FetchDeliverController(world)
    controller.request(("pick_up", "can"))
    while controller.busy:
        world.step(controller.step())

Request policy: an unknown or unfetchable object (or a label without one) is refused with the
reason. A new request while the robot is still approaching pre-empts the current one; once it
is grasping or delivering, one request is queued (a later one replaces it) and starts when the
object in hand has been delivered. The same object again is ``"already fetching"``. After DONE
or FAILED the robot returns to idle behaviour -- arms home, grippers open, base to the parking
spot out of the human's way -- and accepts the next request.

After a failure the state stays clean and refusals are cheap (no tree is started): an object
whose *delivery* failed stays in the hand (tucked); asking for it again retries only the
delivery, and other requests are refused until then (the hand is not free). An object that lies
on no surface (dropped on the floor) is refused; one whose fetch failed and has not moved since
is refused for :data:`RETRY_AFTER_S`. A refusal repeated back to back is logged once.

Safety: the IK keeps every robot geom ``clearance_m`` from every capsule of the perceived human (and, since the
human moves kinematically and can move into the robot, makes a pair inside the clearance
separate again), the planner keeps the base's footprint the same distance from the human's, and
base speed drops to 30% near the human. On top of that the controller *yields*: when any part of
the human's body comes within ``clearance_m + guard_m`` of any robot geom, the task pauses (its
timers and the fetch timeout stop), the grippers hold their opening, the base brakes and the arms
back off (toward the base and up); the task resumes 0.5 s after the human has left the band by
3 cm. Arm speed falls with the remaining margin inside ``guard_m`` (to half at the clearance).
The human is the one the robot perceives (:class:`~hoi_assist_env.robot.human_watch.HumanWatch`:
the observer camera's skeleton as capsules; the avatar's joints with oracle perception); contacts
and the true clearance are the referee's to measure (``envs/safety.py``), not the controller's.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
import py_trees
from py_trees.common import Status

from hoi_assist_env.robot.bt import PARK_SPOT, FetchContext, RobotParts, build_tree
from hoi_assist_env.robot.delivery_spots import DeliverySpots
from hoi_assist_env.robot.grasp import ROUND, fetch_target, surface_of
from hoi_assist_env.robot.human_guard import HumanGuard
from hoi_assist_env.robot.human_watch import HumanWatch
from hoi_assist_env.robot.ik import WholeBodyIK
from hoi_assist_env.robot.navigation import OccupancyGrid, PathFollower, plan
from hoi_assist_env.robot.perception import Perception
from hoi_assist_env.vocabulary import LABELS
from hoi_assist_env.world.builder import World
from hoi_assist_env.world.objects import OBJECTS
from hoi_assist_env.world.yumi import (
    BASE_ACCELERATION_LIMITS,
    GRIPPER_SPEED_MPS,
    HOME_POSE,
    SIDES,
)

#: Largest ``clearance_m`` and ``guard_m`` (m) the controller accepts.
MAX_CLEARANCE_M = 0.3
#: Seconds after a failed fetch before the same object, unmoved, is tried again.
RETRY_AFTER_S = 20.0
#: Base yaw rate (rad/s) and yaw acceleration (rad/s^2) limits while an object is in hand: the
#: held object is ~0.6 m from the turning axis, and turning at the base's 4 rad/s (or 25 rad/s^2)
#: flung a tube rack out of the pinch (9.6 m/s^2 centripetal); 1.5 rad/s and 5 rad/s^2 keep it
#: near 1.4 m/s^2 centripetal, 3 m/s^2 tangential.
CARRY_YAW_RATE = 1.5
CARRY_YAW_ACCEL = 5.0
#: The IK solve is skipped while both arms' setpoints are this close to home (rad) and nothing
#: asks them to move (see ``FetchDeliverController._arms_at_rest``).
REST_TOLERANCE_RAD = 1e-4
#: ... and the human is this much (m) beyond the IK's robot-human detection distance (the IK
#: model holds the fingers closed and integrates setpoints, not measured angles).
REST_HUMAN_MARGIN_M = 0.05


class ControllerStatus(str, enum.Enum):
    IDLE = "idle"
    APPROACHING = "approaching"
    GRASPING = "grasping"
    DELIVERING = "delivering"
    DONE = "done"
    FAILED = "failed"


@dataclass(frozen=True)
class RequestResult:
    """The answer to :meth:`FetchDeliverController.request`.

    ``reason``: why it was refused, or "accepted" / "queued" / "pre-empted <old object>" /
    "already fetching".
    """

    accepted: bool
    reason: str


#: Why a request failed: the detail of the one "failed" event that ends it. Other "failed"
#: events describe an attempt (one arm, one pose) that a recovery may still rescue.
#: ``fallen``: the object stands on no surface the robot picks from (tipped over, or on the floor).
FAILURE_CAUSES: tuple[str, ...] = ("not_found", "unreachable", "fallen", "slipped", "dropped", "timeout")


@dataclass(frozen=True)
class FetchEvent:
    """One entry of the controller's log.

    Attributes:
        time_s: simulated seconds (``world.data.time``).
        kind: "request", "refused", "grasped", "delivered", "failed", "dropped", "recovery",
            "yield" (paused for a human moving close), "resumed"; and notes on how a fetch went:
            "parked", "retry" (a missed grasp), "shift" (the base slid along the table),
            "look_again" (a hand next to the free spots), "turned", "direct" (a stalled
            straight line), "side_step" (the last leg passed furniture too close: stepped
            sideways first), "late_retreat" (the time limit ran out after the delivery: the
            fetch is done, not failed).
        object: the object concerned (None for a refused label without one).
        detail: failure cause ("not_found", "unreachable", "slipped", "timeout"), recovery
            name, or a short description.
    """

    time_s: float
    kind: str
    object: str | None
    detail: str


_PHASE_STATUS = {
    "approach": ControllerStatus.APPROACHING,
    "grasp": ControllerStatus.GRASPING,
    "deliver": ControllerStatus.DELIVERING,
}


class FetchDeliverController:
    """Fetches objects for the human with the behaviour tree of the second paper (Fig. 4).

    Args:
        world: the world to control (robot actuators only; the human is driven elsewhere).
        perception: ``"camera"`` (head-camera depth + segmentation) or ``"oracle"`` (true poses
            of objects in the camera's field of view).
        clearance_m: minimum robot-human distance enforced by the IK and the planner (m).
        seed: seeds the controller's random choices (ties between free delivery spots).
        timeout_s: a fetch that takes longer (simulated seconds) fails with "timeout" -- unless
            the object has been delivered and let go of (only the retreat ran over): then it
            ends DONE.
        first_arm: the arm preferred for a fetch ("r" or "l"); the other goes first when its
            part of the reach zone has more room (see ``_delivering_arm``), and is the recovery.
        guard_m: band above ``clearance_m`` (m) in which the robot pauses and backs off.
    """

    def __init__(
        self,
        world: World,
        perception: str = "camera",
        clearance_m: float = 0.15,
        seed: int = 0,
        timeout_s: float = 90.0,
        first_arm: str = "r",
        guard_m: float = 0.10,
    ) -> None:
        if not 0.0 <= clearance_m <= MAX_CLEARANCE_M:
            raise ValueError(
                f"clearance_m must be within [0, {MAX_CLEARANCE_M}] m, got {clearance_m}: the human sits at "
                "the reach zone, and a larger clearance keeps the robot yielding forever, delivering nothing"
            )
        if not 0.0 <= guard_m <= MAX_CLEARANCE_M:
            raise ValueError(f"guard_m must be within [0, {MAX_CLEARANCE_M}] m, got {guard_m}")
        if first_arm not in SIDES:
            raise ValueError(f"first_arm must be one of {list(SIDES)}, got {first_arm!r}")
        if timeout_s <= 0:
            raise ValueError(f"timeout_s must be positive, got {timeout_s}")
        self.world = world
        self.perception = Perception(world, perception)
        #: where to set objects down, and where this robot set them down this episode
        self.spots = DeliverySpots(world)
        self.clearance_m = float(clearance_m)
        self.seed = int(seed)
        self.timeout_s = float(timeout_s)
        self.first_arm = first_arm
        self.guard_m = float(guard_m)
        self.ik = WholeBodyIK(world, clearance_m=clearance_m)
        #: the robot's view of the human (perceived skeleton; the avatar's joints for the oracle)
        self.watch = HumanWatch(world, self.ik, perception, seed)
        #: the safety yield (pauses for a human moving close, backs off)
        self.guard = HumanGuard(self.ik, self.watch, clearance_m, guard_m)
        m = world.model
        self._arm_act = {s: m.actuator_actadr[world.index.arm_actuators[s]] for s in SIDES}
        self._grip_act = {s: int(m.actuator_actadr[world.index.gripper_actuator[s]]) for s in SIDES}
        self.reset()

    # ------------------------------------------------------------- lifecycle
    def reset(self) -> None:
        """Back to idle with an empty log; call after ``world.reset()``."""
        self.watch.reset()
        self.grid = OccupancyGrid.from_world(
            self.world, human_footprints=self.watch.human.footprints(), human_clearance_m=self.clearance_m
        )
        self.spots.reset(self.seed)
        self.events: list[FetchEvent] = []
        self.recoveries: dict[str, int] = {"spin_search": 0, "other_arm": 0, "regrasp": 0, "other_pose": 0}
        self._status = ControllerStatus.IDLE
        self.reason: str | None = None
        self.target: str | None = None
        self._queued: str | None = None
        self._released: str | None = None  # the target last set down and let go of
        self._failed: dict[str, tuple[np.ndarray, str, float]] = {}
        self._tree: py_trees.behaviour.Behaviour | None = None
        self.ctx = FetchContext(self.world, self._parts(), self.first_arm)
        self._started = 0.0
        self._idle_follower: PathFollower | None = None
        self._idle_planned = False
        self.last_base_cmd = self.world.data.qvel[self.world.index.base_dof].copy()
        self.ik.solve_times.clear()
        #: Control steps on which the IK solve was skipped (arms at rest, see ``_arms_at_rest``).
        self.ik_skipped = 0
        self.guard.reset()

    @property
    def yielding(self) -> bool:
        """Whether the robot is paused for the human (:class:`~hoi_assist_env.robot.human_guard.HumanGuard`)."""
        return self.guard.yielding

    @property
    def min_clearance(self) -> float:
        """The closest robot-human distance (m) the robot perceived this episode."""
        return self.guard.min_clearance

    @property
    def status(self) -> ControllerStatus:
        return self._status

    @property
    def released(self) -> bool:
        """Whether the current target has been set down in the reach zone and let go (the robot
        may still be retreating: the human may take it)."""
        return self.target is not None and self._released == self.target

    @property
    def held_object(self) -> str | None:
        """The object in the robot's hand, or None (kept after a failed delivery, which the next
        request for it delivers again)."""
        return self.ctx.target if self.ctx.held is not None else None

    @property
    def busy(self) -> bool:
        return self._status in (
            ControllerStatus.APPROACHING,
            ControllerStatus.GRASPING,
            ControllerStatus.DELIVERING,
        )

    # -------------------------------------------------------------- requests
    def request(self, label) -> RequestResult:
        """Ask for the object of ``label`` (a vocabulary id or an ``(action, object)`` tuple)."""
        named, bad = self._object_of(label)
        obj = None
        if bad is None:
            obj, bad = fetch_target(named)
        if bad is None and obj not in self.world.index.object_body:
            bad = f"{obj} is not in this world; present: {list(self.world.index.object_names)}"
        if bad is not None:
            self._event("refused", named, bad)
            if not self.busy:
                self.reason = bad
            return RequestResult(False, bad)
        if self.busy and obj == self.target:
            return RequestResult(True, "already fetching")
        bad = self._cannot_retry(obj)
        if bad is not None:
            # Cheap and logged once: the human (or a policy) may ask many times a second.
            last = self.events[-1] if self.events else None
            if last is None or (last.kind, last.object, last.detail) != ("refused", obj, bad):
                self._event("refused", obj, bad)
            return RequestResult(False, bad)
        if self.world.reach_zone.contains(self.world.object_position(obj)) and obj != self.ctx.target:
            reason = f"{obj} is already within the human's reach"
            self._event("refused", named, reason)
            return RequestResult(False, reason)
        self._event("request", obj, "" if obj == named else f"{named} in its {obj}")
        if self.busy and self._status == ControllerStatus.APPROACHING:
            old = self.target
            self._start(obj)
            return RequestResult(True, f"pre-empted {old}")
        if self.busy:
            self._queued = obj
            return RequestResult(True, "queued")
        self._start(obj)
        return RequestResult(True, "accepted")

    def _object_of(self, label) -> tuple[str | None, str | None]:
        if isinstance(label, (int, np.integer)) and not isinstance(label, bool):
            if not 0 <= int(label) < len(LABELS):
                return None, f"label id {label} out of range 0..{len(LABELS) - 1}"
            return LABELS[int(label)][1], None
        if isinstance(label, tuple) and len(label) == 2:
            if tuple(label) not in LABELS:
                return None, f"unknown label {tuple(label)!r}; valid labels: {list(LABELS)}"
            return label[1], None
        return None, f"a request is a label id (int) or an (action, object) tuple, got {label!r}"

    def _cannot_retry(self, obj: str) -> str | None:
        """Why a new fetch of ``obj`` would fail at once (None: it may be tried).

        - The robot still holds another object whose delivery failed: it is delivered first
          (ask for it again) -- the hand is not free.
        - ``obj`` lies on no surface the robot picks from (dropped on the floor).
        - Its last fetch failed less than :data:`RETRY_AFTER_S` ago and it has not moved since.
        """
        held = self.ctx.target if self.ctx.held is not None and not self.busy else None
        if held is not None and held != obj:
            return f"holding {held}, whose delivery failed ({self.reason}); ask for {held} again to retry it"
        if held == obj:
            return None
        position = self.world.object_position(obj)
        surface = surface_of(self.world, position)
        if surface is None:
            return f"{obj} is not on the table, the counter or a shelf (dropped?); it cannot be picked up"
        if surface.startswith("shelf") and obj not in ROUND:
            return (
                f"{obj} is on the {surface}: the board above leaves no room for a grasp from above and "
                f"only round objects ({', '.join(r for r in ROUND if OBJECTS[r].holder is None)}) "
                "are grasped from the side there"
            )
        failed = self._failed.get(obj)
        if failed is not None:
            where, cause, when = failed
            now = float(self.world.data.time)
            if now - when < RETRY_AFTER_S and np.linalg.norm(position - where) < 0.02:
                return (
                    f"the fetch of {obj} failed ({cause}) {now - when:.0f} s ago and it has not moved; "
                    f"retry after {RETRY_AFTER_S:.0f} s"
                )
        return None

    def _start(self, obj: str) -> None:
        old = self.ctx
        self.ctx = FetchContext(self.world, self._parts(), self.first_arm)
        self.ctx.target = obj
        self.target = obj
        self._released = None
        self.reason = None
        deliver_only = old.held is not None and old.target == obj
        if deliver_only:  # still in hand from a failed delivery: deliver it again
            for name in ("held", "carry_rot", "grasp_offset", "pose", "plan", "surface"):
                if hasattr(old, name):
                    setattr(self.ctx, name, getattr(old, name))
        else:
            self.ctx.first_arm = self.spots.delivering_arm(self.first_arm, obj)
        self._tree = build_tree(self.ctx, deliver_only=deliver_only)
        self._tree.setup_with_descendants()
        self._status = ControllerStatus.APPROACHING
        self._started = float(self.world.data.time)

    def _event(self, kind: str, obj: str | None, detail: str, position: np.ndarray | None = None) -> None:
        self.events.append(FetchEvent(float(self.world.data.time), kind, obj, detail))
        if kind == "delivered":
            self._released = obj
            if position is not None and obj is not None:
                self.spots.remember(obj, position)

    # ------------------------------------------------------------------ step
    def step(self, frame=None) -> np.ndarray:
        """The (nu,) control vector for this control step (``frame``: optional perception Frame)."""
        self.watch.observe(frame)
        change = self.guard.update(float(self.world.data.time), self.busy)
        if change is not None:  # the straight-line setpoints start afresh after a pause
            self.ctx.cart.clear()
            self._event(change[0], self.target, change[1])
        ctx = self.ctx
        ctx.reset_motion()
        if self.busy and self.guard.yielding:
            self._started += self.world.control_dt  # a pause for the human is not the robot's time
            grips = {s: float(self.world.data.act[self._grip_act[s]]) for s in SIDES}
            self.guard.back_off(ctx, self._brake(), grips)
        elif self.busy:
            if float(self.world.data.time) - self._started > self.timeout_s:
                if self.released:  # set down and let go: only the retreat ran over, the fetch is done
                    self._event("late_retreat", self.target, "the time limit ran out while retreating")
                    self._finish(True, None)
                else:
                    self._finish(False, "timeout")
            else:
                self._tree.tick_once()
                self._status = _PHASE_STATUS[ctx.phase]
                if self._tree.status == Status.SUCCESS:
                    self._finish(True, None)
                elif self._tree.status == Status.FAILURE:
                    self._finish(False, ctx.cause or "unreachable")
        if not self.busy:
            self._idle()
        return self._compose(ctx.motion)

    # ---------------------------------------------------------------- safety
    def human_clearance(self, limit: float = 1.0) -> tuple[float, int, np.ndarray]:
        """Smallest distance (m, capped at ``limit``) between the robot as it stands and the
        human as it perceives them; returns (distance, body capsule index or -1, unit normal (3,)
        from the human toward the robot). See :meth:`WholeBodyIK.human_clearance`."""
        return self.ik.human_clearance(limit)[:3]

    def _finish(self, ok: bool, cause: str | None) -> None:
        if not ok and cause not in FAILURE_CAUSES:
            raise ValueError(f"unknown failure cause {cause!r}; valid: {FAILURE_CAUSES}")
        self._tree.stop(Status.INVALID) if self._tree.status == Status.RUNNING else None
        if ok:
            self._status = ControllerStatus.DONE
        else:
            self._status = ControllerStatus.FAILED
            self.reason = cause
            self._event("failed", self.target, cause)
            if cause in ("dropped", "slipped") or (self.ctx.held is not None and not self.ctx.holding_ok()):
                self.ctx.held = None  # not in hand any more: a later request fetches it afresh
            if self.ctx.held is None and self.target is not None:
                self._failed[self.target] = (
                    self.world.object_position(self.target),
                    cause,
                    float(self.world.data.time),
                )
        self._idle_follower = None
        self._idle_planned = False
        self.ctx.cart.clear()
        if self._queued is not None:
            queued, self._queued = self._queued, None
            self._start(queued)

    def _idle(self) -> None:
        """Arms home, grippers open (a held object is kept), base to the parking spot."""
        ctx = self.ctx
        ctx.reset_motion()
        if ctx.held is not None:
            ctx.tuck([ctx.held])
        if not self._idle_planned:
            self._idle_planned = True
            pose = ctx.base_pose
            if np.linalg.norm(pose[:2] - PARK_SPOT[:2]) > 0.1:
                route = plan(self.grid, pose, PARK_SPOT, leg_clear=ctx.leg_clear)
                if route is not None:
                    self._idle_follower = PathFollower(route[0], PARK_SPOT[2], 0.05, 0.05, grid=self.grid)
        if self._idle_follower is not None:
            pose, vel = ctx.base_pose, ctx.base_vel
            ctx.motion.base_velocity = self._idle_follower.command(
                pose, ctx.base_cmd, self.world.control_dt, ctx.speed_scale()
            )
            if self._idle_follower.arrived(pose, vel):
                self._idle_follower = None
        else:
            ctx.motion.base_velocity = self._brake()

    def _brake(self) -> np.ndarray:
        v = self.last_base_cmd
        step = BASE_ACCELERATION_LIMITS * self.world.control_dt
        return np.clip(np.zeros(3), v - step, v + step)

    def arm_setpoints(self) -> dict[str, np.ndarray]:
        return {s: self.world.data.act[self._arm_act[s]].copy() for s in SIDES}

    def _arms_at_rest(self, motion, setpoints: dict[str, np.ndarray]) -> bool:
        """Whether this step's IK would only hold the arms at home: no TCP target, the base's
        velocity given (the IK would freeze it), both arms' setpoints within
        :data:`REST_TOLERANCE_RAD` of home and the human beyond the IK's collision detection
        distance plus :data:`REST_HUMAN_MARGIN_M` (so no separation row could act)."""
        if motion.arm_targets or motion.base_velocity is None:
            return False
        if self.guard.clearance < self.ik.human_limit.collision_detection_distance + REST_HUMAN_MARGIN_M:
            return False
        return all(np.max(np.abs(setpoints[s] - HOME_POSE[s])) < REST_TOLERANCE_RAD for s in SIDES)

    def _limit_base(self, base: np.ndarray) -> np.ndarray:
        """``base`` (3,) world-frame rates within the acceleration limits from the last command
        (and, with an object in hand, the carrying yaw limits)."""
        step = BASE_ACCELERATION_LIMITS * self.world.control_dt
        if self.ctx.held is not None:
            step = step.copy()
            step[2] = CARRY_YAW_ACCEL * self.world.control_dt
            base = base.copy()
            base[2] = np.clip(base[2], -CARRY_YAW_RATE, CARRY_YAW_RATE)
        return np.clip(base, self.last_base_cmd - step, self.last_base_cmd + step)

    def _compose(self, motion) -> np.ndarray:
        world, idx = self.world, self.world.index
        ctrl = np.zeros(world.model.nu)
        setpoints = self.arm_setpoints()
        base_free = motion.base_velocity is None
        commanded = None if base_free else self._limit_base(np.asarray(motion.base_velocity, dtype=float))
        if self._arms_at_rest(motion, setpoints):
            # Driving or standing with the arms home and nobody near: the IK's answer is
            # zero arm velocity (posture error below tolerance, no active collision row);
            # skipping the solve saves ~1 ms (most of the step while the robot waits).
            self.ik_skipped += 1
            base = commanded
        else:
            held = self.ctx.held if self.ctx.holding_ok() else None
            self.ik.hold(held, self.ctx.target if held is not None else None)
            self.ik.sync(setpoints)
            near = self.ctx.human_distance() < 1.6
            result = self.ik.solve(
                motion.arm_targets,
                base_cost=motion.base_cost if base_free else np.inf,
                base_speed_scale=0.3 if near else 1.0,
                ignore_objects=motion.ignore_objects,
                arm_speed_scale=1.0
                if self.guard.yielding
                else (0.5 if near else 1.0) * self.guard.margin_scale(),
                base_anchor=motion.base_anchor,
                posture_scale=motion.posture_scale,
            )
            for s in SIDES:
                ctrl[idx.arm_actuators[s]] = result.arm_velocity[s]
            base = self._limit_base(result.base_velocity) if base_free else commanded
        self.last_base_cmd = base.copy()
        ctrl[idx.base_actuators] = base
        for s in SIDES:
            target = motion.gripper.get(s, float(world.data.act[self._grip_act[s]]))
            rate = (target - world.data.act[self._grip_act[s]]) / world.control_dt
            ctrl[idx.gripper_actuator[s]] = float(np.clip(rate, -GRIPPER_SPEED_MPS, GRIPPER_SPEED_MPS))
        lo, hi = world.model.actuator_ctrlrange.T
        return np.clip(ctrl, lo, hi)

    # ------------------------------------------------------------- queries
    def human_position(self) -> np.ndarray:
        """The human's torso (3,), world metres, as the robot perceives it (:attr:`watch`)."""
        return self.ctx.human_position()

    def human_hands(self) -> np.ndarray:
        """The human's right and left hands (2, 3), world metres, as the robot perceives them."""
        return self.ctx.human_hands()

    def _parts(self) -> RobotParts:
        """What the tree's leaves act through (:class:`~hoi_assist_env.robot.bt.RobotParts`)."""
        return RobotParts(
            perception=self.perception,
            ik=self.ik,
            grid=self.grid,
            spots=self.spots,
            guard=self.guard,
            watch=self.watch,
            recoveries=self.recoveries,
            log=self._event,
            base_cmd=lambda: self.last_base_cmd,
            arm_setpoints=self.arm_setpoints,
        )

    def ik_solve_times(self) -> np.ndarray:
        """Wall-clock seconds of every IK solve since reset (dry runs excluded)."""
        return np.asarray(self.ik.solve_times)
