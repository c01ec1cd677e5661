"""World building: assets, layouts, lookups, determinism and resting stability."""

import mujoco
import numpy as np
import pytest

from hoi_assist_env.robot.tour import default_tour, run_tour
from hoi_assist_env.world import OBJECTS, ObjectLayout, Placement, build_world, default_layout
from hoi_assist_env.world.assets import OBJECTS_XML, ROBOT_XML, ROOM_XML, asset_path
from hoi_assist_env.world.objects import GRIPPER_STROKE_M, ROBOT_PAYLOAD_KG


@pytest.mark.parametrize("filename", [ROBOT_XML, ROOM_XML, OBJECTS_XML])
def test_each_asset_compiles_on_its_own(filename):
    model = mujoco.MjModel.from_xml_path(str(asset_path(filename)))
    assert model.nbody > 1


def test_missing_asset_names_the_available_ones():
    with pytest.raises(FileNotFoundError, match="mobile_yumi.xml"):
        asset_path("nope.xml")


def test_object_catalogue_matches_the_mjcf(default_world):
    m = default_world.model
    for name, info in OBJECTS.items():
        body = m.body(name).id
        assert m.body_subtreemass[body] == pytest.approx(info.mass_kg, abs=0.005), name
        assert m.jnt_type[m.body_jntadr[body]] == mujoco.mjtJoint.mjJNT_FREE
        if info.fetchable:
            assert info.grasp_width_m < GRIPPER_STROKE_M
            assert info.mass_kg <= ROBOT_PAYLOAD_KG
            m.site(info.grasp_site)  # exists
        else:
            assert info.grasp_site is None


def test_objects_rest_stably(default_world):
    world = default_world
    world.reset()
    start = {n: world.object_position(n) for n in world.index.object_names}
    world.step(n_control_steps=90)  # 3 s
    for name, p0 in start.items():
        assert np.linalg.norm(world.object_position(name) - p0) < 2e-3, name
    assert world.physics_warnings() == {}


def test_reach_zone_separates_table_objects_from_the_rest(default_world):
    zone = default_world.reach_zone
    default_world.reset()
    assert zone.contains(default_world.object_position("mug"))
    for far in ("can", "bottle", "phone", "test_tube"):
        position = default_world.object_position(far)
        assert not zone.contains(position)
        human = np.array([-0.72, 0.0])
        assert np.linalg.norm(position[:2] - human) >= 2.5


def test_same_seed_same_world_bit_for_bit():
    a, b = build_world(3, seed=11), build_world(3, seed=11)
    np.testing.assert_array_equal(a.model.key_qpos, b.model.key_qpos)
    tour = default_tour()[:4]
    run_tour(a, tour)
    run_tour(b, tour)
    assert np.array_equal(a.data.qpos, b.data.qpos)
    assert np.array_equal(a.data.qvel, b.data.qvel)
    a.reset()
    np.testing.assert_array_equal(a.data.qpos, a.model.key_qpos[0])


def test_different_seeds_move_objects_and_robot():
    a, b = build_world(1, seed=0), build_world(1, seed=1)
    assert not np.allclose(a.object_position("can"), b.object_position("can"))
    assert not np.allclose(a.data.qpos[a.index.base_qpos], b.data.qpos[b.index.base_qpos])


def test_randomize_false_uses_the_layout_exactly():
    world = build_world(1, seed=5, randomize=False)
    surface = world.model.site("surface_counter")
    np.testing.assert_allclose(world.object_position("can")[:2], surface.pos[:2] + [-0.05, -0.40], atol=1e-6)


def test_layout_errors_are_clear():
    with pytest.raises(ValueError, match="unknown object 'spoon'"):
        ObjectLayout({"spoon": Placement("table")})
    with pytest.raises(ValueError, match="unknown surface 'floor'"):
        ObjectLayout({"can": Placement("floor")})
    with pytest.raises(ValueError, match="not in the layout"):
        ObjectLayout({"phone": Placement("phone_stand")})
    with pytest.raises(ValueError, match="outside surface 'table'"):
        build_world(1, layout=ObjectLayout({"can": Placement("table", dx=2.0)}), randomize=False)
    with pytest.raises(ValueError, match="non-negative integer"):
        build_world(1, seed=-1)


def test_layout_subset_builds_only_those_objects():
    world = build_world(1, layout=ObjectLayout({"can": Placement("table")}), randomize=False)
    assert world.index.object_names == ("can",)
    with pytest.raises(KeyError, match="present: \\['can'\\]"):
        world.object_position("mug")


def test_lookups_raise_clear_errors(default_world):
    idx = default_world.index
    with pytest.raises(KeyError, match="no joint named 'elbow'"):
        idx.joint("elbow")
    assert idx.qpos_adr("yumi_joint_1_r") == default_world.model.jnt_qposadr[idx.joint("yumi_joint_1_r")]
    mug_geoms = idx.object_geoms("mug")
    assert len(mug_geoms) > 0 and np.all(idx.geom_object[mug_geoms] == idx.object_names.index("mug"))


def test_default_layout_puts_holders_first():
    layout = default_layout()
    assert layout.placements["phone"].surface == "phone_stand"
    assert layout.placements["test_tube"].surface == "tube_rack"


def test_step_rejects_bad_controls(default_world):
    with pytest.raises(ValueError, match="shape"):
        default_world.step(np.zeros(3))
    bad = np.zeros(default_world.model.nu)
    bad[0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        default_world.step(bad)


def test_tour_runs_without_physics_warnings():
    world = build_world(2, seed=3)
    steps = run_tour(world)
    assert steps == sum(int(round(w.duration_s * 30)) for w in default_tour())
    assert world.physics_warnings() == {}
    assert np.all(np.isfinite(world.data.qpos))


def _shift_objects(world, names, delta):
    """Translate objects' free joints by ``delta`` (3,) m and run forward kinematics."""
    for name in names:
        adr = world.index.object_qpos[name]
        world.data.qpos[adr : adr + 3] += delta
    mujoco.mj_forward(world.model, world.data)


def test_a_tube_in_its_rack_is_within_reach_where_its_rack_is(default_world):
    """The robot brings the tube in its rack, so the human's rule judges a tube resting in its rack
    by the rack: the rack inside the zone's edge, the tube just past it, is within reach."""
    world = default_world
    world.reset()
    zone = world.reach_zone
    offset = world.object_position("test_tube") - world.object_position("tube_rack")
    assert world.rests_in("test_tube", "tube_rack")
    # The rack 5 mm inside the zone's x edge on the side the tube sticks out of.
    edge_x = zone.centre[0] + np.sign(offset[0]) * zone.half_extents[0]
    target = np.array([edge_x - np.sign(offset[0]) * 0.005, zone.centre[1], zone.centre[2] + 0.005])
    _shift_objects(world, ("tube_rack", "test_tube"), target - world.object_position("tube_rack"))
    assert zone.contains(world.object_position("tube_rack"))
    assert not zone.contains(world.object_position("test_tube")), "the tube's own origin is past the edge"
    assert world.within_reach("test_tube")
    # Out of its rack the tube is judged by itself.
    _shift_objects(world, ("test_tube",), np.array([0.0, 0.0, 0.08]))
    assert not world.rests_in("test_tube", "tube_rack")
    assert world.within_reach("test_tube") == zone.contains(world.object_position("test_tube"))
    assert world.within_reach("mug") == zone.contains(world.object_position("mug"))
    world.reset()
