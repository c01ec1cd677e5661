"""Collision groups: the compiled world's contype/conaffinity bits match world/collision.py."""

import numpy as np
import pytest

from hoi_assist_env.world.collision import CONAFFINITY, FURNITURE, GROUP_NAMES, HUMAN, OBJECT, ROBOT, geoms_in


def test_every_geom_is_in_one_documented_group(default_world):
    m = default_world.model
    for g in range(m.ngeom):
        contype, conaffinity = int(m.geom_contype[g]), int(m.geom_conaffinity[g])
        name = m.geom(g).name or f"geom {g}"
        if contype == 0:
            assert conaffinity == 0, f"{name}: visual geom with conaffinity {conaffinity}"
            continue
        assert contype in GROUP_NAMES, f"{name}: contype {contype} is not a group"
        assert conaffinity == CONAFFINITY[contype], (
            f"{name} ({GROUP_NAMES[contype]}): conaffinity {conaffinity}"
        )


def test_groups_hold_what_their_names_say(default_world):
    m, index = default_world.model, default_world.index
    bodies = {
        group: {m.body(m.body_rootid[m.geom_bodyid[g]]).name for g in geoms_in(m, group)}
        for group in GROUP_NAMES
    }
    assert "mobile_base" in bodies[ROBOT]
    assert bodies[OBJECT] == set(index.object_names)
    assert {"table", "counter", "shelf"} <= bodies[FURNITURE]
    assert all(name.startswith("human") for name in bodies[HUMAN])
    # The human touches only the robot; furniture never touches furniture.
    assert CONAFFINITY[HUMAN] & (FURNITURE | OBJECT | HUMAN) == 0
    assert CONAFFINITY[FURNITURE] & FURNITURE == 0


def test_geoms_in_is_sorted_and_rejects_unknown_groups(default_world):
    ids = geoms_in(default_world.model, ROBOT)
    assert ids.size and np.all(np.diff(ids) > 0)
    with pytest.raises(ValueError, match="unknown collision group 3"):
        geoms_in(default_world.model, 3)


def test_a_robot_and_a_human_geom_collide_and_a_human_and_a_table_do_not(default_world):
    m = default_world.model

    def collide(g1: int, g2: int) -> bool:
        return bool(
            m.geom_contype[g1] & m.geom_conaffinity[g2] or m.geom_contype[g2] & m.geom_conaffinity[g1]
        )

    robot, human = geoms_in(m, ROBOT)[0], geoms_in(m, HUMAN)[0]
    table = next(g for g in geoms_in(m, FURNITURE) if m.body(m.geom_bodyid[g]).name == "table")
    assert collide(robot, human) and collide(robot, table)
    assert not collide(human, table)
