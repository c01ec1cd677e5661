"""The avatar: anthropometric segment lengths for six subjects, sites, kinematic driving."""

import mujoco
import numpy as np
import pytest

from hoi_assist_env.world import DEFAULT_BODIES, BodyProfile, ObjectLayout, body_profile, build_world
from hoi_assist_env.world.anthropometry import LENGTH_FRACTIONS, MASS_FRACTIONS
from hoi_assist_env.world.avatar import HUMAN_JOINTS, SKELETON_SITES


def _zero_pose_sites(world):
    world.set_human_qpos(np.zeros(len(HUMAN_JOINTS)))
    mujoco.mj_kinematics(world.model, world.data)
    return lambda name: world.data.site(name).xpos.copy()


@pytest.fixture(scope="module")
def worlds():
    return {b.subject_id: build_world(b.subject_id, randomize=False) for b in DEFAULT_BODIES}


@pytest.mark.parametrize("subject", [b.subject_id for b in DEFAULT_BODIES])
def test_segment_lengths_follow_the_tables(worlds, subject):
    world = worlds[subject]
    H = world.subject.height_m
    site = _zero_pose_sites(world)
    measured = {
        "shoulder_width": np.linalg.norm(site("human_shoulder_r") - site("human_shoulder_l")),
        "hip_width": np.linalg.norm(site("human_hip_r") - site("human_hip_l")),
        "torso": site("human_neck")[2] - 0.5 * (site("human_hip_r") + site("human_hip_l"))[2],
    }
    for s in ("r", "l"):
        measured[f"upper_arm_{s}"] = np.linalg.norm(site(f"human_shoulder_{s}") - site(f"human_elbow_{s}"))
        measured[f"forearm_{s}"] = np.linalg.norm(site(f"human_elbow_{s}") - site(f"human_wrist_{s}"))
        measured[f"hand_{s}"] = np.linalg.norm(site(f"human_wrist_{s}") - site(f"human_fingertip_{s}"))
    for key, value in measured.items():
        expected = LENGTH_FRACTIONS[key.rsplit("_", 1)[0] if key[-2:] in ("_r", "_l") else key] * H
        assert value == pytest.approx(expected, rel=0.01), key
    # Neck + head reach the vertex at 0.818 + 0.052 + 0.130 = 1.0 H above the hip line's 0.530 H.
    head = world.model.geom("human_head_geom")
    top = world.data.geom_xpos[head.id][2] + world.model.geom_size[head.id][2]
    hip_z = site("human_hip_r")[2]
    assert top - hip_z == pytest.approx((1.0 - 0.530) * H, rel=0.02)


def test_six_subjects_have_distinct_heights_and_masses(worlds):
    heights = [w.subject.height_m for w in worlds.values()]
    assert len(set(heights)) == 6
    handed = {w.subject.handedness for w in worlds.values()}
    assert handed == {"left", "right"}
    for world in worlds.values():
        m = world.model
        arm = m.body_subtreemass[m.body("human_upper_arm_r").id]
        frac = MASS_FRACTIONS["upper_arm"] + MASS_FRACTIONS["forearm"] + MASS_FRACTIONS["hand"]
        assert arm == pytest.approx(frac * world.subject.mass_kg, rel=1e-6)
    shoulders = [_zero_pose_sites(w)("human_shoulder_r")[2] for w in worlds.values()]
    assert np.all(np.diff(shoulders) > 0), "taller subjects sit with higher shoulders"


def test_skeleton_sites_and_joints_exist(default_world):
    idx = default_world.index
    assert len(idx.skeleton_sites) == len(SKELETON_SITES) == 11
    assert len(idx.human_qpos) == len(HUMAN_JOINTS) == 19
    m = default_world.model
    for name in HUMAN_JOINTS:
        assert m.jnt_type[m.joint(name).id] == mujoco.mjtJoint.mjJNT_HINGE


def test_avatar_holds_its_pose_and_can_be_driven(default_world):
    world = default_world
    world.reset()
    q0 = world.data.qpos[world.index.human_qpos].copy()
    world.step(n_control_steps=30)
    np.testing.assert_allclose(world.data.qpos[world.index.human_qpos], q0, atol=1e-4)
    target = q0.copy()
    target[HUMAN_JOINTS.index("human_elbow_flex_r")] = 2.0
    world.set_human_qpos(target)
    world.step()
    assert world.data.qpos[world.index.qpos_adr("human_elbow_flex_r")] == pytest.approx(2.0, abs=1e-3)
    with pytest.raises(ValueError, match="shape"):
        world.set_human_qpos(np.zeros(3))


def test_human_collides_with_the_robot_only(default_world):
    m = default_world.model
    human = [g for g in range(m.ngeom) if m.geom(g).name.startswith("human_") and m.geom_contype[g]]
    robot = m.geom("base_chassis").id
    table = m.geom("table_top").id
    can = m.geom("can_body").id
    for g in human:
        assert (m.geom_contype[g] & m.geom_conaffinity[robot]) or (
            m.geom_contype[robot] & m.geom_conaffinity[g]
        )
        for other in (table, can):
            assert not (m.geom_contype[g] & m.geom_conaffinity[other]) and not (
                m.geom_contype[other] & m.geom_conaffinity[g]
            )


def test_robot_cannot_pass_through_the_human():
    """The chassis placed 2 cm into the human's shank is pushed out, never through."""
    world = build_world(1, layout=ObjectLayout({}), randomize=False)
    m, d, idx = world.model, world.data, world.index
    shank = m.geom("human_shank_r").id
    mujoco.mj_forward(m, d)
    shank_x = d.geom_xpos[shank][0]
    radius = m.geom_size[shank][0]
    # Base facing +x, its rear face (0.48 m behind the centre) 2 cm into the shank, from the front.
    d.qpos[idx.base_qpos] = [shank_x + radius + 0.48 - 0.02, d.geom_xpos[shank][1] - 0.3, 0.0]
    mujoco.mj_forward(m, d)

    def human_contacts():
        pairs = [(c.geom1, c.geom2, c.dist) for c in d.contact[: d.ncon]]
        return [dist for g1, g2, dist in pairs if shank in (g1, g2)]

    assert human_contacts() and min(human_contacts()) < -0.015
    ctrl = np.zeros(m.nu)
    world.step(ctrl, n_control_steps=15)
    assert min(human_contacts(), default=0.0) > -0.003, "the contact pushes the robot out"
    assert d.qpos[idx.base_qpos[0]] - 0.48 > shank_x + radius - 0.003


def test_body_profile_validation():
    with pytest.raises(ValueError, match="valid subject ids"):
        body_profile(7)
    with pytest.raises(ValueError, match="height_m"):
        BodyProfile(9, 3.0, 70.0, "right", (1, 1, 1, 1))
    with pytest.raises(ValueError, match="handedness"):
        BodyProfile(9, 1.7, 70.0, "both", (1, 1, 1, 1))
    custom = BodyProfile(7, 1.62, 58.0, "left", (0.5, 0.5, 0.5, 1.0))
    world = build_world(custom, randomize=False)
    assert world.subject is custom
