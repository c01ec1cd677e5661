"""One assistance episode's set-up: the human's script and where every object starts.

Two scenarios exist (:data:`SCENARIOS`); ``HOIAssist-v0`` runs ``v0``, ``HOIAssist-v1`` runs ``v1``.

``v0``: the human sits at the table and runs a script sampled from their habits. Of the objects
the script needs, those the robot can fetch (:data:`FETCH_CANDIDATES`) and that the first
activity does not need each start *away* -- on the counter or the low shelf, out of reach --
with probability ``p_away``, and at least one always does, so every episode asks for assistance
and anticipation has the first activity's duration to pay off (when the first activity needs
every fetchable object, any of them may start away). Everything else starts at its
:func:`~hoi_assist_env.world.layout.table_layout` place within reach. The phone stays in its
stand on the table and the test tube in its rack: the rack is what the robot fetches when the
tube is needed. In the daily set the laptop and notebook, which its scripts never use, stand at
the back of the counter, so the table keeps room for deliveries.

``v1`` (anticipation has to pay): the script follows the subject's *routine*
(:mod:`hoi_assist_env.human.routines`): 4-8 activities, each chosen from the previous one, with
long activities that need nothing the robot fetches (talking on the phone; working on the laptop
and solving on the notebook) lasting 15-90 s. The kitchen -- the front of the counter and of
the low shelf -- holds every fetchable object of the set's kitchen (:data:`KITCHEN`: all six in
``daily``, all but the biscuit box in ``lab``) that is not on the table: each object the script
needs starts away with probability ``p_away`` (at least one always; the first activity's objects
too), and every kitchen object the script never needs starts away as a *distractor* (at least
three per episode in ``daily``, two in ``lab``: the other set's objects). Fetching a distractor
is a wrong fetch.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from hoi_assist_env.human.grammar import ACTIVITY_SETS, IDLE, sample_script
from hoi_assist_env.human.routines import V1_ACTIVITIES, routine_of, sample_routine_script
from hoi_assist_env.human.subjects import SubjectProfile
from hoi_assist_env.vocabulary import required_in_reach
from hoi_assist_env.world.layout import ObjectLayout, Placement, table_layout
from hoi_assist_env.world.objects import FETCHED_FOR

#: The scenarios, oldest first: ``v0`` (HOIAssist-v0), ``v1`` (HOIAssist-v1).
SCENARIOS: tuple[str, ...] = ("v0", "v1")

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

#: v1: the fetchable objects each set's kitchen holds when they are not on the table. ``daily``
#: adds the bottle, the cup and the tube rack (its scripts never use them) to its mug, can and
#: biscuit box; ``lab`` adds the mug and the can (a lab's coffee corner) to its bottle, cup and
#: tube rack. Not the biscuit box: 20 cm long (11 cm clear around it), it found no free spot on
#: the lab table, where the laptop stands in the middle and the notebook on the side the right
#: arm delivers from (``robot.grasp.delivery_pose``), and the fetch timed out (it stays on the
#: high shelf, :data:`STORED_V1`). Vocabulary objects, so requests, observations and forecasts need no new
#: entries; a policy that fetches "everything away" meets all of them.
KITCHEN: dict[str, tuple[str, ...]] = {
    "daily": ("mug", "can", "biscuit_box", "bottle", "cup", "test_tube"),
    "lab": ("bottle", "cup", "test_tube", "mug", "can"),
}

#: v1: the kitchen's slots, (surface, dx, dy) offsets in m: four along the counter's front, two
#: along the low shelf's, one per away object. Each slot was fetched from for every object that
#: may take it, 3 robot starts each (all delivered but for two camera misestimates, since
#: handled); elsewhere the controller failed: a can, cup or bottle near the low shelf's centre or
#: ends, a bottle on the counter (its cap too high for the top grasp), a biscuit box lying along
#: the counter (set down turned, it stalled over the table). With six objects drawn anywhere in
#: :data:`AWAY_REGIONS`, neighbours 10-20 cm apart blocked grasps too.
KITCHEN_SLOTS: tuple[tuple[str, float, float], ...] = (
    ("counter", -0.14, -0.45),
    ("counter", -0.14, -0.15),
    ("counter", -0.14, 0.15),
    ("counter", -0.14, 0.45),
    ("shelf_low", -0.12, -0.065),
    ("shelf_low", 0.14, -0.065),
)
#: v1: objects the set never uses (and that are not in its kitchen), out of the kitchen's way on
#: the high shelf, placed exactly (not jittered: the laptop turned by the table layouts' jitter
#: touched the shelf's back and fell). The one owner of where they stand in v1. With the laptop
#: and the notebook at the ends of the counter, the counter slots were 24 cm apart, and a biscuit
#: box between a cup and the tube rack could not be grasped from the parking pose its neighbours
#: left (30 cm now).
STORED_V1: dict[str, dict[str, Placement]] = {
    "daily": {
        "laptop": Placement("shelf_high", dx=0.22, dy=0.0),
        "notebook": Placement("shelf_high", dx=-0.30, dy=0.0),
    },
    "lab": {
        "biscuit_box": Placement("shelf_high", dx=0.25, dy=0.0),
        "phone_stand": Placement("shelf_high", dx=-0.20, dy=0.0),
    },
}
#: v1: which slots each object may take: round ones the shelf too (grasped from the side there),
#: the bottle the shelf only; the others the counter.
SLOT_SURFACES: dict[str, tuple[str, ...]] = {
    "can": ("counter", "shelf_low"),
    "cup": ("counter", "shelf_low"),
    "bottle": ("shelf_low",),
}
#: v1: a kitchen object's yaw about the vertical is this (default 0) plus up to +-0.4 rad: the
#: biscuit box stands across the counter, as in the default layout.
SLOT_YAW: dict[str, float] = {"biscuit_box": 1.5708}
#: v1: each slot's placement is jittered by up to this much (m) along the surface.
SLOT_JITTER_M = 0.02

#: v1: at least this many fetchable objects the script never needs start away in every episode.
MIN_DISTRACTORS = 2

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
        away: the fetchable objects that start out of reach (body names: ``tube_rack`` for the
            tube), sorted; in ``v1`` the distractors too.
        needed: the objects the script needs within reach at some point, sorted.
        distractors: the away objects (body names) the script never needs (``v1``), sorted.
        hold_s: (min, max) seconds of the long actions' held part (``v1``: the subject's
            routine; None: the datasets' defaults).
        version: the scenario, one of :data:`SCENARIOS`.
    """

    subject_id: int
    activity_set: str
    script: tuple[int, ...]
    layout: ObjectLayout
    away: tuple[str, ...]
    needed: tuple[str, ...]
    distractors: tuple[str, ...] = ()
    hold_s: tuple[tuple[str, tuple[float, float]], ...] | None = None
    version: str = "v0"

    @property
    def hold_durations(self) -> dict[str, tuple[float, float]] | None:
        """:attr:`hold_s` as the mapping :class:`~hoi_assist_env.human.driver.HumanDriver` takes."""
        return None if self.hold_s is None else dict(self.hold_s)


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


def _slot_placements(rng: np.random.Generator, away_bodies: list[str]) -> dict[str, Placement]:
    """v1: every away object in its own :data:`KITCHEN_SLOTS` slot (of the surfaces
    :data:`SLOT_SURFACES` allows it), drawn at random, jittered.

    Objects bound to one surface choose first, so the others always find a slot (at most one
    shelf-only object, the bottle, and three counter-only ones come before the two that may go
    either way).
    """
    allowed = {b: SLOT_SURFACES.get(b, ("counter",)) for b in away_bodies}
    free = [KITCHEN_SLOTS[i] for i in rng.permutation(len(KITCHEN_SLOTS))]
    out = {}
    for name in sorted(away_bodies, key=lambda b: (len(allowed[b]), b)):
        options = [slot for slot in free if slot[0] in allowed[name]]
        if not options:
            raise ValueError(f"{away_bodies} do not fit the kitchen's slots {KITCHEN_SLOTS}")
        surface, dx, dy = options[0]
        free.remove(options[0])
        (x0, x1), (y0, y1) = AWAY_REGIONS[surface]
        jitter = rng.uniform(-SLOT_JITTER_M, SLOT_JITTER_M, size=2)
        out[name] = Placement(
            surface,
            dx=float(np.clip(dx + jitter[0], x0, x1)),
            dy=float(np.clip(dy + jitter[1], y0, y1)),
            yaw=float(SLOT_YAW.get(name, 0.0) + rng.uniform(-0.4, 0.4)),
        )
    return out


def sample_scenario(
    rng: np.random.Generator,
    subject: SubjectProfile,
    activity_set: str = "daily",
    n_activities: int | None = None,
    p_away: float = 0.5,
    scenario: str = "v0",
) -> Scenario:
    """Sample a script and a layout for one episode (see the module docstring).

    ``n_activities``: activities in the script; None is the scenario's default (``v0``: 3;
    ``v1``: drawn uniformly from 4..8).
    """
    if scenario not in SCENARIOS:
        raise ValueError(f"unknown scenario {scenario!r}; valid: {list(SCENARIOS)}")
    if activity_set not in ACTIVITY_SETS:
        raise ValueError(f"unknown activity set {activity_set!r}; valid: {list(ACTIVITY_SETS)}")
    if not 0.0 <= p_away <= 1.0:
        raise ValueError(f"p_away must be in [0, 1], got {p_away}")
    if n_activities is not None and (
        isinstance(n_activities, bool) or int(n_activities) != n_activities or n_activities < 1
    ):
        raise ValueError(f"n_activities must be a positive integer or None, got {n_activities!r}")
    if scenario == "v1":
        return _sample_v1(rng, subject, activity_set, n_activities, p_away)
    script = sample_script(
        rng, subject.habits, activity_set, 3 if n_activities is None else int(n_activities)
    )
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

    return Scenario(
        subject_id=subject.subject_id,
        activity_set=activity_set,
        script=tuple(int(s) for s in script),
        layout=_layout(rng, activity_set, away_bodies),
        away=tuple(away_bodies),
        needed=needed,
    )


def _layout(
    rng: np.random.Generator, activity_set: str, away_bodies: list[str], version: str = "v0"
) -> ObjectLayout:
    """The set's table layout (jittered) with ``away_bodies`` moved into the kitchen.

    ``v0``: anywhere in :data:`AWAY_REGIONS`, footprints apart; ``v1``: one slot each.
    """
    placements = dict(table_layout(activity_set, version).jittered(rng).placements)
    if version == "v1":
        placements.update(STORED_V1.get(activity_set, {}))
        placements.update(_slot_placements(rng, away_bodies))
        return ObjectLayout(placements)
    placements.update(OFF_TABLE.get(activity_set, {}))
    taken: dict[str, list[tuple[np.ndarray, float]]] = {s: [] for s in AWAY_REGIONS}
    radii = footprint_radii()
    for name, p in placements.items():
        if p.surface in taken and name not in away_bodies:
            taken[p.surface].append((np.array([p.dx, p.dy]), radii[name]))
    for name in away_bodies:
        placements[name] = _away_placement(rng, taken, name)
    return ObjectLayout(placements)


def _sample_v1(
    rng: np.random.Generator,
    subject: SubjectProfile,
    activity_set: str,
    n_activities: int | None,
    p_away: float,
) -> Scenario:
    routine = routine_of(subject.subject_id, activity_set)
    lo, hi = V1_ACTIVITIES
    n = int(rng.integers(lo, hi + 1)) if n_activities is None else int(n_activities)
    script = sample_routine_script(rng, subject, routine, n)
    needed = needed_objects(script)
    kitchen = KITCHEN[activity_set]
    fetchable_needed = [obj for obj in kitchen if obj in needed]
    draws = rng.random(len(fetchable_needed)) < p_away
    if fetchable_needed and not draws.any():
        draws[int(rng.integers(len(fetchable_needed)))] = True
    needed_away = [obj for obj, away in zip(fetchable_needed, draws) if away]
    return v1_scenario(rng, subject, activity_set, script, needed_away)


def v1_scenario(
    rng: np.random.Generator,
    subject: SubjectProfile,
    activity_set: str,
    script: list[int] | tuple[int, ...],
    needed_away: list[str] | tuple[str, ...],
) -> Scenario:
    """A ``v1`` set-up for a given script: ``needed_away`` (vocabulary objects the script needs)
    start in the kitchen with every object of ``KITCHEN[activity_set]`` the script never needs;
    the rest of the set's table layout within reach; the subject's routine's long durations.

    Replays or hand-made episodes use it directly (``env.reset(options={"scenario": ...})``);
    :func:`sample_scenario` draws ``script`` and ``needed_away`` first.
    """
    if activity_set not in KITCHEN:
        raise ValueError(f"unknown activity set {activity_set!r}; valid: {list(KITCHEN)}")
    needed = needed_objects(script)
    kitchen = KITCHEN[activity_set]
    wrong = sorted(set(needed_away) - (set(kitchen) & set(needed)))
    if wrong:
        raise ValueError(
            f"needed_away {wrong} are not objects of the {activity_set!r} kitchen the script needs; "
            f"valid: {sorted(set(kitchen) & set(needed))}"
        )
    distractors = sorted(FETCHED_FOR.get(obj, obj) for obj in kitchen if obj not in needed)
    if len(distractors) < MIN_DISTRACTORS:
        raise ValueError(
            f"the script needs {sorted(set(kitchen) & set(needed))}: fewer than {MIN_DISTRACTORS} "
            f"of the kitchen's {list(kitchen)} are left as distractors"
        )
    away_bodies = sorted([FETCHED_FOR.get(obj, obj) for obj in needed_away] + distractors)
    return Scenario(
        subject_id=subject.subject_id,
        activity_set=activity_set,
        script=tuple(int(s) for s in script),
        layout=_layout(rng, activity_set, away_bodies, "v1"),
        away=tuple(away_bodies),
        needed=needed,
        distractors=tuple(distractors),
        hold_s=tuple(sorted(routine_of(subject.subject_id, activity_set).hold_s.items())),
        version="v1",
    )
