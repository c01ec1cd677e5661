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
delivery, and other requests are refused until then (the hand is not free). An object last seen
on no surface (dropped on the floor), or within the human's reach, is refused; one whose fetch
failed and has not been seen elsewhere since is refused for
:data:`~hoi_assist_env.robot.requests.RETRY_AFTER_S`. What the robot knows of where an object
lies is its own last sighting of it (:meth:`~hoi_assist_env.robot.perception.Perception.last_seen`).
A refusal repeated back to back is logged once.

Safety: the IK keeps every robot geom ``clearance_m`` from every capsule of the perceived human (and, since the
human moves kinematically and can move into the robot, makes a pair inside the clearance
separate again), the planner keeps the base's footprint the same distance from the human's, and
base speed drops to 30% near the human. On top of that the controller *yields*: when any part of
the human's body comes within ``clearance_m + guard_m`` of any robot geom, the task pauses (its
timers and the fetch timeout stop; an idle robot's return home and to the parking spot waits
too), the grippers hold their opening, the base brakes and the arms
back off (toward the base and up); the task resumes 0.5 s after the human has left the band by
3 cm. Arm speed falls with the remaining margin inside ``guard_m`` (to half at the clearance).
The human is the one the robot perceives (:class:`~hoi_assist_env.robot.human_watch.HumanWatch`:
the observer camera's skeleton as capsules; the avatar's joints with oracle perception); contacts
and the true clearance are the referee's to measure (``envs/safety.py``), not the controller's.
"""

from __future__ import annotations

import numpy as np
import py_trees
from py_trees.common import Status

from hoi_assist_env.robot.behaviours.drive import PARK_SPOT, RouteDrive
from hoi_assist_env.robot.body import RobotBody
from hoi_assist_env.robot.bt import build_tree
from hoi_assist_env.robot.context import FetchContext, RobotParts
from hoi_assist_env.robot.delivery_spots import DeliverySpots
from hoi_assist_env.robot.human_guard import HumanGuard
from hoi_assist_env.robot.human_watch import HumanWatch
from hoi_assist_env.robot.ik import WholeBodyIK
from hoi_assist_env.robot.legs import StraightLegs
from hoi_assist_env.robot.navigation import OccupancyGrid
from hoi_assist_env.robot.perception import Perception
from hoi_assist_env.robot.requests import RequestRules
from hoi_assist_env.robot.status import FAILURE_CAUSES, ControllerStatus, FetchEvent, RequestResult
from hoi_assist_env.timing import steps_per_update
from hoi_assist_env.world.builder import World
from hoi_assist_env.world.yumi import (
    SIDES,
)

#: Largest ``clearance_m`` and ``guard_m`` (m) the controller accepts.
MAX_CLEARANCE_M = 0.3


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
        ik_rate_hz: how often the whole-body IK is solved (Hz): the control rate (30 Hz, every
            step) or that divided by a whole number (15, 10, ...), the rates of a solve held
            in between (:class:`~hoi_assist_env.robot.body.RobotBody`). The perception, the
            guard and the tree still run every control step.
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
        ik_rate_hz: float = 30.0,
    ) -> None:
        period = steps_per_update(ik_rate_hz, "ik_rate_hz")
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
        self.ik_rate_hz = float(ik_rate_hz)
        self.ik = WholeBodyIK(world, clearance_m=clearance_m, dt=world.control_dt * period)
        #: the robot's view of the human (perceived skeleton; the avatar's joints for the oracle)
        self.watch = HumanWatch(world, self.ik, perception, seed)
        #: the safety yield (pauses for a human moving close, backs off)
        self.guard = HumanGuard(self.ik, self.watch, clearance_m, guard_m)
        #: motion -> actuator commands
        self.body = RobotBody(world, self.ik, self.guard, period)
        #: furniture clearance of straight base legs (the arms as they stand)
        self.legs = StraightLegs(self.ik, self.body.arm_setpoints)
        #: which requests are taken (label -> object, refusals, retries)
        self.rules = RequestRules(world, self.perception)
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
        self._tree: py_trees.behaviour.Behaviour | None = None
        self.ctx = FetchContext(self.world, self._parts(), self.first_arm)
        self._started = 0.0
        self._idle_drive: RouteDrive | None = None
        self._idle_planned = False
        self.rules.reset()
        self.perception.forget()
        self.perception.map_home()
        self.body.reset()
        self.ik.solve_times.clear()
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
        named, obj, bad = self.rules.carried(label)
        if bad is not None:
            self._event("refused", named, bad)
            if not self.busy:
                self.reason = bad
            return RequestResult(False, bad)
        if self.busy and obj == self.target:
            return RequestResult(True, "already fetching")
        held = self.ctx.target if self.ctx.held is not None and not self.busy else None
        bad = self.rules.cannot_retry(obj, held, self.reason)
        if bad is not None:
            # Cheap and logged once: the human (or a policy) may ask many times a second.
            last = self.events[-1] if self.events else None
            if last is None or (last.kind, last.object, last.detail) != ("refused", obj, bad):
                self._event("refused", obj, bad)
            return RequestResult(False, bad)
        seen = self.perception.last_seen(obj)
        if seen is not None and self.world.reach_zone.contains(seen[0]) and obj != self.ctx.target:
            reason = f"{obj} was last seen within the human's reach"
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

    def _start(self, obj: str) -> None:
        old = self.ctx
        self.ctx = FetchContext(self.world, self._parts(), self.first_arm)
        self.ctx.target = obj
        self.target = obj
        self._released = None
        self.reason = None
        deliver_only = old.held is not None and old.target == obj
        if deliver_only:  # still in hand from a failed delivery: deliver it again
            for name in ("held", "carry_rot", "grasp_offset", "pose", "plan"):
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
        change = self.guard.update(float(self.world.data.time))
        if change is not None:  # the straight-line setpoints start afresh after a pause
            self.ctx.cart.clear()
            self._event(change[0], self.target, change[1])
        ctx = self.ctx
        ctx.reset_motion()
        if self.busy and self.guard.yielding:
            self._started += self.world.control_dt  # a pause for the human is not the robot's time
            self.guard.back_off(ctx, self.body.brake(), self.body.grip_setpoints())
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
            if self.guard.yielding:  # idle too: arms home or a drive to the parking spot waits
                self.guard.back_off(ctx, self.body.brake(), self.body.grip_setpoints())
            else:
                self._idle()
        now = self.ctx  # a new fetch's context, when the last one finished and a queued one began
        gripped = now.held if now.holding_ok() else None
        return self.body.command(
            ctx.motion, now.held is not None, gripped, now.target, now.human_distance() < 1.6
        )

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
                self.rules.failed(self.target, cause)
        self._idle_drive = None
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
            if np.linalg.norm(ctx.base_pose[:2] - PARK_SPOT[:2]) > 0.1:
                drive = RouteDrive(ctx, PARK_SPOT, tolerance_m=0.05, tolerance_rad=0.05)
                self._idle_drive = drive if drive.planned else None
        if self._idle_drive is not None:
            if self._idle_drive.step():
                self._idle_drive = None
        else:
            ctx.motion.base_velocity = self.body.brake()

    # ------------------------------------------------------------- queries
    def human_position(self) -> np.ndarray:
        """The human's torso (3,), world metres, as the robot perceives it (:attr:`watch`)."""
        return self.ctx.human_position()

    def human_hands(self) -> np.ndarray:
        """The human's right and left hands (2, 3), world metres, as the robot perceives them."""
        return self.ctx.human_hands()

    def _parts(self) -> RobotParts:
        """What the tree's leaves act through (:class:`~hoi_assist_env.robot.context.RobotParts`)."""
        return RobotParts(
            perception=self.perception,
            ik=self.ik,
            legs=self.legs,
            grid=self.grid,
            spots=self.spots,
            guard=self.guard,
            watch=self.watch,
            recoveries=self.recoveries,
            log=self._event,
            base_cmd=lambda: self.body.last_base_cmd,
            arm_setpoints=self.body.arm_setpoints,
        )

    def ik_solve_times(self) -> np.ndarray:
        """Wall-clock seconds of every IK solve since reset (dry runs excluded)."""
        return np.asarray(self.ik.solve_times)
