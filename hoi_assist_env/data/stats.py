"""Dataset statistics: segments per class and the duration distribution of each class."""

from __future__ import annotations

import numpy as np

from hoi_assist_env.data.episode import Episode
from hoi_assist_env.timing import FPS
from hoi_assist_env.vocabulary import label_name


def segment_statistics(episodes: list[Episode]) -> list[dict]:
    """Per label: segment count and duration median, 5th and 95th percentile, max (seconds).

    Segments cut by the start or end of an episode are included.
    """
    durations: dict[int, list[float]] = {}
    for ep in episodes:
        for label, start, end in ep.segments():
            durations.setdefault(label, []).append((end - start) / FPS)
    rows = []
    for label in sorted(durations):
        d = np.array(durations[label])
        rows.append(
            {
                "label": label_name(label),
                "segments": int(d.size),
                "median_s": float(np.median(d)),
                "p5_s": float(np.percentile(d, 5)),
                "p95_s": float(np.percentile(d, 95)),
                "max_s": float(d.max()),
            }
        )
    return rows


def format_statistics(rows: list[dict]) -> str:
    """A Markdown table of :func:`segment_statistics`."""
    lines = ["| label | segments | median (s) | 5-95% (s) | max (s) |", "|---|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(
            f"| {r['label']} | {r['segments']} | {r['median_s']:.2f} | {r['p5_s']:.2f}-{r['p95_s']:.2f} | {r['max_s']:.2f} |"
        )
    return "\n".join(lines)
