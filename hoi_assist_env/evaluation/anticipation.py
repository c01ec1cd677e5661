"""The anticipation benchmark: a predictor's need forecast, scored offline fold by fold.

The offline twin of ``benchmark assist``: on a recorded dataset (``hoi-assist dataset
--scenario v1`` gives the v1-length scripts), each fold's predictor is made afresh, fitted on
the training subjects and run online over each test episode (frames without truth; the
``oracle`` alone is handed the labels). Every frame's ``Prediction.need_probs`` is checked
(:func:`~hoi_assist_env.predictors.base.check_need_probs`: a malformed forecast stops the run
with the predictor's name and the problem) and scored as ``design/metrics.md`` defines
(:mod:`~hoi_assist_env.metrics.need_forecast`):

- per object and horizon, average precision and Brier score of "needed within h s", pooled over
  every test episode; their mean over the objects that have a positive frame;
- per need event, the need lead time at ``lead_s`` (the forecast rule's look-ahead) and the
  predictor's commit threshold, summarised as the segment lead time is;
- for a predictor that can roll out labels (``can_rollout``: ``oracle``, ``markov``, ``gwr``),
  the long-term anticipation protocol of Abu Farha et al. (:mod:`~hoi_assist_env.metrics.long_term`):
  the predictor reset, the first 20% / 30% of the episode observed, the next 10 / 20 / 30 / 50%
  rolled out, the mean over classes of the frame accuracy, counts pooled over the test episodes.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hoi_assist_env.data.storage import Dataset
from hoi_assist_env.evaluation.files import write_atomic
from hoi_assist_env.evaluation.folds import dataset_record, fold_store, run_folds
from hoi_assist_env.evaluation.provenance import provenance, result_name
from hoi_assist_env.metrics import need_targets, summarise_lead_times
from hoi_assist_env.metrics.long_term import OBSERVED, PREDICTED, class_counts, mean_over_classes, windows
from hoi_assist_env.metrics.need_forecast import interpolate_within, need_forecast_scores, need_lead_times
from hoi_assist_env.predictors import DEFAULT_LEAD_S, NEED_HORIZONS_S, check_need_probs, make_predictor
from hoi_assist_env.predictors.registry import labelled_base
from hoi_assist_env.timing import FPS
from hoi_assist_env.vocabulary import FETCHABLE_OBJECTS, LABELS

PROTOCOLS = ("loso",)
#: The horizon (s) of the headline AP: about one fetch.
HEADLINE_HORIZON_S = 30.0


@dataclass
class ForecastRun:
    """One test episode's need forecasts: ``probs`` (T, K, H) beside the truth ``tau`` (T, K) s."""

    subject: int
    index: int
    labels: np.ndarray
    tau: np.ndarray
    probs: np.ndarray
    #: (observed, predicted, 2, labels) long-term anticipation counts, None without rollouts
    long_term: np.ndarray | None = None


def run_forecasts(predictor, episode) -> ForecastRun:
    """Run ``predictor`` over ``episode`` (online, frames without truth) and keep its forecasts;
    a predictor that can roll out labels also rolls out the long-term protocol's windows when it
    has observed each observed share (:func:`_rollout_counts`).

    Raises ValueError naming the predictor when a frame's forecast is missing or malformed.
    """
    if getattr(predictor, "offline", False):
        raise ValueError(f"predictor {predictor.name!r} is offline (non-causal): it cannot forecast needs")
    predictor.reset()
    if getattr(predictor, "privileged", False):
        predictor.set_episode(episode.labels)
    labels = episode.labels.astype(np.int64)
    long_term = None
    rollout_at: dict[int, int] = {}  # frame -> index into OBSERVED: roll out before observing it
    if getattr(predictor, "can_rollout", False):
        long_term = np.zeros((len(OBSERVED), len(PREDICTED), 2, len(LABELS)), dtype=np.int64)
        rollout_at = {windows(labels.size, alpha, PREDICTED[0])[0]: i for i, alpha in enumerate(OBSERVED)}
    probs = np.empty((episode.n_frames, len(FETCHABLE_OBJECTS), len(NEED_HORIZONS_S)), dtype=np.float32)
    for t, frame in enumerate(episode.frames()):
        if t in rollout_at:  # frames 0 .. t-1 observed: the observed share of the protocol
            long_term[rollout_at[t]] = _rollout_counts(predictor, labels, OBSERVED[rollout_at[t]])
        pred = predictor.observe(frame)
        if pred.need_probs is None:
            raise ValueError(
                f"predictor {predictor.name!r} gives no need forecast (Prediction.need_probs is None); "
                f"forecasting predictors: {', '.join(forecasting_predictors())}"
            )
        where = (
            f"predictor {predictor.name!r}, subject {episode.subject_id} episode {episode.index} frame {t}"
        )
        probs[t] = check_need_probs(pred.need_probs, where)
    return ForecastRun(episode.subject_id, episode.index, labels, need_targets(labels, FPS), probs, long_term)


def _rollout_counts(predictor, labels: np.ndarray, alpha: float) -> np.ndarray:
    """(len(PREDICTED), 2, labels) long-term counts of one observed share ``alpha``: each
    predicted window rolled out from what ``predictor`` has observed (the first ``alpha`` of
    ``labels``; a rollout only reads the predictor's state)."""
    out = np.zeros((len(PREDICTED), 2, len(LABELS)), dtype=np.int64)
    for j, beta in enumerate(PREDICTED):
        start, stop = windows(labels.size, alpha, beta)
        rolled = np.asarray(predictor.rollout((stop - start) / FPS), dtype=np.int64)
        if rolled.shape != (stop - start,):
            raise ValueError(
                f"predictor {predictor.name!r}: rollout({(stop - start) / FPS:g} s) gave "
                f"{rolled.shape[0] if rolled.ndim else 0} labels, not {stop - start}"
            )
        out[j] = class_counts(labels[start:stop], rolled, len(LABELS))
    return out


def forecasting_predictors() -> list[str]:
    """The registered predictors whose predictions carry a need forecast (``forecasts_needs``)."""
    from hoi_assist_env.predictors import available_predictors, predictor_class

    names = []
    for name in available_predictors():
        cls = predictor_class(name)
        if getattr(cls, "forecasts_needs", False):
            names.append(name)
    return names


def score_forecasts(runs: list[ForecastRun], lead_s: float, threshold: float, details: bool = True) -> dict:
    """AP, Brier and need lead times of ``runs`` (see the module docstring)."""
    scores = need_forecast_scores([r.tau for r in runs], [r.probs for r in runs], NEED_HORIZONS_S, FPS)
    per_object = {
        obj: {
            f"{h:g}s": {
                "ap": _num(scores["ap"][k, j]),
                "brier": _num(scores["brier"][k, j]),
                "positives": int(scores["positives"][k, j]),
                "evaluated": int(scores["evaluated"][k, j]),
            }
            for j, h in enumerate(NEED_HORIZONS_S)
        }
        for k, obj in enumerate(FETCHABLE_OBJECTS)
        if scores["positives"][k].any()
    }
    mean = {}
    for j, h in enumerate(NEED_HORIZONS_S):
        ap = scores["ap"][:, j]
        has = ~np.isnan(ap)
        mean[f"{h:g}s"] = {
            "ap": _num(ap[has].mean()) if has.any() else None,
            "brier": _num(np.nanmean(scores["brier"][has, j])) if has.any() else None,
            "objects": int(has.sum()),
        }
    leads = [
        need_lead_times(r.labels, interpolate_within(r.probs, NEED_HORIZONS_S, lead_s), threshold, FPS)
        for r in runs
    ]
    leads = np.concatenate(leads) if leads else np.zeros(0)
    out = {
        "episodes": len(runs),
        "frames": int(sum(r.labels.size for r in runs)),
        "mean_over_objects": mean,
        "per_object": per_object,
        "need_lead_time": summarise_lead_times(leads).as_dict(),
        "long_term": None,
    }
    if runs and all(r.long_term is not None for r in runs):
        counts = np.sum([r.long_term for r in runs], axis=0)
        out["long_term"] = {
            f"observe {100 * a:g}%": {
                f"predict {100 * b:g}%": mean_over_classes(counts[i, j]) for j, b in enumerate(PREDICTED)
            }
            for i, a in enumerate(OBSERVED)
        }
    if details:
        out["need_lead_time"]["values_s"] = [round(float(v), 4) for v in leads]
    return out


def _num(value: float) -> float | None:
    """A JSON-ready float (None for NaN)."""
    return None if np.isnan(value) else float(value)


def check_predictor(name: str, config: dict):
    """A predictor made from ``name`` and ``config`` (its options checked), or ValueError when it
    says it has no need forecast (one that does not say is found at its first frame)."""
    predictor = make_predictor(name, **config)
    if getattr(type(predictor), "forecasts_needs", None) is False:
        raise ValueError(
            f"predictor {name!r} gives no need forecast; forecasting predictors: "
            f"{', '.join(forecasting_predictors())}"
        )
    return predictor


def check_anticipation_run(
    name: str,
    config: dict,
    dataset: Dataset,
    protocol: str = "loso",
    lead_s: float = DEFAULT_LEAD_S,
    out: str | Path | None = None,
    resume: bool = False,
):
    """Refuse (``ValueError``) what :func:`benchmark_anticipation` cannot run, before any fold:
    the protocol, ``lead_s``, a predictor without a forecast, a ``resume`` of nothing or of
    another run. Returns the fold store for ``out`` (None without ``out``); writes nothing."""
    if protocol not in PROTOCOLS:
        raise ValueError(f"unknown protocol {protocol!r}; valid: {list(PROTOCOLS)}")
    if not (np.isfinite(lead_s) and lead_s > 0):
        raise ValueError(f"lead_s must be a positive number of seconds, got {lead_s}")
    check_predictor(name, config)
    return fold_store(
        out, resume, "anticipation", name, config, dataset, protocol, ForecastRun, lead_s=float(lead_s)
    )


def benchmark_anticipation(
    name: str,
    config: dict,
    dataset: Dataset,
    protocol: str = "loso",
    lead_s: float = DEFAULT_LEAD_S,
    progress: bool = True,
    out: str | Path | None = None,
    resume: bool = False,
) -> tuple[dict, list[ForecastRun]]:
    """Results dictionary (see the module docstring) and the per-episode forecasts.

    ``out``: each finished fold is kept in ``out/folds/`` as it finishes; ``resume`` runs only
    the folds an interrupted run there did not finish (:mod:`~hoi_assist_env.evaluation.fold_store`).
    """
    store = check_anticipation_run(name, config, dataset, protocol, lead_s, out, resume)
    predictor = check_predictor(name, config)
    if store is not None:
        store.begin(resume)
    fold_results, all_runs = run_folds(
        name,
        config,
        dataset,
        run_forecasts,
        lambda runs, predictor: score_forecasts(runs, lead_s, predictor.commit_threshold, details=False),
        progress,
        store,
    )

    results = {
        "benchmark": "anticipation",
        "predictor": name,
        "privileged": bool(getattr(predictor, "privileged", False)),
        "config": predictor.config(),
        "options": dict(sorted(config.items())),
        "protocol": protocol,
        "lead_s": float(lead_s),
        "commit_threshold": predictor.commit_threshold,
        "horizons_s": list(NEED_HORIZONS_S),
        "dataset": dataset_record(dataset),
        **provenance(),
        "overall": score_forecasts(all_runs, lead_s, predictor.commit_threshold),
        "folds": fold_results,
        "conventions": _conventions(lead_s, predictor.commit_threshold),
    }
    return results, all_runs


def _conventions(lead_s: float, commit_threshold: float) -> dict:
    """``results.json``'s ``conventions``: how each figure is computed."""
    return {
        "target": "y = [seconds to the next need of the object <= h]; frames whose remaining "
        "episode is shorter than h and show no need are censored (left out for h)",
        "ap": "step-wise average precision (scikit-learn's), pooled over the test episodes' "
        "evaluated frames; mean over the objects with a positive frame",
        "brier": "mean squared error of need_within(o, h) against y",
        "need_lead_time": f"per need event (a need after a period without it; none at frame 0): "
        f"how long need_within(o, {lead_s:g} s) stayed >= the commit threshold "
        f"({commit_threshold}) before the need; 0 = missed",
        "long_term": "Abu Farha et al. 2018: observe the first 20/30% of each episode, roll out the "
        "next 10/20/30/50%; mean over classes of the frame accuracy (percent), counts pooled over "
        "the test episodes; null for a predictor that cannot roll out",
    }


def markdown_row(results: dict) -> str:
    o = results["overall"]
    name = result_name(results) + (" (privileged upper bound)" if results.get("privileged") else "")
    aps = " / ".join(
        "-"
        if o["mean_over_objects"][f"{h:g}s"]["ap"] is None
        else f"{o['mean_over_objects'][f'{h:g}s']['ap']:.2f}"
        for h in results["horizons_s"]
    )
    head = o["mean_over_objects"][f"{HEADLINE_HORIZON_S:g}s"]
    brier = "-" if head["brier"] is None else f"{head['brier']:.3f}"
    lead = o["need_lead_time"]
    long_term = "-"
    if o.get("long_term"):
        long_term = " ; ".join(
            " / ".join(f"{v:.1f}" for v in row.values()) for row in o["long_term"].values()
        )
    return (
        f"| {name} | {aps} | {brier} | {lead['median_s']:.1f} / {lead['mean_s']:.1f} "
        f"| {100 * lead['miss_rate']:.0f}% | {lead['boundaries']} | {long_term} |"
    )


def markdown_header(horizons_s=NEED_HORIZONS_S) -> str:
    hs = "/".join(f"{h:g}" for h in horizons_s)
    return (
        f"| predictor | need AP at {hs} s (mean over objects) | Brier at {HEADLINE_HORIZON_S:g} s "
        "| need lead median / mean (s) | missed | need events "
        "| long-term MoC accuracy (%), observe 20% ; 30%: predict 10 / 20 / 30 / 50% |\n|---|---|---|---|---|---|---|"
    )


def write_results(results: dict, runs: list[ForecastRun], out: str | Path, figures: bool = True) -> Path:
    """Write results.json, results.md and (optionally) the figures into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "results.json", json.dumps(results, indent=1))
    write_atomic(
        out / "results.md", markdown_header(results["horizons_s"]) + "\n" + markdown_row(results) + "\n"
    )
    if figures:
        from hoi_assist_env.viz.need_figures import anticipation_figures

        anticipation_figures([results], out)
    return out


def rank_correlation(x: Sequence[float], y: Sequence[float]) -> float:
    """Spearman's rank correlation of ``x`` and ``y`` (ties take their mean rank; NaN for fewer
    than two pairs or a constant side)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.shape != y.shape or x.ndim != 1:
        raise ValueError(f"need two equally long sequences, got shapes {x.shape} and {y.shape}")

    def ranks(v: np.ndarray) -> np.ndarray:
        order = np.argsort(v, kind="stable")
        r = np.empty(v.size)
        r[order] = np.arange(v.size, dtype=float)
        for value in np.unique(v):  # ties: their mean rank
            r[v == value] = r[v == value].mean()
        return r

    if x.size < 2 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return float("nan")
    return float(np.corrcoef(ranks(x), ranks(y))[0, 1])


def recorded_scenario(dataset: dict) -> str:
    """The scenario a results file's ``dataset`` entry was recorded in: datasets from before the
    ``scenario`` field existed are all ``v0`` recordings."""
    return dataset.get("scenario") or "v0"


def same_setting(anticipation: dict, assist: dict) -> bool:
    """Whether an anticipation result's dataset was recorded in a closed-loop run's setting: the
    same scenario and activity set (``dataset`` of the one, ``env`` of the other)."""
    dataset, env = anticipation.get("dataset") or {}, assist.get("env") or {}
    return (recorded_scenario(dataset), dataset.get("activity_set")) == (
        env.get("scenario"),
        env.get("activity_set"),
    )


def closed_loop_row(anticipation: dict, assist: dict) -> str | None:
    """The row of the closed-loop run ``assist`` that ran the predictor of the anticipation result
    ``anticipation`` with the same options: the row named after the predictor, or a labelled row
    ``NAME-LABEL`` of it (``config`` equal to the result's ``options``); None when there is none."""
    options = anticipation.get("options") or {}
    for name, row in assist.get("rows", {}).items():
        if row.get("kind", "predictor") != "predictor":
            continue
        if (labelled_base(name) or name) == anticipation["predictor"] and (
            row.get("config") or {}
        ) == options:
            return name
    return None


def rank_agreement(anticipation: Sequence[dict], assist: dict) -> dict | None:
    """How the offline benchmark ranks the predictors against the closed loop: Spearman's
    correlation between each predictor's need AP at :data:`HEADLINE_HORIZON_S` and minus its mean
    human wait, over the predictors both results hold, counting only anticipation results recorded
    in the closed loop's scenario and activity set (:func:`same_setting`) whose predictor ran there
    with the same options (:func:`closed_loop_row`: a ``gwr`` result with another need read-out
    is not the closed loop's ``gwr``, but may be its ``gwr-next_links``). None for fewer than two.

    Returns ``{"predictors": [...], "ap": [...], "wait_s": [...], "spearman": float}`` in the
    order of ``anticipation``, each named by its closed-loop row; two results for one row are
    refused."""
    rows = assist.get("rows", {})
    key = f"{HEADLINE_HORIZON_S:g}s"
    matched = [
        (closed_loop_row(r, assist), r["overall"]["mean_over_objects"][key]["ap"])
        for r in anticipation
        if same_setting(r, assist)
    ]
    pairs = [
        (row, ap, rows[row]["summary"]["human_wait_s"]["mean"])
        for row, ap in matched
        if row is not None and ap is not None
    ]
    names = [name for name, _, _ in pairs]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(
            f"more than one anticipation result for {twice} in the setting of the closed loop "
            f"({assist.get('env', {}).get('activity_set')}): give one per closed-loop row"
        )
    if len(pairs) < 2:
        return None
    names, ap, wait = zip(*pairs)
    return {
        "predictors": list(names),
        "ap": list(ap),
        "wait_s": list(wait),
        "spearman": rank_correlation(ap, [-w for w in wait]),
    }
