"""One assistance episode's set-up: the human's script and where every object starts.

The human sits at the table and runs a script sampled from their habits. Of the objects the
script needs, those the robot can fetch (:data:`FETCH_CANDIDATES`) and that the first activity
does not need each start *away* -- on the counter or the low shelf, out of reach -- with
probability ``p_away``, and at least one always does, so every episode asks for assistance and
anticipation has the first activity's duration to pay off (when the first activity needs every
fetchable object, any of them may start away). Everything else starts at its
:func:`~hoi_assist_env.world.layout.table_layout` place within reach. The phone stays in its
stand on the table and the test tube in its rack: the rack is what the robot fetches when the
tube is needed. In the daily set the laptop and notebook, which its scripts never use, stand at
the back of the counter, so the table keeps room for deliveries.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from hoi_assist_env.human.driver import required_in_reach
from hoi_assist_env.human.grammar import ACTIVITY_SETS, IDLE, sample_script
from hoi_assist_env.human.subjects import SubjectProfile
from hoi_assist_env.world.layout import ObjectLayout, Placement, table_layout

#: Objects that may start away, per activity set, and the needed object each one brings.
FETCH_CANDIDATES: dict[str, dict[str, str]] = {
    "daily": {"mug": "mug", "can": "can", "biscuit_box": "biscuit_box"},
    "lab": {"bottle": "bottle", "cup": "cup", "test_tube": "tube_rack"},
}

#: Where away objects are put: surface -> (dx range, dy range) of allowed offsets, metres --
#: the front of the counter and of the low shelf, the regions the fetch benchmark
#: (``evaluation/fetch.py``) draws from, so its success rate applies here.
AWAY_REGIONS: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {
    "counter": ((-0.20, -0.08), (-0.55, 0.55)),
    "shelf_low": ((-0.38, 0.38), (-0.10, -0.03)),
}

#: Objects that may stand on the low shelf (round: grasped from the side there); others use the counter.
SHELF_OBJECTS: tuple[str, ...] = ("can", "bottle", "cup")

#: Objects a set does not use that would crowd the table: kept at the back of the counter.
OFF_TABLE: dict[str, dict[str, Placement]] = {
    "daily": {
        "laptop": Placement("counter", dx=0.10, dy=0.38),
        "notebook": Placement("counter", dx=0.12, dy=-0.40),
    },
}

#: Smallest gap (m) between two objects' footprints (radii about their origins) on one surface.
MIN_GAP_M = 0.03


@functools.lru_cache(maxsize=1)
def footprint_radii() -> dict[str, float]:
    """Horizontal radius (m) of each object's footprint about its origin, from its geoms.

    Away objects keep the two radii plus :data:`MIN_GAP_M` from every other object on their
    surface (a fixed 15 cm between origins let a biscuit box start inside the laptop).
    """
    from hoi_assist_env.world import build_world
    from hoi_assist_env.world.geometry import geom_corners_in_body

    world = build_world(1)
    out = {}
    for name in world.index.object_names:
        corners = geom_corners_in_body(world.model, world.index.object_geoms(name))
        out[name] = float(np.max(np.linalg.norm(corners[:, :2], axis=1))) if len(corners) else 0.0
    return out


@dataclass(frozen=True)
class Scenario:
    """What one episode starts from.

    Attributes:
        subject_id: the subject (1..6).
        activity_set: ``"daily"`` or ``"lab"``.
        script: planned segment label ids.
        layout: every object's starting placement.
        away: the objects that start out of reach (body names), sorted.
        needed: the objects the script needs within reach at some point, sorted.
    """

    subject_id: int
    activity_set: str
    script: tuple[int, ...]
    layout: ObjectLayout
    away: tuple[str, ...]
    needed: tuple[str, ...]


def needed_objects(script: list[int] | tuple[int, ...]) -> tuple[str, ...]:
    """Objects that some segment of ``script`` needs within reach, sorted."""
    return tuple(sorted({obj for label in script for obj in required_in_reach(label)}))


def _first_activity(script: list[int] | tuple[int, ...]) -> dict[str, int]:
    """Object -> index of the first activity (0-based; activities end at ``idle``) that needs it."""
    first: dict[str, int] = {}
    activity = -1
    for label in script:
        if label == IDLE:
            activity += 1
            continue
        for obj in required_in_reach(label):
            first.setdefault(obj, max(activity, 0))
    return first


def _away_placement(
    rng: np.random.Generator, taken: dict[str, list[tuple[np.ndarray, float]]], name: str
) -> Placement:
    surfaces = list(AWAY_REGIONS) if name in SHELF_OBJECTS else ["counter"]
    radius = footprint_radii()[name]
    for _ in range(200):
        surface = surfaces[int(rng.integers(len(surfaces)))]
        (x0, x1), (y0, y1) = AWAY_REGIONS[surface]
        offset = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])
        if all(np.linalg.norm(offset - o) >= radius + r + MIN_GAP_M for o, r in taken[surface]):
            taken[surface].append((offset, radius))
            return Placement(
                surface, dx=float(offset[0]), dy=float(offset[1]), yaw=float(rng.uniform(-0.4, 0.4))
            )
    raise RuntimeError(f"no free spot for {name!r} on {surfaces}")  # pragma: no cover - spacing leaves room


def sample_scenario(
    rng: np.random.Generator,
    subject: SubjectProfile,
    activity_set: str = "daily",
    n_activities: int = 3,
    p_away: float = 0.5,
) -> Scenario:
    """Sample a script and a layout for one episode (see the module docstring)."""
    if activity_set not in ACTIVITY_SETS:
        raise ValueError(f"unknown activity set {activity_set!r}; valid: {list(ACTIVITY_SETS)}")
    if not 0.0 <= p_away <= 1.0:
        raise ValueError(f"p_away must be in [0, 1], got {p_away}")
    script = sample_script(rng, subject.habits, activity_set, n_activities)
    needed = needed_objects(script)
    candidates = FETCH_CANDIDATES[activity_set]
    first_activity = _first_activity(script)
    fetchable_needed = [obj for obj in needed if obj in candidates and first_activity[obj] >= 1]
    if not fetchable_needed:  # everything is needed in the first activity: any of it may be away
        fetchable_needed = [obj for obj in needed if obj in candidates]
    draws = rng.random(len(fetchable_needed)) < p_away
    if fetchable_needed and not draws.any():
        draws[int(rng.integers(len(fetchable_needed)))] = True
    away_bodies = sorted(candidates[obj] for obj, away in zip(fetchable_needed, draws) if away)

    placements = dict(table_layout(activity_set).jittered(rng).placements)
    placements.update(OFF_TABLE.get(activity_set, {}))
    taken: dict[str, list[tuple[np.ndarray, float]]] = {s: [] for s in AWAY_REGIONS}
    radii = footprint_radii()
    for name, p in placements.items():
        if p.surface in taken and name not in away_bodies:
            taken[p.surface].append((np.array([p.dx, p.dy]), radii[name]))
    for name in away_bodies:
        placements[name] = _away_placement(rng, taken, name)
    return Scenario(
        subject_id=subject.subject_id,
        activity_set=activity_set,
        script=tuple(int(s) for s in script),
        layout=ObjectLayout(placements),
        away=tuple(away_bodies),
        needed=needed,
    )
