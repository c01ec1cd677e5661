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

from hoi_assist_env.robot.bt import PARK_SPOT, FetchContext, build_tree
from hoi_assist_env.robot.grasp import ROUND, delivery_pose, fetch_target, surface_of
from hoi_assist_env.robot.human_watch import HumanWatch
from hoi_assist_env.robot.ik import WholeBodyIK
from hoi_assist_env.robot.navigation import OccupancyGrid, PathFollower, plan
from hoi_assist_env.robot.perception import Perception
from hoi_assist_env.vocabulary import LABELS
from hoi_assist_env.world.builder import World
from hoi_assist_env.world.geometry import geom_corners_in_body
from hoi_assist_env.world.objects import OBJECTS
from hoi_assist_env.world.yumi import (
    BASE_ACCELERATION_LIMITS,
    GRIPPER_OPEN_M,
    GRIPPER_SPEED_MPS,
    HOME_POSE,
    SIDES,
)

#: Largest ``clearance_m`` and ``guard_m`` (m) the controller accepts.
MAX_CLEARANCE_M = 0.3
#: Seconds after a failed fetch before the same object, unmoved, is tried again.
RETRY_AFTER_S = 20.0
#: Extra clearance (m) the IK keeps while a body capsule within 0.5 m of the robot is moving.
MOVING_HUMAN_MARGIN_M = 0.05
#: Speed (m/s) above which a body capsule near the robot counts as moving: above the perceived
#: skeleton's noise floor (a still human's fastest capsule reads 0.06 m/s median, 0.12 m/s at
#: most, with the default 1 cm joint noise), far below an arm's reach (0.3-1.5 m/s).
HUMAN_MOVING_MPS = 0.15
#: Approach speed (m/s) of the nearest body capsule above which the robot yields inside the
#: band: a resting hand drifts at a few cm/s, and at 2 cm/s the robot yielded to every sway of the
#: hand next to its delivery spot and never put the object down.
YIELD_APPROACH_MPS = 0.3
#: Base speed (m/s) backing away from a human who reaches in while the robot yields.
BACK_AWAY_SPEED_MPS = 0.4
#: Distance (m) of delivery spots from the reach zone's edges: a placed object lands up to ~3 cm
#: from its spot (it settles, or turns in the pinch), and its origin must end inside the zone.
SPOT_EDGE_MARGIN_M = 0.05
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


def _spot_radius(target: str | None) -> float:
    """Clearance (m) of a delivery spot for ``target`` from anything standing on the table."""
    return 0.11 if target == "biscuit_box" else 0.06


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
        #: each object's footprint radius about its origin (m), from its geoms
        self._footprint = {
            name: float(
                np.max(
                    np.linalg.norm(
                        geom_corners_in_body(world.model, world.index.object_geoms(name))[:, :2], axis=1
                    )
                )
            )
            for name in world.index.object_names
        }
        self.clearance_m = float(clearance_m)
        self.seed = int(seed)
        self.timeout_s = float(timeout_s)
        self.first_arm = first_arm
        self.guard_m = float(guard_m)
        self.ik = WholeBodyIK(world, clearance_m=clearance_m)
        #: the robot's view of the human (perceived skeleton; the avatar's joints for the oracle)
        self.watch = HumanWatch(world, self.ik, perception, seed)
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
        self.rng = np.random.default_rng(self.seed)
        self.events: list[FetchEvent] = []
        self.recoveries: dict[str, int] = {"spin_search": 0, "other_arm": 0, "regrasp": 0, "other_pose": 0}
        self._status = ControllerStatus.IDLE
        self.reason: str | None = None
        self.target: str | None = None
        self._queued: str | None = None
        self._released: str | None = None  # the target last set down and let go of
        #: object -> where (world xy, m) this robot set it down this episode: its place on the
        #: table while the human holds it (they put objects back where they took them)
        self.placed: dict[str, np.ndarray] = {}
        self._failed: dict[str, tuple[np.ndarray, str, float]] = {}
        self._tree: py_trees.behaviour.Behaviour | None = None
        self.ctx = FetchContext(self)
        self._started = 0.0
        self._idle_follower: PathFollower | None = None
        self._idle_planned = False
        self.last_base_cmd = self.world.data.qvel[self.world.index.base_dof].copy()
        self.ik.solve_times.clear()
        self.clearance_now = np.inf
        #: Control steps on which the IK solve was skipped (arms at rest, see ``_arms_at_rest``).
        self.ik_skipped = 0
        self._clear_normal = np.zeros(3)
        self.min_clearance = np.inf
        self.yielding = False
        self.backed_away = False  # the base backed away while yielding (placing drives back)
        self.yield_count = 0
        self._clear_steps = 0
        self._retreat: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self._yield_k = 0  # control steps since the current yield began
        self._still_steps = 0
        self._human_moving = False
        self.human_speed_near = 0.0
        self._human_active_at = -np.inf
        self.ik.set_clearance(self.clearance_m)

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
        self.ctx = FetchContext(self)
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
            self.ctx.first_arm = self._delivering_arm(obj)
        self._tree = build_tree(self.ctx, deliver_only=deliver_only)
        self._tree.setup_with_descendants()
        self._status = ControllerStatus.APPROACHING
        self._started = float(self.world.data.time)

    def _event(self, kind: str, obj: str | None, detail: str, position: np.ndarray | None = None) -> None:
        self.events.append(FetchEvent(float(self.world.data.time), kind, obj, detail))
        if kind == "delivered":
            self._released = obj
            if position is not None and obj is not None:
                self.placed[obj] = np.asarray(position, dtype=float)[:2].copy()

    # ------------------------------------------------------------------ step
    def step(self, frame=None) -> np.ndarray:
        """The (nu,) control vector for this control step (``frame``: optional perception Frame)."""
        self.watch.observe(frame)
        self._watch_human()
        ctx = self.ctx
        ctx.reset_motion()
        if self.busy and self.yielding:
            self._started += self.world.control_dt  # a pause for the human is not the robot's time
            self._back_off()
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

    def _watch_human(self) -> None:
        """Update the clearance and the yield state (see the module docstring)."""
        d = self.world.data
        self.watch.measure(self.clearance_m + 3.0 * self.guard_m)
        dist = self.watch.clearance
        self.clearance_now = dist
        self._clear_normal = self.watch.normal
        self.min_clearance = self.watch.min_clearance
        self.human_speed_near = self.watch.speed_near
        approach_speed = self.watch.approach_speed
        self._human_moving = approach_speed > YIELD_APPROACH_MPS
        # A moving human nearby widens the IK's clearance (the arm backs off to it): the human
        # moves between control steps and the arm needs room to react.
        now = float(d.time)
        if self.human_speed_near > HUMAN_MOVING_MPS:
            self._human_active_at = now
        extra = MOVING_HUMAN_MARGIN_M if self.human_speed_near > HUMAN_MOVING_MPS else 0.0
        self.ik.set_clearance(self.clearance_m + extra)
        # While the human's arms have been active near the robot in the last 3 s, the IK also
        # accounts for the open fingers (its model holds them closed).
        self.ik.finger_margin = now - self._human_active_at < 3.0
        band = self.clearance_m + self.guard_m
        if not self.busy:
            self.yielding = False
            return
        if not self.yielding:
            # Only a human moving toward the robot makes it yield: the robot's own approach to a
            # still human is bounded by the IK's clearance.
            if dist < band and (self._human_moving or dist < self.clearance_m):
                self.yielding = True
                self.yield_count += 1
                self._clear_steps = 0
                self._still_steps = 0
                self._retreat = {}
                self._yield_k = 0
                self.ctx.cart.clear()
                self._event("yield", self.target, f"human {dist:.3f} m from the robot, moving closer")
            return
        self._clear_steps = self._clear_steps + 1 if dist > band + 0.03 else 0
        self._still_steps = self._still_steps + 1 if not self._human_moving else 0
        if self._clear_steps >= 15 or (self._still_steps >= 30 and dist >= self.clearance_m + 0.01):
            self.yielding = False
            self.ctx.cart.clear()
            self._event("resumed", self.target, f"human {dist:.3f} m from the robot")

    def _back_off(self) -> None:
        """While yielding: grippers hold, arms move back toward the base and up; the base brakes,
        or, while the human is inside the clearance plus the guard band, backs away from them
        (along the horizontal direction from the nearest body capsule, :data:`BACK_AWAY_SPEED_MPS`): a hand
        reaching in past the backed-off arms would otherwise end up next to them."""
        ctx, motion = self.ctx, self.ctx.motion
        for s in SIDES:
            motion.gripper[s] = float(self.world.data.act[self._grip_act[s]])
        # Caught while letting go of an object standing on the table: finish opening and go
        # straight up (backing away with the fingers half open dragged it out of the zone).
        letting_go = ctx.letting_go and ctx.held is not None
        if letting_go:
            motion.gripper[ctx.held] = GRIPPER_OPEN_M
            motion.ignore_objects = ctx.target_objects
        motion.base_velocity = self._brake()
        away = np.array([*self._clear_normal[:2], 0.0])
        if self.clearance_now < self.clearance_m + self.guard_m and np.linalg.norm(away) > 0.3:
            motion.base_velocity = BACK_AWAY_SPEED_MPS * away / np.linalg.norm(away)
            self.backed_away = True
        rot_b = ctx.base_rot()
        origin = np.array([*ctx.base_pose[:2], 0.0])
        for s in SIDES:
            pos, rot = ctx.tcp(s)
            if s not in self._retreat:
                local = rot_b.T @ (pos - origin)
                if not (letting_go and s == ctx.held):
                    local[0] = max(min(local[0], 0.40), local[0] - 0.20)  # not into the torso
                local[2] += 0.05
                self._retreat[s] = (origin + rot_b @ local, rot)
            goal, goal_rot = self._retreat[s]
            # Speed ramps up at 1.5 m/s^2: a held object pinched at its top tilted in the fingers
            # when the hand jerked away at full speed.
            ctx.move(s, goal, goal_rot, speed=min(0.2, 0.05 + 1.5 * self._yield_k * self.world.control_dt))
        self._yield_k += 1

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
            if cause in ("dropped", "slipped") or (self.ctx.held is not None and not self.holding_ok()):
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

    def _margin_scale(self) -> float:
        """Arm speed factor: 1 beyond ``guard_m`` of margin over the clearance, down to 0.5 at it."""
        if self.guard_m == 0:
            return 1.0
        margin = (self.clearance_now - self.clearance_m) / self.guard_m
        return float(np.clip(0.5 + 0.5 * margin, 0.5, 1.0))

    def arm_setpoints(self) -> dict[str, np.ndarray]:
        return {s: self.world.data.act[self._arm_act[s]].copy() for s in SIDES}

    def _arms_at_rest(self, motion, setpoints: dict[str, np.ndarray]) -> bool:
        """Whether this step's IK would only hold the arms at home: no TCP target, the base's
        velocity given (the IK would freeze it), both arms' setpoints within
        :data:`REST_TOLERANCE_RAD` of home and the human beyond the IK's collision detection
        distance plus :data:`REST_HUMAN_MARGIN_M` (so no separation row could act)."""
        if motion.arm_targets or motion.base_velocity is None:
            return False
        if self.clearance_now < self.ik.human_limit.collision_detection_distance + REST_HUMAN_MARGIN_M:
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
            held = self.ctx.held if self.holding_ok() else None
            self.ik.hold(held, self.ctx.target if held is not None else None)
            self.ik.sync(setpoints)
            near = self.ctx.human_distance() < 1.6
            result = self.ik.solve(
                motion.arm_targets,
                base_cost=motion.base_cost if base_free else np.inf,
                base_speed_scale=0.3 if near else 1.0,
                ignore_objects=motion.ignore_objects,
                arm_speed_scale=1.0 if self.yielding else (0.5 if near else 1.0) * self._margin_scale(),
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
        return self.watch.human.torso()

    def human_hands(self) -> np.ndarray:
        """The human's right and left hands (2, 3), world metres, as the robot perceives them."""
        return self.watch.human.hands()

    def within_reach(self, position: np.ndarray) -> bool:
        """Whether an object at ``position`` is already in front of an arm (no need to drive)."""
        pose = self.ctx.base_pose
        fwd = np.array([np.cos(pose[2]), np.sin(pose[2])])
        body = pose[:2] + 0.285 * fwd
        rel = np.asarray(position[:2]) - body
        ahead = rel @ fwd
        lateral = rel @ np.array([-fwd[1], fwd[0]])
        return bool(0.3 <= ahead <= 0.5 and abs(lateral) <= 0.4 and np.linalg.norm(self.ctx.base_vel) < 0.05)

    def holding_ok(self) -> bool:
        """Proprioceptive grip check: the held object still keeps the fingers apart."""
        side = self.ctx.held
        if side is None or self.ctx.target is None:
            return False
        width = OBJECTS[self.ctx.target].grasp_width_m
        return self.ctx.opening(side) > 0.5 * width - 0.004

    def arm_point(self, side: str) -> np.ndarray:
        """Where the ``side`` arm works best (2,), world xy: 0.485 m ahead of the base origin, 0.2 m out."""
        pose = self.ctx.base_pose
        fwd = np.array([np.cos(pose[2]), np.sin(pose[2])])
        left = np.array([-fwd[1], fwd[0]])
        return pose[:2] + (0.285 + 0.2) * fwd + (0.2 if side == "l" else -0.2) * left

    def free_spots(self, side: str, tcp_offset: np.ndarray | None = None) -> np.ndarray:
        """Free delivery spots (N, 4): x, y (world, m), then the TCP's forward and lateral offset
        (m, base frame) from the ``side`` arm's working point, ranked best first.

        Candidates on a 2 cm grid inside the zone (:data:`SPOT_EDGE_MARGIN_M` from its edges),
        where bare table top was seen, at least the object's radius plus a margin from anything
        seen standing on the table, ranked by distance from the arm's working point (favouring
        spots farther from the human's torso and, within 0.35 m, from their hands: a spot next to
        a resting hand makes the robot yield to every move of it). ``tcp_offset`` (3,): where the TCP is relative to the
        object's origin (a mug held by its handle); reach is ranked for the TCP.
        """
        occupied, bare = self.perception.table_occupancy(exclude=self.ctx.target)
        occupied = np.concatenate([occupied, self._reserved(self.ctx.target)])
        radius = _spot_radius(self.ctx.target)
        pose = self.ctx.base_pose
        fwd = np.array([np.cos(pose[2]), np.sin(pose[2])])
        left = np.array([-fwd[1], fwd[0]])
        arm_point = self.arm_point(side)
        ranked = []
        torso = self.human_position()
        hands = self.human_hands()[:, :2]
        offset = np.zeros(2) if tcp_offset is None else np.asarray(tcp_offset[:2])
        for p in self._spot_grid():
            x, y = p
            if len(occupied) and np.min(np.linalg.norm(occupied - p, axis=1)) < radius:
                continue
            # Only where bare table was actually seen (what the arm hides is not free).
            if np.count_nonzero(np.linalg.norm(bare - p, axis=1) < 0.5 * radius) < 8:
                continue
            rel = p + offset - arm_point
            human = np.linalg.norm(p - torso[:2])
            hand = float(np.min(np.linalg.norm(hands - p, axis=1)))
            key = (
                np.linalg.norm(rel) - 0.2 * min(human, 0.8) - 0.5 * min(hand, 0.35) + 1e-6 * self.rng.random()
            )
            ranked.append((key, x, y, rel @ fwd, rel @ left))
        ranked.sort()
        return np.array([r[1:] for r in ranked]).reshape(-1, 4)

    def _spot_grid(self) -> np.ndarray:
        """(N, 2) world xy of the candidate delivery spots: a 2 cm grid inside the reach zone,
        :data:`SPOT_EDGE_MARGIN_M` from its edges, x from the zone's far edge down, y up."""
        zone = self.world.reach_zone
        lo = zone.centre[:2] - zone.half_extents + SPOT_EDGE_MARGIN_M
        hi = zone.centre[:2] + zone.half_extents - SPOT_EDGE_MARGIN_M
        xs, ys = np.arange(hi[0], lo[0] - 1e-9, -0.02), np.arange(lo[1], hi[1] + 1e-9, 0.02)
        return np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)

    def zone_room(self, side: str, target: str) -> int:
        """Room for ``target`` on ``side``'s part of the reach zone, as this robot remembers it:
        the number of points of the spot grid (:meth:`_spot_grid`) nearer
        ``side``'s delivery pose than the other arm's, and at least ``target``'s spot radius from
        every object this robot set down (:meth:`_reserved`).

        Each arm reaches only its own part: from a side of the table the zone's far half is
        0.9-1.4 m ahead of the base.
        """
        grid = self._spot_grid()
        other = "l" if side == "r" else "r"
        mine = np.linalg.norm(grid - delivery_pose(self.world, side)[:2], axis=1)
        theirs = np.linalg.norm(grid - delivery_pose(self.world, other)[:2], axis=1)
        grid = grid[mine < theirs]
        reserved = self._reserved(target)
        if len(reserved):
            gaps = np.linalg.norm(grid[:, None, :] - reserved[None, :, :], axis=-1).min(axis=1)
            grid = grid[gaps >= _spot_radius(target)]
        return len(grid)

    def _delivering_arm(self, target: str) -> str:
        """The arm that fetches ``target`` first: ``first_arm``, unless the other arm's part of
        the reach zone has more room (:meth:`zone_room`). The holding arm delivers from its own
        side of the table, so with one arm doing every fetch its part filled up while the other
        part stayed empty, and a third object found no spot within reach (the delivery failed
        over and over)."""
        other = "l" if self.first_arm == "r" else "r"
        if self.zone_room(other, target) > self.zone_room(self.first_arm, target):
            return other
        return self.first_arm

    def _reserved(self, target: str | None) -> np.ndarray:
        """(N, 2) world xy covering the footprint of every object this robot set down this
        episode (but ``target``): where it is, or will be again once the human who took it puts
        it back (placing there while a human held the biscuit box, the box came down on the mug)."""
        angles = np.linspace(0.0, 2 * np.pi, 12, endpoint=False)
        ring = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
        discs = [
            np.vstack([xy, xy + self._footprint[name] * ring, xy + 0.5 * self._footprint[name] * ring])
            for name, xy in self.placed.items()
            if name != target
        ]
        return np.concatenate(discs) if discs else np.zeros((0, 2))

    def free_spot(
        self,
        side: str,
        reachable=None,
        tries: int = 6,
        tcp_offset: np.ndarray | None = None,
        spots: np.ndarray | None = None,
    ) -> np.ndarray | None:
        """The best free point (3,) on the reach zone's table top for an object held by ``side``.

        Ranked as :meth:`free_spots` (or ``spots``, its result for the current view: the table
        occupancy is one head-camera render); ``reachable(p)``, when given, vets the best
        ``tries`` candidates in that order (if none passes, the best-ranked one is returned and
        the arm tries it). None when no free spot is seen.
        """
        if spots is None:
            spots = self.free_spots(side, tcp_offset)
        z = self.world.reach_zone.centre[2]
        for x, y, _, _ in spots[:tries]:
            spot = np.array([x, y, z])
            if reachable is None or reachable(spot):
                return spot
        # No dry run converged (they are strict): try the best-ranked spot for real.
        return np.array([spots[0, 0], spots[0, 1], z]) if len(spots) else None

    def ik_solve_times(self) -> np.ndarray:
        """Wall-clock seconds of every IK solve since reset (dry runs excluded)."""
        return np.asarray(self.ik.solve_times)
