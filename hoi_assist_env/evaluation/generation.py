"""Motion generation, scored: the first paper's Section IV-B on every test subject.

The paper feeds its trained architecture "only the first action-object segment composing a
learned sequence" and lets GWR_a's temporal links complete it, a label choosing the branch at a
bifurcation; it judges the result by eye (its Fig. 7). Here, per leave-one-subject-out fold, on
every *activity* of a test episode (a run of segments between two ``idle`` segments, at least two
segments long):

1. ``gwr`` is reset and observes the activity's first segment, frame by frame (no more);
2. from GWR_a's best unit for its last frame the chain is followed, label-guided by the labels
   of the activity's remaining recorded segments (``GWRPredictor.continue_motion``);
3. the generated poses (torso frame, m, at the frame rate) are scored against the recorded rest
   of the activity (:mod:`hoi_assist_env.metrics.motion`): the per-joint error over time from the
   end of the observed segment, the DTW distance, and the share of the recorded segment labels the
   chain passes through in order.

An activity whose first segment is shorter than gwr's window (nothing recognised yet) is counted
as ``skipped``.
"""

from __future__ import annotations

import itertools
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hoi_assist_env.data.episode import Episode
from hoi_assist_env.data.storage import Dataset
from hoi_assist_env.evaluation.files import write_atomic
from hoi_assist_env.evaluation.folds import dataset_record, fold_store, run_folds
from hoi_assist_env.evaluation.provenance import provenance
from hoi_assist_env.metrics.motion import dtw_distance, joint_errors, labels_reached, segment_labels
from hoi_assist_env.metrics.segmental import segments_of
from hoi_assist_env.predictors import make_predictor
from hoi_assist_env.timing import FPS
from hoi_assist_env.vocabulary import label_id

IDLE = label_id("idle", None)
#: Times after the observed segment (s) at which the mean joint error is reported, and their
#: keys in ``error_at`` ("0.5s", "1s", ...).
ERROR_AT_S = (0.5, 1.0, 2.0, 4.0)
ERROR_AT_KEYS = tuple(f"{s:g}s" for s in ERROR_AT_S)
#: DTW is computed on every ``DTW_STRIDE``-th frame of both sequences (10 Hz): the motion is
#: smooth at that rate, and a 900 x 900 table would cost 9x more.
DTW_STRIDE = 3
#: Poses kept per activity for the example figure (evenly spaced over the scored frames).
SNAPSHOTS = 6


def activities_of(labels: np.ndarray) -> list[tuple[int, int, int]]:
    """``(start, first_end, end)`` frames of each activity in ``labels`` (T,): a maximal run of
    non-idle segments with at least two segments; ``first_end`` ends its first segment, ``end`` its
    last (exclusive)."""
    out, run = [], []
    for label, start, end in [*segments_of(labels), (IDLE, -1, -1)]:
        if label == IDLE or label < 0:
            if len(run) >= 2:
                out.append((run[0][1], run[0][2], run[-1][2]))
            run = []
        else:
            run.append((label, start, end))
    return out


def generate_activity(predictor, episode: Episode, start: int, first_end: int, end: int) -> dict | None:
    """One activity's generation and scores (see the module docstring); None when the first
    segment is too short for ``predictor`` to recognise anything."""
    predictor.reset()
    for frame in itertools.islice(episode.frames(), start, first_end):
        predictor.observe(frame)
    plan = segment_labels(episode.labels[first_end:end])
    try:
        poses, labels = predictor.continue_motion(plan)
    except ValueError:
        return None
    generated = segment_labels(labels)
    recorded = np.asarray(episode.skeleton_3d[first_end:end], dtype=float)
    # The reference a generator must beat: the last observed pose held, as long as the chain ran.
    held = np.repeat(
        np.asarray(episode.skeleton_3d[first_end - 1 : first_end], dtype=float), len(poses), axis=0
    )
    scores = {name: _scores(seq, recorded) for name, seq in (("chain", poses), ("hold", held))}
    # Fig. 7's analogue: both pose sequences at SNAPSHOTS times over the frames both have
    shown = np.linspace(0, min(len(poses), len(recorded)) - 1, SNAPSHOTS).round().astype(int)
    return {
        "subject": episode.subject_id,
        "episode": episode.index,
        "start_s": start / FPS,
        "observed_s": (first_end - start) / FPS,
        "recorded_s": (end - first_end) / FPS,
        "generated_s": len(poses) / FPS,
        "observed_label": int(episode.labels[start]),
        "recorded_labels": plan,
        "generated_labels": generated,
        "labels_reached": labels_reached(generated, plan),
        **scores["chain"],
        "hold": scores["hold"],
        "snapshots": {
            "time_s": [round(float(t) / FPS, 3) for t in shown],
            "generated": np.round(poses[shown], 4).tolist(),
            "recorded": np.round(recorded[shown], 4).tolist(),
        },
    }


def _scores(poses: np.ndarray, recorded: np.ndarray) -> dict:
    """DTW distance, mean joint error over the frames both have, the error at each of
    :data:`ERROR_AT_S` (None past either sequence's end) and the per-frame error curve (m)."""
    errors = np.nanmean(joint_errors(poses, recorded), axis=1)  # (T,) mean over joints, m
    at = {}
    for s, key in zip(ERROR_AT_S, ERROR_AT_KEYS):
        frame = int(round(s * FPS)) - 1
        at[key] = float(errors[frame]) if frame < len(errors) else None
    return {
        "dtw_m": dtw_distance(poses[::DTW_STRIDE], recorded[::DTW_STRIDE]),
        "mean_error_m": float(np.nanmean(errors)),
        "error_at": at,
        "error_curve_m": [round(float(e), 5) for e in errors],
    }


@dataclass
class GenerationRun:
    """One test episode's activities: ``activities`` is the JSON text of their
    :func:`generate_activity` results (kept so by the fold store), ``skipped`` how many were too
    short to recognise."""

    subject: int
    activities: str
    skipped: int

    def scored(self) -> list[dict]:
        return json.loads(self.activities)


def run_generation(predictor, episode: Episode) -> GenerationRun:
    """Every activity of ``episode`` generated and scored."""
    scored, skipped = [], 0
    for start, first_end, end in activities_of(episode.labels):
        result = generate_activity(predictor, episode, start, first_end, end)
        if result is None:
            skipped += 1
        else:
            scored.append(result)
    return GenerationRun(episode.subject_id, json.dumps(scored), skipped)


def score_generation(runs: list[GenerationRun]) -> dict:
    """Summary over the activities of ``runs`` (``run_generation`` results): how many, the mean
    and median ``labels_reached``, and for the chain and the held last pose (``hold``) the means
    and medians of ``dtw_m`` and ``mean_error_m`` and the mean error at each of
    :data:`ERROR_AT_S` over the activities the chain ran that long."""
    acts = [a for r in runs for a in r.scored()]
    out: dict = {
        "activities": len(acts),
        "skipped": int(sum(r.skipped for r in runs)),
        "labels_reached": _centre([a["labels_reached"] for a in acts]),
    }
    for name, pick in (("chain", lambda a: a), ("hold", lambda a: a["hold"])):
        out[name] = {key: _centre([pick(a)[key] for a in acts]) for key in ("dtw_m", "mean_error_m")}
        out[name]["error_at"] = {}
        for key in ERROR_AT_KEYS:
            values = [pick(a)["error_at"][key] for a in acts]
            values = [v for v in values if v is not None]
            out[name]["error_at"][key] = {
                "mean": float(np.mean(values)) if values else None,
                "n": len(values),
            }
    return out


def _centre(values: list[float]) -> dict:
    v = np.array(values, dtype=float)
    v = v[np.isfinite(v)]
    return {"mean": float(v.mean()) if len(v) else None, "median": float(np.median(v)) if len(v) else None}


def check_generation_run(config: dict, dataset: Dataset, out: str | Path | None = None, resume: bool = False):
    """Refuse (``ValueError``) what :func:`benchmark_generation` cannot run, before any fold: gwr's
    options, a ``resume`` of nothing or of another run. Returns the fold store (None without
    ``out``); writes nothing."""
    make_predictor("gwr", **config)
    return fold_store(out, resume, "generation", "gwr", config, dataset, "loso", GenerationRun)


def benchmark_generation(
    config: dict, dataset: Dataset, progress: bool = True, out: str | Path | None = None, resume: bool = False
) -> tuple[dict, list[GenerationRun]]:
    """Leave-one-subject-out motion generation of ``gwr`` under ``config`` on ``dataset``: the
    results dictionary (per fold and over all test activities, :func:`score_generation`) and the
    runs. ``out``/``resume`` as for the prediction benchmark (finished folds kept, resumed)."""
    store = check_generation_run(config, dataset, out, resume)
    if store is not None:
        store.begin(resume)
    folds, runs = run_folds(
        "gwr", config, dataset, run_generation, lambda r, _p: score_generation(r), progress, store
    )
    return {
        "benchmark": "generation",
        "predictor": "gwr",
        "config": make_predictor("gwr", **config).config(),
        "protocol": "loso",
        "dataset": dataset_record(dataset),
        **provenance(),
        "overall": score_generation(runs),
        "folds": folds,
        "conventions": {
            "observed": "the activity's first segment only, gwr reset before it",
            "plan": "the labels of the activity's remaining recorded segments guide the chain at bifurcations",
            "errors": "mean over the 11 joints of the distance (m, torso frame) between generated and "
            "recorded poses, aligned at the end of the observed segment, over the frames both have",
            "dtw_m": f"dynamic-time-warping distance per aligned step, both sequences at every {DTW_STRIDE}th frame",
            "hold": "the reference: the last observed pose held as long as the chain ran",
        },
    }, runs


def write_generation_results(results: dict, runs: list[GenerationRun], out: str | Path) -> Path:
    """``out/results.json`` and the figures ``out/generation.png``
    (:func:`~hoi_assist_env.viz.figures.generation_figure`) and ``out/generation_example.png``
    (:func:`~hoi_assist_env.viz.figures.generation_example`: the activity of median DTW)."""
    from hoi_assist_env.viz.figures import generation_example, generation_figure

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "results.json", json.dumps(results, indent=1))
    activities = [a for r in runs for a in r.scored()]
    generation_figure(activities, out / "generation.png")
    if activities:
        by_dtw = sorted(activities, key=lambda a: a["dtw_m"])
        generation_example(by_dtw[len(by_dtw) // 2], out / "generation_example.png")
    return out


def summary_lines(results: dict) -> list[str]:
    """The results in a few printed lines."""
    o = results["overall"]

    def mm(v):
        return "-" if v is None else f"{1e3 * v:.0f}"

    lines = [
        f"{o['activities']} activities ({o['skipped']} skipped), labels reached {o['labels_reached']['mean']:.2f} (mean)",
        "| | DTW (mm) | mean error (mm) | " + " | ".join(f"error at {s:g} s (mm)" for s in ERROR_AT_S) + " |",
    ]
    for name in ("chain", "hold"):
        r = o[name]
        lines.append(
            f"| {name} | {mm(r['dtw_m']['mean'])} | {mm(r['mean_error_m']['mean'])} | "
            + " | ".join(mm(r["error_at"][key]["mean"]) for key in ERROR_AT_KEYS)
            + " |"
        )
    return lines
