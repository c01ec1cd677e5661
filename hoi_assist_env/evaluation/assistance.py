"""The assistance benchmark: seeded ``HOIAssist-v0`` episodes with a predictor-driven policy.

``benchmark_assist("markov", episodes=12, seed=0)`` makes the predictor (loading a checkpoint,
or fitting it on a freshly generated training set when it learns and none is given), runs the
episodes -- episode ``i`` uses subject ``1 + i % 6`` and the reset seed ``seed + i`` -- and
summarises them with :mod:`hoi_assist_env.metrics.assistance`. The training set is generated
with a dataset seed different from every evaluation episode's world (``train_seed``), so the
predictor never saw the episodes it is scored on.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from tqdm import tqdm

from hoi_assist_env.envs.hoi_assist import HOIAssistEnv
from hoi_assist_env.envs.policy import PredictorPolicy
from hoi_assist_env.metrics.assistance import summarise_assistance, summarise_by_subject
from hoi_assist_env.predictors.registry import make_predictor
from hoi_assist_env.vocabulary import label_name

N_SUBJECTS = 6


def make_policy(
    predictor: str,
    checkpoint: str | Path | None = None,
    config: dict | None = None,
    activity_set: str = "daily",
    train_episodes_per_subject: int = 1,
    train_seed: int = 1000,
    progress: bool = True,
) -> tuple[PredictorPolicy, dict]:
    """A policy around predictor ``predictor``; returns it and how it was trained."""
    n = train_episodes_per_subject
    if isinstance(n, bool) or not isinstance(n, (int, float, np.integer, np.floating)) or int(n) != n:
        raise ValueError(f"train_episodes_per_subject must be an integer, got {n!r}")
    if n < 1:
        raise ValueError(f"train_episodes_per_subject must be >= 1, got {n}")
    train_episodes_per_subject = int(n)
    model = make_predictor(predictor, **(config or {}))
    training: dict = {"source": "none (does not learn)" if not model.learns else None}
    if checkpoint is not None:
        model.load(checkpoint)
        training = {"source": f"checkpoint {checkpoint}"}
    elif model.learns:
        from hoi_assist_env.data.record import record_episode

        start = time.perf_counter()
        episodes = []
        total = N_SUBJECTS * train_episodes_per_subject
        with tqdm(total=total, desc=f"training data for {predictor}", unit="ep", disable=not progress) as bar:
            for subject in range(1, N_SUBJECTS + 1):
                for index in range(train_episodes_per_subject):
                    episodes.append(record_episode(subject, index, train_seed, activity_set=activity_set))
                    bar.update()
        generated = time.perf_counter() - start
        model.fit(episodes)
        training = {
            "source": "fitted on the fly",
            "episodes": len(episodes),
            "dataset_seed": int(train_seed),
            "frames": int(sum(e.n_frames for e in episodes)),
            "generate_s": round(generated, 2),
            "fit_s": round(time.perf_counter() - start - generated, 2),
        }
    return PredictorPolicy(model), training


def run_assist_episode(
    env: HOIAssistEnv,
    policy: PredictorPolicy,
    seed: int,
    subject: int | None = None,
    on_step: Callable[[HOIAssistEnv, dict, dict, PredictorPolicy], None] | None = None,
) -> dict:
    """One episode; returns its scores dict plus the label timeline and step timing."""
    options = {"subject": subject} if subject is not None else None
    obs, info = env.reset(seed=seed, options=options)
    policy.reset(info)
    timeline = {"time_s": [], "true": [], "predicted_next": [], "status": []}
    step_s = []
    if on_step is not None:
        on_step(env, obs, info, policy)
    while True:
        start = time.perf_counter()
        action = policy.act(obs, info)
        obs, _, terminated, truncated, info = env.step(action)
        step_s.append(time.perf_counter() - start)
        pred = policy.last_prediction
        timeline["time_s"].append(round(float(obs["time_s"][0]), 4))
        timeline["true"].append(int(info["truth"]["label"]))
        timeline["predicted_next"].append(-1 if pred is None else int(pred.next))
        timeline["status"].append(info["controller_status"])
        if on_step is not None:
            on_step(env, obs, info, policy)
        if terminated or truncated:
            break
    scores = dict(info["scores"])
    scores["script"] = [label_name(s) for s in info["truth"]["script"]]
    scores["away"] = info["truth"]["away"]
    scores["steps"] = len(step_s)
    scores["wall_s"] = float(np.sum(step_s))
    return {"scores": scores, "timeline": timeline}


def benchmark_assist(
    predictor: str,
    episodes: int = 12,
    seed: int = 0,
    checkpoint: str | Path | None = None,
    config: dict | None = None,
    env_kwargs: dict | None = None,
    progress: bool = True,
    on_step: Callable | None = None,
    train_episodes_per_subject: int = 1,
) -> tuple[dict, list[dict]]:
    """Run the benchmark; returns ``(results, runs)`` (see the module docstring).

    ``train_episodes_per_subject``: without ``checkpoint``, a learning predictor is fitted on
    this many generated episodes of each subject (dataset seed 1000).
    """
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    if seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed}")
    env_kwargs = dict(env_kwargs or {})
    policy, training = make_policy(
        predictor,
        checkpoint,
        config,
        env_kwargs.get("activity_set", "daily"),
        train_episodes_per_subject=train_episodes_per_subject,
        progress=progress,
    )
    # Only a predictor that reads object appearance pays for the observer render at reset.
    env_kwargs.setdefault("object_appearance", bool(getattr(policy.predictor, "uses_appearance", False)))
    env = HOIAssistEnv(**env_kwargs)
    runs = []
    start = time.perf_counter()
    try:
        for i in tqdm(range(episodes), desc=f"assist {predictor}", unit="ep", disable=not progress):
            runs.append(run_assist_episode(env, policy, seed + i, 1 + i % N_SUBJECTS, on_step))
    finally:
        env.close()
    wall = time.perf_counter() - start
    scores = [r["scores"] for r in runs]
    sim = sum(s["duration_s"] for s in scores)
    results = {
        "benchmark": "assist",
        "predictor": predictor,
        "privileged": bool(policy.privileged),
        "config": policy.predictor.config(),
        "commit_threshold": policy.commit_threshold,
        "training": training,
        "episodes": episodes,
        "seed": seed,
        "env": {k: v for k, v in env.config.__dict__.items()},
        "overall": summarise_assistance(scores),
        "per_subject": summarise_by_subject(scores),
        "per_episode": scores,
        "timing": {
            "wall_s": round(wall, 2),
            "simulated_s": round(sim, 2),
            "real_time_factor": round(sim / wall, 2),
        },
    }
    return results, runs


def _fmt(summary: dict, digits: int = 1) -> str:
    if not summary["n"]:
        return "-"
    lo, hi = summary["ci95"]
    return f"{summary['mean']:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


ASSIST_HEADER = (
    "| predictor | human wait (s) | delivery margin (s) | wrong fetches | fetch success | time per fetch (s) "
    "| recoveries | robot-human contacts | episodes |\n|---|---|---|---|---|---|---|---|---|"
)


def assist_markdown_row(results: dict) -> str:
    o = results["overall"]
    name = results["predictor"] + (" (privileged)" if results.get("privileged") else "")
    recov = ", ".join(f"{k} {v}" for k, v in o["recoveries"].items() if v) or "0"
    success = (
        "-" if o["fetch_success_rate"] != o["fetch_success_rate"] else f"{100 * o['fetch_success_rate']:.0f}%"
    )
    return (
        f"| {name} | {_fmt(o['human_wait_s'])} | {_fmt(o['delivery_margin_s'])} | {o['wrong_fetches']['total']} "
        f"| {success} | {_fmt(o['time_per_fetch_s'])} | {recov} | {o['human_contacts']} | {o['episodes']} |"
    )


def write_assist_results(results: dict, runs: list[dict], out: str | Path, figures: bool = True) -> Path:
    """Write results.json (with per-episode timelines in timelines.json), results.md and figures."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(results, indent=1))
    (out / "timelines.json").write_text(json.dumps([r["timeline"] for r in runs]))
    (out / "results.md").write_text(ASSIST_HEADER + "\n" + assist_markdown_row(results) + "\n")
    if figures:
        from hoi_assist_env.viz.figures import assistance_figures

        assistance_figures(results, out)
    return out
