"""Dataset generation speed (multiple of real time, one core, no rendering) and size on disk.

Usage: python benchmarks/dataset_speed.py [--episodes-per-subject 2] [--activities daily|lab] [--out DIR]

Generates a 6-subject dataset into a temporary directory, prints the real-time factor, the
megabytes per hour of recorded 30 Hz episodes, and the per-class segment statistics.
Printed, never asserted.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _record import SpeedRecord, add_out_argument  # noqa: E402

from hoi_assist_env.data import generate_dataset, load_dataset  # noqa: E402
from hoi_assist_env.data.stats import format_statistics, segment_statistics  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes-per-subject", type=int, default=2)
    parser.add_argument("--activities", default="daily", choices=("daily", "lab"))
    parser.add_argument("--seed", type=int, default=0)
    add_out_argument(parser)
    args = parser.parse_args()
    record = SpeedRecord()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "dataset"
        start = time.perf_counter()
        cpu0 = os.times()
        generate_dataset(
            out, 6, args.episodes_per_subject, args.seed, "default", args.activities, progress=False
        )
        wall = time.perf_counter() - start
        cpu = sum(os.times()[:2]) - sum(cpu0[:2])
        dataset = load_dataset(out)
        seconds = sum(e.duration_s for e in dataset.episodes)
        size = sum(f.stat().st_size for f in (out / "episodes").glob("*.npz"))
        what = f"`{args.activities}` dataset, 6 subjects x {args.episodes_per_subject} episodes, seed {args.seed}"
        record.figure(what, f"{len(dataset.episodes)} episodes, {seconds / 60:.1f} min of 30 Hz frames")
        record.figure(
            f"generation of the {args.activities} dataset, no rendering, one process",
            f"{seconds / wall:.1f}x real time (wall {wall:.1f} s, CPU {cpu:.1f} s: {seconds / cpu:.1f}x per core)",
        )
        record.figure(
            f"size on disk of the {args.activities} dataset (compressed .npz, no video)",
            f"{size / 1e6:.2f} MB, {size / 1e6 / (seconds / 3600):.1f} MB per hour of episodes",
        )
        record.table(
            f"segment durations of the {what}", format_statistics(segment_statistics(dataset.episodes))
        )
    record.write(args.out)


if __name__ == "__main__":
    main()
