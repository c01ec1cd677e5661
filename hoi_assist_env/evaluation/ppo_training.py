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
saved all the same; ``ppo.json`` says which). The agent is saved every ten minutes of training
as well, so a training cut off loses at most that much: :func:`resume_ppo` (``train_ppo.py
--resume``) continues it from the last save, counting both limits over all its parts.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from hoi_assist_env.envs.agent import AgentSetup, make_agent_env
from hoi_assist_env.envs.ppo_policy import FORECAST_CHECKPOINT, META_FILE, MODEL_FILE, import_sb3
from hoi_assist_env.evaluation.ppo_records import (
    episode_logger,
    keep_logged_episodes,
    save_agent,
    training_summary,
)

#: Decisions a training runs for unless told otherwise (all env copies together).
DEFAULT_TOTAL_STEPS = 200_000
#: First training-episode seed (see the module docstring).
TRAIN_EPISODE_SEED = 1_000_000
#: The forecast predictor's training set: as the assistance benchmark fits its learners.
FORECAST_TRAIN_EPISODES, FORECAST_TRAIN_SEED = 3, 1000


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

    @classmethod
    def from_dict(cls, values: dict) -> PPOSettings:
        """The settings saved in ``ppo.json`` (``asdict`` of an instance)."""
        return cls(**{**values, "net_arch": tuple(values["net_arch"])})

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


def _check_budget(total_steps: int, envs: int, max_hours: float | None, save_every_s: float | None) -> None:
    for name, value in (("total_steps", total_steps), ("envs", envs)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
    if max_hours is not None and not (math.isfinite(max_hours) and max_hours > 0):
        raise ValueError(f"max_hours must be a positive number of hours, got {max_hours}")
    if save_every_s is not None and not (math.isfinite(save_every_s) and save_every_s > 0):
        raise ValueError(f"save_every_s must be a positive number of seconds, got {save_every_s}")


def train_ppo(
    out: str | Path,
    setup: AgentSetup,
    total_steps: int = DEFAULT_TOTAL_STEPS,
    envs: int = 2,
    seed: int = 0,
    max_hours: float | None = 2.0,
    settings: PPOSettings | None = None,
    device: str = "cpu",
    progress: bool = True,
    save_every_s: float | None = 600.0,
) -> dict:
    """Train the PPO baseline (see the module docstring); returns ``ppo.json``'s content.

    The agent is also saved every ``save_every_s`` seconds of training (``None``: only at the
    end), so a training cut off (a killed process, a machine shut down) loses at most that much:
    :func:`resume_ppo` continues it. ``out`` must not hold a trained agent already."""
    import_sb3()
    _check_budget(total_steps, envs, max_hours, save_every_s)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    settings = settings or PPOSettings()
    out = Path(out)
    if (out / META_FILE).exists() or (out / MODEL_FILE).exists():
        raise ValueError(
            f"{out} already holds a trained agent: resume it (--resume) or choose another folder"
        )
    out.mkdir(parents=True, exist_ok=True)
    (out / "episodes.csv").unlink(missing_ok=True)
    forecast = fit_forecast(setup, out, progress) if setup.forecast is not None else None
    plan = {"total_steps": total_steps, "max_hours": max_hours, "seed": seed, "forecast": forecast}
    return _train(out, setup, settings, plan, [], envs, device, save_every_s)


def resume_ppo(
    out: str | Path,
    total_steps: int | None = None,
    max_hours: float | None = None,
    envs: int | None = None,
    device: str = "cpu",
    save_every_s: float | None = 600.0,
) -> dict:
    """Continue the training saved in ``out`` (by :func:`train_ppo`, finished or cut off) from its
    last saved model, with its setup and hyper-parameters, up to ``total_steps`` decisions and
    ``max_hours`` of training wall time counted over all its parts (``None``: the limits it was
    started with). The episodes logged after the last save are dropped from ``episodes.csv``; the
    new part's episodes are seeded apart from every earlier part's. A resumed training is not
    the same run as an uninterrupted one (the rollout in progress and the random streams start
    afresh), and ``ppo.json`` lists its parts."""
    import_sb3()
    out = Path(out)
    try:
        meta = json.loads((out / META_FILE).read_text())
        setup, settings = AgentSetup(**meta["setup"]), PPOSettings.from_dict(meta["settings"])
        done = meta["training"]
        parts = list(done["parts"])
    except FileNotFoundError:
        raise ValueError(f"{out} holds no training to resume (no {META_FILE})") from None
    except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError) as err:
        raise ValueError(f"{out / META_FILE}: not a resumable training's metadata ({err!r})") from None
    if not (out / MODEL_FILE).is_file():
        raise ValueError(f"{out} holds no saved model ({MODEL_FILE}) to resume from")
    plan = {
        "total_steps": done["total_steps"] if total_steps is None else total_steps,
        "max_hours": done["max_hours"] if max_hours is None else max_hours,
        "seed": done["seed"],
        "forecast": done["forecast"],
    }
    envs = done["envs"] if envs is None else envs
    _check_budget(plan["total_steps"], envs, plan["max_hours"], save_every_s)
    if done["env_steps"] >= plan["total_steps"]:
        raise ValueError(
            f"{out} has trained {done['env_steps']} decisions already, total_steps is {plan['total_steps']}: "
            "nothing to resume (raise --steps)"
        )
    if plan["max_hours"] is not None and done["wall_s"] >= 3600.0 * plan["max_hours"]:
        raise ValueError(
            f"{out} has trained for {done['wall_s'] / 3600:.2f} h already, max_hours is {plan['max_hours']}: "
            "nothing to resume (raise --max-hours)"
        )
    keep_logged_episodes(out / "episodes.csv", done["env_steps"])
    return _train(out, setup, settings, plan, parts, envs, device, save_every_s)


def _train(
    out: Path,
    setup: AgentSetup,
    settings: PPOSettings,
    plan: dict,
    parts: list[dict],
    envs: int,
    device: str,
    save_every_s: float | None,
) -> dict:
    """One part of a training (the first, or a resumed one): builds the envs, learns, saves."""
    before_wall = sum(p["wall_s"] for p in parts)
    before_episodes = parts[-1]["episodes_at_end"] if parts else 0
    this_part = {
        "part": len(parts),
        "envs": envs,
        # the episodes' seeds, apart from the network's and from every earlier part's
        "episode_seeds_from": TRAIN_EPISODE_SEED + 1000 * plan["seed"] + sum(p["envs"] for p in parts),
        "env_steps_at_start": parts[-1]["env_steps_at_end"] if parts else 0,
    }
    ppo = {**settings.ppo_kwargs(), "policy": "MultiInputPolicy", "device": device}

    def save(model, env_steps: int, wall_s: float, episodes: int, stopped_by: str) -> dict:
        training = training_summary(plan, parts, this_part, env_steps, wall_s, episodes, stopped_by)
        save_agent(out, model, setup, ppo, training, settings=asdict(settings))
        return training

    venv = _vector_env(setup, out if plan["forecast"] else None, envs)
    try:
        model = _model(out, venv, settings, plan["seed"], this_part["part"], device)
        venv.seed(this_part["episode_seeds_from"])
        budget = None if plan["max_hours"] is None else 3600.0 * plan["max_hours"] - before_wall
        logger = episode_logger(
            out / "episodes.csv",
            budget,
            lambda env_steps, wall_s, episodes: save(
                model, env_steps, wall_s, episodes, "cut off (saved while training)"
            ),
            save_every_s,
            before_episodes,
            before_wall,
        )
        start, interrupted = time.perf_counter(), False
        try:
            model.learn(
                total_timesteps=plan["total_steps"] - model.num_timesteps,
                callback=logger,
                progress_bar=False,
                tb_log_name="ppo",
                reset_num_timesteps=this_part["part"] == 0,
            )
        except KeyboardInterrupt:  # keep what was learnt: the model is saved below
            interrupted = True
        wall_s = before_wall + time.perf_counter() - start
    finally:
        try:
            venv.close()
        except (EOFError, BrokenPipeError, ConnectionResetError):  # workers gone after an interrupt
            pass
    stopped_by = "interrupted" if interrupted else "max_hours" if logger.stopped_by_time else "total_steps"
    training = save(model, model.num_timesteps, wall_s, logger.episodes, stopped_by)
    from hoi_assist_env.viz.agent_figures import learning_curve

    learning_curve(out / "episodes.csv", out / "learning_curve.png", title=_title(setup))
    return {"setup": setup.as_dict(), "ppo": ppo, "settings": asdict(settings), "training": training}


def _vector_env(setup: AgentSetup, forecast_dir: Path | None, envs: int):
    """``envs`` monitored copies of the agent's env (one in this process, else spawned workers)."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    factory = AgentEnvFactory(
        setup, None if forecast_dir is None else str(forecast_dir / FORECAST_CHECKPOINT)
    )
    venv = DummyVecEnv([factory]) if envs == 1 else SubprocVecEnv([factory] * envs, start_method="spawn")
    return VecMonitor(venv)


def _model(out: Path, venv, settings: PPOSettings, seed: int, part: int, device: str):
    """A fresh PPO (part 0) or the one saved in ``out``, re-seeded apart for a later part."""
    sb3 = import_sb3()
    if part == 0:
        return sb3.PPO(
            "MultiInputPolicy",
            venv,
            seed=seed,
            device=device,
            verbose=0,
            tensorboard_log=str(out / "tensorboard"),
            **settings.ppo_kwargs(),
        )
    from stable_baselines3.common.utils import set_random_seed

    model = sb3.PPO.load(out / MODEL_FILE, env=venv, device=device)
    set_random_seed(seed + 7919 * part)
    return model


def _title(setup: AgentSetup) -> str:
    seen = f"with {setup.forecast}'s forecast" if setup.forecast else "without a forecast"
    return f"PPO on HOIAssist-v1 {setup.activity_set}, {seen}"
