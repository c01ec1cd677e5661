"""Matplotlib figures of the prediction benchmark (PNG, headless Agg backend).

- ``confusion_classified.png`` / ``confusion_predicted_500ms.png``: row-normalised confusion
  matrices of the classified and the predicted (500 ms) labels (the first paper's Figs. 5-6);
- ``per_class_prf.png``: per-class precision, recall and F1 (its Fig. 4);
- ``lead_time_hist.png``: lead times over boundaries;
- ``timelines.png``: true vs predicted tuples for one episode per subject (the second paper's
  Figs. 6-7);

and of the assistance benchmark (:func:`assistance_figures`) and of motion generation
(:func:`generation_figure`).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hoi_assist_env.timing import FPS
from hoi_assist_env.vocabulary import LABELS, label_name  # noqa: E402


def _present(results: dict) -> list[int]:
    names = set(results["overall"]["per_class"])
    return [i for i in range(len(LABELS)) if label_name(i) in names]


def _confusion(matrix: np.ndarray, labels: list[int], title: str, path: Path) -> None:
    m = np.asarray(matrix)[np.ix_(labels, labels)]
    fig, ax = plt.subplots(figsize=(1.0 + 0.42 * len(labels), 0.8 + 0.42 * len(labels)))
    im = ax.imshow(m, vmin=0, vmax=1, cmap="Blues")
    names = [label_name(i) for i in labels]
    ax.set_xticks(range(len(labels)), names, rotation=60, ha="right", fontsize=8)
    ax.set_yticks(range(len(labels)), names, fontsize=8)
    for i in range(len(labels)):
        for j in range(len(labels)):
            if m[i, j] >= 0.05:
                ax.text(
                    j,
                    i,
                    f"{m[i, j]:.2f}",
                    ha="center",
                    va="center",
                    fontsize=6,
                    color="white" if m[i, j] > 0.5 else "black",
                )
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.set_title(title)
    fig.colorbar(im, ax=ax, fraction=0.04)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def prediction_figures(results: dict, runs, out: Path) -> list[Path]:
    """Write the figures into ``out``; returns their paths."""
    out = Path(out)
    labels = _present(results)
    name = results["predictor"]
    paths = [out / "confusion_classified.png", out / "confusion_predicted_500ms.png"]
    _confusion(results["overall"]["confusion_classified"], labels, f"{name}: classified (current)", paths[0])
    _confusion(
        results["overall"]["confusion_predicted_500ms"], labels, f"{name}: predicted at 500 ms", paths[1]
    )
    paths += [out / "per_class_prf.png", out / "lead_time_hist.png", out / "timelines.png"]
    _per_class_bars(results, labels, name, paths[2])
    _lead_time_histogram(results, name, paths[3])
    _timelines(runs, paths[4])
    return paths


def _per_class_bars(results: dict, labels: list[int], name: str, path: Path) -> None:
    """Precision, recall and F1 per present label, classified and predicted 500 ms ahead."""
    per_class = results["overall"]["per_class"]
    fig, axes = plt.subplots(2, 1, figsize=(max(6, 0.5 * len(labels)), 6), sharex=True)
    x = np.arange(len(labels))
    for ax, kind, title in zip(axes, ("classified", "predicted_500ms"), ("classified", "predicted (500 ms)")):
        for k, (metric, colour) in enumerate(
            (("precision", "#4c72b0"), ("recall", "#dd8452"), ("f1", "#55a868"))
        ):
            values = [per_class[label_name(i)][kind][metric] for i in labels]
            ax.bar(x + (k - 1) * 0.27, values, 0.27, label=metric, color=colour)
        ax.set_ylim(0, 1)
        ax.set_title(f"{name}: {title}")
        ax.legend(fontsize=7, ncol=3)
    axes[1].set_xticks(x, [label_name(i) for i in labels], rotation=60, ha="right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _lead_time_histogram(results: dict, name: str, path: Path) -> None:
    """The lead times of the predicted boundaries (0 = missed)."""
    leads = np.asarray(results["overall"]["lead_time"]["values_s"])
    fig, ax = plt.subplots(figsize=(5, 3))
    ax.hist(leads, bins=np.arange(0, max(leads.max() if leads.size else 1, 1) + 0.25, 0.25), color="#4c72b0")
    ax.set_xlabel("lead time (s); 0 = missed")
    ax.set_ylabel("boundaries")
    ax.set_title(f"{name}: median {results['overall']['lead_time']['median_s']:.2f} s")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _timelines(runs, path: Path) -> None:
    """True, recognised, true next and predicted next labels over time, one episode per subject."""
    first = {}
    for r in runs:
        first.setdefault(r.subject, r)
    chosen = [first[s] for s in sorted(first)]
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    palette = list(plt.get_cmap("tab20").colors) + list(plt.get_cmap("tab10").colors)
    cmap = ListedColormap(palette[: len(LABELS)])
    fig, axes = plt.subplots(len(chosen), 1, figsize=(10, 1.6 + 1.1 * len(chosen)), squeeze=False)
    from hoi_assist_env.metrics import next_segment_labels

    for ax, r in zip(axes[:, 0], chosen):
        rows = [r.labels, r.current, next_segment_labels(r.labels), r.next]
        image = np.stack([np.where(row < 0, np.nan, row) for row in rows]).astype(float)
        ax.imshow(
            image,
            aspect="auto",
            interpolation="nearest",
            cmap=cmap,
            vmin=0,
            vmax=len(LABELS) - 1,
            extent=(0, r.labels.size / FPS, 3.5, -0.5),
        )
        ax.set_yticks(range(4), ["true", "recognised", "true next", "predicted next"], fontsize=7)
        ax.set_title(f"subject {r.subject}, episode {r.index}", fontsize=8)
    axes[-1, 0].set_xlabel("time (s)")
    shown = sorted({int(v) for r in chosen for v in np.concatenate([r.labels, r.current, r.next]) if v >= 0})
    fig.legend(
        handles=[Patch(color=palette[i], label=label_name(i)) for i in shown],
        loc="lower center",
        ncol=4,
        fontsize=7,
        frameon=False,
    )
    fig.tight_layout(rect=(0, 0.06 + 0.012 * len(shown) / 4, 1, 1))
    fig.savefig(path, dpi=100)
    plt.close(fig)


def assistance_figures(results: dict, out: Path) -> list[Path]:
    """Figures of an assistance benchmark run (``results.json`` format 2).

    ``human_wait_by_policy.png``: each row's mean human wait per episode with its 95% interval;
    ``paired_differences.png``: per baseline (and against the oracle when it ran), each row's mean
    paired difference of the wait with its 95% paired interval (left of 0: the row waits less).
    """
    from hoi_assist_env.evaluation.assist_results import compared_rows, row_label

    out = Path(out)
    names = [n for n in results["row_names"] if results["rows"][n]["summary"] is not None]
    paths = []
    means = np.array([results["rows"][n]["summary"]["human_wait_s"]["mean"] for n in names])
    cis = np.array([results["rows"][n]["summary"]["human_wait_s"]["ci95"] for n in names]).reshape(-1, 2)
    fig, ax = plt.subplots(figsize=(6, 0.45 * len(names) + 1.2))
    y = np.arange(len(names))[::-1]
    ax.barh(
        y, means, xerr=np.abs(np.vstack([means - cis[:, 0], cis[:, 1] - means])), capsize=3, color="#4c72b0"
    )
    ax.set_yticks(y, [row_label(n) for n in names], fontsize=8)
    ax.set_xlabel("human wait per episode (s), mean and 95% interval")
    ax.set_title(f"{results['env_id']} ({results['env']['activity_set']}), {results['episodes']} episodes")
    fig.tight_layout()
    paths.append(out / "human_wait_by_policy.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)

    bases = [b for b in compared_rows(results) if b in results["rows"]]
    fig, axes = plt.subplots(1, len(bases), figsize=(3.2 * len(bases), 0.45 * len(names) + 1.2), sharey=True)
    for ax, base in zip(np.atleast_1d(axes), bases):
        for k, name in zip(y, names):
            p = results["paired"].get(name, {}).get(base)
            if not p or not p["n"]:
                continue
            lo, hi = p["ci95"]
            colour = "#c44e52" if p["separates"] else "#8c8c8c"
            ax.errorbar(
                p["mean"], k, xerr=[[p["mean"] - lo], [hi - p["mean"]]], fmt="o", color=colour, capsize=3
            )
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set_title(f"wait minus {base}'s (s)", fontsize=9)
    np.atleast_1d(axes)[0].set_yticks(y, [row_label(n) for n in names], fontsize=8)
    fig.tight_layout()
    paths.append(out / "paired_differences.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)
    return paths


def generation_figure(activities: list[dict], path: Path) -> Path:
    """Motion generation (``benchmark generation``): left, the mean joint error (mm) against the
    time since the observed segment ended, over the activities still running at that time, for
    the chain and for the last observed pose held; right, each activity's DTW distance, chain
    against hold (below the diagonal: the chain follows the recording more closely)."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.8))
    for key, colour, name in (("chain", "#4c72b0", "GWR_a chain"), ("hold", "#8c8c8c", "last pose held")):
        curves = [np.asarray((a if key == "chain" else a["hold"])["error_curve_m"]) for a in activities]
        length = max((len(c) for c in curves), default=0)
        if not length:
            continue
        table = np.full((len(curves), length), np.nan)
        for i, c in enumerate(curves):
            table[i, : len(c)] = c
        running = np.sum(np.isfinite(table), axis=0)
        keep = running >= max(3, 0.1 * len(curves))  # where enough activities remain
        t = np.arange(length) / FPS
        left.plot(t[keep], 1e3 * np.nanmean(table[:, keep], axis=0), color=colour, label=name)
    left.set_xlabel("time after the observed segment (s)")
    left.set_ylabel("mean joint error (mm)")
    left.legend(fontsize=8)
    left.set_title(f"{len(activities)} test activities", fontsize=9)
    chain = np.array([1e3 * a["dtw_m"] for a in activities])
    hold = np.array([1e3 * a["hold"]["dtw_m"] for a in activities])
    right.scatter(hold, chain, s=10, color="#4c72b0")
    top = float(max(chain.max(initial=1.0), hold.max(initial=1.0)))
    right.plot([0, top], [0, top], color="k", lw=0.8)
    right.set_xlabel("DTW, last pose held (mm)")
    right.set_ylabel("DTW, GWR_a chain (mm)")
    right.set_title(f"chain closer in {int(np.sum(chain < hold))} of {len(activities)}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def generation_example(activity: dict, path: Path) -> Path:
    """The first paper's Fig. 7, beside the recording: one activity's recorded (top) and generated
    (bottom) poses, front view (x right, y up, torso frame), at its ``snapshots`` times after the
    observed segment."""
    from hoi_assist_env.viz.skeleton import BONES

    snap = activity["snapshots"]
    rows = (
        ("recorded", np.asarray(snap["recorded"]), "#8c8c8c"),
        ("generated", np.asarray(snap["generated"]), "#4c72b0"),
    )
    every = np.concatenate([r[1].reshape(-1, 3) for r in rows])
    every = every[np.all(np.isfinite(every), axis=1)]
    lo, hi = every.min(axis=0) - 0.05, every.max(axis=0) + 0.05
    cols = len(snap["time_s"])
    fig, axes = plt.subplots(2, cols, figsize=(1.6 * cols, 4.2), squeeze=False)
    for r, (name, poses, colour) in enumerate(rows):
        for c, (pose, t) in enumerate(zip(poses, snap["time_s"])):
            ax = axes[r, c]
            for a, b in BONES:
                ax.plot([pose[a, 0], pose[b, 0]], [pose[a, 1], pose[b, 1]], "-o", color=colour, markersize=2)
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"{name}, +{t:.1f} s", fontsize=7)
    planned = " -> ".join(label_name(v) for v in activity["recorded_labels"])
    fig.suptitle(
        f"observed {label_name(activity['observed_label'])} ({activity['observed_s']:.1f} s), then {planned}; "
        f"DTW {1e3 * activity['dtw_m']:.0f} mm (held pose {1e3 * activity['hold']['dtw_m']:.0f} mm)",
        fontsize=8,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)
