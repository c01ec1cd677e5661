"""Matplotlib figures of the anticipation benchmark (PNG, headless Agg backend).

- ``need_ap_vs_horizon.png``: the need forecast's average precision (mean over objects)
  against the horizon, one line per predictor;
- ``need_lead_hist.png``: need lead times over need events, one histogram per predictor.

``benchmark anticipation`` draws one predictor; ``benchmark compare --figures DIR`` draws every
anticipation result it is given in the same two figures.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def _label(results: dict) -> str:
    from hoi_assist_env.evaluation.provenance import result_name

    return result_name(results) + (" (privileged)" if results.get("privileged") else "")


def anticipation_figures(runs: list[dict], out: str | Path) -> list[Path]:
    """Write the two figures for the anticipation ``results.json`` dicts ``runs`` into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "need_ap_vs_horizon.png", out / "need_lead_hist.png"]

    fig, ax = plt.subplots(figsize=(5.5, 3.5))
    for r in runs:
        horizons = r["horizons_s"]
        ap = [r["overall"]["mean_over_objects"][f"{h:g}s"]["ap"] for h in horizons]
        ax.plot(horizons, [np.nan if v is None else v for v in ap], marker="o", label=_label(r))
    ax.set_xscale("log")
    if runs:
        ax.set_xticks(runs[0]["horizons_s"], [f"{h:g}" for h in runs[0]["horizons_s"]])
    ax.set_xlabel("horizon h (s)")
    ax.set_ylabel("AP of 'needed within h' (mean over objects)")
    ax.set_ylim(0, 1.02)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(paths[0], dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5.5, 3.5))
    values = [np.asarray(r["overall"]["need_lead_time"].get("values_s", []), dtype=float) for r in runs]
    top = max([float(v.max()) for v in values if v.size] + [1.0])
    bins = np.linspace(0.0, top, 25)
    for r, v in zip(runs, values):
        ax.hist(v, bins=bins, histtype="step", linewidth=1.5, label=f"{_label(r)} (n={v.size})")
    if runs:
        ax.axvline(runs[0]["lead_s"], color="grey", linestyle=":", label=f"lead_s = {runs[0]['lead_s']:g} s")
    ax.set_xlabel("need lead time (s); 0 = missed")
    ax.set_ylabel("need events")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(paths[1], dpi=110)
    plt.close(fig)
    return paths
