"""The MuJoCo world: room, mobile YuMi, human avatar and objects, with name -> id lookups."""

from hoi_assist_env.world.anthropometry import DEFAULT_BODIES, BodyProfile, body_profile
from hoi_assist_env.world.builder import CONTROL_HZ, ReachZone, World, build_spec, build_world
from hoi_assist_env.world.index import WorldIndex
from hoi_assist_env.world.layout import ObjectLayout, Placement, default_layout
from hoi_assist_env.world.objects import OBJECTS, ObjectInfo, object_info

__all__ = [
    "CONTROL_HZ",
    "DEFAULT_BODIES",
    "OBJECTS",
    "BodyProfile",
    "ObjectInfo",
    "ObjectLayout",
    "Placement",
    "ReachZone",
    "World",
    "WorldIndex",
    "body_profile",
    "build_spec",
    "build_world",
    "default_layout",
    "object_info",
]
