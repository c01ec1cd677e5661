"""The fetch benchmark: N seeded fetch-and-deliver trials, scored from the simulator's truth.

Trial ``i`` of a run with seed ``S`` uses seed ``S + i`` for everything: which object (one of
:data:`BENCH_OBJECTS`), where it starts (the counter's front half for every object; the low
shelf's front for the round ones, half of the time), the world's seeded jitter and the robot's
random start pose (its heading is uniform, so the object often starts outside the camera's view).
The rest of the default layout stays where it is, except that the laptop and the notebook stand
at the back of the counter as in the environment's daily scenario
(:data:`hoi_assist_env.envs.scenario.OFF_TABLE`), so the table holds only the mug when it is not
the target; the target keeps its own and each neighbour's footprint radius plus 3 cm from every
other object on its surface (:func:`trial_layout`).

A trial succeeds when the controller reports DONE and the object rests upright (tilt under 10
degrees) on the table inside the reach zone. Its time per fetch is, as ``design/metrics.md``
defines it, the simulated time from the request to the delivery (the controller's ``delivered``
event: the object set down in the zone and released, the hand lifted clear of it); the time to
DONE (the robot has also retreated from the table) is recorded too (``time_to_done_s``).
Failures are counted by the controller's cause
(``robot.status.FAILURE_CAUSES``: ``not_found``, ``unreachable``, ``fallen``, ``slipped``, ``dropped``,
``timeout``) or ``misplaced`` (DONE, but
the object is not upright in the zone).
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from hoi_assist_env.envs.scenario import OFF_TABLE, footprint_radii
from hoi_assist_env.evaluation.files import write_atomic
from hoi_assist_env.evaluation.provenance import provenance
from hoi_assist_env.perception.modes import check_perception_mode
from hoi_assist_env.timing import CONTROL_HZ, steps_per_update
from hoi_assist_env.world import build_world
from hoi_assist_env.world.layout import ObjectLayout, Placement, default_layout

#: Objects the benchmark fetches: every fetchable object that rests on a surface.
BENCH_OBJECTS: tuple[str, ...] = ("can", "bottle", "cup", "mug", "biscuit_box", "tube_rack")
#: Objects that may also start on the low shelf (round: grasped from the side there).
SHELF_OBJECTS: tuple[str, ...] = ("can", "bottle", "cup")
#: Request label per object (the vocabulary tuple a predictor would send).
REQUEST_LABELS: dict[str, tuple[str, str]] = {
    "can": ("pick_up", "can"),
    "bottle": ("approach", "bottle"),
    "cup": ("wait", "cup"),
    "mug": ("pick_up", "mug"),
    "biscuit_box": ("pick_up", "biscuit_box"),
    "tube_rack": ("approach", "test_tube"),
}


#: Gap (m) kept between the target's footprint and any other object's on its surface.
PLACEMENT_GAP_M = 0.03


#: Placements the benchmark changes besides :data:`OFF_TABLE`: the default layout's phone stand
#: stands at the counter's front right, where the laptop moved off the table would overlap it (an
#: earlier version flung the stand and the phone onto the floor at the first step of every trial);
#: it goes to the back of the counter between the laptop and the notebook.
BENCH_FIXED: dict[str, Placement] = {"phone_stand": Placement("counter", dx=0.12, dy=-0.08, yaw=3.1416)}


def check_no_overlap(placements: dict[str, Placement]) -> None:
    """Raise ValueError if two objects on one surface are closer than their footprint radii."""
    radii = footprint_radii()
    items = [
        (n, p) for n, p in placements.items() if p.surface in ("counter", "table", "shelf_low", "shelf_high")
    ]
    for i, (a, pa) in enumerate(items):
        for b, pb in items[i + 1 :]:
            if pa.surface == pb.surface and np.hypot(pa.dx - pb.dx, pa.dy - pb.dy) < radii[a] + radii[b]:
                raise ValueError(f"{a} and {b} overlap on the {pa.surface}: {pa} / {pb}")


def trial_layout(rng: np.random.Generator, obj: str) -> tuple[ObjectLayout, str]:
    """The default layout with ``obj`` moved to a random spot; returns (layout, surface).

    The spot keeps the two objects' footprint radii plus :data:`PLACEMENT_GAP_M` between the
    target's origin and every other object's on the same surface (an earlier version kept only
    12 cm between origins, and a biscuit box could start inside the laptop or the phone stand:
    the solver flung it out at the first step).
    """
    radii = footprint_radii()
    base = dict(default_layout().placements)
    base.update(OFF_TABLE["daily"])
    base.update(BENCH_FIXED)
    surface = "shelf_low" if obj in SHELF_OBJECTS and rng.random() < 0.5 else "counter"
    others = [
        (p.dx, p.dy, radii[obj] + radii[n] + PLACEMENT_GAP_M)
        for n, p in base.items()
        if p.surface == surface and n != obj and base.get(n) is not None and n not in ("phone", "test_tube")
    ]
    for _ in range(200):
        if surface == "counter":
            dx, dy = rng.uniform(-0.20, -0.08), rng.uniform(-0.55, 0.55)
        else:
            dx, dy = rng.uniform(-0.38, 0.38), rng.uniform(-0.10, -0.03)
        if all(np.hypot(dx - ox, dy - oy) >= gap for ox, oy, gap in others):
            break
    else:
        raise RuntimeError(f"no free spot for {obj} on the {surface} in 200 draws")
    base[obj] = replace(
        base[obj], surface=surface, dx=float(dx), dy=float(dy), yaw=float(rng.uniform(-0.3, 0.3))
    )
    if obj == "tube_rack":
        base["test_tube"] = Placement("tube_rack", slot=1)
    check_no_overlap(base)
    return ObjectLayout(base), surface


def run_trial(
    seed: int, perception: str = "camera", timeout_s: float = 90.0, subject: int = 1, ik_rate_hz: float = 30.0
) -> dict:
    """One seeded trial; returns its record (see the module docstring). ``ik_rate_hz``: the
    controller's IK rate (:class:`~hoi_assist_env.robot.controller.FetchDeliverController`)."""
    from hoi_assist_env.envs.safety import SafetyMonitor
    from hoi_assist_env.robot import ControllerStatus, FetchDeliverController

    rng = np.random.default_rng(seed)
    obj = BENCH_OBJECTS[int(rng.integers(len(BENCH_OBJECTS)))]
    layout, surface = trial_layout(rng, obj)
    world = build_world(subject, layout=layout, seed=seed)
    controller = FetchDeliverController(
        world, perception=perception, seed=seed, timeout_s=timeout_s, ik_rate_hz=ik_rate_hz
    )
    referee = SafetyMonitor(world)  # contacts measured in the simulation, not by the controller
    start = world.object_position(obj)
    wall = time.perf_counter()
    result = controller.request(REQUEST_LABELS[obj])
    t0 = float(world.data.time)
    steps = 0
    limit = int((timeout_s + 5.0) / world.control_dt)
    while controller.busy and steps < limit:
        world.step(controller.step())
        referee.update()
        steps += 1
    wall = time.perf_counter() - wall
    pos = world.object_position(obj)
    z_axis = world.data.xmat[world.index.object_body[obj]].reshape(3, 3)[:, 2]
    upright = bool(z_axis[2] > np.cos(np.deg2rad(10.0)))
    resting = abs(pos[2] - world.reach_zone.centre[2]) < 0.01
    in_zone = world.reach_zone.contains(pos)
    done = controller.status == ControllerStatus.DONE
    success = bool(done and upright and resting and in_zone)
    cause = None if success else ("misplaced" if done else (controller.reason or "unknown"))
    solve = controller.ik_solve_times()
    delivered = next((e.time_s for e in controller.events if e.kind == "delivered" and e.object == obj), None)
    return {
        "seed": int(seed),
        "object": obj,
        "surface": surface,
        "start_position": [round(float(v), 4) for v in start],
        "robot_start": [round(float(v), 4) for v in world.model.key_qpos[0][world.index.base_qpos]],
        "accepted": bool(result.accepted),
        "success": success,
        "failure": cause,
        "time_s": delivered - t0 if delivered is not None else float(world.data.time) - t0,
        "time_to_done_s": float(world.data.time) - t0,
        "final_position": [round(float(v), 4) for v in pos],
        "upright": upright,
        "in_zone": bool(in_zone),
        "recoveries": dict(controller.recoveries),
        "human_contacts": int(referee.contacts),
        "human_contact_peak_n": float(referee.peak_force_n),
        "ik_solve_ms": [float(v) * 1e3 for v in solve],
        "wall_s": wall,
        "events": [
            {"time_s": round(e.time_s, 3), "kind": e.kind, "object": e.object, "detail": e.detail}
            for e in controller.events
        ],
    }


def benchmark_fetch(
    trials: int = 50,
    seed: int = 0,
    perception: str = "camera",
    timeout_s: float = 90.0,
    progress: bool = True,
    ik_rate_hz: float = 30.0,
) -> dict:
    """Run ``trials`` trials (seeds ``seed`` .. ``seed + trials - 1``) and summarise them."""
    if trials < 1:
        raise ValueError(f"trials must be >= 1, got {trials}")
    check_perception_mode(perception)
    steps_per_update(ik_rate_hz, "ik_rate_hz")
    records = []
    for i in range(trials):
        rec = run_trial(seed + i, perception, timeout_s, ik_rate_hz=ik_rate_hz)
        records.append(rec)
        if progress:
            print(
                f"  trial {i + 1}/{trials} seed {seed + i} {rec['object']:<11} on {rec['surface']:<9} "
                f"{'ok ' if rec['success'] else 'FAIL'} {rec['time_s']:5.1f} s sim, {rec['wall_s']:5.1f} s wall"
                + ("" if rec["success"] else f" ({rec['failure']})"),
                flush=True,
            )
    results = summarise(records, perception=perception, seed=seed, timeout_s=timeout_s)
    if ik_rate_hz != CONTROL_HZ:  # results of the default rate keep their keys
        results["ik_rate_hz"] = float(ik_rate_hz)
    return results


def summarise(records: list[dict], perception: str, seed: int, timeout_s: float) -> dict:
    """The figures of the issue from trial records."""
    from hoi_assist_env.robot.status import FAILURE_CAUSES

    ok = [r for r in records if r["success"]]
    times = np.array([r["time_s"] for r in ok]) if ok else np.zeros(0)
    failures: dict[str, int] = {c: 0 for c in (*FAILURE_CAUSES, "misplaced")}
    for r in records:
        if not r["success"]:
            failures[r["failure"]] = failures.get(r["failure"], 0) + 1
    recoveries: dict[str, int] = {}
    for r in records:
        for k, v in r["recoveries"].items():
            recoveries[k] = recoveries.get(k, 0) + v
    solve = np.concatenate([np.asarray(r["ik_solve_ms"]) for r in records]) if records else np.zeros(0)
    sim = float(sum(r.get("time_to_done_s", r["time_s"]) for r in records))
    wall = float(sum(r["wall_s"] for r in records))
    per_object = {}
    for r in records:
        o = per_object.setdefault(r["object"], {"trials": 0, "successes": 0})
        o["trials"] += 1
        o["successes"] += int(r["success"])
    return {
        "benchmark": "fetch",
        "trials": len(records),
        "seed": seed,
        "perception": perception,
        "timeout_s": timeout_s,
        "success_rate": len(ok) / max(len(records), 1),
        "time_per_fetch_s": {
            "median": float(np.median(times)) if len(times) else None,
            "mean": float(np.mean(times)) if len(times) else None,
            "std": float(np.std(times)) if len(times) else None,
            "to_done_median": float(np.median([r.get("time_to_done_s", r["time_s"]) for r in ok]))
            if ok
            else None,
            "paper_real_robot": {"mean": 76.0, "std": 16.2},
            "note": "successful trials, simulated seconds from the request to the delivery",
        },
        "failures": failures,
        "recoveries": recoveries,
        "human_contacts": int(sum(r["human_contacts"] for r in records)),
        "human_contact_peak_n": float(max((r["human_contact_peak_n"] for r in records), default=0.0)),
        "ik_solve_ms": {
            "median": float(np.median(solve)) if len(solve) else None,
            "p99": float(np.percentile(solve, 99)) if len(solve) else None,
        },
        "per_object": per_object,
        "simulated_s": sim,
        "wall_s": wall,
        "real_time_factor": sim / wall if wall > 0 else None,
        **provenance(),
        "trials_detail": [{k: v for k, v in r.items() if k != "ik_solve_ms"} for r in records],
    }


def write_results(results: dict, out: str | Path) -> Path:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "results.json", json.dumps(results, indent=2))
    return out


def format_summary(r: dict) -> str:
    t = r["time_per_fetch_s"]
    fmt = lambda v: "n/a" if v is None else f"{v:.1f}"  # noqa: E731
    lines = [
        f"fetch benchmark: {r['trials']} trials, seed {r['seed']}, perception {r['perception']}"
        + (f", IK at {r['ik_rate_hz']:g} Hz" if "ik_rate_hz" in r else ""),
        f"  success rate        {100 * r['success_rate']:.0f}%",
        f"  time per fetch (s)  median {fmt(t['median'])}, mean {fmt(t['mean'])}, std {fmt(t['std'])}"
        f"  (request to delivery; paper's real robot: mean 76, std 16.2); to DONE median "
        f"{fmt(t.get('to_done_median'))}",
        "  failures            " + ", ".join(f"{k} {v}" for k, v in r["failures"].items()),
        "  recoveries          " + ", ".join(f"{k} {v}" for k, v in r["recoveries"].items()),
        f"  robot-human contacts {r['human_contacts']} (peak {r['human_contact_peak_n']:.1f} N)",
        f"  IK solve per step   median {r['ik_solve_ms']['median']:.2f} ms, p99 {r['ik_solve_ms']['p99']:.2f} ms",
        "  per object          "
        + ", ".join(f"{k} {v['successes']}/{v['trials']}" for k, v in sorted(r["per_object"].items())),
        f"  simulated {r['simulated_s']:.0f} s in {r['wall_s']:.0f} s wall ({r['real_time_factor']:.1f}x real time)",
    ]
    return "\n".join(lines)
