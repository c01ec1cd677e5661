"""The predictor interface: what every predictor implements and what it returns.

A predictor sees one :class:`~hoi_assist_env.perception.frame.Frame` at a time, online, and
never the ground truth: :meth:`BasePredictor.observe` refuses a frame that still carries its
``truth`` (the benchmark hands over ``frame.without_truth()``, and recorded episodes yield
frames without truth by default), so reading the labels is impossible by construction. The one
exception is the ``oracle`` baseline, which is *privileged*: the benchmark gives it the
episode's true labels through :meth:`PrivilegedPredictor.set_episode`, and every table marks it
as the upper bound it is.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from hoi_assist_env.data.episode import Episode
from hoi_assist_env.perception.frame import Frame
from hoi_assist_env.perception.missed import MissedDetections
from hoi_assist_env.timing import FPS
from hoi_assist_env.vocabulary import FETCHABLE_OBJECTS

NO_PREDICTION = -1

#: Horizons (s) of the need forecast: ``Prediction.need_probs[k, j]`` is the probability that
#: ``FETCHABLE_OBJECTS[k]`` is needed within reach within ``NEED_HORIZONS_S[j]`` seconds.
NEED_HORIZONS_S: tuple[float, ...] = (5.0, 10.0, 20.0, 30.0, 60.0, 120.0)
#: The look-ahead (s) a forecast is acted on and scored at by default: the expected time per
#: fetch (the fetch benchmark's median, 28.8 s over 50 trials, rounded up).
DEFAULT_LEAD_S = 30.0


def check_need_probs(need_probs: object, who: str = "a predictor") -> np.ndarray:
    """``need_probs`` as a float32 array, or ValueError naming ``who`` and the problem.

    A forecast is (len(FETCHABLE_OBJECTS), len(NEED_HORIZONS_S)), finite, within [0, 1] and
    non-decreasing along the horizons (needed within 10 s implies needed within 20 s).
    """
    arr = np.asarray(need_probs, dtype=np.float32)
    shape = (len(FETCHABLE_OBJECTS), len(NEED_HORIZONS_S))
    if arr.shape != shape:
        raise ValueError(f"{who}: need_probs must have shape {shape} (objects x horizons), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{who}: need_probs holds NaN or infinite values")
    if arr.min() < 0.0 or arr.max() > 1.0:
        raise ValueError(f"{who}: need_probs must lie within [0, 1], got {arr.min():.3g}..{arr.max():.3g}")
    if np.any(np.diff(arr, axis=1) < -1e-6):
        raise ValueError(f"{who}: need_probs must not decrease along the horizons {NEED_HORIZONS_S}")
    return arr


@dataclass(frozen=True)
class Prediction:
    """One frame's output.

    Attributes:
        current: recognised current label id (-1 when unknown).
        next: predicted label id of the *next segment* (-1: no prediction).
        confidence: belief in ``next``, in [0, 1].
        horizon_s: expected time until the next segment starts, seconds (inf when unknown).
        need_probs: the need forecast, float32 (len(FETCHABLE_OBJECTS), len(NEED_HORIZONS_S)):
            entry ``[k, j]`` is the probability that ``FETCHABLE_OBJECTS[k]`` is needed within
            reach within ``NEED_HORIZONS_S[j]`` seconds (:func:`check_need_probs`); None from a
            predictor that forecasts only the next segment.
    """

    current: int
    next: int
    confidence: float
    horizon_s: float = math.inf
    need_probs: np.ndarray | None = field(default=None, compare=False, repr=False)

    def label_at(self, seconds: float) -> int:
        """The label expected ``seconds`` from now: ``next`` once its start is that close."""
        if self.next != NO_PREDICTION and self.horizon_s <= seconds:
            return self.next
        return self.current

    def _row(self, obj: str) -> np.ndarray:
        if self.need_probs is None:
            raise ValueError("this prediction carries no need forecast (need_probs is None)")
        if obj not in FETCHABLE_OBJECTS:
            raise ValueError(f"unknown fetchable object {obj!r}; valid: {list(FETCHABLE_OBJECTS)}")
        return np.asarray(self.need_probs[FETCHABLE_OBJECTS.index(obj)], dtype=np.float64)

    def need_within(self, obj: str, seconds: float) -> float:
        """P(``obj`` is needed within ``seconds``), interpolated linearly between the horizons
        (from 0 at 0 s; beyond the last horizon its value)."""
        if not seconds >= 0:
            raise ValueError(f"seconds must be >= 0, got {seconds}")
        return float(np.interp(seconds, (0.0, *NEED_HORIZONS_S), (0.0, *self._row(obj))))

    def time_to_need(self, obj: str) -> float:
        """Seconds until ``obj`` is more likely needed than not -- the median of its need time,
        interpolated between the horizons -- or inf when that is not expected within the last
        horizon (P(needed within 120 s) < 0.5)."""
        cdf = np.array((0.0, *self._row(obj)))
        if cdf[-1] < 0.5:
            return math.inf
        horizons = (0.0, *NEED_HORIZONS_S)
        j = int(np.argmax(cdf >= 0.5))
        lo, hi = cdf[j - 1], cdf[j]
        return float(horizons[j - 1] + (0.5 - lo) / (hi - lo) * (horizons[j] - horizons[j - 1]))


@runtime_checkable
class Predictor(Protocol):
    """What the benchmark and the environment's policy call."""

    name: str
    commit_threshold: float

    def reset(self) -> None: ...

    def observe(self, frame: Frame) -> Prediction: ...

    def fit(self, episodes: Sequence[Episode]) -> None: ...

    @classmethod
    def upgraded_config(cls, config: dict) -> dict:
        """A checkpoint's configuration in this version's terms (the options added since it was
        written, at the values it was trained with); unchanged by default."""
        return config

    def save(self, path: str | Path) -> None: ...

    def load(self, path: str | Path) -> None: ...


class BasePredictor(ABC):
    """Common plumbing: truth guard, config, checkpoints (arrays + JSON, no pickle).

    Subclasses implement :meth:`_observe`, and where they learn :meth:`fit`,
    :meth:`_state` (arrays to save) and :meth:`_restore`.
    """

    name = "base"
    privileged = False
    learns = False
    #: True for a predictor that needs the whole sequence at once (non-causal): the benchmark
    #: calls :meth:`predict_sequence` instead of :meth:`observe` and labels its results offline.
    offline = False
    #: array format of :meth:`save` checkpoints: "npz" or "safetensors".
    checkpoint_format = "npz"
    #: True for a predictor that reads ``Frame.object_appearance`` (the observer image's object
    #: features): the environment then renders that image at reset (one off-screen render).
    uses_appearance = False
    #: True for a predictor that reads ``Frame.visual_crops`` (the entities' crops of the observer
    #: image: ``hoi-assist dataset --visual``, or the environment made with ``visual_crops=True``).
    uses_visual = False
    #: True for a predictor whose every prediction carries a need forecast (``need_probs``).
    forecasts_needs = False
    #: True for a predictor that can roll out a label sequence from what it has observed
    #: (:meth:`rollout`; the long-term anticipation protocol uses it).
    can_rollout = False

    def __init__(self, commit_threshold: float = 0.5) -> None:
        if not 0.0 <= commit_threshold <= 1.0:
            raise ValueError(f"commit_threshold must be in [0, 1], got {commit_threshold}")
        self.commit_threshold = float(commit_threshold)
        self._missed = MissedDetections()  # non-finite inputs read as missed detections

    def config(self) -> dict:
        """The constructor arguments (JSON-ready), stored in checkpoints and results."""
        return {"commit_threshold": self.commit_threshold}

    def reset(self) -> None:
        """Forget the current episode (called before each one). Subclasses call it too."""
        self._missed.reset()

    def fit(self, episodes: Sequence[Episode]) -> None:  # noqa: B027 - optional hook
        """Learn from training episodes (no-op for predictors that do not learn)."""

    def observe(self, frame: Frame) -> Prediction:
        """The prediction for ``frame``; a frame with ground truth attached is refused. Non-finite
        values are read as missed detections first (:mod:`~hoi_assist_env.perception.missed`)."""
        if frame.truth is not None:
            raise ValueError("predictors must not see ground truth: pass frame.without_truth()")
        return self._observe(self._missed(frame))

    @abstractmethod
    def _observe(self, frame: Frame) -> Prediction:
        """The prediction for a frame without truth."""

    def rollout(self, seconds: float) -> np.ndarray:
        """(round(seconds * 30),) int64 label ids of the frames after the last observed one:
        the predictor's most likely continuation; it reads the predictor's state and leaves it
        as it is. Only where ``can_rollout``."""
        raise NotImplementedError(f"predictor {self.name!r} cannot roll out a label sequence")

    @staticmethod
    def _rollout_frames(seconds: float) -> int:
        if not (np.isfinite(seconds) and seconds >= 0):
            raise ValueError(f"seconds must be a non-negative number, got {seconds}")
        return int(round(seconds * FPS))

    def predict_sequence(self, frames: Sequence[Frame]) -> list[Prediction]:
        """Predictions for every frame of one episode (frames without truth).

        The default resets and calls :meth:`observe` frame by frame, so it is causal; an
        ``offline`` predictor overrides it and may use the whole sequence.
        """
        frames = list(frames)
        if any(f.truth is not None for f in frames):
            raise ValueError("predictors must not see ground truth: pass frame.without_truth()")
        self.reset()
        return [self._observe(self._missed(f)) for f in frames]

    # -- checkpoints ---------------------------------------------------------------------
    def _state(self) -> dict[str, np.ndarray]:
        return {}

    def _restore(self, arrays: dict[str, np.ndarray]) -> None:  # noqa: B027 - optional hook
        """Take back the arrays of :meth:`_state` (nothing for stateless predictors)."""

    @classmethod
    def upgraded_config(cls, config: dict) -> dict:
        """A checkpoint's configuration in this version's terms (the options added since it was
        written, at the values it was trained with); unchanged by default."""
        return config

    def save(self, path: str | Path) -> None:
        """Write ``path`` (arrays, see ``checkpoint_format``) and its ``.json`` metadata."""
        from hoi_assist_env.predictors.checkpoint import save_checkpoint

        save_checkpoint(path, self.name, self.config(), self._state(), self.checkpoint_format)

    def load(self, path: str | Path) -> None:
        """Restore the state saved by :meth:`save`; refuses another predictor or vocabulary, a
        configuration this class does not take and arrays that do not fit it, with a
        :class:`~hoi_assist_env.predictors.checkpoint.CheckpointError`. The checkpoint is restored
        into a fresh instance first: a failed load leaves this predictor as it was."""
        from hoi_assist_env.predictors.checkpoint import CheckpointError, load_checkpoint

        config, arrays = load_checkpoint(path, self.name, self.checkpoint_format)
        config = type(self).upgraded_config(config)
        fresh = type(self).__new__(type(self))
        try:
            fresh.__init__(**config)
        except (TypeError, ValueError) as err:
            raise CheckpointError(f"{path}: its configuration does not fit {self.name!r}: {err}") from None
        try:
            fresh._restore(arrays)
        except CheckpointError:
            raise
        except (KeyError, ValueError, TypeError, IndexError, RuntimeError) as err:
            raise CheckpointError(f"{path}: its arrays do not fit {self.name!r}: {err}") from None
        self.__dict__.clear()
        self.__dict__.update(fresh.__dict__)


class PrivilegedPredictor(BasePredictor):
    """A predictor that is given the episode's true labels: an upper bound, never a method."""

    privileged = True

    @abstractmethod
    def set_episode(self, labels: np.ndarray) -> None:
        """Receive the true per-frame labels of the episode about to be observed."""
