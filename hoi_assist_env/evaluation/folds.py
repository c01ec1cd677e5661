"""Leave-one-subject-out runs of a predictor: each fold's predictor made afresh and fitted on the
training subjects, then run over each test episode (shared by the prediction and the
anticipation benchmarks)."""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from tqdm import tqdm

from hoi_assist_env.data.splits import leave_one_subject_out
from hoi_assist_env.data.storage import Dataset
from hoi_assist_env.evaluation.fold_store import FoldStore
from hoi_assist_env.predictors import make_predictor


def dataset_id(dataset: Dataset) -> str:
    """Short content hash of the dataset's metadata (seed, subjects, episodes, scripts)."""
    digest = hashlib.sha256(json.dumps(dataset.metadata, sort_keys=True).encode()).hexdigest()
    return digest[:12]


def dataset_record(dataset: Dataset) -> dict:
    """What a benchmark's ``results.json`` records of the dataset it ran on: path, :func:`dataset_id`,
    generation seed, activity set, scenario, subjects and episode count."""
    return {
        "path": str(dataset.path),
        "id": dataset_id(dataset),
        "seed": dataset.metadata.get("seed"),
        "activity_set": dataset.metadata.get("activity_set"),
        "scenario": dataset.metadata.get("scenario"),
        "subjects": dataset.subjects,
        "episodes": len(dataset.episodes),
    }


def fold_store(
    out: str | Path | None,
    resume: bool,
    benchmark: str,
    name: str,
    config: dict,
    dataset: Dataset,
    protocol: str,
    run_type: type,
    **settings: Any,
) -> FoldStore | None:
    """The checked fold store of one run in ``out`` (None without ``out``; ``resume`` needs one).

    What a resumed run must match is the benchmark, the predictor and its options, the dataset
    (by :func:`dataset_id`), the protocol, the ``settings`` and the package version; a
    mismatch, or a ``resume`` with nothing to resume, raises ``ValueError``. Writes nothing.
    """
    from hoi_assist_env import __version__

    if out is None:
        if resume:
            raise ValueError("resume needs the out directory of the interrupted run")
        return None
    manifest = {
        "benchmark": benchmark,
        "predictor": name,
        "config": config,
        "dataset_id": dataset_id(dataset),
        "protocol": protocol,
        **settings,
        "package_version": __version__,
    }
    store = FoldStore(out, manifest, run_type)
    store.check(resume)
    return store


def run_folds(
    name: str,
    config: dict,
    dataset: Dataset,
    run: Callable[[Any, Any], Any],
    score: Callable[[list, Any], dict],
    progress: bool = True,
    store: FoldStore | None = None,
) -> tuple[list[dict], list]:
    """``(fold_results, runs)``: per fold ``{"test_subject", "train_time_s", **score(runs, predictor)}``
    and every test episode's ``run(predictor, episode)``, in fold order. With a ``store``, each
    fold is kept as it finishes and a fold the store already holds is read back, not rerun."""
    folds = leave_one_subject_out(dataset.episodes)
    fold_results, all_runs = [], []
    bar = tqdm(
        total=sum(len(f.test) for f in folds), desc=f"{name} test episodes", unit="ep", disable=not progress
    )
    for fold in folds:
        kept = store.load(fold.test_subject) if store is not None else None
        if kept is not None:
            fold_result, runs = kept
            bar.update(len(runs))
        else:
            predictor = make_predictor(name, **config)
            start = time.perf_counter()
            predictor.fit(list(fold.train))
            train_s = time.perf_counter() - start
            runs = []
            for episode in fold.test:
                runs.append(run(predictor, episode))
                bar.update(1)
            fold_result = {
                "test_subject": fold.test_subject,
                "train_time_s": train_s,
                **score(runs, predictor),
            }
            if store is not None:
                store.save(fold.test_subject, fold_result, runs)
        fold_results.append(fold_result)
        all_runs += runs
    bar.close()
    return fold_results, all_runs
