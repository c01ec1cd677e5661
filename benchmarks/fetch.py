"""Fetch-and-deliver benchmark: N seeded trials, success rate, time per fetch, failures, recoveries.

Usage: python benchmarks/fetch.py [--trials 50] [--seed 0] [--perception camera|oracle] [--ik-rate-hz 30]
       [--out DIR]

Same as ``hoi-assist benchmark fetch``; writes DIR/results.json (default results/fetch) and
prints the summary. Printed, never asserted.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _machine import machine_description  # noqa: E402

import hoi_assist_env.viz.gl  # noqa: E402, F401  (EGL before mujoco)
from hoi_assist_env.evaluation.fetch import benchmark_fetch, format_summary, write_results  # noqa: E402
from hoi_assist_env.perception.modes import PERCEPTION_MODES  # noqa: E402
from hoi_assist_env.timing import steps_per_update  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--perception", default="camera", choices=PERCEPTION_MODES)
    parser.add_argument(
        "--ik-rate-hz", type=float, default=30.0, help="the controller's IK rate: 30, 15, 10, ..."
    )
    parser.add_argument("--out", default="results/fetch")
    args = parser.parse_args()
    try:
        steps_per_update(args.ik_rate_hz, "--ik-rate-hz")
    except ValueError as err:
        parser.error(str(err))
    print(machine_description())
    results = benchmark_fetch(args.trials, args.seed, args.perception, ik_rate_hz=args.ik_rate_hz)
    out = write_results(results, args.out)
    print(format_summary(results))
    print(f"wrote {out.resolve()}/results.json")


if __name__ == "__main__":
    main()
