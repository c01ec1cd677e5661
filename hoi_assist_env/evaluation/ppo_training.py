"""The learned baseline: PPO (Stable-Baselines3) on ``HOIAssist-v1``, trained as ``benchmarks/train_ppo.py``.

The agent's env is :func:`~hoi_assist_env.envs.agent.make_agent_env` (0.5 s decisions, no truth,
one fetch in flight, optionally a predictor's need forecast in the observation). ``envs``
copies of it step in subprocesses (spawn; one copy steps in this process), each drawing its
subject per episode; training episodes are seeded from :data:`TRAIN_EPISODE_SEED` + 1000 *
``seed`` + rank (a range no benchmark episode uses: the assistance benchmark plays reset seeds
0..59 with the subject fixed). A forecast predictor is fitted first on the episodes the
assistance benchmark fits its learners on (3 generated episodes per subject, dataset seed 1000).

Writes into ``out``: ``ppo.zip`` (the model), ``ppo.json`` (setup, hyper-parameters, training
summary, versions), ``forecast.*`` (the fitted forecast predictor, when there is one),
``episodes.csv`` (one row per finished training episode: env steps so far, wall seconds,
return, human wait, wrong fetches, deliveries, dropped requests, truncated), ``tensorboard/``
(SB3's losses plus the episode figures) and ``learning_curve.png`` (human wait per training
episode against env steps, with a running mean). Training stops at ``total_steps`` decisions or
``max_hours`` of wall time, whichever comes first, or at Ctrl-C (the model learnt so far is
saved all the same; ``ppo.json`` says which).
"""

from __future__ import annotations

import csv
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hoi_assist_env.envs.agent import AgentSetup, make_agent_env
from hoi_assist_env.envs.ppo_policy import FORECAST_CHECKPOINT, import_sb3, save_agent

#: First training-episode seed (see the module docstring).
TRAIN_EPISODE_SEED = 1_000_000
#: The forecast predictor's training set: as the assistance benchmark fits its learners.
FORECAST_TRAIN_EPISODES, FORECAST_TRAIN_SEED = 3, 1000
EPISODE_COLUMNS = (
    "episode",
    "env_steps",
    "wall_s",
    "return",
    "human_wait_s",
    "wrong_fetches",
    "deliveries",
    "requests_dropped",
    "truncated",
)


@dataclass(frozen=True)
class PPOSettings:
    """PPO's hyper-parameters (Stable-Baselines3 names; ``n_steps`` per env copy)."""

    n_steps: int = 512
    batch_size: int = 256
    n_epochs: int = 10
    learning_rate: float = 3e-4
    gamma: float = 0.995
    gae_lambda: float = 0.95
    ent_coef: float = 0.01
    clip_range: float = 0.2
    net_arch: tuple[int, ...] = (128, 128)
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("n_steps", "batch_size", "n_epochs"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        if not 0.0 < self.gamma <= 1.0:
            raise ValueError(f"gamma must be in (0, 1], got {self.gamma}")
        if not (math.isfinite(self.learning_rate) and self.learning_rate > 0):
            raise ValueError(f"learning_rate must be positive, got {self.learning_rate}")
        if not self.ent_coef >= 0.0:
            raise ValueError(f"ent_coef must be >= 0, got {self.ent_coef}")

    def ppo_kwargs(self) -> dict:
        return {
            "n_steps": self.n_steps,
            "batch_size": self.batch_size,
            "n_epochs": self.n_epochs,
            "learning_rate": self.learning_rate,
            "gamma": self.gamma,
            "gae_lambda": self.gae_lambda,
            "ent_coef": self.ent_coef,
            "clip_range": self.clip_range,
            "policy_kwargs": {"net_arch": list(self.net_arch)},
            **self.extra,
        }


class AgentEnvFactory:
    """Builds one copy of the agent's env in whichever process (picklable for spawn)."""

    def __init__(self, setup: AgentSetup, forecast_checkpoint: str | None) -> None:
        self.setup, self.forecast_checkpoint = setup, forecast_checkpoint

    def __call__(self):
        predictor = None
        if self.setup.forecast is not None:
            from hoi_assist_env.predictors.registry import make_predictor

            predictor = make_predictor(self.setup.forecast)
            predictor.load(self.forecast_checkpoint)
        return make_agent_env(self.setup, predictor)


def fit_forecast(setup: AgentSetup, out: Path, progress: bool = True) -> dict:
    """Fit ``setup.forecast`` on the benchmark's learner training set, save it as ``out/forecast``."""
    from hoi_assist_env.envs.config import AssistConfig
    from hoi_assist_env.evaluation.assistance import training_episodes
    from hoi_assist_env.predictors.registry import make_predictor

    predictor = make_predictor(setup.forecast)
    if getattr(predictor, "privileged", False) or not getattr(predictor, "forecasts_needs", False):
        raise ValueError(
            f"predictor {setup.forecast!r} cannot feed an agent's observation: it is privileged or gives "
            "no need forecast"
        )
    start = time.perf_counter()
    if predictor.learns:
        config = AssistConfig(scenario="v1", activity_set=setup.activity_set)
        predictor.fit(training_episodes(config, FORECAST_TRAIN_EPISODES, FORECAST_TRAIN_SEED, progress))
    predictor.save(out / FORECAST_CHECKPOINT)
    return {
        "predictor": setup.forecast,
        "episodes_per_subject": FORECAST_TRAIN_EPISODES if predictor.learns else 0,
        "dataset_seed": FORECAST_TRAIN_SEED,
        "fit_s": round(time.perf_counter() - start, 2),
    }


def _episode_logger(csv_path: Path, max_hours: float | None):
    """SB3 callback: one CSV row and TensorBoard scalars per finished episode; stops at ``max_hours``."""
    from stable_baselines3.common.callbacks import BaseCallback

    class EpisodeLog(BaseCallback):
        def _on_training_start(self) -> None:
            self.start = time.perf_counter()
            self.episodes = 0
            self.dropped = np.zeros(self.training_env.num_envs, dtype=np.int64)
            self.stopped_by_time = False
            self.file = open(csv_path, "w", newline="")  # noqa: SIM115  (closed at training end)
            self.writer = csv.writer(self.file)
            self.writer.writerow(EPISODE_COLUMNS)

        def _on_step(self) -> bool:
            wall = time.perf_counter() - self.start
            for i, (info, done) in enumerate(zip(self.locals["infos"], self.locals["dones"], strict=True)):
                self.dropped[i] += int(info.get("request_dropped", False))
                if not done:
                    continue
                scores = info["scores"]
                row = (
                    self.episodes,
                    self.num_timesteps,
                    round(wall, 1),
                    round(float(info["episode"]["r"]), 3),
                    round(float(scores["human_wait_s"]), 3),
                    int(scores["wrong_fetches"]),
                    int(scores["deliveries"]),
                    int(self.dropped[i]),
                    int(bool(info.get("TimeLimit.truncated", False) or scores.get("truncated", False))),
                )
                self.writer.writerow(row)
                self.file.flush()
                for key in ("human_wait_s", "wrong_fetches", "deliveries"):
                    self.logger.record_mean(f"episode/{key}", float(scores[key]))
                self.episodes += 1
                self.dropped[i] = 0
            if max_hours is not None and wall > 3600.0 * max_hours:
                self.stopped_by_time = True
                return False
            return True

        def _on_training_end(self) -> None:
            self.file.close()

    return EpisodeLog()


def train_ppo(
    out: str | Path,
    setup: AgentSetup,
    total_steps: int,
    envs: int = 2,
    seed: int = 0,
    max_hours: float | None = 2.0,
    settings: PPOSettings | None = None,
    device: str = "cpu",
    progress: bool = True,
) -> dict:
    """Train the PPO baseline (see the module docstring); returns ``ppo.json``'s content."""
    sb3 = import_sb3()
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    from hoi_assist_env.evaluation.provenance import provenance

    for name, value in (("total_steps", total_steps), ("envs", envs)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    if max_hours is not None and not (math.isfinite(max_hours) and max_hours > 0):
        raise ValueError(f"max_hours must be a positive number of hours, got {max_hours}")
    settings = settings or PPOSettings()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    forecast = fit_forecast(setup, out, progress) if setup.forecast is not None else None
    factory = AgentEnvFactory(setup, str(out / FORECAST_CHECKPOINT) if forecast else None)
    if envs == 1:
        venv = DummyVecEnv([factory])
    else:
        venv = SubprocVecEnv([factory] * envs, start_method="spawn")
    venv = VecMonitor(venv)
    try:
        model = sb3.PPO(
            "MultiInputPolicy",
            venv,
            seed=seed,
            device=device,
            verbose=0,
            tensorboard_log=str(out / "tensorboard"),
            **settings.ppo_kwargs(),
        )
        venv.seed(TRAIN_EPISODE_SEED + 1000 * seed)  # the episodes' seeds, apart from the network's
        logger = _episode_logger(out / "episodes.csv", max_hours)
        start, interrupted = time.perf_counter(), False
        try:
            model.learn(total_timesteps=total_steps, callback=logger, progress_bar=False, tb_log_name="ppo")
        except KeyboardInterrupt:  # keep what was learnt: the model is saved below
            interrupted = True
        wall_s = time.perf_counter() - start
    finally:
        try:
            venv.close()
        except (EOFError, BrokenPipeError, ConnectionResetError):  # workers gone after an interrupt
            pass
    import stable_baselines3
    import torch

    ppo = {**settings.ppo_kwargs(), "policy": "MultiInputPolicy", "device": device}
    training = {
        "env_steps": int(model.num_timesteps),
        "episodes": int(logger.episodes),
        "wall_s": round(wall_s, 1),
        "envs": envs,
        "seed": seed,
        "total_steps": total_steps,
        "max_hours": max_hours,
        "stopped_by": "interrupted"
        if interrupted
        else "max_hours"
        if logger.stopped_by_time
        else "total_steps",
        "episode_seeds_from": TRAIN_EPISODE_SEED + 1000 * seed,
        "forecast": forecast,
        "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__,
        **provenance(),
    }
    save_agent(out, model, setup, ppo, training)
    from hoi_assist_env.viz.agent_figures import learning_curve

    learning_curve(out / "episodes.csv", out / "learning_curve.png", title=_title(setup))
    return {"setup": setup.as_dict(), "ppo": ppo, "training": training}


def _title(setup: AgentSetup) -> str:
    seen = f"with {setup.forecast}'s forecast" if setup.forecast else "without a forecast"
    return f"PPO on HOIAssist-v1 {setup.activity_set}, {seen}"
