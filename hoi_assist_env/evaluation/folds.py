"""Leave-one-subject-out runs of a predictor: each fold's predictor made afresh and fitted on the
training subjects, then run over each test episode (shared by the prediction and the
anticipation benchmarks)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from tqdm import tqdm

from hoi_assist_env.data.splits import leave_one_subject_out
from hoi_assist_env.data.storage import Dataset
from hoi_assist_env.predictors import make_predictor


def run_folds(
    name: str,
    config: dict,
    dataset: Dataset,
    run: Callable[[Any, Any], Any],
    score: Callable[[list, Any], dict],
    progress: bool = True,
) -> tuple[list[dict], list]:
    """``(fold_results, runs)``: per fold ``{"test_subject", "train_time_s", **score(runs, predictor)}``
    and every test episode's ``run(predictor, episode)``, in fold order."""
    folds = leave_one_subject_out(dataset.episodes)
    fold_results, all_runs = [], []
    bar = tqdm(
        total=sum(len(f.test) for f in folds), desc=f"{name} test episodes", unit="ep", disable=not progress
    )
    for fold in folds:
        predictor = make_predictor(name, **config)
        start = time.perf_counter()
        predictor.fit(list(fold.train))
        train_s = time.perf_counter() - start
        runs = []
        for episode in fold.test:
            runs.append(run(predictor, episode))
            bar.update(1)
        fold_results.append(
            {"test_subject": fold.test_subject, "train_time_s": train_s, **score(runs, predictor)}
        )
        all_runs += runs
    bar.close()
    return fold_results, all_runs
