"""The assistance benchmark's run: checked, created or reopened, its episodes run, summarised.

:func:`benchmark_assist` is what ``hoi-assist benchmark assist`` calls: it checks everything it
would refuse (:func:`check_assist_run`) before any training or episode, writes the run's manifest
and rows into its directory (:class:`~hoi_assist_env.evaluation.run_store.RunStore`), runs the
unfinished episodes (:func:`~hoi_assist_env.evaluation.runner.run_tasks`: one process, N
processes or Ray) and writes ``results.json`` from every finished episode.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from hoi_assist_env.envs.config import AssistConfig
from hoi_assist_env.evaluation.run_store import RunStore, episode_tasks
from hoi_assist_env.evaluation.runner import check_ray_address, ray_module, run_tasks


def check_assist_run(
    out: str | Path,
    predictors: Sequence[str] = (),
    policies: Sequence[str] = (),
    episodes: int = 60,
    seed: int = 0,
    checkpoints: dict[str, str | Path] | None = None,
    options: dict[str, dict] | None = None,
    train_episodes_per_subject: int | None = None,
    workers: int = 1,
    ray_address: str | None = None,
    resume: bool = False,
    config: AssistConfig | None = None,
) -> None:
    """Everything :func:`benchmark_assist` refuses, checked before any training or episode: a
    ``ValueError`` naming the problem. Writes nothing.

    A new run: the counts, the Ray address, ``out`` new or empty, every row buildable (names,
    options, checkpoints that load and fit ``config``, default v1 daily). ``resume``: ``out``
    holds a run whose rows load, and the rows to add are buildable for its environment.
    """
    from hoi_assist_env.evaluation.assistance import check_count, check_rows, row_names

    store = RunStore(out)
    if train_episodes_per_subject is not None:
        check_count(train_episodes_per_subject, "train_episodes_per_subject")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    if ray_address is not None:
        ray_module()
        check_ray_address(ray_address)
    if resume:
        manifest = store.manifest()
        store.load_rows(manifest["row_names"])
        added = (
            [n for n in row_names(predictors, policies) if n not in manifest["row_names"]]
            if predictors or policies
            else []
        )
        check_rows(added, checkpoints, options, AssistConfig(**manifest["env"]))
        return
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    store.check_new()
    check_rows(row_names(predictors, policies), checkpoints, options, config or AssistConfig(scenario="v1"))


def benchmark_assist(
    out: str | Path,
    predictors: Sequence[str] = (),
    policies: Sequence[str] = (),
    episodes: int = 60,
    seed: int = 0,
    config: AssistConfig | None = None,
    checkpoints: dict[str, str | Path] | None = None,
    options: dict[str, dict] | None = None,
    train_episodes_per_subject: int | None = None,
    train_seed: int = 1000,
    workers: int = 1,
    ray_address: str | None = None,
    resume: bool = False,
    progress: bool = True,
    on_step: Callable | None = None,
    figures: bool = True,
    scenario_statistics: bool = True,
    env_options: dict | None = None,
) -> dict:
    """Run (or, ``resume``, complete) the assistance benchmark into ``out``; returns ``results.json``.

    Rows: ``predictors`` and ``policies`` (none: every registered one) plus the baselines,
    episode ``i`` = subject ``1 + i % 6``, reset seed ``seed + i``, for every row. A learner
    without a checkpoint is fitted on ``train_episodes_per_subject`` generated episodes per
    subject (default: 1 in scenario v0, 3 in v1). With ``resume``, the settings come from
    ``out/run.json`` and only the unfinished episodes run; ``predictors`` and ``policies`` given
    with ``resume`` are added to the run as new rows (with ``checkpoints`` and ``options``,
    trained as the run's learners were), on the same episodes and seeds: paired with the rows
    already there. ``env_options``: see :func:`run_tasks` (not kept for ``resume``).
    """
    from hoi_assist_env.evaluation.assist_results import summarise_run, write_results

    check_assist_run(
        out,
        predictors,
        policies,
        episodes,
        seed,
        checkpoints,
        options,
        train_episodes_per_subject,
        workers,
        ray_address,
        resume,
        config,
    )
    store = RunStore(out)
    if resume:
        manifest, config, names, rows = _resume_run(
            store, predictors, policies, checkpoints, options, progress
        )
    else:
        manifest, config, names, rows = _new_run(
            store,
            predictors,
            policies,
            episodes,
            seed,
            config,
            checkpoints,
            options,
            train_episodes_per_subject,
            train_seed,
            progress,
        )
    tasks = [t for t in episode_tasks(names, manifest["episodes"], manifest["seed"]) if not store.done(t)]

    def on_result(outcome: dict) -> None:
        if outcome["error"] is None:
            store.write_episode(outcome["task"], outcome["result"])
        else:
            store.write_error(outcome["task"], outcome["error"])

    start = time.perf_counter()
    run_tasks(rows, tasks, config, on_result, workers, ray_address, progress, on_step, env_options)
    wall = time.perf_counter() - start
    specs = {r.name: {"kind": r.kind, "config": r.config, "training": r.training} for r in rows}
    finished = store.episodes(names)
    results = summarise_run(manifest, specs, finished, store.errors())
    simulated = sum(finished[t.row].get(t.index, {}).get("duration_s", 0.0) for t in tasks)
    results["timing"] = _timing(Path(out), len(tasks), wall, simulated, workers, ray_address)
    if scenario_statistics:
        results["scenario_statistics"] = _scenario_statistics(results, config)
    write_results(results, out, figures)
    return results


def _resume_run(
    store: RunStore,
    predictors: Sequence[str],
    policies: Sequence[str],
    checkpoints: dict[str, str | Path] | None,
    options: dict[str, dict] | None,
    progress: bool,
) -> tuple[dict, AssistConfig, list[str], list]:
    """The run in ``store`` reopened: ``(manifest, config, row names, rows)``, with the rows of
    ``predictors`` and ``policies`` it lacks prepared as its learners were and added to it."""
    from hoi_assist_env.evaluation.assistance import prepare_rows, row_names, table_order

    manifest = store.manifest()
    config = AssistConfig(**manifest["env"])
    names = manifest["row_names"]
    rows = store.load_rows(names)
    added = [n for n in row_names(predictors, policies) if n not in names] if predictors or policies else []
    if added:
        n_train, train_seed = manifest["train_episodes_per_subject"], manifest["train_seed"]
        new_rows = prepare_rows(added, config, checkpoints, options, n_train, train_seed, progress)
        store.save_rows(new_rows)
        rows += new_rows
        names = manifest["row_names"] = table_order([*names, *added])
        rows.sort(key=lambda r: names.index(r.name))
        store.update_manifest(manifest)
    return manifest, config, names, rows


def _new_run(
    store: RunStore,
    predictors: Sequence[str],
    policies: Sequence[str],
    episodes: int,
    seed: int,
    config: AssistConfig | None,
    checkpoints: dict[str, str | Path] | None,
    options: dict[str, dict] | None,
    train_episodes_per_subject: int | None,
    train_seed: int,
    progress: bool,
) -> tuple[dict, AssistConfig, list[str], list]:
    """A new run created in ``store``: ``(manifest, config, row names, rows)``, its learners
    fitted (or loaded from ``checkpoints``) after the manifest is written."""
    from hoi_assist_env.evaluation.assistance import prepare_rows, row_names

    config = config or AssistConfig(scenario="v1")
    names = row_names(predictors, policies)
    n_train = train_episodes_per_subject or (1 if config.scenario == "v0" else 3)
    manifest = {
        "benchmark": "assist",
        "row_names": names,
        "episodes": episodes,
        "seed": seed,
        "env": {k: getattr(config, k) for k in AssistConfig.__dataclass_fields__},
        "train_episodes_per_subject": n_train,
        "train_seed": train_seed,
    }
    store.create(manifest)  # before training: a bad --out fails now, not after hours
    rows = prepare_rows(names, config, checkpoints, options, n_train, train_seed, progress)
    store.save_rows(rows)
    return manifest, config, names, rows


def _timing(
    out: Path, episodes_run: int, wall: float, simulated: float, workers: int, ray_address: str | None
) -> dict:
    """``results.json``'s ``timing``: this invocation's episodes, wall and simulated seconds, and
    the earlier invocations' timings (:func:`_earlier_timing`)."""
    return {
        "episodes_run": episodes_run,
        "wall_s": round(wall, 2),
        "simulated_s": round(simulated, 2),
        "real_time_factor": round(simulated / wall, 2) if wall > 0 else None,
        "episodes_per_hour": round(3600 * episodes_run / wall, 1) if wall > 0 else None,
        "workers": 1 if ray_address else workers,
        "ray": ray_address,
        "earlier": _earlier_timing(out),
    }


def _earlier_timing(out: Path) -> list[dict]:
    """The timings of the earlier invocations that ran episodes of the run in ``out`` (its
    ``results.json`` before this one replaces it), so that resuming loses none of them; the last
    of them with the machine and date that file was stamped with."""
    try:
        previous = json.loads((out / "results.json").read_text())
    except (OSError, ValueError):
        return []
    timing = dict(previous.get("timing") or {})
    earlier = list(timing.pop("earlier", []))
    if not timing.get("episodes_run"):
        return earlier
    for key in ("machine", "measured_utc"):
        if key in previous:
            timing.setdefault(key, previous[key])
    return [*earlier, timing]


def _scenario_statistics(results: dict, config: AssistConfig) -> dict:
    """Need times of the run's episodes against the time per fetch measured in this run."""
    from hoi_assist_env.evaluation.scenarios import scenario_statistics

    fetch_times = [
        t for row in results["rows"].values() for e in row["per_episode"] for t in e["fetch_times_s"]
    ]
    fetch_s = float(np.median(fetch_times)) if fetch_times else 30.0
    stats = scenario_statistics(config, results["episodes"], results["seed"], fetch_s, entropy_scripts=2000)
    stats["fetch_time_source"] = (
        f"median time per fetch of this run ({len(fetch_times)} fetches)"
        if fetch_times
        else "30 s (no fetch ran)"
    )
    return stats
