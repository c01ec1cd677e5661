"""End-to-end assistance figures over episodes, as ``design/metrics.md`` defines them.

Input: one dict per episode (``EpisodeScores.as_dict()``). Output: per-figure summaries with
95% bootstrap intervals of the mean over episodes (percentile method, seeded), and the same
figures per subject. Pooled lists (delivery margins, fetch times) are bootstrapped over their
pooled values.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def bootstrap_interval(x: np.ndarray, n_boot: int, seed: int) -> tuple[float, float]:
    """95% percentile bootstrap interval of the mean of ``x`` (N,): ``n_boot`` resamples, seeded."""
    rng = np.random.default_rng(seed)
    boots = x[rng.integers(0, x.size, size=(n_boot, x.size))].mean(axis=1)
    lo, hi = np.percentile(boots, [2.5, 97.5])
    return float(lo), float(hi)


def mean_interval(values: Sequence[float], n_boot: int = 1000, seed: int = 0) -> dict:
    """Mean, median, std and the 95% bootstrap interval of the mean; NaNs when empty."""
    x = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if x.size == 0:
        return {"n": 0, "mean": math.nan, "median": math.nan, "std": math.nan, "ci95": [math.nan, math.nan]}
    lo, hi = bootstrap_interval(x, n_boot, seed)
    return {
        "n": int(x.size),
        "mean": float(x.mean()),
        "median": float(np.median(x)),
        "std": float(x.std(ddof=1)) if x.size > 1 else 0.0,
        "ci95": [float(lo), float(hi)],
    }


def _sum_dicts(dicts: Sequence[dict]) -> dict[str, int]:
    out: dict[str, int] = {}
    for d in dicts:
        for k, v in d.items():
            out[k] = out.get(k, 0) + int(v)
    return dict(sorted(out.items()))


def summarise_assistance(episodes: Sequence[dict], n_boot: int = 1000, seed: int = 0) -> dict:
    """The assistance table's figures for a list of episode score dicts."""
    if not episodes:
        raise ValueError("no episodes to summarise")
    deliveries = sum(e["deliveries"] for e in episodes)
    failed = sum(e["failed_fetches"] for e in episodes)
    clearances = [e["min_clearance_m"] for e in episodes if e["min_clearance_m"] is not None]
    return {
        "episodes": len(episodes),
        "human_wait_s": mean_interval([e["human_wait_s"] for e in episodes], n_boot, seed),
        "delivery_margin_s": mean_interval(
            [m for e in episodes for m in e["delivery_margins_s"]], n_boot, seed
        ),
        "wrong_fetches": {
            "total": int(sum(e["wrong_fetches"] for e in episodes)),
            "per_episode": mean_interval([e["wrong_fetches"] for e in episodes], n_boot, seed),
        },
        "fetch_success_rate": deliveries / (deliveries + failed) if deliveries + failed else math.nan,
        "deliveries": int(deliveries),
        "failed_fetches": int(failed),
        "failure_causes": _sum_dicts([e["failure_causes"] for e in episodes]),
        "time_per_fetch_s": mean_interval([t for e in episodes for t in e["fetch_times_s"]], n_boot, seed),
        "drops": int(sum(e["drops"] for e in episodes)),
        "recoveries": _sum_dicts([e["recoveries"] for e in episodes]),
        "human_asks": int(sum(e["human_asks"] for e in episodes)),
        "human_contacts": int(sum(e["human_contacts"] for e in episodes)),
        "human_contact_peak_n": float(max(e["human_contact_peak_n"] for e in episodes)),
        "min_clearance_m": float(min(clearances)) if clearances else math.nan,
        "truncated": int(sum(bool(e["truncated"]) for e in episodes)),
    }


def summarise_by_subject(episodes: Sequence[dict], n_boot: int = 1000, seed: int = 0) -> dict[str, dict]:
    """:func:`summarise_assistance` per subject id (keys are the ids as strings)."""
    subjects = sorted({int(e["subject_id"]) for e in episodes})
    return {
        str(s): summarise_assistance([e for e in episodes if int(e["subject_id"]) == s], n_boot, seed)
        for s in subjects
    }


def paired_difference(a: Sequence[float], b: Sequence[float], n_boot: int = 10_000, seed: int = 0) -> dict:
    """The paired comparison of ``design/metrics.md``: mean over episodes of ``a - b``.

    ``a`` and ``b`` are one figure (e.g. the human wait) of the same episodes, in the same
    order. Returns ``n``, ``mean``, its 95% percentile bootstrap interval ``ci95`` over
    episodes (``n_boot`` resamples, seeded) and ``separates`` (the interval excludes 0).
    """
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.shape != y.shape or x.ndim != 1:
        raise ValueError(f"paired figures must be two equally long lists, got {x.shape} and {y.shape}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("paired figures must be finite")
    if x.size == 0:
        return {"n": 0, "mean": math.nan, "ci95": [math.nan, math.nan], "separates": False}
    d = x - y
    lo, hi = bootstrap_interval(d, n_boot, seed)
    return {
        "n": int(d.size),
        "mean": float(d.mean()),
        "ci95": [float(lo), float(hi)],
        "separates": bool(lo > 0 or hi < 0),
    }
