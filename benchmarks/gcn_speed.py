"""gcn speed: training time per leave-one-subject-out fold and per-frame online latency (CPU).

Usage: python benchmarks/gcn_speed.py --data DIR [--folds 1] [--config FILE] [--threads 1] [--out DIR]

For each of the first ``--folds`` folds of the dataset: trains a fresh ``gcn`` predictor (the
defaults, or the options in ``--config``) on the training subjects and prints the training
time, the epochs run and the epoch kept by early stopping; then runs it online over the test
subject's episodes, one ``observe`` per frame (the causal variant: GRU state carried between
frames), and prints the per-frame latency -- wall clock (median, p99, max) and the thread's CPU
time (median, p99), which leaves out the waits for a core on a shared machine.
The bidirectional variant (``"temporal": "bidirectional"`` in ``--config``) is timed per whole
sequence instead. Printed, never asserted; the machine is printed first.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
import torch  # noqa: E402
from _record import SpeedRecord, add_out_argument  # noqa: E402

from hoi_assist_env.data import leave_one_subject_out, load_dataset  # noqa: E402
from hoi_assist_env.evaluation.prediction import run_episode  # noqa: E402
from hoi_assist_env.predictors import make_predictor  # noqa: E402


def cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def online_latency(predictor, episodes) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame wall-clock and CPU (this thread) milliseconds of ``observe``, frame by frame.

    The CPU time leaves out the waits for a core on a shared machine; the wall clock does not.
    """
    wall, cpu = [], []
    for episode in episodes:
        predictor.reset()
        for frame in episode.frames():
            w, c = time.perf_counter(), time.thread_time()
            predictor.observe(frame)
            wall.append(time.perf_counter() - w)
            cpu.append(time.thread_time() - c)
    return np.asarray(wall) * 1e3, np.asarray(cpu) * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="dataset directory written by `hoi-assist dataset`")
    parser.add_argument("--folds", type=int, default=1, help="how many folds to time (default 1)")
    parser.add_argument("--config", help="JSON file of gcn options")
    parser.add_argument("--threads", type=int, default=1, help="torch intra-op threads (default 1)")
    add_out_argument(parser)
    args = parser.parse_args()
    config = json.loads(Path(args.config).read_text()) if args.config else {}
    config = {"progress": False, "threads": args.threads, "device": "cpu", **config}
    record = SpeedRecord()
    record.figure("torch", f"{torch.__version__}, {args.threads} intra-op thread(s)")
    folds = leave_one_subject_out(load_dataset(args.data).episodes)[: max(1, args.folds)]
    latencies, train_times = [], []
    for fold in folds:
        predictor = make_predictor("gcn", **config)
        wall, cpu = time.perf_counter(), cpu_seconds()
        predictor.fit(list(fold.train))
        train_s, train_cpu = time.perf_counter() - wall, cpu_seconds() - cpu
        train_times.append(train_s)
        frames = sum(e.n_frames for e in fold.train)
        h = predictor.history
        record.figure(
            f"`gcn` training, fold {fold.test_subject} ({len(fold.train)} episodes, {frames} frames, "
            f"validation subject {h['validation']})",
            f"{train_s:.1f} s wall, {train_cpu:.1f} s CPU; {len(h['train_loss'])} epochs, kept epoch {h['best_epoch'] + 1}",
        )
        if predictor.offline:
            fold_latency = np.concatenate([run_episode(predictor, e).latency_ms for e in fold.test])
            fold_cpu = None
        else:
            fold_latency, fold_cpu = online_latency(predictor, fold.test)
        latencies.append(fold_latency)
        mode = "per frame of a whole-sequence pass" if predictor.offline else "online per frame"
        record.figure(
            f"`gcn` latency, fold {fold.test_subject} ({mode}, {fold_latency.size} frames)",
            f"wall median {np.median(fold_latency):.3f} ms, "
            f"p99 {np.percentile(fold_latency, 99):.3f} ms, max {fold_latency.max():.3f} ms"
            + (
                ""
                if fold_cpu is None
                else f"; CPU time median {np.median(fold_cpu):.3f} ms, p99 {np.percentile(fold_cpu, 99):.3f} ms"
            ),
        )
    latency = np.concatenate(latencies)
    record.figure(
        f"`gcn` over {len(train_times)} fold(s)",
        f"training {np.mean(train_times):.1f} s per fold; latency median {np.median(latency):.3f} ms, "
        f"p99 {np.percentile(latency, 99):.3f} ms; peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB",
    )
    record.write(args.out)


if __name__ == "__main__":
    main()
