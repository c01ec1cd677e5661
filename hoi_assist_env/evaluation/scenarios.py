"""Scenario statistics: how much time a fetch has, and how predictable the next need is.

Two figures say whether a scenario can measure anticipation (``hoi-assist scenarios`` prints them):

- **Need time** -- for each object that starts away and that the script needs, the seconds from
  the start (the first such object) or from the previous one's first need (the others) to the
  start of the first segment that needs it, on the script's *nominal timeline*: the human's
  motion with everything within reach, so that nobody waits (the fastest the script can run).
  It is the time a robot has for that fetch when it delivered the previous object just in time;
  compare it with the time per fetch (~30 s).
- **Routine entropy** -- per subject, H(next needed fetchable object | current activity) against
  H(next needed object) (:func:`~hoi_assist_env.human.routines.routine_entropy`), over sampled
  scripts: without sequential structure no predictor can beat frequencies.

The nominal timeline plays the episode's script with the episode's motion generator on the
episode's world with the away objects the script needs put back at their table places, driving
the avatar kinematically (``mj_kinematics`` per frame, no physics: phase durations never depend
on it; tested against a physical run).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from hoi_assist_env.envs.hoi_assist import episode_seed
from hoi_assist_env.envs.scenario import Scenario, sample_scenario
from hoi_assist_env.envs.session import AssistConfig, episode_generators
from hoi_assist_env.human.driver import HumanDriver
from hoi_assist_env.human.kinematics import AvatarIK
from hoi_assist_env.human.routines import V1_ACTIVITIES, routine_entropy, routine_of, sample_routine_script
from hoi_assist_env.human.subjects import subject_profile
from hoi_assist_env.vocabulary import required_in_reach
from hoi_assist_env.world.builder import build_world
from hoi_assist_env.world.layout import ObjectLayout, table_layout
from hoi_assist_env.world.objects import BRINGS

N_SUBJECTS = 6


def nominal_timeline(
    scenario: Scenario, motion_rng: np.random.Generator, ik: AvatarIK | None = None, physics: bool = False
) -> np.ndarray:
    """(S + 1,) start time, seconds, of every segment of ``scenario.script`` when nobody waits,
    then the time the script ends.

    ``physics``: step the full simulation instead of kinematics only (slower; the same
    durations up to the motion's dependence on where released objects settle).
    """
    profile = subject_profile(scenario.subject_id)
    table = table_layout(scenario.activity_set, scenario.version)
    placements = dict(scenario.layout.placements)
    for body in scenario.away:
        if body not in scenario.distractors:
            placements[body] = table.placements[body]
    world = build_world(profile.body, layout=ObjectLayout(placements), randomize=False)
    driver = HumanDriver(
        world, profile, list(scenario.script), motion_rng, ik=ik, hold_s=scenario.hold_durations
    )
    starts = np.full(len(scenario.script) + 1, np.nan)
    starts[0] = 0.0
    limit = int(3600 / world.control_dt)
    for _ in range(limit):
        if driver.done:
            break
        index = driver.script_index
        driver.step()
        if physics:
            world.step()
        else:
            mujoco.mj_kinematics(world.model, world.data)
        if driver.waiting_for is not None:
            raise RuntimeError(f"the human waits for {driver.waiting_for} on the nominal timeline")
        if driver.script_index != index:
            starts[driver.script_index] = driver.time
    if not driver.done:
        raise RuntimeError("the script did not finish within an hour")
    return starts


def first_needs(scenario: Scenario, starts: np.ndarray) -> list[tuple[str, float]]:
    """(object, time of its first need) for each away object the script needs, in order of need."""
    needed_away = {BRINGS.get(b, b) for b in scenario.away if b not in scenario.distractors}
    first: dict[str, float] = {}
    for index, label in enumerate(scenario.script):
        for obj in required_in_reach(label):
            if obj in needed_away and obj not in first:
                first[obj] = float(starts[index])
    return sorted(first.items(), key=lambda item: item[1])


def need_times(needs: Sequence[tuple[str, float]]) -> list[float]:
    """The need times of :func:`first_needs`' events: from the start, then from the previous need."""
    times = [t for _, t in needs]
    return [t - prev for t, prev in zip(times, [0.0, *times[:-1]])]


def benchmark_scenarios(
    episodes: int, seed: int, config: AssistConfig
) -> list[tuple[Scenario, np.random.Generator]]:
    """The set-up and motion generator of each episode ``hoi-assist benchmark assist`` plays:
    episode ``i`` is subject ``1 + i % 6`` reset with seed ``seed + i``."""
    out = []
    for i in range(episodes):
        subject = 1 + i % N_SUBJECTS
        scenario_rng, motion_rng, _, _ = episode_generators(episode_seed(seed + i), subject)
        profile = subject_profile(subject)
        scenario = sample_scenario(
            scenario_rng, profile, config.activity_set, config.n_activities, config.p_away, config.scenario
        )
        out.append((scenario, motion_rng))
    return out


def _summary(values: Sequence[float]) -> dict:
    x = np.asarray(values, dtype=float)
    if not x.size:
        return {"n": 0}
    q = np.percentile(x, [10, 25, 50, 75, 90])
    return {
        "n": int(x.size),
        "mean": float(x.mean()),
        "p10": float(q[0]),
        "p25": float(q[1]),
        "median": float(q[2]),
        "p75": float(q[3]),
        "p90": float(q[4]),
        "max": float(x.max()),
    }


def scenario_statistics(
    config: AssistConfig,
    episodes: int = 60,
    seed: int = 0,
    fetch_time_s: float = 30.0,
    entropy_scripts: int = 2000,
    progress: bool = False,
) -> dict:
    """Need times of the benchmark's episodes against ``fetch_time_s``, and routine entropies.

    Returns ``need_time_s`` (summary), ``share_before_one_fetch`` (need times shorter than
    ``fetch_time_s``), ``median_over_fetch``, ``script_s`` (nominal script durations),
    ``entropy`` (per subject, ``v1`` only: routines exist there) and ``per_episode``.
    """
    if not (math.isfinite(fetch_time_s) and fetch_time_s > 0):
        raise ValueError(f"fetch_time_s must be a positive number of seconds, got {fetch_time_s}")
    from tqdm import tqdm

    iks: dict[int, AvatarIK] = {}
    per_episode, all_times, durations = [], [], []
    for i, (scenario, motion_rng) in enumerate(
        tqdm(benchmark_scenarios(episodes, seed, config), desc="nominal timelines", disable=not progress)
    ):
        subject = scenario.subject_id
        ik = iks.setdefault(subject, AvatarIK(subject_profile(subject).body))
        starts = nominal_timeline(scenario, motion_rng, ik)
        needs = first_needs(scenario, starts)
        times = need_times(needs)
        all_times += times
        end = float(starts[-1])
        durations.append(end)
        per_episode.append(
            {
                "episode": i,
                "subject_id": subject,
                "reset_seed": seed + i,
                "away": list(scenario.away),
                "distractors": list(scenario.distractors),
                "first_needs_s": {o: round(t, 2) for o, t in needs},
                "need_times_s": [round(t, 2) for t in times],
                "script_s": round(end, 2),
            }
        )
    summary = _summary(all_times)
    before = float(np.mean(np.asarray(all_times) < fetch_time_s)) if all_times else math.nan
    out = {
        "scenario": config.scenario,
        "activity_set": config.activity_set,
        "episodes": episodes,
        "seed": seed,
        "fetch_time_s": fetch_time_s,
        "need_time_s": summary,
        "share_before_one_fetch": before,
        "median_over_fetch": summary.get("median", math.nan) / fetch_time_s,
        "script_s": _summary(durations),
        "per_episode": per_episode,
    }
    if config.scenario == "v1":
        out["entropy"] = {
            str(s): routine_entropy(
                _sampled_scripts(s, config.activity_set, entropy_scripts, seed), config.activity_set
            )
            for s in range(1, N_SUBJECTS + 1)
        }
    return out


def _sampled_scripts(subject: int, activity_set: str, n: int, seed: int) -> list[list[int]]:
    rng = np.random.default_rng([seed, subject, 17])
    routine = routine_of(subject, activity_set)
    lo, hi = V1_ACTIVITIES
    profile = subject_profile(subject)
    return [sample_routine_script(rng, profile, routine, int(rng.integers(lo, hi + 1))) for _ in range(n)]


def format_statistics(stats: dict) -> str:
    """The printed report of :func:`scenario_statistics`."""
    lines = [
        f"scenario {stats['scenario']}, {stats['activity_set']}: {stats['episodes']} episodes "
        f"(seeds {stats['seed']}..{stats['seed'] + stats['episodes'] - 1}), nominal timelines (nobody waits)"
    ]
    n = stats["need_time_s"]
    if n["n"]:
        lines.append(
            f"need time [s] over {n['n']} needs of away objects: median {n['median']:.1f}, "
            f"p10-p90 {n['p10']:.1f}-{n['p90']:.1f}, mean {n['mean']:.1f}"
        )
        lines.append(
            f"  against a fetch of {stats['fetch_time_s']:.1f} s: median / fetch = {stats['median_over_fetch']:.2f} "
            f"(target >= 1.5), needs sooner than one fetch {100 * stats['share_before_one_fetch']:.0f}% (target >= 20%)"
        )
    d = stats["script_s"]
    lines.append(
        f"script duration [s] (nominal): median {d['median']:.0f}, p90 {d['p90']:.0f}, max {d['max']:.0f}"
    )
    if "entropy" in stats:
        lines.append(
            "routine entropy of the next needed object (bits): subject, H(next | activity), H(next), ratio"
        )
        for s, e in stats["entropy"].items():
            lines.append(
                f"  {s}: {e['conditional']:.2f}  {e['marginal']:.2f}  {e['ratio']:.2f} (target <= 0.60)"
            )
    return "\n".join(lines)
