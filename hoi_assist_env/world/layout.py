"""Object layouts: where each object starts, on which surface or in which holder.

A :class:`Placement` puts an object's origin (the centre of its bottom face) at an offset
``(dx, dy)`` metres from the centre of a named surface, in world axes, rotated by ``yaw``
radians about the vertical; or into slot ``slot`` of a holder object. Surfaces are the
``surface_<name>`` sites of ``assets/room.xml``: ``table``, ``counter``, ``shelf_low`` and
``shelf_high``. The human's reach zone is part of the table (see ``World.reach_zone``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from hoi_assist_env.world.objects import OBJECTS

SURFACES: tuple[str, ...] = ("table", "counter", "shelf_low", "shelf_high")


@dataclass(frozen=True)
class Placement:
    """Where one object starts.

    Attributes:
        surface: a surface name (:data:`SURFACES`) or a holder object's name.
        dx, dy: offset from the surface centre in world axes, metres (ignored in a holder).
        yaw: rotation about world z, radians (in a holder: relative to the holder).
        slot: slot index when ``surface`` is a holder.
    """

    surface: str
    dx: float = 0.0
    dy: float = 0.0
    yaw: float = 0.0
    slot: int = 0


@dataclass(frozen=True)
class ObjectLayout:
    """A complete starting arrangement: object name -> :class:`Placement`.

    Objects left out of ``placements`` are not added to the world.
    """

    placements: Mapping[str, Placement] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name, placement in self.placements.items():
            if name not in OBJECTS:
                raise ValueError(f"unknown object {name!r} in layout; valid objects: {list(OBJECTS)}")
            where = placement.surface
            if where in SURFACES:
                continue
            if where not in OBJECTS:
                raise ValueError(
                    f"object {name!r} placed on unknown surface {where!r}; valid surfaces: "
                    f"{list(SURFACES)} or a holder object"
                )
            if where not in self.placements:
                raise ValueError(f"object {name!r} is placed in {where!r}, which is not in the layout")
            if self.placements[where].surface not in SURFACES:
                raise ValueError(f"holder {where!r} must itself rest on a surface")

    def __contains__(self, name: object) -> bool:
        return name in self.placements

    def jittered(
        self, rng: np.random.Generator, position_m: float = 0.02, yaw_rad: float = 0.25
    ) -> ObjectLayout:
        """A copy with each surface placement moved by up to ``position_m`` and ``yaw_rad``.

        Objects in holders keep their slot; the holder moves and they move with it.
        """
        moved = {}
        for name in sorted(self.placements):
            p = self.placements[name]
            offset = rng.uniform(-1.0, 1.0, size=3)
            if p.surface in SURFACES:
                p = replace(
                    p,
                    dx=p.dx + position_m * offset[0],
                    dy=p.dy + position_m * offset[1],
                    yaw=p.yaw + yaw_rad * offset[2],
                )
            moved[name] = p
        return ObjectLayout(moved)


def default_layout() -> ObjectLayout:
    """Laptop, notebook and mug on the table; the rest on the counter and the shelf.

    The mug starts inside the reach zone; everything on the counter and shelf is 3.5 m or
    more from the human and must be fetched.
    """
    return ObjectLayout(
        {
            "laptop": Placement("table", dx=0.05, dy=0.22, yaw=0.0),
            "notebook": Placement("table", dx=-0.16, dy=-0.26, yaw=0.1),
            "mug": Placement("table", dx=-0.20, dy=-0.02, yaw=-1.2),
            "can": Placement("counter", dx=-0.05, dy=-0.40, yaw=0.0),
            "biscuit_box": Placement("counter", dx=-0.05, dy=-0.05, yaw=1.5708),
            "phone_stand": Placement("counter", dx=-0.05, dy=0.35, yaw=3.1416),
            "phone": Placement("phone_stand", slot=0),
            "bottle": Placement("shelf_low", dx=-0.25, dy=0.0),
            "cup": Placement("shelf_low", dx=0.10, dy=0.0),
            "tube_rack": Placement("shelf_high", dx=0.0, dy=0.0, yaw=0.0),
            "test_tube": Placement("tube_rack", slot=1),
        }
    )


#: Version ``v1`` of the layouts (scenario ``v1``). The lab table: the laptop stands at the zone's centre,
#: the notebook beside it, the bottle and the cup on the other side, so a human typing or
#: writing keeps their hands well inside the zone, clear of its side rows, where the robot
#: delivers (from the table's sides, reaching only the nearest rows). With the ``v0`` laptop on
#: the +y side, a typing hand blocked every spot the right arm could reach, and deliveries
#: failed or went round to the table's far end.
TABLE_V1: dict[str, dict[str, Placement]] = {
    # The phone stand 2.5 cm farther right: at v0's dy -0.22 the jitter put it on either side of
    # the hand-choice line (motion.SegmentPlanner.choose_side), and left-handed subjects reached
    # across the body for it, 1.5-3 cm off its grasp. The can 2 cm nearer the human: with v0's
    # jitter it could start 4 mm inside the biscuit box. (Where scenario v1 keeps the objects a
    # set never uses: ``envs.scenario.STORED_V1``.)
    "daily": {
        "phone_stand": Placement("table", dx=-0.12, dy=-0.245, yaw=3.1416),
        "can": Placement("table", dx=-0.24, dy=0.11),
    },
    "lab": {
        "laptop": Placement("table", dx=-0.15, dy=-0.02),
        "notebook": Placement("table", dx=-0.26, dy=0.255, yaw=1.5708),
        "bottle": Placement("table", dx=-0.25, dy=-0.23),
        "cup": Placement("table", dx=-0.11, dy=-0.24),
    },
}

#: Table layout versions, oldest first (``table_layout``'s ``version``).
TABLE_VERSIONS: tuple[str, ...] = ("v0", "v1")


def table_layout(activity_set: str = "daily", version: str = "v0") -> ObjectLayout:
    """Everything an activity set needs on the table, within the reach zone.

    Every object a script needs sits at least 4 cm inside the zone, so seeded jitter (2 cm)
    keeps it there. ``"daily"`` (first paper): mug, can, biscuit box and phone (in its stand) within reach,
    laptop and notebook at the far side. ``"lab"`` (second paper's SPHOI): bottle, cup, tube in
    its rack, laptop and notebook within reach. Objects the set does not use stay on the
    counter and the shelf. ``version`` ``"v1"`` applies :data:`TABLE_V1` (the datasets and
    scenario ``v0`` use ``"v0"``).
    """
    if version not in TABLE_VERSIONS:
        raise ValueError(f"unknown table layout version {version!r}; valid: {list(TABLE_VERSIONS)}")
    base = dict(default_layout().placements)
    if activity_set == "daily":
        base.update(
            {
                "mug": Placement("table", dx=-0.20, dy=-0.10, yaw=-1.2),
                "can": Placement("table", dx=-0.22, dy=0.12),
                # The zone's side rows (|dy| > 0.3) stay free: the robot delivers from the
                # table's sides (robot/grasp.py delivery_pose) and reaches only the nearest rows.
                "biscuit_box": Placement("table", dx=-0.12, dy=0.20),
                "phone_stand": Placement("table", dx=-0.12, dy=-0.22, yaw=3.1416),
                "laptop": Placement("table", dx=0.14, dy=0.25),
                "notebook": Placement("table", dx=0.16, dy=-0.22),
            }
        )
    elif activity_set == "lab":
        base.update(
            {
                "bottle": Placement("table", dx=-0.24, dy=0.02),
                "cup": Placement("table", dx=-0.12, dy=-0.05),
                "tube_rack": Placement("table", dx=-0.12, dy=-0.35),
                "laptop": Placement("table", dx=-0.13, dy=0.24),
                "notebook": Placement("table", dx=-0.26, dy=-0.18, yaw=1.5708),
                # (dy 0.05 put the mug's handle inside the biscuit box standing across the
                # counter beside it; the solver pushed them 10-20 cm apart at the first step.)
                "mug": Placement("counter", dx=-0.05, dy=0.17),
            }
        )
    else:
        raise ValueError(f"unknown activity set {activity_set!r}; valid: ['daily', 'lab']")
    if version == "v1":
        base.update(TABLE_V1.get(activity_set, {}))
    return ObjectLayout(base)
