"""Locate the MJCF files shipped with the package (``assets/`` in the source tree).

The top-level ``assets/`` folder is installed as the package ``hoi_assist_env.assets``
(see ``pyproject.toml``), so a plain ``pip install .`` finds the files from any directory.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from xml.etree import ElementTree as ET

ROBOT_XML = "mobile_yumi.xml"
ROOM_XML = "room.xml"
OBJECTS_XML = "objects.xml"


def asset_path(filename: str) -> Path:
    """Absolute path of an asset file; raises ``FileNotFoundError`` naming what exists."""
    folder = Path(str(resources.files("hoi_assist_env.assets")))
    path = folder / filename
    if not path.is_file():
        available = sorted(p.name for p in folder.glob("*.xml"))
        raise FileNotFoundError(f"asset {filename!r} not found in {folder}; available: {available}")
    return path


_MERGED_SECTIONS = ("asset", "default", "worldbody", "contact", "tendon", "equality", "actuator", "sensor")


def merge_mjcf(root: str, parts: list[str]) -> str:
    """One MJCF document: ``root``'s file with the sections of each file in ``parts`` appended.

    Each part must compile on its own; its ``compiler``, ``option`` and ``visual`` are dropped
    in favour of the root's, and its top-level ``<default>`` may only hold named classes
    (which keep their names), so nothing is renamed. Element names must be unique across
    files; MuJoCo's compiler reports any clash.
    """
    tree = ET.parse(asset_path(root))
    base = tree.getroot()
    for part in parts:
        other = ET.parse(asset_path(part)).getroot()
        for section in _MERGED_SECTIONS:
            for block in other.findall(section):
                if section == "default" and any(child.tag != "default" for child in block):
                    raise ValueError(f"{part}: top-level <default> may only contain named classes")
                target = base.find(section)
                if target is None:
                    target = ET.SubElement(base, section)
                target.extend(list(block))
    return ET.tostring(base, encoding="unicode")
