"""One prediction benchmark over several training seeds: the spread a learned predictor's
numbers have from its seed alone (``hoi-assist benchmark prediction --seeds 0 1 2``).

Each seed is a full run of :func:`~hoi_assist_env.evaluation.prediction.benchmark_prediction`
with the predictor's ``seed`` option set, on the same dataset and folds, kept in
``OUT/seed_<s>/`` (its own ``results.json``, ``results.md``, folds and figures; ``resume``
completes each). ``OUT/results.json`` combines them with the single run's schema: ``overall``
holds the **mean over seeds** of every number, ``seed_std`` the same structure with the
sample standard deviations (``ddof=1``), ``seeds`` the seeds and ``seed_runs`` their folders;
tables print a cell as ``mean ± std``.
"""

from __future__ import annotations

import inspect
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hoi_assist_env.data.storage import Dataset
from hoi_assist_env.evaluation.fold_store import FOLDS_DIR
from hoi_assist_env.evaluation.prediction import benchmark_prediction, check_prediction_run, write_results
from hoi_assist_env.predictors import predictor_class


def check_seeds(name: str, config: dict, seeds: Sequence[int]) -> list[int]:
    """The seeds as ints: at least two, distinct, non-negative, for a predictor with a ``seed``
    option that ``config`` does not set; a ``ValueError`` naming the problem otherwise."""
    seeds = list(seeds)
    if len(seeds) < 2 or len(set(seeds)) != len(seeds):
        raise ValueError(f"--seeds needs at least two distinct seeds, got {seeds}")
    if any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in seeds):
        raise ValueError(f"seeds must be non-negative integers, got {seeds}")
    if "seed" not in inspect.signature(predictor_class(name).__init__).parameters:
        raise ValueError(f"predictor {name!r} has no seed option: its training does not depend on one")
    if "seed" in config:
        raise ValueError("give the seeds with --seeds, not as 'seed' in --config")
    return seeds


def _resumes(folder: Path, resume: bool) -> bool:
    """A seed's run is resumed when the run is and that seed had started (a later seed of an
    interrupted run starts afresh)."""
    return resume and (folder / FOLDS_DIR).is_dir()


def check_seeds_run(name: str, config: dict, dataset: Dataset, seeds, protocol, out, resume) -> list[int]:
    """Everything :func:`benchmark_prediction_seeds` refuses, before any fold runs."""
    seeds = check_seeds(name, config, seeds)
    if resume and not any((Path(out) / f"seed_{s}" / FOLDS_DIR).is_dir() for s in seeds):
        raise ValueError(f"nothing to resume in {out}: no seed_<s>/ run of these seeds {seeds}")
    for seed in seeds:
        folder = Path(out) / f"seed_{seed}"
        check_prediction_run(
            name, {**config, "seed": seed}, dataset, protocol, folder, _resumes(folder, resume)
        )
    return seeds


def benchmark_prediction_seeds(
    name: str,
    config: dict,
    dataset: Dataset,
    seeds: Sequence[int],
    out: str | Path,
    protocol: str = "loso",
    resume: bool = False,
    progress: bool = True,
    figures: bool = True,
) -> dict:
    """Run every seed (see the module docstring), write each and the combined ``results.json``
    into ``out``; returns the combined results."""
    seeds = check_seeds_run(name, config, dataset, seeds, protocol, out, resume)
    per_seed = []
    for seed in seeds:
        folder = Path(out) / f"seed_{seed}"
        results, runs = benchmark_prediction(
            name,
            {**config, "seed": seed},
            dataset,
            protocol,
            progress,
            out=folder,
            resume=_resumes(folder, resume),
        )
        write_results(results, runs, folder, figures=figures)
        per_seed.append(results)
    combined = combine(per_seed, seeds, config)
    write_results(combined, [], out, figures=False)
    return combined


def combine(per_seed: list[dict], seeds: list[int], config: dict) -> dict:
    """The combined results of runs that differ only in the seed (``per_seed``, in ``seeds``
    order; ``config`` the options given, without the seed)."""
    first = per_seed[0]
    return {
        **{k: v for k, v in first.items() if k not in ("folds", "across_folds", "train_time_s")},
        "options": dict(sorted(config.items())),
        "config": {**first["config"], "seed": None},
        "seeds": list(seeds),
        "seed_runs": [f"seed_{s}" for s in seeds],
        "train_time_s": {"mean": float(np.mean([r["train_time_s"]["mean"] for r in per_seed]))},
        "overall": _tree(np.mean, [r["overall"] for r in per_seed]),
        "seed_std": _tree(lambda a, axis: np.std(a, axis=axis, ddof=1), [r["overall"] for r in per_seed]),
    }


def _tree(reduce, trees: list):
    """``reduce(values, axis=0)`` at every numeric leaf of equally shaped trees (dicts, lists of
    numbers, numbers); other leaves (names) from the first tree."""
    first = trees[0]
    if isinstance(first, dict):
        return {k: _tree(reduce, [t[k] for t in trees]) for k in first if all(k in t for t in trees)}
    if isinstance(first, bool) or not isinstance(first, (int, float, list)):
        return first
    values = np.asarray(trees, dtype=np.float64)
    out = reduce(values, axis=0)
    return out.tolist() if isinstance(first, list) else float(out)
