"""The episode and reward settings of the assistance environments (:class:`AssistConfig`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from hoi_assist_env.perception.modes import check_perception_mode
from hoi_assist_env.perception.noise import NoiseModel

#: Defaults that depend on the scenario: activities per script (None: ``v1`` draws 4..8) and
#: the time limit (simulated seconds) per activity set, scaled to the scenario's scripts (``v1``
#: nominal script durations over the benchmark's 60 episodes: daily median 171 s, max 344 s;
#: lab median 222 s, max 590 s; ``hoi-assist scenarios``).
SCENARIO_DEFAULTS: dict[str, dict] = {
    "v0": {"n_activities": 3, "max_episode_seconds": {"daily": 300.0, "lab": 300.0}},
    "v1": {"n_activities": None, "max_episode_seconds": {"daily": 600.0, "lab": 900.0}},
}


@dataclass(frozen=True)
class AssistConfig:
    """Episode and reward settings (all documented in the README's environment section).

    Attributes:
        scenario: the episode set-up, ``"v0"`` or ``"v1"`` (:mod:`hoi_assist_env.envs.scenario`).
        activity_set: ``"daily"`` or ``"lab"``.
        n_activities: activities in the human's script; None: the scenario's default
            (:data:`SCENARIO_DEFAULTS`: 3 in ``v0``, drawn from 4..8 in ``v1``).
        p_away: chance that each fetchable object the script needs starts out of reach
            (at least one always does).
        noise: perception noise, ``"default"`` or ``"clean"``.
        perception: how the controller localises objects, ``"camera"`` or ``"oracle"``
            (privileged: true poses).
        ask_after_s: seconds of waiting after which the human asks for the object
            (None: never).
        max_episode_seconds: time limit (truncation), simulated seconds; None: the scenario's
            default (300 s in ``v0``; ``v1``: 600 s daily, 900 s lab).
        wait_cost_per_s: reward lost per second the human waits.
        wrong_fetch_penalty: reward lost per wrong fetch.
        contact_penalty: reward lost per robot-human contact onset.
        clearance_m: the controller's minimum robot-human clearance.
    """

    scenario: str = "v0"
    activity_set: str = "daily"
    n_activities: int | None = None
    p_away: float = 0.5
    noise: str = "default"
    perception: str = "camera"
    ask_after_s: float | None = 2.0
    max_episode_seconds: float | None = None
    wait_cost_per_s: float = 1.0
    wrong_fetch_penalty: float = 5.0
    contact_penalty: float = 10.0
    clearance_m: float = 0.15

    def __post_init__(self) -> None:
        from hoi_assist_env.envs.scenario import SCENARIOS
        from hoi_assist_env.human.grammar import ACTIVITY_SETS

        if self.scenario not in SCENARIOS:
            raise ValueError(f"unknown scenario {self.scenario!r}; valid: {list(SCENARIOS)}")
        if self.activity_set not in ACTIVITY_SETS:
            raise ValueError(f"unknown activity_set {self.activity_set!r}; valid: {list(ACTIVITY_SETS)}")
        defaults = SCENARIO_DEFAULTS[self.scenario]
        if self.n_activities is None:
            object.__setattr__(self, "n_activities", defaults["n_activities"])
        if self.max_episode_seconds is None:
            object.__setattr__(
                self, "max_episode_seconds", defaults["max_episode_seconds"][self.activity_set]
            )
        NoiseModel.named(self.noise)
        check_perception_mode(self.perception)
        if self.n_activities is not None and not (
            isinstance(self.n_activities, int)
            and not isinstance(self.n_activities, bool)
            and self.n_activities >= 1
        ):
            raise ValueError(f"n_activities must be a positive integer or None, got {self.n_activities!r}")
        if not 0.0 <= self.p_away <= 1.0:
            raise ValueError(f"p_away must be in [0, 1], got {self.p_away}")
        if self.ask_after_s is not None and not self.ask_after_s >= 0.0:
            raise ValueError(f"ask_after_s must be >= 0 or None, got {self.ask_after_s}")
        if not (
            isinstance(self.max_episode_seconds, (int, float))
            and math.isfinite(self.max_episode_seconds)
            and self.max_episode_seconds > 0
        ):
            raise ValueError(f"max_episode_seconds must be a positive number, got {self.max_episode_seconds}")
        for name in ("wait_cost_per_s", "wrong_fetch_penalty", "contact_penalty", "clearance_m"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
