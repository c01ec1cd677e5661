"""What a planned segment is made of, and what the planner reads of the scene.

A segment's motion is a list of :class:`Phase` s, each a keyframe reached with the
minimum-jerk profile (:func:`~hoi_assist_env.world.geometry.min_jerk`) and an optional event
the driver applies when it is reached (a hand closing on or letting go of an object, a biscuit
taken or eaten). :class:`Scene` and :class:`HandState` are the facts the planner plans from:
objects where they are when the segment starts, the table, the human's head, torso, shoulders
and reach zone, and what each hand holds. World frame, metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Attach:
    """The hand ``side`` closes on ``obj``: from now on the object follows the hand."""

    side: str
    obj: str


@dataclass(frozen=True)
class Release:
    """The hand ``side`` lets go of ``obj``: physics takes the object back."""

    side: str
    obj: str


@dataclass(frozen=True)
class TakeBiscuit:
    """The hand ``side`` takes a biscuit from the box (the box stays where it is)."""

    side: str


@dataclass(frozen=True)
class EatBiscuit:
    """The biscuit in hand ``side`` has been eaten."""

    side: str


Event = Attach | Release | TakeBiscuit | EatBiscuit


@dataclass
class Phase:
    """Move to ``q`` (19,) over ``duration`` seconds (minimum jerk), then apply ``event``."""

    duration: float
    q: np.ndarray
    event: Event | None = None


@dataclass
class ObjectState:
    """Pose and extent of one object when a segment is planned (world frame)."""

    position: np.ndarray  # (3,) origin: centre of the bottom face
    rotation: np.ndarray  # (3, 3)
    height: float  # m, top above the origin

    @property
    def top(self) -> np.ndarray:
        return self.position + self.rotation[:, 2] * self.height

    def at_height(self, fraction: float) -> np.ndarray:
        """Point on the object's axis at ``fraction`` of its height."""
        return self.position + self.rotation[:, 2] * (fraction * self.height)


@dataclass
class Scene:
    """What the planner may read: objects, table height, the human's head."""

    objects: dict[str, ObjectState]
    table_z: float
    head: np.ndarray  # (3,) centre of the head
    torso: np.ndarray  # (3,) torso site
    shoulders: dict[str, np.ndarray]  # side -> (3,)
    reach_centre: np.ndarray = field(default_factory=lambda: np.zeros(3))  # (3,) reach zone centre
    reach_half: np.ndarray = field(default_factory=lambda: np.full(2, np.inf))  # (2,) half extents

    def clip_to_reach(self, point: np.ndarray, margin: float = 0.04) -> np.ndarray:
        """``point`` with x, y moved inside the reach zone shrunk by ``margin``."""
        half = np.maximum(self.reach_half - margin, 0.0)
        out = np.asarray(point, dtype=float).copy()
        out[:2] = np.clip(out[:2], self.reach_centre[:2] - half, self.reach_centre[:2] + half)
        return out


@dataclass
class HandState:
    """What the hands hold: an object name, ``"biscuit"`` or ``None``, per side."""

    held: dict[str, str | None] = field(default_factory=lambda: {"r": None, "l": None})
    origins: dict[str, np.ndarray] = field(default_factory=dict)  # obj -> grasp point at pick-up
    grasp_rotations: dict[str, np.ndarray] = field(default_factory=dict)  # obj -> hand rotation then

    def side_holding(self, obj: str) -> str | None:
        for side, held in self.held.items():
            if held == obj:
                return side
        return None

    def free_side(self, preferred: str) -> str | None:
        other = "l" if preferred == "r" else "r"
        for side in (preferred, other):
            if self.held[side] is None:
                return side
        return None
