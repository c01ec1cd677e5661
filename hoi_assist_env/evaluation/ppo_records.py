"""What a PPO training leaves on disk: the saved agent, its summary and the episode log.

A trained agent's folder holds ``ppo.zip`` (the Stable-Baselines3 model), ``ppo.json`` (its
:class:`~hoi_assist_env.envs.agent.AgentSetup`, the hyper-parameters, the training summary
:func:`training_summary` builds), ``forecast.*`` (the forecast predictor's checkpoint, when the
agent sees one) and ``episodes.csv`` (one row per finished training episode, columns
:data:`EPISODE_COLUMNS`). The model and the metadata are each replaced whole
(:func:`~hoi_assist_env.evaluation.files.write_atomic`): a save cut off leaves the previous one.
:mod:`hoi_assist_env.envs.ppo_policy` reads the folder back.
"""

from __future__ import annotations

import csv
import io
import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from hoi_assist_env.envs.agent import AgentSetup
from hoi_assist_env.envs.ppo_policy import FORECAST_CHECKPOINT, META_FILE, MODEL_FILE
from hoi_assist_env.evaluation.files import write_atomic

#: ``episodes.csv``'s columns: the episode's number, the decisions trained when it ended (all env
#: copies), wall seconds of training, its return, human wait (s), wrong fetches, deliveries,
#: requests dropped while the robot was busy, and whether a time limit cut it.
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


def save_agent(
    folder: str | Path,
    model,
    setup: AgentSetup,
    ppo: dict | None = None,
    training: dict | None = None,
    settings: dict | None = None,
) -> Path:
    """Write a trained agent: ``folder/ppo.zip`` (``model``, an SB3 PPO) and ``folder/ppo.json``
    (``setup``, the hyper-parameters ``ppo`` as SB3 takes them and ``settings`` as the trainer
    keeps them, the ``training`` summary). A forecast predictor's checkpoint goes to
    ``folder/forecast`` beforehand (:data:`~hoi_assist_env.envs.ppo_policy.FORECAST_CHECKPOINT`).
    Each file is replaced atomically, the model first."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    if setup.forecast is not None and not list(folder.glob(f"{FORECAST_CHECKPOINT}.*")):
        raise ValueError(
            f"{folder}: the agent sees {setup.forecast!r}'s forecast, whose checkpoint is missing"
        )
    model_zip = io.BytesIO()
    model.save(model_zip)
    write_atomic(folder / MODEL_FILE, model_zip.getvalue())
    meta = {
        "setup": setup.as_dict(),
        "ppo": ppo or {},
        "settings": settings or {},
        "training": training or {},
    }
    write_atomic(folder / META_FILE, json.dumps(meta, indent=1) + "\n")
    return folder


def training_summary(
    plan: dict,
    parts: list[dict],
    this_part: dict,
    env_steps: int,
    wall_s: float,
    episodes: int,
    stopped_by: str,
) -> dict:
    """``ppo.json``'s ``training``: the whole training's counts after this part.

    Args:
        plan: ``total_steps``, ``max_hours``, ``seed``, ``forecast`` (the fit's summary or None).
        parts: the earlier parts' entries (each as this function wrote it); empty for the first.
        this_part: ``part``, ``envs``, ``episode_seeds_from``, ``env_steps_at_start`` of this part.
        env_steps: decisions trained over all parts so far.
        wall_s: seconds of training over all parts so far.
        episodes: episodes finished over all parts so far.
        stopped_by: why training stopped (or that it was saved while training).
    """
    import stable_baselines3
    import torch

    from hoi_assist_env.evaluation.provenance import provenance

    before_wall = sum(p["wall_s"] for p in parts)
    current = {**this_part, "env_steps_at_end": int(env_steps), "episodes_at_end": int(episodes)}
    current.update(wall_s=round(wall_s - before_wall, 1), stopped_by=stopped_by)
    return {
        "env_steps": int(env_steps),
        "episodes": int(episodes),
        "wall_s": round(wall_s, 1),
        "envs": this_part["envs"],
        "seed": plan["seed"],
        "total_steps": plan["total_steps"],
        "max_hours": plan["max_hours"],
        "stopped_by": stopped_by,
        "episode_seeds_from": parts[0]["episode_seeds_from"] if parts else this_part["episode_seeds_from"],
        "parts": [*parts, current],
        "forecast": plan["forecast"],
        "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__,
        **provenance(),
    }


def episode_logger(
    csv_path: Path,
    wall_budget_s: float | None,
    save: Callable[[int, float, int], None],
    save_every_s: float | None,
    first_episode: int = 0,
    wall_offset_s: float = 0.0,
):
    """SB3 callback: one CSV row (appended) and TensorBoard scalars per finished episode; calls
    ``save(env_steps, wall_s, episodes)`` every ``save_every_s``; stops after ``wall_budget_s`` seconds.
    ``first_episode`` and ``wall_offset_s`` continue a resumed training's numbering and clock."""
    from stable_baselines3.common.callbacks import BaseCallback

    class EpisodeLog(BaseCallback):
        def _on_training_start(self) -> None:
            self.start = self.last_save = time.perf_counter()
            self.episodes = first_episode
            self.dropped = np.zeros(self.training_env.num_envs, dtype=np.int64)
            self.stopped_by_time = False
            new_file = not csv_path.is_file() or csv_path.stat().st_size == 0
            self.file = open(csv_path, "a", newline="")  # noqa: SIM115  (closed at training end)
            self.writer = csv.writer(self.file)
            if new_file:
                self.writer.writerow(EPISODE_COLUMNS)

        def _on_step(self) -> bool:
            now = time.perf_counter()
            wall = now - self.start
            for i, (info, done) in enumerate(zip(self.locals["infos"], self.locals["dones"], strict=True)):
                self.dropped[i] += int(info.get("request_dropped", False))
                if not done:
                    continue
                scores = info["scores"]
                row = (
                    self.episodes,
                    self.num_timesteps,
                    round(wall_offset_s + wall, 1),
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
            if save_every_s is not None and now - self.last_save >= save_every_s:
                save(self.num_timesteps, wall_offset_s + wall, self.episodes)
                self.last_save = now
            if wall_budget_s is not None and wall > wall_budget_s:
                self.stopped_by_time = True
                return False
            return True

        def _on_training_end(self) -> None:
            self.file.close()

    return EpisodeLog()


def keep_logged_episodes(csv_path: Path, env_steps: int) -> None:
    """Drop the episodes logged after the saved model (``env_steps``): a resumed training plays
    them afresh."""
    if not csv_path.is_file():
        return
    with open(csv_path, newline="") as f:
        rows = list(csv.reader(f))
    column = EPISODE_COLUMNS.index("env_steps")
    kept = [rows[0]] + [r for r in rows[1:] if int(r[column]) <= env_steps] if rows else []
    write_atomic(csv_path, _csv_text(kept))


def _csv_text(rows: list[list[str]]) -> str:
    buffer = io.StringIO(newline="")
    csv.writer(buffer).writerows(rows)
    return buffer.getvalue()
