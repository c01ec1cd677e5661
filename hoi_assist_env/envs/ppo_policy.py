"""``ppo``: a trained PPO agent (``benchmarks/train_ppo.py``) as a policy of the benchmark loop.

A trained agent is a folder (or its ``ppo.zip``): ``ppo.zip`` (the Stable-Baselines3 model),
``ppo.json`` (its :class:`~hoi_assist_env.envs.agent.AgentSetup` and how it was trained) and, when
it learned on a forecast, ``forecast.*`` (the fitted predictor's checkpoint). :class:`PPOPolicy`
plays it in an env that decides as often as the agent did or more often (the benchmarks decide
every 1/30 s control step): it decides every ``setup.decision_interval_s`` from the first step on,
sends no request in between, and feeds its forecast predictor every frame -- so it sees the
observations and forecasts it saw in training, at the same control steps, through the same rules
(:mod:`hoi_assist_env.envs.agent`). Actions are the network's most likely ones
(``deterministic=True``) unless told otherwise. Needs the ``rl`` extra (``pip install .[rl]``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from hoi_assist_env.envs.agent import AgentSetup, scaled_time
from hoi_assist_env.envs.hoi_assist import CONTROL_DT_S
from hoi_assist_env.envs.policy import check_every_frame, check_visual_crops, frames_of_step, robot_free
from hoi_assist_env.envs.spaces import NO_FETCH
from hoi_assist_env.predictors.base import Prediction

MODEL_FILE = "ppo.zip"
META_FILE = "ppo.json"
#: The forecast predictor's checkpoint path in a trained agent's folder (its files add suffixes).
FORECAST_CHECKPOINT = "forecast"


def import_sb3():
    """Stable-Baselines3, or ImportError saying how to install it."""
    try:
        import stable_baselines3
    except ImportError:
        raise ImportError(
            "the PPO baseline needs Stable-Baselines3: pip install 'hoi-assist-env[rl]' "
            "(or `pip install -e .[rl]` in a checkout)"
        ) from None
    return stable_baselines3


def agent_folder(checkpoint: str | Path) -> Path:
    """The folder of a trained agent given it or its ``ppo.zip``; ValueError when it holds none."""
    path = Path(checkpoint)
    folder = path if path.is_dir() else path.parent
    if path.is_file() and path.name != MODEL_FILE:
        raise ValueError(f"{checkpoint}: a PPO checkpoint is a folder or its {MODEL_FILE}, got {path.name}")
    missing = [f for f in (MODEL_FILE, META_FILE) if not (folder / f).is_file()]
    if missing:
        raise ValueError(
            f"{checkpoint} holds no trained PPO agent (missing {', '.join(missing)}); "
            "benchmarks/train_ppo.py --out DIR writes one"
        )
    return folder


def agent_files(checkpoint: str | Path) -> dict[str, bytes]:
    """A trained agent's files, name -> bytes (the model, its metadata, the forecast predictor)."""
    folder = agent_folder(checkpoint)
    names = [MODEL_FILE, META_FILE]
    names += sorted(p.name for p in folder.glob(f"{FORECAST_CHECKPOINT}.*"))
    return {name: (folder / name).read_bytes() for name in names}


class PPOPolicy:
    """A trained PPO agent (see the module docstring).

    Args:
        checkpoint: the agent's folder or its ``ppo.zip``.
        deterministic: take the most likely action (default) rather than sample one.
    """

    name = "ppo"
    privileged = False
    #: ``benchmark assist --policy ppo`` needs ``--checkpoint``.
    needs_checkpoint = True

    def __init__(self, checkpoint: str | Path, deterministic: bool = True) -> None:
        if not isinstance(deterministic, bool):
            raise ValueError(f"deterministic must be true or false, got {deterministic!r}")
        folder = agent_folder(checkpoint)
        try:
            self.meta = json.loads((folder / META_FILE).read_text())
            self.setup = AgentSetup(**self.meta["setup"])
        except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError) as err:
            raise ValueError(f"{folder / META_FILE}: not a trained agent's metadata ({err})") from None
        self.predictor = None
        if self.setup.forecast is not None:
            from hoi_assist_env.predictors.registry import make_predictor

            self.predictor = make_predictor(self.setup.forecast)
            self.predictor.load(folder / FORECAST_CHECKPOINT)
        self.model = import_sb3().PPO.load(folder / MODEL_FILE, device="cpu")
        self.deterministic = deterministic
        self.every = 1
        self.last_prediction: Prediction | None = None
        self.reset({})

    def config(self) -> dict:
        return {"deterministic": self.deterministic}

    def check_env_config(self, scenario: str, activity_set: str) -> None:
        """ValueError unless the agent learned on this scenario and activity set."""
        if scenario != "v1" or activity_set != self.setup.activity_set:
            raise ValueError(
                f"this PPO agent learned on HOIAssist-v1 {self.setup.activity_set!r}; the benchmark "
                f"runs scenario {scenario!r}, activity set {activity_set!r}"
            )

    def reset(self, info: dict) -> None:
        """Start an episode; ``info`` is the env's reset info."""
        if info.get("scenario", "v1") != "v1":
            raise ValueError(f"the PPO agent acts on HOIAssist-v1, not scenario {info['scenario']!r}")
        interval = float(info.get("decision_interval_s", CONTROL_DT_S))
        ratio = self.setup.decision_interval_s / interval
        if ratio < 1 - 1e-6 or abs(ratio - round(ratio)) > 1e-6:
            raise ValueError(
                f"this agent decides every {self.setup.decision_interval_s:g} s; the env decides every "
                f"{interval:g} s: make the env decide every control step or at a divisor of the agent's interval"
            )
        self.every = int(round(ratio))
        if self.predictor is not None:
            if info:
                who = f"the PPO agent's forecast predictor {self.predictor.name!r}"
                check_every_frame(info, who)
                check_visual_crops(self.predictor, info, who)
            self.predictor.reset()
        self.appearance = info.get("object_appearance")
        self.steps = 0
        self.last_prediction = None

    def act(self, obs: dict, info: dict):
        """The action for this step: the agent's choice at its decision steps, else no request."""
        need_probs = None
        if self.predictor is not None:
            for frame in frames_of_step(obs, info, self.appearance):
                self.last_prediction = self.predictor.observe(frame)
            need_probs = self.last_prediction.need_probs
        decide = self.steps % self.every == 0
        self.steps += 1
        if not decide or not robot_free(obs):  # RequestWhenFree drops a request while busy
            return NO_FETCH
        # the keys it learned on (an agent saved before the human_box keys does not know them)
        agent_obs = {k: obs[k] for k in self.model.observation_space.spaces if k in obs}
        if need_probs is not None:
            agent_obs["need_probs"] = np.asarray(need_probs, dtype=np.float32)
        action, _ = self.model.predict(
            scaled_time(agent_obs, self.setup.time_scale_s), deterministic=self.deterministic
        )
        return int(np.asarray(action).reshape(-1)[0])
