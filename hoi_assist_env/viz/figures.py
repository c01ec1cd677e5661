"""Matplotlib figures of the prediction benchmark (PNG, headless Agg backend).

- ``confusion_classified.png`` / ``confusion_predicted_500ms.png``: row-normalised confusion
  matrices of the classified and the predicted (500 ms) labels (the first paper's Figs. 5-6);
- ``per_class_prf.png``: per-class precision, recall and F1 (its Fig. 4);
- ``lead_time_hist.png``: lead times over boundaries;
- ``timelines.png``: true vs predicted tuples for one episode per subject (the second paper's
  Figs. 6-7).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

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
    paths.append(out / "per_class_prf.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    leads = np.asarray(results["overall"]["lead_time"]["values_s"])
    fig, ax = plt.subplots(figsize=(5, 3))
    ax.hist(leads, bins=np.arange(0, max(leads.max() if leads.size else 1, 1) + 0.25, 0.25), color="#4c72b0")
    ax.set_xlabel("lead time (s); 0 = missed")
    ax.set_ylabel("boundaries")
    ax.set_title(f"{name}: median {results['overall']['lead_time']['median_s']:.2f} s")
    fig.tight_layout()
    paths.append(out / "lead_time_hist.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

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
            extent=(0, r.labels.size / 30.0, 3.5, -0.5),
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
    paths.append(out / "timelines.png")
    fig.savefig(paths[-1], dpi=100)
    plt.close(fig)
    return paths


def assistance_figures(results: dict, out: Path) -> list[Path]:
    """``human_wait_by_subject.png`` (mean and 95% interval per subject) and
    ``delivery_margins.png`` (histogram; negative = the human waited)."""
    out = Path(out)
    paths = []
    subjects = sorted(results["per_subject"], key=int)
    means = [results["per_subject"][s]["human_wait_s"]["mean"] for s in subjects]
    cis = np.array([results["per_subject"][s]["human_wait_s"]["ci95"] for s in subjects])
    fig, ax = plt.subplots(figsize=(5, 3))
    err = np.abs(np.vstack([np.array(means) - cis[:, 0], cis[:, 1] - np.array(means)]))
    ax.bar([f"S{s}" for s in subjects], means, yerr=err, capsize=3, color="#4c72b0")
    ax.set_ylabel("human wait per episode (s)")
    ax.set_title(f"{results['predictor']}: human wait by subject (95% CI)")
    fig.tight_layout()
    paths.append(out / "human_wait_by_subject.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)

    margins = [m for e in results["per_episode"] for m in e["delivery_margins_s"]]
    fig, ax = plt.subplots(figsize=(5, 3))
    if margins:
        ax.hist(margins, bins=min(30, max(5, len(margins))), color="#55a868")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("delivery margin (s): arrival to first need; < 0 = human waited")
    ax.set_ylabel("deliveries")
    ax.set_title(f"{results['predictor']}: delivery margins")
    fig.tight_layout()
    paths.append(out / "delivery_margins.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)
    return paths
