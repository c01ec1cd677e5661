"""Running the assistance benchmark: episodes in one process, in N processes, or as Ray tasks.

One *task* is one row's policy on one episode (:class:`~hoi_assist_env.evaluation.run_store.Task`).
Every finished episode is written at once into the run's directory
(:class:`~hoi_assist_env.evaluation.run_store.RunStore`), so an interrupted run keeps what
it finished and ``resume=True`` completes it. Each process builds a row's environment once and
its policy afresh for every episode, from the row's
:class:`~hoi_assist_env.evaluation.assistance.RowSpec` (a learner's checkpoint travels as bytes);
an episode depends only on its row and its seed, so ``workers=1`` and ``workers=N`` give the
same results (tested).

- ``workers > 1``: a ``spawn`` process pool (an EGL context created before a ``fork`` hangs the
  child), one BLAS/OpenMP thread per worker;
- ``ray_address``: Ray tasks on an existing cluster (``"auto"``, ``"HOST:PORT"``, or a Ray client
  address ``ray://HOST:PORT``); Ray is an optional extra (``pip install .[ray]``). A Ray
  session already started in this process (``ray.init(...)``) is used as it is.

An episode that raises is reported with its row, seed and error (``errors`` in the results and
on the console), never dropped; a worker process that dies breaks its pool: the episodes it lost
run again one at a time, and the one whose process dies again is reported the same way.
"""

from __future__ import annotations

import os
import signal
import socket
import sys
import time
import traceback
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

from tqdm import tqdm

from hoi_assist_env.envs.config import AssistConfig
from hoi_assist_env.evaluation.assistance import RowSpec, make_env, policy_from_spec, run_assist_episode
from hoi_assist_env.evaluation.run_store import Task

# ---------------------------------------------------------------------------------- workers
#: Per process: run key -> {"rows": {name: RowSpec}, "config": AssistConfig, "env_options": dict,
#: "built": {row name: its env}}
_PROCESS: dict[str, dict] = {}


def _install(key: str, rows: Sequence[RowSpec], config: dict, env_options: dict) -> None:
    if key not in _PROCESS:
        _PROCESS[key] = {
            "rows": {r.name: r for r in rows},
            "config": AssistConfig(**config),
            "env_options": env_options,
            "built": {},
        }


def _run_one(key: str, task: Task, on_step: Callable | None = None) -> dict:
    """Run one task in this process; an exception becomes an ``error`` record."""
    state = _PROCESS[key]
    try:
        # A fresh policy per episode (from the row's checkpoint: no state carried over from the
        # episodes this process ran before); the env is reused, its reset restores everything.
        policy = policy_from_spec(state["rows"][task.row])
        if task.row not in state["built"]:
            state["built"][task.row] = make_env(state["config"], policy, **state["env_options"])
        env = state["built"][task.row]
        result = run_assist_episode(env, policy, task.seed, task.subject, on_step)
        return {"task": task, "result": result, "error": None}
    except Exception as err:  # noqa: BLE001 - reported with the task, never dropped
        detail = "".join(traceback.format_exception_only(type(err), err)).strip()
        where = traceback.extract_tb(err.__traceback__)[-1]
        return {
            "task": task,
            "result": None,
            "error": f"{detail} (at {Path(where.filename).name}:{where.lineno})",
        }


def _pool_init(key: str, rows: Sequence[RowSpec], config: dict, env_options: dict) -> None:
    # Ctrl-C reaches the whole process group: the parent decides (it lets the running episodes
    # finish and keeps them), a worker never dies of it mid-episode.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _install(key, rows, config, env_options)


def _pool_run(key: str, task: Task) -> dict:
    return _run_one(key, task)


def _close_all(key: str) -> None:
    for env in _PROCESS.get(key, {}).get("built", {}).values():
        env.close()
    _PROCESS.pop(key, None)


def check_ray_address(address: str, timeout_s: float = 3.0) -> None:
    """Refuse, in one line, a ``HOST:PORT`` Ray address nothing listens on (before Ray's own
    retries, which take a minute)."""
    target = address.removeprefix("ray://")
    if target == "auto":
        return
    host, sep, port = target.rpartition(":")
    if not sep or not port.isdigit():
        raise ValueError(f"Ray address must be 'auto', HOST:PORT or ray://HOST:PORT, got {address!r}")
    try:
        with socket.create_connection((host or "127.0.0.1", int(port)), timeout=timeout_s):
            pass
    except OSError as err:
        raise ValueError(f"cannot reach a Ray cluster at {address}: {err}") from None


def ray_module():
    """The ``ray`` module; a ``ValueError`` naming the extra to install when Ray is missing."""
    try:
        import ray
    except ImportError:
        raise ValueError("--ray needs Ray, an optional extra: pip install 'hoi-assist-env[ray]'") from None
    return ray


def run_tasks(
    rows: Sequence[RowSpec],
    tasks: Iterable[Task],
    config: AssistConfig,
    on_result: Callable[[dict], None],
    workers: int = 1,
    ray_address: str | None = None,
    progress: bool = True,
    on_step: Callable | None = None,
    env_options: dict | None = None,
) -> None:
    """Run ``tasks`` and hand each outcome (``{"task", "result", "error"}``) to ``on_result``.

    ``env_options``: further :class:`~hoi_assist_env.envs.hoi_assist.HOIAssistEnv` arguments
    (a ``controller_factory`` for tests; it must be importable by name for other processes).
    """
    env_options = dict(env_options or {})
    tasks = list(tasks)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    if on_step is not None and (workers > 1 or ray_address is not None):
        raise ValueError("per-step callbacks (--rerun) need workers=1 and no Ray")
    key = f"run-{os.getpid()}-{time.time_ns()}"
    cfg = {k: getattr(config, k) for k in AssistConfig.__dataclass_fields__}
    bar = tqdm(total=len(tasks), desc="episodes", unit="ep", disable=not progress)

    def report(outcome: dict) -> None:
        on_result(outcome)
        bar.update()
        bar.set_postfix(row=outcome["task"].row, refresh=False)

    try:
        if ray_address is not None:
            _run_ray(key, rows, cfg, env_options, tasks, ray_address, report)
        elif workers == 1:
            _install(key, rows, cfg, env_options)
            try:
                for task in tasks:
                    report(_run_one(key, task, on_step))
            finally:
                _close_all(key)
        else:
            _run_pool(key, rows, cfg, env_options, tasks, workers, report)
    finally:
        bar.close()


def _run_pool(key, rows, cfg, env_options, tasks, workers, report) -> None:
    """A spawn pool; when a worker dies, the episodes the broken pool lost run again one at a
    time in single-worker pools, so the one that kills its process is found and reported."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")  # one thread per worker; the children inherit it
    lost = _pool_round(key, rows, cfg, env_options, tasks, workers, report)
    for task in lost:  # isolated: a death now is this task's own
        if _pool_round(key, rows, cfg, env_options, [task], 1, report):
            report({"task": task, "result": None, "error": "the worker process running it died"})


def _pool_round(key, rows, cfg, env_options, tasks, workers, report) -> list[Task]:
    """Run ``tasks`` in one pool; returns those lost to a broken pool (a worker that died)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    lost: list[Task] = []
    with ProcessPoolExecutor(
        max_workers=min(workers, len(tasks)),
        mp_context=multiprocessing.get_context("spawn"),
        initializer=_pool_init,
        initargs=(key, rows, cfg, env_options),
    ) as pool:
        futures = {pool.submit(_pool_run, key, task): task for task in tasks}

        def collect(done) -> None:
            for future in done:
                try:
                    report(future.result())
                except BrokenProcessPool:
                    lost.append(futures[future])

        try:
            collect(as_completed(futures))
        except KeyboardInterrupt:
            running = [f for f in futures if not f.cancel() and not f.done()]
            print(
                f"\ninterrupted: finishing the {len(running)} running episode(s) to keep them "
                "(Ctrl-C again to stop at once)",
                file=sys.stderr,
            )
            try:
                collect(as_completed(running))
            except KeyboardInterrupt:
                for child in multiprocessing.active_children():
                    child.terminate()
            raise
    return lost


def _run_ray(key, rows, cfg, env_options, tasks, address, report) -> None:
    ray = ray_module()
    if not ray.is_initialized():
        check_ray_address(address)
        try:
            ray.init(address=address, log_to_driver=False)
        except Exception as err:  # noqa: BLE001 - Ray raises ConnectionError and others
            raise ValueError(f"cannot reach a Ray cluster at {address}: {err}") from None

    @ray.remote(num_cpus=1)
    def remote(run_key, rows_, cfg_, options_, task):
        os.environ.setdefault("MUJOCO_GL", "egl")
        _install(run_key, rows_, cfg_, options_)
        return _run_one(run_key, task)

    rows_ref = ray.put(list(rows))
    refs = {remote.remote(key, rows_ref, cfg, env_options, task): task for task in tasks}
    waiting = list(refs)
    try:
        while waiting:
            ready, waiting = ray.wait(waiting, num_returns=1)
            for ref in ready:
                try:
                    report(ray.get(ref))
                except Exception as err:  # noqa: BLE001 - a worker that died, a lost node
                    report({"task": refs[ref], "result": None, "error": f"Ray task failed: {err}"})
    except KeyboardInterrupt:
        for ref in waiting:
            ray.cancel(ref, force=True)
        raise
