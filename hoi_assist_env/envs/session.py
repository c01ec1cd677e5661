"""The assistance episode itself, independent of Gymnasium and dm_control.

An :class:`AssistSession` owns one world (built once per subject), the scripted human, the
perception stream, the fetch-and-deliver controller and the referee's bookkeeping. Both
environment front ends drive it the same way, once per 30 Hz control step::

    ctrl = session.before_physics(request)   # request: a label id, or None for "no request"
    ... physics advances one control step (16 substeps) with ctrl ...
    result = session.after_physics()          # frame, reward, events, termination

The human takes a delivered object only once the robot has let go and withdrawn its arm (the
controller is no longer busy with it). The human *asks*: when they have waited ``ask_after_s`` seconds for an object nobody is
fetching, the session requests it on their behalf (set ``ask_after_s=None`` to switch that
off). So a policy that never anticipates still gets served, late -- which is what the
reactive baseline measures.

Scores follow ``design/metrics.md``: human wait, delivery margin (arrival in the reach zone
to the human first needing it; negative when they waited), wrong fetches (an object delivered
that no remaining segment of the script needs), fetch success and time per fetch, drops,
recoveries, and safety (robot-human contacts, peak force, minimum clearance).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import mujoco
import numpy as np

from hoi_assist_env.envs.config import SCENARIO_DEFAULTS, AssistConfig  # noqa: F401 (re-exported)
from hoi_assist_env.envs.safety import SafetyMonitor
from hoi_assist_env.envs.scenario import Scenario, sample_scenario
from hoi_assist_env.human.driver import HumanDriver
from hoi_assist_env.human.kinematics import AvatarIK
from hoi_assist_env.human.subjects import subject_profile
from hoi_assist_env.perception.frame import Frame, Truth
from hoi_assist_env.perception.noise import NoiseModel
from hoi_assist_env.perception.stream import PerceptionStream
from hoi_assist_env.robot.status import FAILURE_CAUSES, ControllerStatus
from hoi_assist_env.timing import CONTROL_HZ
from hoi_assist_env.vocabulary import LABELS, label_of, required_in_reach, wait_label
from hoi_assist_env.world.builder import ROBOT_START_REGION, World, build_world
from hoi_assist_env.world.objects import BRINGS, FETCHED_FOR
from hoi_assist_env.world.objects import OBJECTS as OBJECT_CATALOGUE

#: Distance (m) the whole robot (every collision geom) keeps from a delivered object before the
#: human reaches for it.
HAND_OFF_M = 0.35

#: The controller's statuses in observation order (``obs["controller_status"]`` indexes it).
CONTROLLER_STATUSES: tuple[str, ...] = tuple(status.value for status in ControllerStatus)


class Controller(Protocol):
    """What the session needs of a fetch-and-deliver controller (see ``robot.controller``)."""

    status: object
    reason: str | None
    #: the object being fetched (None when idle)
    target: str | None
    busy: bool
    #: the controller's log, objects with ``time_s``, ``kind``, ``object`` and ``detail``
    events: list
    #: recovery name -> times used this episode
    recoveries: dict[str, int]
    #: whether ``target`` has been set down in the reach zone and let go of
    released: bool
    #: the object in the robot's hand (None: the hand is empty)
    held_object: str | None

    def reset(self) -> None: ...

    def request(self, label): ...

    def step(self, frame: Frame | None = None) -> np.ndarray: ...


ControllerFactory = Callable[[World, "AssistConfig"], Controller]


def episode_generators(
    seed: int, subject_id: int
) -> tuple[np.random.Generator, np.random.Generator, np.random.Generator, np.random.Generator]:
    """(scenario, motion, perception noise, robot start) generators of the episode ``seed`` of a subject."""
    children = np.random.SeedSequence([int(seed), int(subject_id)]).spawn(4)
    scenario_rng, motion_rng, noise_rng, start_rng = (np.random.default_rng(c) for c in children)
    return scenario_rng, motion_rng, noise_rng, start_rng


def default_controller(world: World, config: AssistConfig, ik_rate_hz: float = CONTROL_HZ) -> Controller:
    """The product's :class:`~hoi_assist_env.robot.controller.FetchDeliverController`
    (``ik_rate_hz``: its IK rate, for measurements of other rates)."""
    from hoi_assist_env.robot.controller import FetchDeliverController

    return FetchDeliverController(
        world, perception=config.perception, clearance_m=config.clearance_m, ik_rate_hz=ik_rate_hz
    )


@dataclass
class Delivery:
    """One object the robot put into the reach zone."""

    object: str
    time_s: float
    wrong: bool
    margin_s: float | None = None  # filled once the human needs it (or was waiting)


@dataclass
class EpisodeScores:
    """The episode's assistance figures (``design/metrics.md``), JSON-ready via :meth:`as_dict`."""

    subject_id: int
    seed: int
    duration_s: float = 0.0
    human_wait_s: float = 0.0
    waits: int = 0
    requests: int = 0
    human_asks: int = 0
    deliveries: int = 0
    wrong_fetches: int = 0
    failed_fetches: int = 0
    failure_causes: dict[str, int] = field(default_factory=dict)
    drops: int = 0
    delivery_margins_s: list[float] = field(default_factory=list)
    fetch_times_s: list[float] = field(default_factory=list)
    recoveries: dict[str, int] = field(default_factory=dict)
    human_contacts: int = 0
    human_contact_peak_n: float = 0.0
    min_clearance_m: float = math.inf
    terminated: bool = False
    truncated: bool = False
    truncation_reason: str | None = None

    @property
    def fetch_success_rate(self) -> float:
        attempts = self.deliveries + self.failed_fetches
        return self.deliveries / attempts if attempts else math.nan

    def as_dict(self) -> dict:
        out = {
            k: (list(v) if isinstance(v, list) else dict(v) if isinstance(v, dict) else v)
            for k, v in self.__dict__.items()
        }
        rate = self.fetch_success_rate
        out["fetch_success_rate"] = None if math.isnan(rate) else rate
        out["min_clearance_m"] = None if not math.isfinite(self.min_clearance_m) else self.min_clearance_m
        return out


@dataclass
class StepResult:
    """What one control step produced."""

    frame: Frame
    reward: float
    waiting: bool
    events: list[dict]
    terminated: bool
    truncated: bool
    truncation_reason: str | None


class AssistSession:
    """One subject's world, stepped through seeded assistance episodes.

    Args:
        subject: subject id (1..6).
        config: the :class:`AssistConfig`.
        controller_factory: builds the controller for the world (default: the product's).
    """

    def __init__(
        self,
        subject: int,
        config: AssistConfig | None = None,
        controller_factory: ControllerFactory | None = None,
    ) -> None:
        self.config = AssistConfig() if config is None else config
        self.profile = subject_profile(subject)
        self.world = build_world(self.profile.body, seed=0, randomize=False)
        self.ik = AvatarIK(self.profile.body)
        self.controller = (controller_factory or default_controller)(self.world, self.config)
        self.safety = SafetyMonitor(self.world)
        self.noise = NoiseModel.named(self.config.noise)
        self.scenario: Scenario | None = None
        self.driver: HumanDriver | None = None
        self.stream: PerceptionStream | None = None
        self.frame: Frame | None = None
        self.scores: EpisodeScores | None = None

    # ------------------------------------------------------------------ episode
    def start(self, seed: int, scenario: Scenario | None = None) -> Frame:
        """Reset to a new episode drawn from ``seed``; return its first frame.

        ``scenario``: play this set-up (script and layout) instead of the one ``seed`` draws (its
        subject must be the session's); the seed still draws motion, noise and the robot's start.
        """
        if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        if scenario is not None and (
            not isinstance(scenario, Scenario) or scenario.subject_id != self.profile.subject_id
        ):
            raise ValueError(
                f"scenario must be a Scenario of subject {self.profile.subject_id}, got {scenario!r:.120}"
            )
        scenario_rng, motion_rng, noise_rng, start_rng = episode_generators(
            int(seed), self.profile.subject_id
        )
        world = self.world
        world.reset()
        cfg = self.config
        self.scenario = (
            scenario
            if scenario is not None
            else sample_scenario(
                scenario_rng, self.profile, cfg.activity_set, cfg.n_activities, cfg.p_away, cfg.scenario
            )
        )
        world.place_objects(self.scenario.layout)
        (x0, x1), (y0, y1) = ROBOT_START_REGION
        world.data.qpos[world.index.base_qpos] = [
            start_rng.uniform(x0, x1),
            start_rng.uniform(y0, y1),
            start_rng.uniform(-np.pi, np.pi),
        ]
        mujoco.mj_forward(world.model, world.data)
        self.driver = HumanDriver(
            world,
            self.profile,
            list(self.scenario.script),
            motion_rng,
            ik=self.ik,
            available=self._available,
            hold_s=self.scenario.hold_durations,
        )
        self.stream = PerceptionStream(world, self.noise, noise_rng)
        self.controller.reset()
        self.safety.reset()
        self.scores = EpisodeScores(subject_id=self.profile.subject_id, seed=int(seed))
        self._event_cursor = 0
        self._seen_index = -1
        self._wait_started: dict[str, float] = {}
        self._pending: dict[str, Delivery] = {}
        self.deliveries: list[Delivery] = []
        self._request_times: dict[str, float] = {}
        self._last_ask = -math.inf
        self._warnings = 0
        self.frame = self._observe(self.driver.label)
        self._note_segment(0.0)
        return self.frame

    @property
    def time(self) -> float:
        return float(self.world.data.time)

    def _observe(self, label: int) -> Frame:
        driver = self.driver
        held = (driver.hands.held["r"], driver.hands.held["l"])
        return self.stream.observe(self.time, Truth(label, driver.waiting_for), held)

    def _available(self, obj: str) -> bool:
        """The human takes an object only once the robot has let go of it (the controller's
        ``delivered`` event) and all of the robot is :data:`HAND_OFF_M` away from it, never
        while it is still being fetched or held."""
        controller = self.controller
        fetch = FETCHED_FOR.get(obj, obj)
        if controller.held_object == fetch:
            return False  # still in the robot's hand (a delivery that failed keeps it there)
        busy_with_it = controller.busy and controller.target == fetch
        if not busy_with_it:
            return True
        if not controller.released:
            return False
        # Let go of: the human reaches for it once the robot is HAND_OFF_M from it (reaching in
        # next to the withdrawing hand brought the human to 9 cm of the robot; past the hands
        # but next to the forearm, into contact with it).
        geoms = self.world.index.object_geoms(fetch)
        return self.safety.robot_distance(geoms, HAND_OFF_M) >= HAND_OFF_M

    # ------------------------------------------------------------------ stepping
    def before_physics(self, request: int | None) -> tuple[np.ndarray, list[dict]]:
        """Handle the agent's request, move the human, and return the robot's ctrl (nu,)."""
        if self.driver is None:
            raise RuntimeError("call start(seed) before stepping the session")
        events: list[dict] = []
        if request is not None:
            events.append(self._forward_request(int(request), by="agent"))
        self._maybe_ask(events)
        self._label = self.driver.step()
        ctrl = np.asarray(self.controller.step(self.frame.without_truth()), dtype=float)
        self._pre_events = events
        return ctrl, events

    def after_physics(self) -> StepResult:
        """Perceive, score the step and report termination."""
        cfg, scores, driver = self.config, self.scores, self.driver
        dt = self.world.control_dt
        now = self.time
        events = self._pre_events
        reward = 0.0
        waiting = label_of(self._label)[0] == "wait"
        if waiting:
            scores.human_wait_s += dt
            reward -= cfg.wait_cost_per_s * dt
        self._note_segment(now)
        for event in self._controller_events(now):
            events.append(event)
            if event["kind"] == "delivered" and event.get("wrong"):
                reward -= cfg.wrong_fetch_penalty
        new_contacts = self.safety.update()
        if new_contacts:
            reward -= cfg.contact_penalty * new_contacts
            events.append({"time_s": now, "kind": "human_contact", "count": new_contacts})
        scores.human_contacts = self.safety.contacts
        scores.human_contact_peak_n = self.safety.peak_force_n
        scores.min_clearance_m = self.safety.min_clearance_m
        self.frame = self._observe(self._label)
        scores.duration_s = now

        terminated = bool(driver.done)
        truncation_reason = None
        warnings = int(self.world.data.warning.number.sum())
        if warnings > self._warnings:
            truncation_reason = f"physics warning: {self.world.physics_warnings()}"
            self._warnings = warnings
        elif now >= cfg.max_episode_seconds - 1e-9 and not terminated:
            truncation_reason = f"time limit ({cfg.max_episode_seconds:g} s)"
        truncated = truncation_reason is not None
        if terminated or truncated:
            scores.terminated, scores.truncated, scores.truncation_reason = (
                terminated,
                truncated,
                truncation_reason,
            )
            scores.recoveries = dict(self.controller.recoveries)
        return StepResult(self.frame, reward, waiting, events, terminated, truncated, truncation_reason)

    # ------------------------------------------------------------------ requests
    def _forward_request(self, label: int, by: str) -> dict:
        now = self.time
        event = {"time_s": now, "kind": "request", "by": by, "label": int(label)}
        if not 0 <= label < len(LABELS):
            event.update(accepted=False, reason=f"label id {label} outside 0..{len(LABELS) - 1}")
            return event
        obj = label_of(label)[1]
        event["object"] = obj
        if obj is None:
            event.update(accepted=False, reason="the label names no object to fetch")
            return event
        fetch = FETCHED_FOR.get(obj, obj)
        # The env's own rule, judged on the true state as the referee judges deliveries (not the
        # robot's knowledge): a request for an object already within reach asks for no fetch.
        if obj in self.world.index.object_body and self.world.within_reach(obj):
            event.update(accepted=False, reason=f"{obj} is already within reach", within_reach=True)
            return event
        if self.controller.target == fetch and self.controller.busy:
            event.update(accepted=True, reason="already fetching")
            return event
        # The label itself: the controller fetches a held object in its holder (the tube in its
        # rack); a label naming the holder is no vocabulary label and was refused.
        result = self.controller.request(label)
        event.update(accepted=bool(result.accepted), reason=str(result.reason), fetch=fetch)
        if result.accepted:
            self.scores.requests += 1
            self._request_times[fetch] = now
        return event

    def _maybe_ask(self, events: list[dict]) -> None:
        cfg, driver = self.config, self.driver
        obj = driver.waiting_for
        if cfg.ask_after_s is None or obj is None:
            return
        now = self.time
        fetch = FETCHED_FOR.get(obj, obj)
        if self.controller.target == fetch and self.controller.busy:
            return
        waited = now - self._wait_started.get(obj, now)
        if waited + 1e-9 < cfg.ask_after_s or now - self._last_ask < max(cfg.ask_after_s, 1.0):
            return
        self._last_ask = now
        self.scores.human_asks += 1
        events.append(self._forward_request(wait_label(obj), by="human"))

    # ------------------------------------------------------------------ bookkeeping
    def _note_segment(self, now: float) -> None:
        """Record when the human first needs objects (a new script index)."""
        driver = self.driver
        if driver.done or driver.script_index == self._seen_index:
            if driver.waiting_for is not None and driver.waiting_for not in self._wait_started:
                self._wait_started[driver.waiting_for] = now
                self.scores.waits += 1
            return
        self._seen_index = driver.script_index
        for obj in required_in_reach(driver.script[driver.script_index]):
            if obj in self._pending:
                delivery = self._pending.pop(obj)
                delivery.margin_s = now - delivery.time_s
                self.scores.delivery_margins_s.append(delivery.margin_s)
        if driver.waiting_for is not None:
            self._wait_started[driver.waiting_for] = now
            self.scores.waits += 1

    def _still_needed(self) -> set[str]:
        driver = self.driver
        return {obj for label in driver.script[driver.script_index :] for obj in required_in_reach(label)}

    def _controller_events(self, now: float) -> list[dict]:
        events = self.controller.events
        out = []
        for event in events[self._event_cursor :]:
            kind, obj = event.kind, event.object
            record = {"time_s": float(event.time_s), "kind": kind, "object": obj, "detail": event.detail}
            scores = self.scores
            if kind == "delivered" and obj is not None and not self._in_zone(obj):
                # The referee's check, not the controller's word: set down outside the reach
                # zone (it slid off its spot), so no delivery -- a fetch that failed, as in the
                # fetch benchmark; the human goes on waiting and may ask again.
                self._fetch_failed(record, obj, "misplaced")
                where = self.world.object_position(obj)
                record["detail"] = (
                    f"misplaced: set down outside the reach zone at ({where[0]:.2f}, {where[1]:.2f})"
                )
            elif kind == "delivered" and obj is not None:
                brought = BRINGS.get(obj, obj)
                wrong = brought not in self._still_needed() or brought in self._pending
                delivery = Delivery(brought, float(event.time_s), wrong)
                self.deliveries.append(delivery)
                scores.deliveries += 1
                scores.wrong_fetches += int(wrong)
                if obj in self._request_times:
                    scores.fetch_times_s.append(float(event.time_s) - self._request_times.pop(obj))
                if brought in self._wait_started:
                    delivery.margin_s = self._wait_started.pop(brought) - float(event.time_s)
                    scores.delivery_margins_s.append(delivery.margin_s)
                elif not wrong:
                    self._pending[brought] = delivery
                record["wrong"] = wrong
            elif kind == "failed" and event.detail in FAILURE_CAUSES:
                # the request failed (other "failed" events describe one attempt -- an arm, a
                # pose -- that a recovery may still rescue; counting them too counted a base
                # blocked short of its pose twice)
                self._fetch_failed(record, obj, event.detail)
            elif kind == "dropped":
                scores.drops += 1
            out.append(record)
        self._event_cursor = len(events)
        return out

    def _fetch_failed(self, record: dict, obj: str | None, cause: str) -> None:
        """Count one failed fetch of ``obj`` with ``cause`` and mark its event record so."""
        scores = self.scores
        scores.failed_fetches += 1
        scores.failure_causes[cause] = scores.failure_causes.get(cause, 0) + 1
        self._request_times.pop(obj, None)
        record["kind"] = "fetch_failed"

    def _in_zone(self, obj: str) -> bool:
        """Whether object ``obj`` rests inside the human's reach zone now."""
        return self.world.within_reach(obj)

    def truth(self) -> dict:
        """Ground truth for ``info``: current and next planned labels, the script, waiting."""
        driver = self.driver
        i = driver.script_index
        nxt = driver.script[i + 1] if i + 1 < len(driver.script) else -1
        return {
            "label": int(self._label) if hasattr(self, "_label") else int(driver.label),
            "planned": int(driver.script[i]) if i < len(driver.script) else -1,
            "next": int(nxt),
            "script": [int(s) for s in driver.script],
            "script_index": int(i),
            "waiting_for": driver.waiting_for,
            "away": list(self.scenario.away),
            "distractors": list(self.scenario.distractors),
        }


def fetchable(obj: str) -> bool:
    """Whether the catalogue lets the robot fetch ``obj`` (or the holder that brings it)."""
    name = FETCHED_FOR.get(obj, obj)
    return name in OBJECT_CATALOGUE and OBJECT_CATALOGUE[name].fetchable
