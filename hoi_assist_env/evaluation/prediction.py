"""The prediction benchmark: train and evaluate a predictor fold by fold (leave one subject out).

For every fold the predictor is made afresh from its name and configuration, fitted on the
training subjects (when it learns), then run online over each test episode -- one frame at a
time, frames without ground truth, the ``oracle`` alone being handed the labels. Scored, with
the conventions of ``design/metrics.md``:

- *detection*: the recognised current tuple vs the true one;
- *prediction*: the predicted next-segment tuple vs the true next segment's (frames of an
  episode's last segment have no target and are ignored);
- *predicted at 500 ms* (the first paper's frame-wise protocol): ``Prediction.label_at(0.5)``
  at frame t vs the true label at frame t + 15;
- lead time per boundary, the false-commit rate at the predictor's commit threshold, latency
  per frame (wall clock around ``observe``), training time.

"overall" figures pool every test episode (each subject is tested exactly once); per-fold
figures are also reported with their mean and standard deviation over folds.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hoi_assist_env.data.storage import Dataset
from hoi_assist_env.evaluation.files import write_atomic
from hoi_assist_env.evaluation.folds import dataset_record, fold_store, run_folds
from hoi_assist_env.evaluation.provenance import provenance, result_name
from hoi_assist_env.metrics import (
    confusion_matrix,
    edit_score,
    f1_at_k,
    false_commit_rate,
    frame_accuracy,
    lead_times,
    next_segment_labels,
    per_class_scores,
    summarise_lead_times,
)
from hoi_assist_env.predictors import make_predictor
from hoi_assist_env.vocabulary import LABELS, label_name

OVERLAPS = (0.10, 0.25, 0.50)
HORIZON_S = 0.5
HORIZON_FRAMES = 15
PROTOCOLS = ("loso",)


@dataclass
class EpisodeRun:
    """Per-frame outputs of a predictor on one test episode."""

    subject: int
    index: int
    labels: np.ndarray
    current: np.ndarray
    next: np.ndarray
    confidence: np.ndarray
    at_horizon: np.ndarray
    latency_ms: np.ndarray


def run_episode(predictor, episode) -> EpisodeRun:
    """Run ``predictor`` over ``episode`` (frames without truth).

    Online -- one ``observe`` per frame -- unless the predictor is ``offline`` (non-causal: it
    needs the whole sequence); then one ``predict_sequence`` call, and every frame's latency is
    that call's time divided by the number of frames.
    """
    predictor.reset()
    if getattr(predictor, "privileged", False):
        predictor.set_episode(episode.labels)
    n = episode.n_frames
    current, nxt, horizon = np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.int64)
    confidence, latency = np.empty(n), np.empty(n)
    if getattr(predictor, "offline", False):
        start = time.perf_counter()
        predictions = predictor.predict_sequence(list(episode.frames()))
        latency[:] = (time.perf_counter() - start) * 1e3 / max(n, 1)
        if len(predictions) != n:
            raise RuntimeError(f"{predictor.name} returned {len(predictions)} predictions for {n} frames")
    else:
        predictions = []
        for t, frame in enumerate(episode.frames()):
            start = time.perf_counter()
            predictions.append(predictor.observe(frame))
            latency[t] = (time.perf_counter() - start) * 1e3
    for t, p in enumerate(predictions):
        current[t], nxt[t], confidence[t], horizon[t] = p.current, p.next, p.confidence, p.label_at(HORIZON_S)
    return EpisodeRun(
        episode.subject_id,
        episode.index,
        episode.labels.astype(np.int64),
        current,
        nxt,
        confidence,
        horizon,
        latency,
    )


def _shifted_truth(labels: np.ndarray, frames: int) -> np.ndarray:
    """True label ``frames`` ahead of each frame (-1 past the end)."""
    out = np.full(labels.shape, -1, dtype=np.int64)
    out[:-frames] = labels[frames:]
    return out


def score_runs(runs: list[EpisodeRun], commit_threshold: float, details: bool = True) -> dict:
    """All the benchmark's figures for a set of episode runs.

    ``details`` adds the confusion matrices and the list of lead times (for the overall figures
    and plots; per-fold results leave them out).
    """
    truth = [r.labels for r in runs]
    truth_next = [next_segment_labels(r.labels) for r in runs]
    truth_ahead = [_shifted_truth(r.labels, HORIZON_FRAMES) for r in runs]
    current = [r.current for r in runs]
    nxt = [r.next for r in runs]
    ahead = [r.at_horizon for r in runs]
    out = {"episodes": len(runs), "frames": int(sum(r.labels.size for r in runs))}
    for task, (t, p) in {"detection": (truth, current), "prediction": (truth_next, nxt)}.items():
        out[task] = {
            **{
                f"f1@{int(k * 100)}_{avg}": f1_at_k(t, p, k, avg)
                for k in OVERLAPS
                for avg in ("pooled", "sequence")
            },
            "edit": edit_score(t, p),
            "frame_accuracy": frame_accuracy(t, p),
        }
    n = len(LABELS)
    classified = per_class_scores(truth, current, n)
    predicted = per_class_scores(truth_ahead, ahead, n)
    out["predicted_at_500ms"] = {"frame_accuracy": frame_accuracy(truth_ahead, ahead)}
    out["per_class"] = {
        label_name(i): {
            "support_frames": int(classified["support"][i]),
            "classified": {k: float(classified[k][i]) for k in ("precision", "recall", "f1")},
            "predicted_500ms": {k: float(predicted[k][i]) for k in ("precision", "recall", "f1")},
        }
        for i in range(n)
        if classified["support"][i] > 0
    }
    leads = np.concatenate([lead_times(r.labels, r.next) for r in runs]) if runs else np.zeros(0)
    out["lead_time"] = summarise_lead_times(leads).as_dict()
    if details:
        out["lead_time"]["values_s"] = [round(float(v), 4) for v in leads]
    out["false_commit_rate"] = false_commit_rate(
        truth_next, nxt, [r.confidence for r in runs], commit_threshold
    )
    latency = np.concatenate([r.latency_ms for r in runs]) if runs else np.zeros(1)
    out["latency_ms"] = {"median": float(np.median(latency)), "p99": float(np.percentile(latency, 99))}
    if details:
        out["confusion_classified"] = confusion_matrix(truth, current, n).tolist()
        out["confusion_predicted_500ms"] = confusion_matrix(truth_ahead, ahead, n).tolist()
    return out


def check_prediction_run(
    name: str,
    config: dict,
    dataset: Dataset,
    protocol: str = "loso",
    out: str | Path | None = None,
    resume: bool = False,
):
    """Refuse (``ValueError``) what :func:`benchmark_prediction` cannot run, before any fold:
    the protocol, the predictor's name and options, a ``resume`` of nothing or of another run.
    Returns the fold store for ``out`` (None without ``out``); writes nothing."""
    if protocol not in PROTOCOLS:
        raise ValueError(f"unknown protocol {protocol!r}; valid: {list(PROTOCOLS)}")
    make_predictor(name, **config)
    return fold_store(out, resume, "prediction", name, config, dataset, protocol, EpisodeRun)


def benchmark_prediction(
    name: str,
    config: dict,
    dataset: Dataset,
    protocol: str = "loso",
    progress: bool = True,
    out: str | Path | None = None,
    resume: bool = False,
) -> tuple[dict, list[EpisodeRun]]:
    """Results dictionary (see the module docstring) and the per-episode runs.

    ``out``: each finished fold is kept in ``out/folds/`` as it finishes; ``resume`` runs only
    the folds an interrupted run there did not finish (:mod:`~hoi_assist_env.evaluation.fold_store`).
    """
    store = check_prediction_run(name, config, dataset, protocol, out, resume)
    if store is not None:
        store.begin(resume)
    fold_results, all_runs = run_folds(
        name,
        config,
        dataset,
        run_episode,
        lambda runs, predictor: score_runs(runs, predictor.commit_threshold, details=False),
        progress,
        store,
    )
    predictor = make_predictor(name, **config)
    overall = score_runs(all_runs, predictor.commit_threshold)

    summary = _across_folds(fold_results)
    results = {
        "predictor": name,
        "privileged": bool(getattr(predictor, "privileged", False)),
        "evaluation": "offline" if getattr(predictor, "offline", False) else "online",
        "config": predictor.config(),
        "options": dict(sorted(config.items())),
        "protocol": protocol,
        "dataset": dataset_record(dataset),
        **provenance(),
        "train_time_s": {
            "per_fold": [f["train_time_s"] for f in fold_results],
            "mean": float(np.mean([f["train_time_s"] for f in fold_results])),
        },
        "overall": overall,
        "folds": fold_results,
        "across_folds": summary,
        "conventions": _conventions(predictor.commit_threshold),
    }
    return results, all_runs


def _across_folds(fold_results: list[dict]) -> dict:
    """Mean and standard deviation over the folds of each per-sequence F1@k (detection and prediction)."""

    def across(path: tuple[str, ...]) -> dict:
        values = []
        for f in fold_results:
            v = f
            for key in path:
                v = v[key]
            values.append(v)
        return {"mean": float(np.mean(values)), "std": float(np.std(values))}

    return {
        f"{task}_f1@{int(k * 100)}_sequence": across((task, f"f1@{int(k * 100)}_sequence"))
        for task in ("detection", "prediction")
        for k in OVERLAPS
    }


def _conventions(commit_threshold: float) -> dict:
    """``results.json``'s ``conventions``: how each figure is computed."""
    return {
        "f1": "segmental F1@k, IoU >= k; pooled = tp/fp/fn summed over sequences (MS-TCN); "
        "sequence = mean of per-sequence F1 (2G-GCN); percentages",
        "prediction_target": "label of the next segment; frames of the last segment ignored",
        "predicted_500ms": "Prediction.label_at(0.5 s) at frame t vs the true label at t + 15 frames",
        "lead_time": "per true boundary; missed boundaries count as 0 s in median and mean",
        "false_commit_rate": f"frames with a wrong next tuple at confidence > commit_threshold "
        f"({commit_threshold})",
        "evaluation": "online: observe() frame by frame, past frames only; offline: one "
        "predict_sequence() call over the whole episode (non-causal, sees the future)",
        "latency": "wall clock around observe(), per frame, this machine (offline: the "
        "predict_sequence() time divided by the frames)",
    }


def markdown_row(results: dict) -> str:
    """One table row; the F1 and edit cells of a several-seed result read ``mean ± std``."""
    o = results["overall"]
    lead, std = o["lead_time"], results.get("seed_std")
    name = result_name(results) + (" (privileged upper bound)" if results.get("privileged") else "")
    if results.get("evaluation") == "offline":
        name += " (offline, non-causal)"

    def f1(branch: str, key: str) -> str:
        value = f"{o[branch][key]:.1f}"
        return value if std is None else f"{value} ± {std[branch][key]:.1f}"

    def triple(branch: str, average: str) -> str:
        return " / ".join(f1(branch, f"f1@{k}_{average}") for k in (10, 25, 50))

    return (
        f"| {name} | {triple('detection', 'pooled')} | {triple('prediction', 'pooled')} "
        f"| {triple('prediction', 'sequence')} | {f1('prediction', 'edit')} | {lead['median_s']:.2f} / {lead['mean_s']:.2f} | {100 * lead['miss_rate']:.0f}% "
        f"| {100 * o['false_commit_rate']:.1f}% | {o['latency_ms']['median']:.3f} / {o['latency_ms']['p99']:.3f} |"
    )


MARKDOWN_HEADER = (
    "| predictor | detection F1@10/25/50 (pooled) | prediction F1@10/25/50 (pooled) "
    "| prediction F1@10/25/50 (per-sequence) | prediction edit | lead median / mean (s) | missed "
    "| false commits | latency median / p99 (ms) |\n|---|---|---|---|---|---|---|---|---|"
)


def per_label_table(group: list[dict]) -> str:
    """Frame-wise F1 per label (the first paper's protocol, Figs. 4-6): for each result in
    ``group`` (prediction results on one dataset, privileged ones left out) the label recognised
    now and the label predicted 500 ms ahead (``Prediction.label_at(0.5)`` against the true label
    15 frames later), as ``classified / predicted at 500 ms``; labels in vocabulary order, with
    their test frames; the last row is each result's 500 ms frame accuracy."""
    shown = [r for r in group if not r.get("privileged")]
    if not shown:
        raise ValueError("per_label_table needs a prediction result that is not privileged")
    names = [
        result_name(r) + (" (offline, non-causal)" if r.get("evaluation") == "offline" else "") for r in shown
    ]
    support = shown[0]["overall"]["per_class"]
    rows = []
    for label in (label_name(i) for i in range(len(LABELS))):
        if label not in support:
            continue
        cells = []
        for r in shown:
            scores = r["overall"]["per_class"].get(label)
            cells.append(
                "-"
                if scores is None
                else f"{scores['classified']['f1']:.2f} / {scores['predicted_500ms']['f1']:.2f}"
            )
        rows.append(f"| {label} | {support[label]['support_frames']} | " + " | ".join(cells) + " |")
    accuracy = " | ".join(f"{r['overall']['predicted_at_500ms']['frame_accuracy']:.1f}%" for r in shown)
    rows.append(f"| frames right at 500 ms | | {accuracy} |")
    header = "| label | test frames | " + " | ".join(names) + " |\n|---|---:|" + "---|" * len(shown)
    return header + "\n" + "\n".join(rows)


def write_results(results: dict, runs: list[EpisodeRun], out: str | Path, figures: bool = True) -> Path:
    """Write results.json, results.md and (optionally) the figures into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "results.json", json.dumps(results, indent=1))
    write_atomic(out / "results.md", MARKDOWN_HEADER + "\n" + markdown_row(results) + "\n")
    if figures:
        from hoi_assist_env.viz.figures import prediction_figures

        prediction_figures(results, runs, out)
    return out


def compare(directories: list[str | Path], figures: str | Path | None = None, details: bool = False) -> str:
    """Markdown tables from several results directories (prediction, anticipation and
    assistance kept apart); ``figures``: a directory for the anticipation results' figures,
    every predictor in one pair; ``details``: under each closed-loop table, its per-episode figures
    (:mod:`~hoi_assist_env.evaluation.assist_details`)."""
    from hoi_assist_env.evaluation.report import load_results

    rows = [results for _, results in load_results(directories)]
    assist = [r for r in rows if r.get("benchmark") == "assist"]
    forecasts = [r for r in rows if r.get("benchmark") == "anticipation"]
    prediction = [r for r in rows if r.get("benchmark", "prediction") == "prediction"]
    tables = []
    if prediction:
        ids = {r["dataset"]["id"] for r in prediction}
        note = (
            ""
            if len(ids) == 1
            else f"\n\nwarning: the results come from {len(ids)} different datasets: {sorted(ids)}"
        )
        prediction.sort(key=lambda r: (not r.get("privileged"), r["predictor"]))
        tables.append(MARKDOWN_HEADER + "\n" + "\n".join(markdown_row(r) for r in prediction) + note)
    if forecasts:
        tables.append(anticipation_table(forecasts, figures))
    elif figures is not None:
        raise ValueError("--figures draws anticipation results; none of the directories holds one")
    if forecasts and assist:
        from hoi_assist_env.evaluation.anticipation import HEADLINE_HORIZON_S, rank_agreement

        for run in assist:
            agreement = rank_agreement(forecasts, run)
            if agreement is not None:
                tables.append(
                    f"offline vs closed loop ({run.get('env_id')}): Spearman {agreement['spearman']:+.2f} between "
                    f"need AP at {HEADLINE_HORIZON_S:g} s and minus the human wait, over "
                    f"{', '.join(agreement['predictors'])}"
                )
    if assist:
        from hoi_assist_env.evaluation.assist_results import markdown_table, table_note

        for r in assist:  # format checked by load_results
            tables.append(markdown_table(r) + "\n\n" + table_note(r))
            if details:
                from hoi_assist_env.evaluation.assist_details import details_text

                tables.append(details_text(r))
    return "\n\n".join(tables)


def anticipation_table(rows: list[dict], figures: str | Path | None) -> str:
    """The anticipation results ``rows`` as one table (oracle first), refusing mixed settings."""
    from hoi_assist_env.evaluation.anticipation import markdown_header, markdown_row

    for key in ("horizons_s", "lead_s"):
        if len({json.dumps(r[key]) for r in rows}) > 1:
            raise ValueError(f"the anticipation results differ in {key}: rerun them with the same settings")
    rows = sorted(rows, key=lambda r: (not r.get("privileged"), r["predictor"]))
    ids = {r["dataset"]["id"] for r in rows}
    note = (
        ""
        if len(ids) == 1
        else f"\n\nwarning: the results come from {len(ids)} different datasets: {sorted(ids)}"
    )
    if figures is not None:
        from hoi_assist_env.viz.need_figures import anticipation_figures

        anticipation_figures(rows, figures)
    return markdown_header(rows[0]["horizons_s"]) + "\n" + "\n".join(markdown_row(r) for r in rows) + note
