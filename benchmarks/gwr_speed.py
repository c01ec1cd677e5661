"""GWR speed: the vectorised network against a per-neuron Python loop, and the gwr predictor.

Usage: python benchmarks/gwr_speed.py [--neurons 500] [--dim 339] [--data DIR --epochs 1 [--loso]] [--out DIR]

1. Per-sample training time of :class:`GWR` against ``ReferenceLoopGWR`` below -- Algorithm 1
   written as the paper describes it, one Python loop over neurons for the distances, the
   neighbours and the edges -- on networks pre-grown to ``--neurons`` units of ``--dim``
   inputs (339 = GWR_a's input size).
2. With ``--data``, the ``gwr`` predictor on the first leave-one-subject-out fold of that
   dataset (every fold with ``--loso``): training time split into its stages (GWR_p, GWR_m and
   GWR_o, building the GWR_a segments, GWR_a, read-out tables) with GWR_a's time per training
   sample, network sizes, per-frame online latency (median, p99) and
   peak resident memory. Timings are process CPU time (less sensitive to other jobs on a
   shared machine) and wall time.

Printed, never asserted. Single-threaded BLAS is forced (one core).
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import sys
import time
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core: before numpy is imported

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from _record import SpeedRecord, add_out_argument  # noqa: E402

from hoi_assist_env.predictors.gwr import GWR, GWRParams  # noqa: E402


class ReferenceLoopGWR:
    """Algorithm 1 with plain Python loops over neurons and edges (for timing only)."""

    def __init__(self, weights: np.ndarray, params: GWRParams) -> None:
        self.w = [list(map(float, row)) for row in weights]
        self.h = [1.0] * len(self.w)
        self.edges: dict[tuple[int, int], int] = {}
        self.p = params

    def step(self, x) -> None:
        x = list(map(float, x))
        best = second = -1
        d_best = d_second = math.inf
        for n, w in enumerate(self.w):
            d = math.sqrt(sum((a - b) ** 2 for a, b in zip(x, w)))
            if d < d_best:
                best, d_best, second, d_second = n, d, best, d_best
            elif d < d_second:
                second, d_second = n, d
        key = (min(best, second), max(best, second))
        self.edges[key] = 0
        activity = math.exp(-d_best)
        if activity < self.p.activation_threshold and self.h[best] < self.p.firing_threshold:
            self.w.append([0.5 * (a + b) for a, b in zip(x, self.w[best])])
            self.h.append(1.0)
            r = len(self.w) - 1
            self.edges[(best, r)] = 0
            self.edges[(second, r)] = 0
            del self.edges[key]
        else:
            self.w[best] = [b + self.p.eps_b * self.h[best] * (a - b) for a, b in zip(x, self.w[best])]
            for (i, j), age in list(self.edges.items()):
                if best in (i, j):
                    other = j if i == best else i
                    self.w[other] = [
                        b + self.p.eps_n * self.h[other] * (a - b) for a, b in zip(x, self.w[other])
                    ]
                    self.edges[(i, j)] = age + 1
        for i, j in list(self.edges):
            if best in (i, j):
                other = j if i == best else i
                self.h[other] += self.p.tau_n * self.p.kappa * (1 - self.h[other]) - self.p.tau_n
        self.h[best] += self.p.tau_b * self.p.kappa * (1 - self.h[best]) - self.p.tau_b
        for key, age in list(self.edges.items()):
            if age > self.p.max_edge_age:
                del self.edges[key]


def time_networks(record: SpeedRecord, neurons: int, dim: int, samples: int) -> None:
    rng = np.random.default_rng(0)
    weights = rng.normal(size=(neurons, dim))
    data = rng.normal(size=(samples, dim))
    params = GWRParams()
    fast = GWR(dim, params, capacity=neurons)
    for row in weights:
        fast._add_neuron(row)
    for i in range(neurons - 1):
        fast._connect(i, i + 1)
    start = time.perf_counter()
    for x in data:
        fast.step(x)
    fast_s = (time.perf_counter() - start) / samples
    slow = ReferenceLoopGWR(weights, params)
    for i in range(neurons - 1):
        slow.edges[(i, i + 1)] = 0
    n_slow = max(3, samples // 20)
    start = time.perf_counter()
    for x in data[:n_slow]:
        slow.step(x)
    slow_s = (time.perf_counter() - start) / n_slow
    record.figure(
        f"GWR training step, {neurons} neurons x {dim} inputs: vectorised vs Algorithm 1 as a per-neuron Python loop",
        f"{fast_s * 1e3:.3f} ms vs {slow_s * 1e3:.2f} ms per sample ({slow_s / fast_s:.0f}x)",
    )


class StageTimer:
    """Wraps functions to add up their CPU and wall time per stage name."""

    def __init__(self) -> None:
        self.cpu: dict[str, float] = {}
        self.wall: dict[str, float] = {}

    def wrap(self, owner, attribute: str, stage: str) -> None:
        function = getattr(owner, attribute)

        def timed(*args, **kwargs):
            c, w = time.process_time(), time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                self.cpu[stage] = self.cpu.get(stage, 0.0) + time.process_time() - c
                self.wall[stage] = self.wall.get(stage, 0.0) + time.perf_counter() - w

        setattr(owner, attribute, timed)


def time_predictor(record: SpeedRecord, data: str, epochs: int, stride: int, loso: bool) -> None:
    from hoi_assist_env.data import leave_one_subject_out, load_dataset
    from hoi_assist_env.evaluation.prediction import run_episode
    from hoi_assist_env.predictors import make_predictor
    from hoi_assist_env.predictors.gwr import predictor as gwr_module
    from hoi_assist_env.predictors.gwr import readouts
    from hoi_assist_env.predictors.gwr.associative import AssociativeGWR

    timer = StageTimer()
    timer.wrap(gwr_module.GWR, "fit", "GWR_p, GWR_m, GWR_o")
    timer.wrap(gwr_module.GWRPredictor, "_segments", "GWR_a segments")
    timer.wrap(AssociativeGWR, "fit_sequences", "GWR_a")
    timer.wrap(readouts, "beam_table", "read-out tables")
    folds = leave_one_subject_out(load_dataset(data).episodes)
    total_cpu, total_wall, latencies = 0.0, 0.0, []
    for fold in folds if loso else folds[:1]:
        timer.cpu.clear()
        timer.wall.clear()
        predictor = make_predictor("gwr", epochs=epochs, stride=stride)
        c, w = time.process_time(), time.perf_counter()
        predictor.fit(list(fold.train))
        train_cpu, train_wall = time.process_time() - c, time.perf_counter() - w
        c, w = time.process_time(), time.perf_counter()
        fold_latency = np.concatenate([run_episode(predictor, e).latency_ms for e in fold.test])
        test_cpu, test_wall = time.process_time() - c, time.perf_counter() - w
        latencies.append(fold_latency)
        total_cpu += train_cpu + test_cpu
        total_wall += train_wall + test_wall
        frames = sum(e.n_frames for e in fold.train)
        sizes = [
            n.n_neurons for n in (predictor.gwr_p, predictor.gwr_m, predictor.objects.net, predictor.gwr_a)
        ]
        steps = epochs * len(range(0, frames, stride))
        stages = "; ".join(
            f"{stage} {cpu:.1f} s" + (f" ({cpu / steps * 1e6:.1f} us per sample)" if stage == "GWR_a" else "")
            for stage, cpu in timer.cpu.items()
        )
        record.figure(
            f"`gwr` training, fold {fold.test_subject} ({len(fold.train)} episodes, {frames} frames, "
            f"{epochs} epochs, stride {stride})",
            f"{train_cpu:.1f} s CPU / {train_wall:.1f} s wall ({stages}); testing {test_cpu:.1f} s CPU; "
            f"neurons p/m/o/a {' / '.join(map(str, sizes))}",
        )
    latencies = np.concatenate(latencies)
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    if loso:
        record.figure(
            f"`gwr` leave-one-subject-out, all {len(folds)} folds, training + testing",
            f"{total_cpu:.0f} s CPU, {total_wall:.0f} s wall",
        )
    record.figure(
        "`gwr` online latency per frame (one thread)",
        f"median {np.median(latencies):.3f} ms, p99 {np.percentile(latencies, 99):.3f} ms; peak RSS {rss_mb:.0f} MB",
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--neurons", type=int, default=500)
    parser.add_argument("--dim", type=int, default=339)
    parser.add_argument("--samples", type=int, default=400)
    parser.add_argument("--data", help="dataset directory for the predictor timing")
    parser.add_argument("--epochs", type=int, default=1)
    parser.add_argument("--stride", type=int, default=1)
    parser.add_argument("--loso", action="store_true", help="time every fold, not only the first")
    add_out_argument(parser)
    args = parser.parse_args()
    record = SpeedRecord()
    for neurons in (100, args.neurons):
        time_networks(record, neurons, args.dim, args.samples)
    if args.data:
        time_predictor(record, args.data, args.epochs, args.stride, args.loso)
    record.write(args.out)


if __name__ == "__main__":
    main()
