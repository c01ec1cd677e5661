"""The controller's safety yield: when to pause for the human, and how to back off while paused.

Every control step :meth:`HumanGuard.update` reads the :class:`~hoi_assist_env.robot.human_watch.
HumanWatch`'s measurements of the perceived human and

- widens the IK's clearance by :data:`MOVING_HUMAN_MARGIN_M` while a body capsule within 0.5 m of
  the robot moves faster than :data:`HUMAN_MOVING_MPS`, and for 3 s after that allows for the open
  fingers (the IK model holds them closed);
- while a fetch runs, **yields** when the human comes within ``clearance_m + guard_m`` moving
  toward the robot faster than :data:`YIELD_APPROACH_MPS` (or comes more than
  :data:`CLEARANCE_SLACK_M` inside ``clearance_m`` whatever their speed), and resumes once the human has been 3 cm beyond that band for 0.5 s, or
  has stood still for 1 s at least 1 cm beyond the clearance.

While yielding, :meth:`HumanGuard.back_off` fills the step's motion: the grippers hold, both arms
back off toward the base and up, the base brakes -- or, while the human is inside the band, backs
away from them (:data:`BACK_AWAY_SPEED_MPS`), which :attr:`HumanGuard.backed_away` records until
the placing behaviour has driven back (:meth:`HumanGuard.returned`).
"""

from __future__ import annotations

import numpy as np

from hoi_assist_env.robot.human_watch import HumanWatch
from hoi_assist_env.robot.ik import WholeBodyIK
from hoi_assist_env.world.yumi import GRIPPER_OPEN_M, SIDES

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
#: How far (m) inside the clearance a still human must be to make the robot yield: the IK holds
#: the robot at the clearance as a constraint it meets to within a few millimetres, so the
#: robot's own approach ends 0-3 mm inside it (0.147-0.150 m at a 0.15 m clearance). Yielding
#: there backed the robot off, drove it back and yielded again every 3-4 s: on HOIAssist-v1
#: daily, fetch_all, episode 33, 25 yields to a still human timed the mug's delivery out.
CLEARANCE_SLACK_M = 0.01
#: Base speed (m/s) backing away from a human who reaches in while the robot yields.
BACK_AWAY_SPEED_MPS = 0.4
#: Seconds after the human's arms were last active near the robot during which the IK allows for
#: the open fingers.
FINGER_MARGIN_S = 3.0
#: Control steps beyond the band (plus 3 cm) that end a yield ...
CLEAR_STEPS = 15
#: ... or steps of a still human at least 1 cm beyond the clearance.
STILL_STEPS = 30


class HumanGuard:
    """The yield (see the module docstring).

    Args:
        ik: the whole-body IK whose clearance the guard widens.
        watch: the robot's measurements of the human.
        clearance_m: the robot-human clearance the IK keeps (m).
        guard_m: the band above it in which the robot pauses and backs off (m).
    """

    def __init__(self, ik: WholeBodyIK, watch: HumanWatch, clearance_m: float, guard_m: float) -> None:
        self.ik, self.watch = ik, watch
        self.clearance_m, self.guard_m = float(clearance_m), float(guard_m)
        self.reset()

    def reset(self) -> None:
        """Not yielding (call with the controller's reset, after the watch's)."""
        self.yielding = False
        self.yield_count = 0
        #: whether the base backed away from the human during a yield (the placing behaviour
        #: drives back, then calls :meth:`returned`)
        self.backed_away = False
        self._human_moving = False
        self._human_active_at = -np.inf
        self._clear_steps = 0
        self._still_steps = 0
        self._retreat: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self._yield_k = 0
        self.ik.set_clearance(self.clearance_m)

    @property
    def clearance(self) -> float:
        """The robot-human distance this step (m): the watch's measurement."""
        return self.watch.clearance

    @property
    def normal(self) -> np.ndarray:
        """Its direction (3,), from the human toward the robot."""
        return self.watch.normal

    @property
    def min_clearance(self) -> float:
        """The smallest robot-human distance measured this episode (m)."""
        return self.watch.min_clearance

    @property
    def band(self) -> float:
        """The guard band's outer distance (m): clearance plus guard."""
        return self.clearance_m + self.guard_m

    def update(self, now: float) -> tuple[str, str] | None:
        """Measure the human at time ``now`` (s) and update the yield; returns ``("yield",
        detail)`` or ``("resumed", detail)`` when it starts or ends this step, else None.

        The yield holds whether a fetch runs or not: after a failed delivery the idle robot's arms
        went home and its base drove off beside a human still reaching into the zone (HOIAssist-v1
        `lab`, `markov`, seed 24: 4 contacts, 838 N)."""
        self.watch.measure(self.clearance_m + 3.0 * self.guard_m)
        dist = self.watch.clearance
        self._human_moving = self.watch.approach_speed > YIELD_APPROACH_MPS
        # A moving human nearby widens the IK's clearance (the arm backs off to it): the human
        # moves between control steps and the arm needs room to react.
        moving_near = self.watch.speed_near > HUMAN_MOVING_MPS
        if moving_near:
            self._human_active_at = now
        self.ik.set_clearance(self.clearance_m + (MOVING_HUMAN_MARGIN_M if moving_near else 0.0))
        self.ik.finger_margin = now - self._human_active_at < FINGER_MARGIN_S
        if not self.yielding:
            # Only a human moving toward the robot makes it yield: the robot's own approach to a
            # still human is bounded by the IK's clearance.
            inside = dist < self.clearance_m - CLEARANCE_SLACK_M
            if dist < self.band and (self._human_moving or inside):
                self.yielding = True
                self.yield_count += 1
                self._clear_steps = self._still_steps = self._yield_k = 0
                self._retreat = {}
                why = "moving closer" if self._human_moving else "inside the clearance"
                return "yield", f"human {dist:.3f} m from the robot, {why}"
            return None
        self._clear_steps = self._clear_steps + 1 if dist > self.band + 0.03 else 0
        self._still_steps = self._still_steps + 1 if not self._human_moving else 0
        if self._clear_steps >= CLEAR_STEPS or (
            self._still_steps >= STILL_STEPS and dist >= self.clearance_m + 0.01
        ):
            self.yielding = False
            return "resumed", f"human {dist:.3f} m from the robot"
        return None

    def back_off(self, ctx, brake: np.ndarray, grip_openings: dict[str, float]) -> None:
        """Fill ``ctx.motion`` for a yielding step: grippers hold (``grip_openings``, m), arms
        move back toward the base and up; the base ``brake`` s (its (3,) braking command), or,
        while the human is inside the band, backs away from them (along the horizontal direction
        from the nearest body capsule): a hand reaching in past the backed-off arms would
        otherwise end up next to them."""
        motion = ctx.motion
        for s in SIDES:
            motion.gripper[s] = grip_openings[s]
        # Caught while letting go of an object standing on the table: finish opening and go
        # straight up (backing away with the fingers half open dragged it out of the zone).
        letting_go = ctx.letting_go and ctx.held is not None
        if letting_go:
            motion.gripper[ctx.held] = GRIPPER_OPEN_M
            motion.ignore_objects = ctx.target_objects
        motion.base_velocity = brake
        away = np.array([*self.normal[:2], 0.0])
        if self.clearance < self.band and np.linalg.norm(away) > 0.3:
            motion.base_velocity = BACK_AWAY_SPEED_MPS * away / np.linalg.norm(away)
            self.backed_away = True
        for s in SIDES:
            pos, rot = ctx.tcp(s)
            if s not in self._retreat:
                local = ctx.world_to_base(pos)
                if not (letting_go and s == ctx.held):
                    local[0] = max(min(local[0], 0.40), local[0] - 0.20)  # not into the torso
                local[2] += 0.05
                self._retreat[s] = (ctx.base_to_world(local), rot)
            goal, goal_rot = self._retreat[s]
            # Speed ramps up at 1.5 m/s^2: a held object pinched at its top tilted in the fingers
            # when the hand jerked away at full speed.
            ctx.move(s, goal, goal_rot, speed=min(0.2, 0.05 + 1.5 * self._yield_k * ctx.world.control_dt))
        self._yield_k += 1

    def returned(self) -> None:
        """The placing behaviour drove the base back to where it placed from."""
        self.backed_away = False

    def margin_scale(self) -> float:
        """Arm speed factor: 1 beyond ``guard_m`` of margin over the clearance, down to 0.5 at it."""
        if self.guard_m == 0:
            return 1.0
        margin = (self.clearance - self.clearance_m) / self.guard_m
        return float(np.clip(0.5 + 0.5 * margin, 0.5, 1.0))
