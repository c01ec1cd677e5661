"""Agents for ``HOIAssist-v0`` / ``-v1``: any registered predictor as a policy, and the blind ``fetch_all``.

:class:`PredictorPolicy` -- each step the predictor sees the observation as a
:class:`~hoi_assist_env.perception.frame.Frame` (the env's perception stream, without truth).
Two commit rules (``rule``):

- ``"next_segment"``: when its prediction of the next segment has ``confidence >=
  commit_threshold`` (the predictor's own threshold unless given), request the object that
  segment needs within reach (:func:`~hoi_assist_env.vocabulary.required_in_reach`: for
  ``pick_up can`` the can, for ``pour_into_mug can`` the mug);
- ``"forecast"``: when the prediction carries a need forecast (``Prediction.need_probs``), and no
  fetch is in flight, request the object not yet requested with the largest
  ``need_within(obj, lead_s)`` if that reaches ``commit_threshold`` (``lead_s``: the expected
  time per fetch, :data:`DEFAULT_LEAD_S`);
- ``"auto"`` (default): ``forecast`` for a prediction that carries a forecast, else
  ``next_segment``.

Actions follow the env's scenario, read from the reset ``info["scenario"]`` (``v1``: the object to
fetch; ``v0``: a label; :func:`~hoi_assist_env.envs.spaces.request_action`); without it, ``v1``.

Each object is requested once, and again only ``retry_after_s`` (5 s) after a fetch of it
failed or dropped it, so the agent does not flood the controller; an object the environment
reports within reach (a refused request, at no cost) is not requested again.

Privileged predictors (``oracle``) cannot be given per-frame labels ahead of time in a live
episode, so the policy reads the script from ``info["truth"]`` instead: it requests, as early
as possible, the next object the remaining script needs that started away and has not been
delivered. That is the lower bound on human wait. The ``reactive`` predictor never predicts a
next segment, so its policy never requests: the human asks once they have waited
(``AssistConfig.ask_after_s``), which is what "no anticipation" costs.

:class:`FetchAllPolicy` (``fetch_all``) -- **blind**: it sees no prediction and no truth, and
requests every fetchable object, one after another, whenever the robot is free, skipping those
reported within reach. In ``v1`` it fetches the distractors too (wrong fetches). Its order is
fixed within an episode and drawn per episode from ``seed`` and the episode's seed
(``info["episode_seed"]``): a single order for all episodes favours whichever set lists its
needed objects first (:data:`~hoi_assist_env.vocabulary.FETCHABLE_OBJECTS` starts with mug,
can and biscuit box, the three ``daily`` needs, so in that order the row equalled the oracle's
on 36 of 60 ``daily`` episodes). ``order=`` fixes one order for every episode.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hoi_assist_env.envs.hoi_assist import CONTROL_DT_S
from hoi_assist_env.envs.session import CONTROLLER_STATUSES
from hoi_assist_env.envs.spaces import no_request, request_action
from hoi_assist_env.perception.frame import Frame
from hoi_assist_env.predictors.base import (
    DEFAULT_LEAD_S,
    NO_PREDICTION,
    BasePredictor,
    Prediction,
    check_need_probs,
)
from hoi_assist_env.vocabulary import FETCHABLE_OBJECTS, LABELS, label_of, required_in_reach, wait_label
from hoi_assist_env.world.objects import BRINGS, FETCHED_FOR

#: Commit rules of :class:`PredictorPolicy`.
RULES: tuple[str, ...] = ("auto", "forecast", "next_segment")
#: Controller statuses in which the robot is free for a new request.
FREE_STATUSES: tuple[str, ...] = ("idle", "done", "failed")


def frame_from_observation(obs: dict, appearance: np.ndarray | None = None, image_size=(640, 480)) -> Frame:
    """The :class:`Frame` an observation encodes (pixels and NaNs restored)."""
    size = np.asarray(image_size, dtype=np.float64)
    visible = np.asarray(obs["object_visible"], dtype=bool)
    boxes = np.asarray(obs["object_boxes"], dtype=np.float64) * np.concatenate([size, size])
    positions = np.asarray(obs["object_positions"], dtype=np.float64).copy()
    boxes[~visible] = np.nan
    positions[~visible] = np.nan
    human_box = None
    if "human_box" in obs:  # absent from observations made before it
        seen = bool(np.asarray(obs["human_visible"]).reshape(-1)[0])
        human_box = np.asarray(obs["human_box"], dtype=np.float64) * np.concatenate([size, size])
        human_box = human_box.astype(np.float32) if seen else np.full(4, np.nan, dtype=np.float32)
    return Frame(
        time=float(obs["time_s"][0]),
        skeleton_3d=np.asarray(obs["skeleton_3d"], dtype=np.float64),
        skeleton_2d=np.asarray(obs["skeleton_2d"], dtype=np.float64) * size,
        object_boxes=boxes,
        object_positions=positions,
        object_visible=visible,
        held=np.asarray(obs["held"], dtype=np.int64) - 1,
        object_appearance=appearance,
        human_box=human_box,
        visual_crops=_new_crops(obs),
    )


def _new_crops(obs: dict) -> np.ndarray | None:
    """The observation's crop set on the frame it was taken (``visual_crops_new``), else None."""
    if "visual_crops" not in obs or not np.asarray(obs["visual_crops_new"]).reshape(-1)[0]:
        return None
    return np.asarray(obs["visual_crops"], dtype=np.uint8)


def check_visual_crops(predictor, reset_info: dict, who: str) -> None:
    """ValueError unless the env shows the entities' crops to a predictor with ``uses_visual``."""
    if getattr(predictor, "uses_visual", False) and not reset_info.get("visual_crops", False):
        raise ValueError(
            f"{who} reads the entities' crops of the observer image (visual=True): make the env with "
            "visual_crops=True (benchmark assist does so for such a row)"
        )


def check_every_frame(reset_info: dict, who: str) -> None:
    """ValueError unless a predictor fed from this env sees every control step's frame: the env
    decides every control step, or its steps carry ``info["step_observations"]``."""
    interval = float(reset_info.get("decision_interval_s", CONTROL_DT_S))
    if interval > CONTROL_DT_S + 1e-9 and not reset_info.get("step_observations", False):
        raise ValueError(
            f"{who} reads every 1/30 s frame, but this env decides every {interval:g} s: make it with "
            "step_observations=True (each step's info then holds every control step's observation) "
            "or decision_interval_s=1/30"
        )


def frames_of_step(obs: dict, info: dict, appearance: np.ndarray | None = None) -> list[Frame]:
    """The frames one env step covers, oldest first: those of ``info["step_observations"]`` when
    the env gives them, else the observation's."""
    observations = info.get("step_observations") or [obs]
    return [frame_from_observation(o, appearance) for o in observations]


def request_label_for(label: int) -> tuple[int, str] | None:
    """(label to request, object fetched) for a predicted next segment, or None.

    The object is the one the segment needs within reach (:func:`required_in_reach`); the
    request names the predicted label when that is its object, else ``wait <object>``.
    """
    if label == NO_PREDICTION or not 0 <= label < len(LABELS):
        return None
    needs = required_in_reach(label)
    if not needs:
        obj = label_of(label)[1]
        return None if obj is None else (label, obj)
    obj = needs[0]
    if label_of(label)[1] == obj:
        return label, obj
    return wait_label(obj), obj


class RequestLedger:
    """What a policy knows of its requests, from the env's ``info["events"]``.

    ``requested``: objects asked for and not failed since; ``delivered``; ``within_reach``:
    objects the env refused as already within reach; ``retry_at``: object -> time (s) before
    which a failed or dropped object is not asked for again.
    """

    def __init__(self, retry_after_s: float = 5.0) -> None:
        if not retry_after_s >= 0.0:
            raise ValueError(f"retry_after_s must be >= 0, got {retry_after_s}")
        self.retry_after_s = float(retry_after_s)
        self.reset()

    def reset(self) -> None:
        self.requested: set[str] = set()
        self.delivered: set[str] = set()
        self.within_reach: set[str] = set()
        self.retry_at: dict[str, float] = {}

    def update(self, info: dict) -> None:
        """Read one step's events."""
        for event in info.get("events", []):
            obj = event.get("object")
            if obj is None:
                continue
            kind = event.get("kind")
            if kind == "delivered":
                self.delivered.update((obj, BRINGS.get(obj, obj)))
            elif kind in ("fetch_failed", "dropped"):
                for name in (obj, BRINGS.get(obj, obj)):
                    if name in self.requested:
                        self.requested.discard(name)
                        self.retry_at[name] = float(event.get("time_s", 0.0)) + self.retry_after_s
            elif kind == "request" and event.get("within_reach"):
                self.within_reach.add(obj)
                self.requested.discard(obj)

    def may_request(self, obj: str, now: float) -> bool:
        """Not asked for (or failed long enough ago), not delivered, not within reach."""
        return (
            obj not in self.requested
            and obj not in self.delivered
            and obj not in self.within_reach
            and now >= self.retry_at.get(obj, -np.inf)
        )


def robot_free(obs: dict) -> bool:
    """Whether the controller (observation ``controller_status``) takes a new request now."""
    return CONTROLLER_STATUSES[int(np.asarray(obs["controller_status"]).reshape(-1)[0])] in FREE_STATUSES


class PredictorPolicy:
    """An agent: ``act(obs, info) -> action`` around a predictor (see the module docstring).

    Args:
        predictor: a fitted (or non-learning) predictor.
        commit_threshold: overrides the predictor's ``commit_threshold`` when given.
        retry_after_s: seconds before an object whose fetch failed is asked for again.
        rule: ``"auto"``, ``"forecast"`` or ``"next_segment"`` (:data:`RULES`).
        lead_s: the forecast rule's look-ahead, seconds (the expected time per fetch).
    """

    def __init__(
        self,
        predictor: BasePredictor,
        commit_threshold: float | None = None,
        retry_after_s: float = 5.0,
        rule: str = "auto",
        lead_s: float = DEFAULT_LEAD_S,
    ) -> None:
        threshold = predictor.commit_threshold if commit_threshold is None else float(commit_threshold)
        if not 0.0 <= threshold <= 1.0:
            raise ValueError(f"commit_threshold must be in [0, 1], got {threshold}")
        if rule not in RULES:
            raise ValueError(f"unknown rule {rule!r}; valid: {list(RULES)}")
        if not (np.isfinite(lead_s) and lead_s > 0):
            raise ValueError(f"lead_s must be a positive number of seconds, got {lead_s}")
        self.predictor = predictor
        self.name = predictor.name
        self.commit_threshold = threshold
        self.rule = rule
        self.lead_s = float(lead_s)
        self.ledger = RequestLedger(retry_after_s)
        self.retry_after_s = self.ledger.retry_after_s
        self.privileged = bool(getattr(predictor, "privileged", False))
        self.last_prediction: Prediction | None = None
        self.reset({})

    def config(self) -> dict:
        """The policy's settings and its predictor's (JSON-ready)."""
        return {
            "predictor": self.predictor.config(),
            "commit_threshold": self.commit_threshold,
            "rule": self.rule,
            "lead_s": self.lead_s,
        }

    def reset(self, info: dict) -> None:
        """Start an episode; ``info`` is the env's reset info (carries ``object_appearance``)."""
        if not self.privileged:
            self.predictor.reset()
        self.appearance = info.get("object_appearance")
        self.scenario = info.get("scenario", "v1")
        if not self.privileged and info:
            check_every_frame(info, f"predictor {self.predictor.name!r}")
            check_visual_crops(self.predictor, info, f"predictor {self.predictor.name!r}")
        self.ledger.reset()
        self.last_prediction = None

    def act(self, obs: dict, info: dict):
        """The action for this step: a request, or the scenario's no-request action."""
        self.ledger.update(info)
        now = float(obs["time_s"][0])
        if self.privileged:
            if "truth" not in info:
                raise ValueError(
                    "the oracle policy reads the script from info['truth'] (privileged): make the env with "
                    "privileged_info=True, e.g. gym.make('hoi_assist_env/HOIAssist-v1', privileged_info=True)"
                )
            return self._oracle(info["truth"], now)
        for frame in frames_of_step(obs, info, self.appearance):
            pred = self.predictor.observe(frame)
        self.last_prediction = pred
        forecast = self.rule == "forecast" or (self.rule == "auto" and pred.need_probs is not None)
        obj, label = self._forecast(pred, obs, now) if forecast else self._next_segment(pred, now)
        if obj is None:
            return no_request(self.scenario)
        self.ledger.requested.add(obj)
        return request_action(self.scenario, obj, label)

    def _next_segment(self, pred: Prediction, now: float) -> tuple[str | None, int]:
        if pred.next == NO_PREDICTION or pred.confidence < self.commit_threshold:
            return None, -1
        choice = request_label_for(pred.next)
        if choice is None or not self.ledger.may_request(choice[1], now):
            return None, -1
        return choice[1], choice[0]

    def _forecast(self, pred: Prediction, obs: dict, now: float) -> tuple[str | None, int]:
        if pred.need_probs is None:
            raise ValueError(
                f"predictor {self.predictor.name!r} gives no need forecast; use rule='next_segment'"
            )
        check_need_probs(pred.need_probs, f"predictor {self.predictor.name!r}")
        if not robot_free(obs):
            return None, -1  # one fetch in flight
        best, best_p = None, -1.0
        for obj in FETCHABLE_OBJECTS:
            if self.ledger.may_request(obj, now):
                p = pred.need_within(obj, self.lead_s)
                if p > best_p:
                    best, best_p = obj, p
        if best is None or best_p < self.commit_threshold:
            return None, -1
        return best, wait_label(best)  # "wait <object>" requests the object

    def _oracle(self, truth: dict, now: float):
        script, i = truth["script"], truth["script_index"]
        away = set(truth["away"])
        delivered = self.ledger.delivered
        for label in script[i:]:
            for obj in required_in_reach(label):
                fetched = FETCHED_FOR.get(obj, obj)
                if fetched in away and fetched not in delivered and obj not in delivered:
                    if obj in self.ledger.requested or now < self.ledger.retry_at.get(obj, -np.inf):
                        return no_request(self.scenario)  # one fetch at a time, in the order of need
                    self.ledger.requested.add(obj)
                    self.last_prediction = Prediction(int(truth["label"]), int(label), 1.0)
                    return request_action(self.scenario, obj, label if label_of(label)[1] == obj else None)
        return no_request(self.scenario)


class FetchAllPolicy:
    """The blind baseline ``fetch_all`` (see the module docstring).

    Args:
        order: the objects to request, in order, in every episode; None (default): a
            permutation of :data:`FETCHABLE_OBJECTS` drawn per episode from ``seed`` and
            ``info["episode_seed"]`` (the same episode gets the same order, bit for bit).
        retry_after_s: seconds before an object whose fetch failed is asked for again.
        seed: seeds the per-episode orders (ignored with ``order``).
    """

    name = "fetch_all"
    privileged = False

    def __init__(self, order: Sequence[str] | None = None, retry_after_s: float = 5.0, seed: int = 0) -> None:
        if order is not None:
            unknown = [o for o in order if o not in FETCHABLE_OBJECTS]
            if isinstance(order, str) or unknown or not order:
                raise ValueError(
                    f"order must list fetchable objects {list(FETCHABLE_OBJECTS)}, got {order!r}"
                )
        self.fixed_order = None if order is None else tuple(order)
        self.seed = int(seed)
        self.order: tuple[str, ...] = self.fixed_order or FETCHABLE_OBJECTS
        self.ledger = RequestLedger(retry_after_s)
        self.last_prediction: Prediction | None = None
        self.scenario = "v1"

    def config(self) -> dict:
        return {
            "order": None if self.fixed_order is None else list(self.fixed_order),
            "retry_after_s": self.ledger.retry_after_s,
            "seed": self.seed,
        }

    def reset(self, info: dict) -> None:
        """Start an episode: clear the requests; draw this episode's order (unless fixed)."""
        self.ledger.reset()
        self.scenario = info.get("scenario", "v1")
        if self.fixed_order is None:
            episode_seed = info.get("episode_seed")
            if episode_seed is None:
                raise ValueError(
                    "fetch_all draws its order per episode from info['episode_seed'], which this "
                    "info lacks; pass the info of HOIAssistEnv.reset, or order=[...] for a fixed order"
                )
            rng = np.random.default_rng([self.seed, int(episode_seed)])
            self.order = tuple(FETCHABLE_OBJECTS[i] for i in rng.permutation(len(FETCHABLE_OBJECTS)))

    def act(self, obs: dict, info: dict):
        self.ledger.update(info)
        if not robot_free(obs):
            return no_request(self.scenario)
        now = float(obs["time_s"][0])
        for obj in self.order:
            if self.ledger.may_request(obj, now):
                self.ledger.requested.add(obj)
                return request_action(self.scenario, obj)
        return no_request(self.scenario)
