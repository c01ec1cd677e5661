"""The options of ``hoi-assist benchmark ...`` and ``hoi-assist scenarios``: one parser per
subcommand, each dispatching to its handler in :mod:`hoi_assist_env.cli_benchmarks`."""

from __future__ import annotations

from hoi_assist_env.cli_benchmarks import (
    cmd_benchmark_anticipation,
    cmd_benchmark_assist,
    cmd_benchmark_compare,
    cmd_benchmark_fetch,
    cmd_benchmark_generation,
    cmd_benchmark_prediction,
    cmd_benchmark_report,
    cmd_scenarios,
)
from hoi_assist_env.perception.modes import PERCEPTION_MODES

RESUME_FOLDS_HELP = (
    "complete an interrupted run in --out: only the folds it did not finish run (the same "
    "predictor, options, dataset, protocol and settings; refused otherwise)"
)


def add_benchmark_parsers(sub) -> None:
    """Add ``benchmark {prediction,anticipation,generation,assist,fetch,compare,report}`` and
    ``scenarios`` to ``sub``."""
    bench = sub.add_parser(
        "benchmark", help="score predictors: `benchmark prediction`, `benchmark assist`, `benchmark compare`"
    )
    bench_sub = bench.add_subparsers(dest="benchmark", required=True)
    _add_prediction(bench_sub)
    _add_assist(bench_sub)
    _add_anticipation(bench_sub)
    _add_generation(bench_sub)
    _add_fetch(bench_sub)
    _add_compare(bench_sub)
    _add_report(bench_sub)
    _add_scenarios_command(sub)


def _add_prediction(bench_sub) -> None:
    """``benchmark prediction``'s options."""
    p = bench_sub.add_parser("prediction", help="train and evaluate a predictor fold by fold on a dataset")
    p.add_argument(
        "--predictor",
        required=True,
        help="a registered predictor name (oracle, reactive, markov, random, ...)",
    )
    p.add_argument("--config", help="JSON file of predictor options")
    p.add_argument("--data", required=True, help="dataset directory written by `hoi-assist dataset`")
    p.add_argument("--protocol", default="loso", choices=("loso",), help="leave-one-subject-out (default)")
    p.add_argument("--out", required=True, help="results directory (finished folds kept in OUT/folds)")
    p.add_argument(
        "--seeds",
        type=int,
        nargs="+",
        metavar="S",
        help="train with each of these seeds (two or more; a predictor with a seed option): each run "
        "in OUT/seed_S, OUT/results.json their mean and standard deviation",
    )
    p.add_argument("--resume", action="store_true", help=RESUME_FOLDS_HELP)
    p.add_argument("--no-figures", action="store_true", help="skip the matplotlib figures")
    p.set_defaults(func=cmd_benchmark_prediction)


def _add_assist(bench_sub) -> None:
    """``benchmark assist``'s options."""
    p = bench_sub.add_parser(
        "assist",
        help="end-to-end assistance episodes in HOIAssist-v1 (or v0): every row on the same seeds, paired",
    )
    p.add_argument(
        "--predictor",
        action="append",
        help="a registered predictor (repeat for several; none and no --policy: every predictor and policy); "
        "reactive, fetch_all and prior always run too",
    )
    p.add_argument(
        "--policy",
        action="append",
        help="a policy that is not a predictor: fetch_all, or ppo (a trained agent: with --checkpoint "
        "DIR written by benchmarks/train_ppo.py); repeatable",
    )
    p.add_argument(
        "--checkpoint",
        action="append",
        help="NAME=FILE (or FILE with one --predictor): a predictor checkpoint; a learner without one "
        "is fitted on the fly",
    )
    p.add_argument(
        "--config", help="JSON file of predictor options (several rows: a map from row names to options)"
    )
    p.add_argument(
        "--train-episodes",
        type=int,
        help="without --checkpoint: generated training episodes per subject for the learners "
        "(default 1 in scenario v0, 3 in v1)",
    )
    p.add_argument("--episodes", type=int, help="episodes (subjects cycle 1..6; default 60)")
    p.add_argument("--seed", type=int, help="first episode seed (episode i uses seed + i; default 0)")
    p.add_argument("--scenario", help="v1 (default: HOIAssist-v1) or v0 (HOIAssist-v0)")
    p.add_argument("--activities", choices=("daily", "lab"), help="activity set (default daily)")
    p.add_argument(
        "--out", required=True, help="results directory (new or empty; with --resume: the run to complete)"
    )
    p.add_argument("--perception", choices=PERCEPTION_MODES, help="controller perception (default camera)")
    p.add_argument("--noise", choices=("default", "clean"), help="perception noise (default: default)")
    p.add_argument(
        "--max-seconds", type=float, help="episode time limit, simulated s (default: the scenario's)"
    )
    p.add_argument("--workers", type=int, help="episodes in N processes (spawn; default 1)")
    p.add_argument(
        "--ray", metavar="ADDRESS", help="run the episodes as Ray tasks on a cluster: auto or HOST:PORT"
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="complete an interrupted run in --out (its episodes and environment are kept); with "
        "--predictor/--policy, add those rows to it, on the same episodes (paired)",
    )
    p.add_argument("--rerun", help="also write a rerun recording (.rrd) of all episodes (one process)")
    p.add_argument("--no-figures", action="store_true", help="skip the matplotlib figures")
    p.set_defaults(func=cmd_benchmark_assist)


def _add_anticipation(bench_sub) -> None:
    """``benchmark anticipation``'s options."""
    p = bench_sub.add_parser(
        "anticipation",
        help="score a predictor's need forecast offline, fold by fold (AP and Brier per horizon, need lead time)",
    )
    p.add_argument("--predictor", required=True, help="a registered predictor that forecasts needs")
    p.add_argument("--config", help="JSON file of predictor options")
    p.add_argument(
        "--data", required=True, help="dataset directory (`hoi-assist dataset --scenario v1` for v1 scripts)"
    )
    p.add_argument("--protocol", default="loso", choices=("loso",), help="leave-one-subject-out (default)")
    p.add_argument(
        "--lead-s",
        type=float,
        default=30.0,
        help="look-ahead of the need lead time, s: the expected time per fetch (default 30)",
    )
    p.add_argument("--out", required=True, help="results directory (finished folds kept in OUT/folds)")
    p.add_argument("--resume", action="store_true", help=RESUME_FOLDS_HELP)
    p.add_argument("--no-figures", action="store_true", help="skip the matplotlib figures")
    p.set_defaults(func=cmd_benchmark_anticipation)


def _add_generation(bench_sub) -> None:
    """``benchmark generation``'s options."""
    p = bench_sub.add_parser(
        "generation",
        help="gwr's motion generation fold by fold: fed each test activity's first segment, the chain "
        "continues it; scored against the recording (paper 1, Section IV-B, Fig. 7)",
    )
    p.add_argument("--config", help="JSON file of gwr options")
    p.add_argument("--data", required=True, help="dataset directory")
    p.add_argument("--out", required=True, help="results directory (finished folds kept in OUT/folds)")
    p.add_argument("--resume", action="store_true", help=RESUME_FOLDS_HELP)
    p.set_defaults(func=cmd_benchmark_generation)


def _add_fetch(bench_sub) -> None:
    """``benchmark fetch``'s options."""
    p = bench_sub.add_parser("fetch", help="seeded fetch-and-deliver trials of the robot controller")
    p.add_argument("--trials", type=int, default=50, help="number of trials (default 50)")
    p.add_argument("--seed", type=int, default=0, help="seed of the first trial (trial i uses seed + i)")
    p.add_argument("--perception", default="camera", choices=PERCEPTION_MODES, help="object localisation")
    p.add_argument(
        "--ik-rate-hz",
        type=float,
        default=30.0,
        help="how often the controller solves its IK (Hz): 30 (every control step, the default) or 30 "
        "divided by a whole number (15, 10, ...), the rates held in between",
    )
    p.add_argument("--out", default="results/fetch", help="results directory (results.json)")
    p.set_defaults(func=cmd_benchmark_fetch)


def _add_compare(bench_sub) -> None:
    """``benchmark compare``'s options."""
    p = bench_sub.add_parser("compare", help="merge results directories into one Markdown table")
    p.add_argument("results", nargs="+", help="results directories")
    p.add_argument(
        "--figures", metavar="DIR", help="also draw every anticipation result in one pair of figures in DIR"
    )
    p.add_argument(
        "--details",
        action="store_true",
        help="under each closed-loop table: deliveries before the need, failed fetches by cause, episodes at "
        "the time limit, contacts, and per compared pair the episodes with less and longer waits",
    )
    p.set_defaults(func=cmd_benchmark_compare)


def _add_report(bench_sub) -> None:
    """``benchmark report``'s options."""
    p = bench_sub.add_parser(
        "report",
        help="write the results page (Markdown) from results directories; --readme also rewrites the README's headline table",
    )
    p.add_argument("results", nargs="+", help="results directories (each with a results.json)")
    p.add_argument("--out", required=True, help="the page to write, e.g. docs/results.md")
    p.add_argument(
        "--readme",
        metavar="FILE",
        help="also replace the headline table between the markers in FILE (README.md)",
    )
    p.set_defaults(func=cmd_benchmark_report)


def _add_scenarios_command(sub) -> None:
    """``scenarios``'s options."""
    p = sub.add_parser(
        "scenarios",
        help="scenario statistics: need times against a fetch, routine entropies (no robot, no rendering)",
    )
    p.add_argument("--scenario", default="v1", help="v1 (default) or v0")
    p.add_argument(
        "--activities", default="daily", choices=("daily", "lab"), help="activity set (default daily)"
    )
    p.add_argument("--episodes", type=int, default=60, help="the benchmark's first N episodes (default 60)")
    p.add_argument("--seed", type=int, default=0, help="the benchmark's seed (default 0)")
    p.add_argument(
        "--fetch-time", type=float, default=30.0, help="time per fetch to compare with, s (default 30)"
    )
    p.add_argument("--out", help="also write the statistics as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_scenarios)
