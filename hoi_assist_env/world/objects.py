"""The object catalogue: what each object in ``assets/objects.xml`` is and how it is grasped.

Geometry and mass live in the MJCF; this table carries what the MJCF cannot say: whether the
robot may fetch the object (payload 0.5 kg, 50 mm gripper stroke), the width its grasp spans,
and which holder, if any, it is normally kept in. Tests check this table against the MJCF.
"""

from __future__ import annotations

from dataclasses import dataclass

#: YuMi's payload per arm (kg) and gripper stroke (m), from the datasheet figures.
ROBOT_PAYLOAD_KG = 0.5
GRIPPER_STROKE_M = 0.050


@dataclass(frozen=True)
class ObjectInfo:
    """Static facts about one object.

    Attributes:
        name: body name in the MJCF (also the object's name in the vocabulary).
        mass_kg: total mass (the MJCF's geom masses sum to this).
        fetchable: whether the robot may grasp and carry it.
        grasp_width_m: width of the part the gripper closes on (None where not fetchable).
        grasp_part: what the gripper holds, in words.
        holder: name of the object it rests in by default (``None``: it rests on a surface).
    """

    name: str
    mass_kg: float
    fetchable: bool
    grasp_width_m: float | None
    grasp_part: str
    holder: str | None = None

    @property
    def grasp_site(self) -> str | None:
        """Site naming the grasp frame (z: approach direction, x: closing direction)."""
        return f"{self.name}_grasp" if self.fetchable else None


OBJECTS: dict[str, ObjectInfo] = {
    info.name: info
    for info in (
        ObjectInfo("mug", 0.30, True, 0.014, "handle, pinched from above"),
        ObjectInfo("can", 0.205, True, 0.045, "body, from above (45 mm slim can)"),
        ObjectInfo("biscuit_box", 0.20, True, 0.045, "across its 45 mm depth, from above"),
        ObjectInfo("phone", 0.19, True, 0.009, "across its 9 mm thickness, from its stand", "phone_stand"),
        ObjectInfo("phone_stand", 0.35, False, None, "stays where it is"),
        ObjectInfo("bottle", 0.28, True, 0.030, "cap and neck, from above"),
        ObjectInfo("cup", 0.04, True, 0.046, "body, from above (46 mm beaker)"),
        ObjectInfo("test_tube", 0.015, True, 0.016, "upper tube, from above", "tube_rack"),
        ObjectInfo("tube_rack", 0.12, True, 0.045, "end post, from above"),
        ObjectInfo("laptop", 1.40, False, None, "too heavy (1.4 kg > 0.5 kg payload)"),
        ObjectInfo("notebook", 0.25, False, None, "lies flat, 148 mm wide: no grasp fits"),
    )
}

OBJECT_NAMES: tuple[str, ...] = tuple(OBJECTS)

#: An object the robot delivers -> the object it brings within reach (the rack brings the tube):
#: every object kept in a holder the robot may fetch.
BRINGS: dict[str, str] = {
    info.holder: name
    for name, info in OBJECTS.items()
    if info.holder is not None and OBJECTS[info.holder].fetchable
}
#: The object fetched to bring a needed object within reach (inverse of :data:`BRINGS`).
FETCHED_FOR: dict[str, str] = {v: k for k, v in BRINGS.items()}


def object_info(name: str) -> ObjectInfo:
    """Return the :class:`ObjectInfo` of ``name``; unknown names list the valid ones."""
    try:
        return OBJECTS[name]
    except KeyError:
        raise KeyError(f"unknown object {name!r}; valid objects: {list(OBJECTS)}") from None
