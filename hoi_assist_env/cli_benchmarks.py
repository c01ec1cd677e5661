"""``hoi-assist benchmark ...`` and ``hoi-assist scenarios``: the benchmark commands and their options.

``hoi_assist_env.cli`` builds the parser and dispatches; this module holds the handlers of the
benchmark subcommands (prediction, anticipation, fetch, assist, compare, report) and of the scenario
statistics, with the option helpers they share; :mod:`hoi_assist_env.cli_benchmark_parsers` declares
their options. Each command checks its options and the files they name inside
:func:`~hoi_assist_env.cli_errors.refusing` before it works: a refusal is one ``error:`` line with
exit status 2, a failure of the work exit status 1 (:mod:`hoi_assist_env.cli_errors`).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from hoi_assist_env.cli_errors import EXIT_FAILED, EXIT_INTERRUPTED, Refused, refusing


def nonneg_seed(seed: int) -> int:
    if seed < 0:
        raise Refused(f"--seed must be a non-negative integer, got {seed}")
    return seed


def _checkpoint_args(values: list[str], predictors: list[str]) -> dict[str, str]:
    """``--checkpoint FILE`` (one row that takes one: a --predictor or ``--policy ppo``) or
    ``--checkpoint NAME=FILE`` (any) -> name: file."""
    out = {}
    for value in values:
        name, sep, file = value.partition("=")
        if not sep:
            if len(predictors) != 1:
                raise Refused(
                    "with several rows that take a checkpoint (or none), name each: --checkpoint NAME=FILE"
                )
            name, file = predictors[0], value
        out[name] = file
    return out


def _trained_policies(policies: list[str] | None) -> list[str]:
    """The ``--policy`` rows that play a checkpoint (``ppo``); unknown names are refused later."""
    from hoi_assist_env.envs.policies import is_policy, needs_checkpoint

    return [p for p in policies or [] if is_policy(p) and needs_checkpoint(p)]


def _option_args(path: str | None, predictors: list[str]) -> dict[str, dict]:
    """``--config FILE``: one --predictor's options, or a map from row names to options."""
    config = read_config(path)
    if not config:
        return {}
    if len(predictors) == 1 and not set(config) <= set(predictors):
        return {predictors[0]: config}
    bad = [k for k, v in config.items() if not isinstance(v, dict)]
    if bad:
        raise Refused(
            f"--config {path}: with several rows it maps row names to option objects; {bad} are not objects"
        )
    return config


def writable_dir(path: str, flag: str = "--out") -> Path:
    """``path`` as a directory this process can write into (created when absent), checked before
    any work: :class:`Refused` naming the problem."""
    import os
    import tempfile

    out = Path(path)
    if out.exists() and not out.is_dir():
        raise Refused(f"{flag} {path} exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".write-check-"):
            pass
    except OSError as err:
        reason = err.strerror or type(err).__name__
        raise Refused(f"cannot write into {flag} {path}: {reason}") from None
    if not os.access(out, os.W_OK):
        raise Refused(f"cannot write into {flag} {path}: permission denied")
    return out


def writable_file(path: str, flag: str = "--out") -> Path:
    """``path`` as a file this process can create or replace, checked before any work (its
    directory is created when absent): :class:`Refused` naming the problem."""
    out = Path(path)
    if out.is_dir():
        raise Refused(f"{flag} {path} is a directory; name a file")
    writable_dir(str(out.parent), f"{flag}'s directory")
    return out


def _positive(value: int | None, flag: str) -> None:
    if value is not None and value < 1:
        raise Refused(f"{flag} must be a positive integer, got {value}")


def _assist_request(args: argparse.Namespace):
    """``benchmark assist``'s options checked: the env config (None with ``--resume``) and the
    run's other arguments."""
    from hoi_assist_env.envs.config import AssistConfig
    from hoi_assist_env.envs.scenario import SCENARIOS

    if args.scenario is not None and args.scenario not in SCENARIOS:
        raise Refused(f"unknown scenario {args.scenario!r}; valid: {', '.join(SCENARIOS)}")
    _positive(args.workers, "--workers")
    _positive(args.episodes, "--episodes")
    _positive(args.train_episodes, "--train-episodes")
    if args.seed is not None:
        nonneg_seed(args.seed)
    if args.rerun and (args.workers or 1) > 1 or args.rerun and args.ray:
        raise Refused("--rerun records one process's episodes: use it without --workers and --ray")
    settings = {
        "--predictor": args.predictor,
        "--policy": args.policy,
        "--checkpoint": args.checkpoint,
        "--config": args.config,
        "--train-episodes": args.train_episodes,
        "--episodes": args.episodes,
        "--seed": args.seed,
        "--scenario": args.scenario,
        "--activities": args.activities,
        "--perception": args.perception,
        "--noise": args.noise,
        "--max-seconds": args.max_seconds,
    }
    if args.resume:
        # Rows may be added to a run (paired with its rows); its episodes and environment are kept.
        row_flags = ("--predictor", "--policy", "--checkpoint", "--config")
        given = [flag for flag, value in settings.items() if value and flag not in row_flags]
        if given:
            raise Refused(
                f"--resume takes the episodes and environment from {args.out}/run.json "
                f"(only rows may be added: {', '.join(row_flags)}); drop {', '.join(given)}"
            )
        config = None
    else:
        config = AssistConfig(
            scenario=args.scenario or "v1",
            activity_set=args.activities or "daily",
            perception=args.perception or "camera",
            noise=args.noise or "default",
            max_episode_seconds=args.max_seconds,
        )
    predictors = args.predictor or []
    return config, {
        "predictors": predictors,
        "policies": args.policy or [],
        "episodes": 60 if args.episodes is None else args.episodes,
        "seed": 0 if args.seed is None else args.seed,
        "checkpoints": _checkpoint_args(
            args.checkpoint or [], [*predictors, *_trained_policies(args.policy)]
        ),
        "options": _option_args(args.config, predictors),
        "workers": args.workers or 1,
    }


def cmd_benchmark_assist(args: argparse.Namespace) -> int:
    from hoi_assist_env.evaluation.assist_results import format_errors
    from hoi_assist_env.evaluation.assist_run import benchmark_assist, check_assist_run

    with refusing():
        config, run_args = _assist_request(args)
        check_assist_run(
            args.out,
            run_args["predictors"],
            run_args["policies"],
            run_args["episodes"],
            run_args["seed"],
            run_args["checkpoints"],
            run_args["options"],
            args.train_episodes,
            run_args["workers"],
            args.ray,
            args.resume,
            config,
        )
    recording = None
    if args.rerun:
        from hoi_assist_env.viz.rerun_log import AssistRecording

        recording = AssistRecording(args.rerun, cameras=())
    try:
        results = benchmark_assist(
            args.out,
            config=config,
            train_episodes_per_subject=args.train_episodes,
            ray_address=args.ray,
            resume=args.resume,
            on_step=recording,
            figures=not args.no_figures,
            **run_args,
        )
    except KeyboardInterrupt:
        print(
            f"\ninterrupted: the finished episodes are kept in {args.out}; "
            f"`hoi-assist benchmark assist --out {args.out} --resume` completes the run",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    finally:
        if recording is not None:
            recording.close()
    _print_assist_summary(results, args)
    for line in format_errors(results["errors"]):
        print(f"error: {line}", file=sys.stderr)
    return EXIT_FAILED if results["errors"] else 0


def _print_assist_summary(results: dict, args: argparse.Namespace) -> None:
    """The assistance table, its note, the run's timing and need times, and what was written."""
    from hoi_assist_env.evaluation.assist_results import markdown_table, table_note

    print(markdown_table(results))
    print()
    print(table_note(results))
    t = results["timing"]
    print(
        f"  {t['episodes_run']} episodes, {t['simulated_s']:.0f} s simulated in {t['wall_s']:.0f} s wall "
        f"({t['episodes_per_hour'] or 0:.0f} episodes per hour, {t['workers']} worker(s)"
        + (f", Ray at {t['ray']}" if t["ray"] else "")
        + ")"
    )
    stats = results.get("scenario_statistics")
    if stats and stats["need_time_s"]["n"]:
        n = stats["need_time_s"]
        print(
            f"  need time: median {n['median']:.1f} s = {stats['median_over_fetch']:.2f} x the median time per fetch "
            f"({stats['fetch_time_s']:.1f} s); {100 * stats['share_before_one_fetch']:.0f}% of needs sooner than one fetch"
        )
    print(
        f"wrote {Path(args.out).resolve()}/results.json, results.md"
        + ("" if args.no_figures else " and figures")
    )


def cmd_scenarios(args: argparse.Namespace) -> int:
    import json

    from hoi_assist_env.envs.config import AssistConfig
    from hoi_assist_env.envs.scenario import SCENARIOS
    from hoi_assist_env.evaluation.files import write_atomic
    from hoi_assist_env.evaluation.scenarios import format_statistics, scenario_statistics

    with refusing():
        if args.scenario not in SCENARIOS:
            raise Refused(f"unknown scenario {args.scenario!r}; valid: {', '.join(SCENARIOS)}")
        _positive(args.episodes, "--episodes")
        nonneg_seed(args.seed)
        if not (math.isfinite(args.fetch_time) and args.fetch_time > 0):
            raise Refused(f"--fetch-time must be a positive number of seconds, got {args.fetch_time}")
        config = AssistConfig(scenario=args.scenario, activity_set=args.activities)
        if args.out:
            writable_file(args.out)
    stats = scenario_statistics(config, args.episodes, args.seed, args.fetch_time, progress=not args.quiet)
    print(format_statistics(stats))
    if args.out:
        write_atomic(args.out, json.dumps(stats, indent=1))
        print(f"wrote {Path(args.out).resolve()}")
    return 0


def read_config(path: str | None) -> dict:
    import json

    if not path:
        return {}
    try:
        config = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise Refused(f"cannot read --config {path}: {err}") from None
    if not isinstance(config, dict):
        raise Refused(f"--config {path} must hold a JSON object of predictor options")
    return config


def _interrupted_folds(benchmark: str, out: str) -> int:
    from hoi_assist_env.evaluation.fold_store import FOLDS_DIR, finished_folds

    kept = len(finished_folds(out))
    print(
        f"\ninterrupted: {kept} finished fold(s) kept in {out}/{FOLDS_DIR}; the same command with "
        f"--resume runs the others (`hoi-assist benchmark {benchmark} ... --out {out} --resume`)",
        file=sys.stderr,
    )
    return EXIT_INTERRUPTED


def cmd_benchmark_prediction(args: argparse.Namespace) -> int:

    from hoi_assist_env.data import load_dataset
    from hoi_assist_env.evaluation.prediction import (
        MARKDOWN_HEADER,
        benchmark_prediction,
        check_prediction_run,
        markdown_row,
        write_results,
    )

    with refusing():  # the name, options, dataset and --out before any fold runs
        config = read_config(args.config)
        dataset = load_dataset(args.data)
        if args.seeds is not None:
            from hoi_assist_env.evaluation.seeds import check_seeds_run

            check_seeds_run(args.predictor, config, dataset, args.seeds, args.protocol, args.out, args.resume)
        else:
            check_prediction_run(args.predictor, config, dataset, args.protocol, args.out, args.resume)
        writable_dir(args.out)  # last: it creates --out
    if args.seeds is not None:
        return _prediction_seeds(args, config, dataset)
    try:
        results, runs = benchmark_prediction(
            args.predictor, config, dataset, args.protocol, out=args.out, resume=args.resume
        )
    except KeyboardInterrupt:
        return _interrupted_folds("prediction", args.out)
    out = write_results(results, runs, args.out, figures=not args.no_figures)
    print(MARKDOWN_HEADER)
    print(markdown_row(results))
    print(f"wrote {out.resolve()}/results.json, results.md" + ("" if args.no_figures else " and figures"))
    return 0


def _prediction_seeds(args: argparse.Namespace, config: dict, dataset) -> int:
    """``benchmark prediction --seeds``: every seed's run, then their combination."""
    from hoi_assist_env.evaluation.prediction import MARKDOWN_HEADER, markdown_row
    from hoi_assist_env.evaluation.seeds import benchmark_prediction_seeds

    try:
        results = benchmark_prediction_seeds(
            args.predictor,
            config,
            dataset,
            args.seeds,
            args.out,
            args.protocol,
            resume=args.resume,
            figures=not args.no_figures,
        )
    except KeyboardInterrupt:
        print(
            f"\ninterrupted: the finished seeds and folds are kept in {args.out}/seed_*; the same command "
            "with --resume runs the rest",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    print(MARKDOWN_HEADER)
    print(markdown_row(results))
    print(f"wrote {Path(args.out).resolve()}/results.json (mean and std over seeds {args.seeds}) and seed_*/")
    return 0


def cmd_benchmark_anticipation(args: argparse.Namespace) -> int:
    import numpy as np

    from hoi_assist_env.data import load_dataset
    from hoi_assist_env.evaluation.anticipation import (
        benchmark_anticipation,
        check_anticipation_run,
        markdown_header,
        markdown_row,
        write_results,
    )
    from hoi_assist_env.predictors import available_predictors

    with refusing():  # the name, options, dataset and --out before any fold runs
        if args.predictor not in available_predictors():
            raise Refused(f"unknown predictor {args.predictor!r}; valid: {', '.join(available_predictors())}")
        if not (np.isfinite(args.lead_s) and args.lead_s > 0):
            raise Refused(f"--lead-s must be a positive number of seconds, got {args.lead_s}")
        config = read_config(args.config)
        dataset = load_dataset(args.data)
        check_anticipation_run(
            args.predictor, config, dataset, args.protocol, args.lead_s, args.out, args.resume
        )
        writable_dir(args.out)  # last: it creates --out
    try:
        results, runs = benchmark_anticipation(
            args.predictor, config, dataset, args.protocol, args.lead_s, out=args.out, resume=args.resume
        )
    except KeyboardInterrupt:
        return _interrupted_folds("anticipation", args.out)
    out = write_results(results, runs, args.out, figures=not args.no_figures)
    print(markdown_header(results["horizons_s"]))
    print(markdown_row(results))
    print(f"wrote {out.resolve()}/results.json, results.md" + ("" if args.no_figures else " and figures"))
    return 0


def cmd_benchmark_generation(args: argparse.Namespace) -> int:
    from hoi_assist_env.data import load_dataset
    from hoi_assist_env.evaluation.generation import (
        benchmark_generation,
        check_generation_run,
        summary_lines,
        write_generation_results,
    )

    with refusing():  # gwr's options, the dataset and --out before any fold runs
        config = read_config(args.config)
        dataset = load_dataset(args.data)
        check_generation_run(config, dataset, args.out, args.resume)
        writable_dir(args.out)  # last: it creates --out
    try:
        results, runs = benchmark_generation(config, dataset, out=args.out, resume=args.resume)
    except KeyboardInterrupt:
        return _interrupted_folds("generation", args.out)
    out = write_generation_results(results, runs, args.out)
    print("\n".join(summary_lines(results)))
    print(f"wrote {out.resolve()}/results.json, generation.png and generation_example.png")
    return 0


def cmd_benchmark_fetch(args: argparse.Namespace) -> int:
    from hoi_assist_env.evaluation.fetch import benchmark_fetch, format_summary, write_results
    from hoi_assist_env.timing import steps_per_update

    with refusing():  # before the trials run
        if args.trials < 1:
            raise Refused(f"--trials must be >= 1, got {args.trials}")
        nonneg_seed(args.seed)
        steps_per_update(args.ik_rate_hz, "--ik-rate-hz")
        writable_dir(args.out)
    results = benchmark_fetch(args.trials, args.seed, args.perception, ik_rate_hz=args.ik_rate_hz)
    out = write_results(results, args.out)
    print(format_summary(results))
    print(f"wrote {out.resolve()}/results.json")
    return 0


def cmd_benchmark_compare(args: argparse.Namespace) -> int:
    from hoi_assist_env.evaluation.prediction import compare

    with refusing():  # compare only reads the results it is given (and draws into --figures)
        if args.figures:
            writable_dir(args.figures, "--figures")
        table = compare(args.results, figures=args.figures, details=args.details)
    print(table)
    return 0


def cmd_benchmark_report(args: argparse.Namespace) -> int:
    from hoi_assist_env.evaluation.files import write_atomic
    from hoi_assist_env.evaluation.report import headline, replace_headline, report

    command = " ".join(["hoi-assist benchmark report", *args.results, "--out", args.out])
    with refusing():  # reads only the results it is given; writes --out (and --readme) at the end
        writable_file(args.out)
        readme = None
        if args.readme:
            writable_file(args.readme, "--readme")
            readme = replace_headline(Path(args.readme).read_text(), headline(args.results))
        page = report(args.results, command)
    write_atomic(Path(args.out), page)
    print(f"wrote {args.out}")
    if readme is not None:
        write_atomic(Path(args.readme), readme)
        print(f"wrote the headline table into {args.readme}")
    return 0
