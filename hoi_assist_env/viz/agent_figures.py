"""The PPO baseline's learning curve (PNG, headless Agg backend): human wait per training episode."""

from __future__ import annotations

import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

#: Episodes in the running mean of the learning curve.
RUNNING_MEAN_EPISODES = 20


def read_episodes(csv_path: str | Path) -> dict[str, np.ndarray]:
    """``episodes.csv`` (``hoi_assist_env.evaluation.ppo_training``) as column name -> array."""
    with open(csv_path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return {}
    return {key: np.array([float(r[key]) for r in rows]) for key in rows[0]}


def learning_curve(csv_path: str | Path, out: str | Path, title: str = "PPO") -> Path:
    """Human wait (s) per finished training episode against env steps (decisions), each episode a
    dot, with the running mean over :data:`RUNNING_MEAN_EPISODES` episodes; an empty log gives a
    figure that says no episode finished."""
    columns = read_episodes(csv_path)
    fig, ax = plt.subplots(figsize=(7, 4))
    if columns:
        steps, wait = columns["env_steps"], columns["human_wait_s"]
        ax.plot(steps, wait, ".", alpha=0.35, label="one training episode")
        if wait.size >= 2:
            k = min(RUNNING_MEAN_EPISODES, wait.size)
            mean = np.convolve(wait, np.ones(k) / k, mode="valid")
            ax.plot(steps[k - 1 :], mean, "-", lw=2, label=f"running mean ({k} episodes)")
        ax.legend(loc="upper right")
    else:
        ax.text(0.5, 0.5, "no training episode finished", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel("env steps (decisions, 0.5 s each)")
    ax.set_ylabel("human wait per episode (s)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out = Path(out)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
