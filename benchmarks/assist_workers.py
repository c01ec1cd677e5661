"""Assistance-benchmark episodes per hour with 1 and with N worker processes (the same episodes).

Usage: python benchmarks/assist_workers.py [--episodes 6] [--workers 2] [--scenario v1] [--seed 0] [--out DIR]

Runs the rows ``oracle`` and ``fetch_all`` (no training needed) on the benchmark's first
``--episodes`` episodes, first in this process, then in a ``--workers`` spawn pool, with the
physical controller and camera perception, and prints the wall time, episodes per hour, the
speed-up and whether both gave the same scores. Target: >= 1.7x with 2 workers on 2
cores. Printed, never asserted.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _record import SpeedRecord, add_out_argument  # noqa: E402

from hoi_assist_env.envs.config import AssistConfig  # noqa: E402
from hoi_assist_env.evaluation.assistance import prepare_rows  # noqa: E402
from hoi_assist_env.evaluation.run_store import episode_tasks  # noqa: E402
from hoi_assist_env.evaluation.runner import run_tasks  # noqa: E402

ROWS = ("oracle", "fetch_all")


def timed_run(rows, tasks, config, workers: int) -> tuple[float, dict]:
    """Wall seconds of the tasks and their scores (wall-clock fields dropped), by (row, index)."""
    scores = {}

    def keep(outcome: dict) -> None:
        if outcome["error"] is not None:
            raise RuntimeError(f"{outcome['task']}: {outcome['error']}")
        s = {k: v for k, v in outcome["result"]["scores"].items() if k != "wall_s"}
        scores[(outcome["task"].row, outcome["task"].index)] = s

    start = time.perf_counter()
    run_tasks(rows, tasks, config, keep, workers=workers, progress=False)
    return time.perf_counter() - start, scores


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=6)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--scenario", default="v1", choices=("v0", "v1"))
    parser.add_argument("--seed", type=int, default=0)
    add_out_argument(parser)
    args = parser.parse_args()
    config = AssistConfig(scenario=args.scenario)
    rows = prepare_rows(ROWS, config, progress=False)
    tasks = episode_tasks(ROWS, args.episodes, args.seed)
    record = SpeedRecord()
    what = f"{len(tasks)} episodes ({', '.join(ROWS)} x {args.episodes}, HOIAssist-{args.scenario}, camera perception)"
    one_s, one = timed_run(rows, tasks, config, 1)
    many_s, many = timed_run(rows, tasks, config, args.workers)
    simulated = sum(s["duration_s"] for s in one.values())
    record.figure(
        f"assistance-benchmark episodes per hour, 1 process vs {args.workers} spawn workers: {what}",
        ", ".join(
            f"{label} {3600 * len(tasks) / wall:.0f} episodes/h ({simulated / wall:.1f}x real time)"
            for label, wall in (("1 process", one_s), (f"{args.workers} workers", many_s))
        )
        + f": {one_s / many_s:.2f}x (target >= 1.7x: {'met' if one_s / many_s >= 1.7 else 'not met'}); "
        f"the same scores both ways: {'yes' if one == many else 'NO'}",
    )
    record.write(args.out)


if __name__ == "__main__":
    main()
