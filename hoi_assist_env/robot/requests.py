"""Which requests the robot takes: the one place a label becomes the object to carry.

:class:`RequestRules` turns a request (a vocabulary label id or an ``(action, object)`` tuple)
into the object the robot carries (:func:`~hoi_assist_env.robot.grasp.fetch_target`: the test
tube in its rack) or the reason it is refused, and remembers failed fetches so that a retry that
would fail at once is refused cheaply (:data:`RETRY_AFTER_S`). Where an object lies, the rules
know from the robot's last sighting of it (:meth:`~hoi_assist_env.robot.perception.Perception.
last_seen`), never from the simulator: an object not seen yet is tried.
"""

from __future__ import annotations

import numpy as np

from hoi_assist_env.robot.grasp import ROUND, fetch_target, surface_of
from hoi_assist_env.robot.perception import Perception
from hoi_assist_env.vocabulary import LABELS
from hoi_assist_env.world.builder import World
from hoi_assist_env.world.objects import OBJECTS

#: A fetch that failed is refused again for this long (s) unless the object was seen since, 2 cm
#: or more from where it was last seen before the failure.
RETRY_AFTER_S = 20.0
#: How far (m) a later sighting must lie from the one before a failure to count as moved.
MOVED_M = 0.02


def named_object(label) -> tuple[str | None, str | None]:
    """(object named by ``label``, None) or (None, why the label is not a valid request)."""
    if isinstance(label, (int, np.integer)) and not isinstance(label, bool):
        if not 0 <= int(label) < len(LABELS):
            return None, f"label id {label} out of range 0..{len(LABELS) - 1}"
        return LABELS[int(label)][1], None
    if isinstance(label, tuple) and len(label) == 2:
        if tuple(label) not in LABELS:
            return None, f"unknown label {tuple(label)!r}; valid labels: {list(LABELS)}"
        return label[1], None
    return None, f"a request is a label id (int) or an (action, object) tuple, got {label!r}"


class RequestRules:
    """The request rules of one robot in one world, with the memory of its failed fetches.

    Args:
        world: the world (which objects exist; the time).
        perception: the robot's perception, whose last sightings say where objects lie.
    """

    def __init__(self, world: World, perception: Perception) -> None:
        self.world = world
        self.perception = perception
        self._failed: dict[str, tuple[np.ndarray | None, str, float]] = {}

    def reset(self) -> None:
        """Forget the failed fetches (a new episode)."""
        self._failed.clear()

    def carried(self, label) -> tuple[str | None, str | None, str | None]:
        """(named object, object to carry, None) or (named object or None, None, reason refused)."""
        named, bad = named_object(label)
        obj = None
        if bad is None:
            obj, bad = fetch_target(named)
        if bad is None and obj not in self.world.index.object_body:
            bad = f"{obj} is not in this world; present: {list(self.world.index.object_names)}"
        return named, (None if bad is not None else obj), bad

    def cannot_retry(self, obj: str, held: str | None, held_failure: str | None) -> str | None:
        """Why a new fetch of ``obj`` would fail at once (None: it may be tried).

        - The robot still holds another object (``held``) whose delivery failed
          (``held_failure``): it is delivered first (ask for it again) -- the hand is not free.
        - ``obj`` was last seen on no surface the robot picks from (dropped on the floor), or on
          a shelf where only round objects are grasped (from the side).
        - Its last fetch failed less than :data:`RETRY_AFTER_S` ago and it has not been seen
          elsewhere (:data:`MOVED_M`) since.
        """
        if held is not None and held != obj:
            return f"holding {held}, whose delivery failed ({held_failure}); ask for {held} again to retry it"
        if held == obj:
            return None
        seen = self.perception.last_seen(obj)
        if seen is not None:
            surface = surface_of(self.world, seen[0])
            if surface is None:
                return (
                    f"{obj} was last seen off the table, the counter and the shelves (dropped?); "
                    "it cannot be picked up"
                )
            if surface.startswith("shelf") and obj not in ROUND:
                return (
                    f"{obj} is on the {surface}: the board above leaves no room for a grasp from above and "
                    f"only round objects ({', '.join(r for r in ROUND if OBJECTS[r].holder is None)}) "
                    "are grasped from the side there"
                )
        failed = self._failed.get(obj)
        if failed is not None:
            where, cause, when = failed
            now = float(self.world.data.time)
            moved = (
                seen is not None
                and seen[1] > when
                and (where is None or np.linalg.norm(seen[0] - where) >= MOVED_M)
            )
            if now - when < RETRY_AFTER_S and not moved:
                return (
                    f"the fetch of {obj} failed ({cause}) {now - when:.0f} s ago and it has not been seen "
                    f"elsewhere since; retry after {RETRY_AFTER_S:.0f} s"
                )
        return None

    def failed(self, obj: str, cause: str) -> None:
        """Note that the fetch of ``obj`` failed now (with ``cause``), where it was last seen."""
        seen = self.perception.last_seen(obj)
        self._failed[obj] = (None if seen is None else seen[0], cause, float(self.world.data.time))
