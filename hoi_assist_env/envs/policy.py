"""Turn any registered predictor into an agent for ``HOIAssist-v0``.

The commit rule: each step the predictor sees the observation as a
:class:`~hoi_assist_env.perception.frame.Frame` (the env's perception stream, without truth).
When its prediction of the next segment has ``confidence >= commit_threshold`` (the
predictor's own threshold unless given), the policy requests the object that segment needs
within reach (:func:`~hoi_assist_env.human.driver.required_in_reach`: for ``pick_up can`` the
can, for ``pour_into_mug can`` the mug).
Each object is requested once, and again only ``retry_after_s`` (5 s) after a fetch of it
failed or dropped it, so the agent does not flood the controller; objects already within reach are refused by the
environment at no cost.

Privileged predictors (``oracle``) cannot be given per-frame labels ahead of time in a live
episode, so the policy reads the script from ``info["truth"]`` instead: it requests, as early
as possible, the next object the remaining script needs that started away and has not been
delivered. That is the lower bound on human wait. The ``reactive`` predictor never predicts a
next segment, so its policy never requests: the human asks once they have waited
(``AssistConfig.ask_after_s``), which is what "no anticipation" costs.
"""

from __future__ import annotations

import numpy as np

from hoi_assist_env.envs.session import BRINGS, FETCHED_FOR
from hoi_assist_env.envs.spaces import NO_REQUEST, encode_request
from hoi_assist_env.human.driver import required_in_reach
from hoi_assist_env.perception.frame import Frame
from hoi_assist_env.predictors.base import NO_PREDICTION, BasePredictor, Prediction
from hoi_assist_env.vocabulary import LABELS, label_of, wait_label


def frame_from_observation(obs: dict, appearance: np.ndarray | None = None, image_size=(640, 480)) -> Frame:
    """The :class:`Frame` an observation encodes (pixels and NaNs restored)."""
    size = np.asarray(image_size, dtype=np.float64)
    visible = np.asarray(obs["object_visible"], dtype=bool)
    boxes = np.asarray(obs["object_boxes"], dtype=np.float64) * np.concatenate([size, size])
    positions = np.asarray(obs["object_positions"], dtype=np.float64).copy()
    boxes[~visible] = np.nan
    positions[~visible] = np.nan
    return Frame(
        time=float(obs["time_s"][0]),
        skeleton_3d=np.asarray(obs["skeleton_3d"], dtype=np.float64),
        skeleton_2d=np.asarray(obs["skeleton_2d"], dtype=np.float64) * size,
        object_boxes=boxes,
        object_positions=positions,
        object_visible=visible,
        held=np.asarray(obs["held"], dtype=np.int64) - 1,
        object_appearance=appearance,
    )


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


class PredictorPolicy:
    """An agent: ``act(obs, info) -> action`` around a predictor (see the module docstring).

    Args:
        predictor: a fitted (or non-learning) predictor.
        commit_threshold: overrides the predictor's ``commit_threshold`` when given.
    """

    def __init__(
        self, predictor: BasePredictor, commit_threshold: float | None = None, retry_after_s: float = 5.0
    ) -> None:
        threshold = predictor.commit_threshold if commit_threshold is None else float(commit_threshold)
        if not 0.0 <= threshold <= 1.0:
            raise ValueError(f"commit_threshold must be in [0, 1], got {threshold}")
        if not retry_after_s >= 0.0:
            raise ValueError(f"retry_after_s must be >= 0, got {retry_after_s}")
        self.predictor = predictor
        self.commit_threshold = threshold
        self.retry_after_s = float(retry_after_s)
        self.privileged = bool(getattr(predictor, "privileged", False))
        self.last_prediction: Prediction | None = None
        self.reset({})

    def reset(self, info: dict) -> None:
        """Start an episode; ``info`` is the env's reset info (carries ``object_appearance``)."""
        if not self.privileged:
            self.predictor.reset()
        self.appearance = info.get("object_appearance")
        self.requested: set[str] = set()
        self.delivered: set[str] = set()
        self.retry_at: dict[str, float] = {}
        self.last_prediction = None

    def _update(self, info: dict) -> None:
        for event in info.get("events", []):
            obj = event.get("object")
            if event.get("kind") == "delivered" and obj is not None:
                self.delivered.add(obj)
            elif event.get("kind") in ("fetch_failed", "dropped") and obj is not None:
                for name in (obj, BRINGS.get(obj, obj)):
                    if name in self.requested:
                        self.requested.discard(name)
                        self.retry_at[name] = float(event.get("time_s", 0.0)) + self.retry_after_s

    def _may_request(self, obj: str, now: float) -> bool:
        return obj not in self.requested and now >= self.retry_at.get(obj, -np.inf)

    def act(self, obs: dict, info: dict) -> np.ndarray:
        """The action for this step: a request (2,) or :data:`NO_REQUEST`."""
        self._update(info)
        now = float(obs["time_s"][0])
        if self.privileged:
            return self._oracle(info["truth"], now)
        pred = self.predictor.observe(frame_from_observation(obs, self.appearance))
        self.last_prediction = pred
        if pred.next == NO_PREDICTION or pred.confidence < self.commit_threshold:
            return NO_REQUEST
        choice = request_label_for(pred.next)
        if choice is None or not self._may_request(choice[1], now):
            return NO_REQUEST
        self.requested.add(choice[1])
        return encode_request(choice[0])

    def _oracle(self, truth: dict, now: float) -> np.ndarray:
        script, i = truth["script"], truth["script_index"]
        away = set(truth["away"])
        for label in script[i:]:
            for obj in required_in_reach(label):
                fetched = FETCHED_FOR.get(obj, obj)
                if fetched in away and fetched not in self.delivered and obj not in self.delivered:
                    if not self._may_request(obj, now):
                        return NO_REQUEST  # one fetch at a time, in the order of need
                    self.requested.add(obj)
                    self.last_prediction = Prediction(int(truth["label"]), int(label), 1.0)
                    return encode_request(label if label_of(label)[1] == obj else wait_label(obj))
        return NO_REQUEST
