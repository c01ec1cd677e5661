"""``hoi-assist demo``: one assistance episode with its video, forecast bars and scores.

The main job of the README's first command (``make demo``): a predictor (fitted on the fly
unless a checkpoint is given) drives the robot through ``PredictorPolicy`` in one episode; the
overview camera's frames, captioned with the true tuple, the predicted next tuple, the robot's
status and the need forecast, go to an MP4 (and, with ``--rerun``, a rerun recording); the
episode's scores are printed. Options are checked before any work (:mod:`hoi_assist_env.cli_errors`).
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import hoi_assist_env.viz.gl  # noqa: F401  (must precede the first mujoco import)
from hoi_assist_env.cli_benchmarks import nonneg_seed, writable_file
from hoi_assist_env.cli_errors import Refused, refusing
from hoi_assist_env.timing import FPS

SUBJECT_IDS = (1, 2, 3, 4, 5, 6)


def _episode_caption(info: dict, policy, wait_s: float) -> list[str]:
    from hoi_assist_env.vocabulary import label_name

    truth = info["truth"]
    pred = policy.last_prediction
    predicted = "-" if pred is None or pred.next < 0 else f"{label_name(pred.next)} ({pred.confidence:.2f})"
    target = info["controller_target"] or "-"
    return [
        f"true: {label_name(truth['label'])}    next planned: "
        + (label_name(truth["next"]) if truth["next"] >= 0 else "-"),
        f"predicted next: {predicted}",
        f"robot: {info['controller_status']} ({target})    human wait so far: {wait_s:.1f} s",
    ]


def forecast_panel(frame, policy):
    """The frame with the policy's last need forecast drawn as bars (``need_within(obj, lead_s)``
    per fetchable object, the commit threshold ticked), when its prediction carries one."""
    from hoi_assist_env.viz.overlay import forecast_bars
    from hoi_assist_env.vocabulary import FETCHABLE_OBJECTS

    pred, lead_s = policy.last_prediction, getattr(policy, "lead_s", None)
    if pred is None or pred.need_probs is None or lead_s is None:
        return frame
    values = {obj: pred.need_within(obj, lead_s) for obj in FETCHABLE_OBJECTS}
    return forecast_bars(frame, values, policy.commit_threshold, f"needed within {lead_s:g} s")


def _check_demo_options(args: argparse.Namespace) -> None:
    """Refuse (:class:`Refused`) a demo option out of range, or a checkpoint that does not load."""
    from hoi_assist_env.envs.policies import POLICIES
    from hoi_assist_env.evaluation.assistance import check_rows
    from hoi_assist_env.predictors import available_predictors

    if args.subject not in SUBJECT_IDS:
        raise Refused(f"--subject must be one of {list(SUBJECT_IDS)}, got {args.subject}")
    valid = [*available_predictors(), *sorted(POLICIES)]
    if args.predictor not in valid:
        raise Refused(f"unknown predictor {args.predictor!r}; valid: {', '.join(valid)}")
    nonneg_seed(args.seed)
    if args.width < 16 or args.height < 16:
        raise Refused(f"--width and --height must be at least 16 pixels, got {args.width}x{args.height}")
    if not (math.isfinite(args.max_seconds) and args.max_seconds > 0):
        raise Refused(f"--max-seconds must be a positive number of seconds, got {args.max_seconds}")
    out = Path(args.out)
    if out.suffix.lower() != ".mp4":
        raise Refused(f"--out must name an .mp4 file, got {args.out}")
    writable_file(args.out)
    if args.rerun:
        if Path(args.rerun).suffix.lower() != ".rrd":
            raise Refused(f"--rerun must name an .rrd file, got {args.rerun}")
        writable_file(args.rerun, "--rerun")
    check_rows([args.predictor], {args.predictor: args.checkpoint} if args.checkpoint else None)


def _print_scores(s: dict, wall: float) -> None:
    """The demo episode's scores (``info["scores"]``) and its speed (``wall`` seconds)."""
    print(f"  subject {s['subject_id']}, script: {' -> '.join(s['script'])}; started away: {s['away']}")
    print(
        f"  simulated {s['duration_s']:.1f} s in {wall:.1f} s wall ({s['duration_s'] / wall:.2f}x real time, video included)"
    )
    margins = ", ".join(f"{m:+.1f}" for m in s["delivery_margins_s"]) or "-"
    times = ", ".join(f"{t:.1f}" for t in s["fetch_times_s"]) or "-"
    print(
        f"  human wait {s['human_wait_s']:.1f} s over {s['waits']} wait(s); human asked {s['human_asks']} time(s)"
    )
    print(
        f"  deliveries {s['deliveries']} (wrong {s['wrong_fetches']}, failed {s['failed_fetches']}), margins [s]: {margins}"
    )
    print(f"  time per fetch [s]: {times}; recoveries {s['recoveries']}")
    clearance = "-" if s["min_clearance_m"] is None else f"{s['min_clearance_m']:.3f} m"
    print(f"  robot-human contacts {s['human_contacts']}, minimum clearance {clearance}")
    if s["truncated"]:
        print(f"  truncated: {s['truncation_reason']}")


def cmd_demo(args: argparse.Namespace) -> int:
    from hoi_assist_env.envs.config import AssistConfig
    from hoi_assist_env.evaluation.assistance import make_env, make_policy, run_assist_episode
    from hoi_assist_env.viz.overlay import caption
    from hoi_assist_env.viz.video import VideoWriter

    with refusing():  # before fitting a predictor: a mistake costs no time
        _check_demo_options(args)
    start = time.perf_counter()
    config = AssistConfig(
        scenario=args.scenario, perception=args.perception, max_episode_seconds=args.max_seconds
    )
    policy, training = make_policy(
        args.predictor, args.checkpoint, env_config=config, progress=not args.quiet
    )
    trained = time.perf_counter() - start
    print(
        f"demo: predictor {args.predictor} -- {training['source']}"
        + (f" in {trained:.1f} s" if training.get("episodes") else "")
    )
    env = make_env(
        config,
        policy,
        render_mode="rgb_array",
        subject=args.subject,
        camera=args.camera,
        width=args.width,
        height=args.height,
    )
    out = Path(args.out)
    recording = None
    if args.rerun:
        from hoi_assist_env.viz.rerun_log import AssistRecording

        recording = AssistRecording(args.rerun)
    with VideoWriter(out, fps=FPS) as video:

        def on_step(env, obs, info, policy):
            lines = _episode_caption(info, policy, info["scores"]["human_wait_s"])
            video.append(forecast_panel(caption(env.render(), lines), policy))
            if recording is not None:
                recording(env, obs, info, policy)

        episode_start = time.perf_counter()
        run = run_assist_episode(env, policy, nonneg_seed(args.seed), on_step=on_step)
        wall = time.perf_counter() - episode_start
    env.close()
    if recording is not None:
        recording.close()
    _print_scores(run["scores"], wall)
    print(f"wrote {out.resolve()} ({video.frames} frames, {args.width}x{args.height}, camera {args.camera})")
    if args.rerun:
        print(f"wrote {Path(args.rerun).resolve()}")
    return 0
