"""The YuMi model against the published kinematic description.

The reference chain is computed here from the tabulated joint origins (xyz, fixed-axis rpy)
with every joint rotating about its own z axis, independently of the MJCF.
"""

import mujoco
import numpy as np
import pytest

from hoi_assist_env.world.assets import ROBOT_XML, asset_path
from hoi_assist_env.world.yumi import ARM_JOINTS, ARM_VELOCITY_LIMITS, HOME_POSE, SIDES

# (joint, xyz, rpy, lower, upper, velocity) in kinematic order, from the reference table.
_ARM_REFERENCE = [
    ("1", None, None, -2.94088, 2.94088, 3.1416),
    ("2", (0.03, 0.0, 0.1), (1.5708, 0.0, 0.0), -2.50455, 0.75922, 3.1416),
    ("7", (-0.03, 0.17283, 0.0), (-1.5708, 0.0, 0.0), -2.94088, 2.94088, 3.1416),
    ("3", (-0.04188, 0.0, 0.07873), (1.5708, -1.5708, 0.0), -2.15548, 1.39626, 3.1416),
    ("4", (0.0405, 0.16461, 0.0), (-1.5708, 0.0, 0.0), -5.06145, 5.06145, 6.98132),
    ("5", (-0.027, 0.0, 0.10039), (1.5708, 0.0, 0.0), -1.53589, 2.40855, 6.98132),
    ("6", (0.027, 0.029, 0.0), (-1.5708, 0.0, 0.0), -3.99680, 3.99680, 6.98132),
]
_JOINT1_ORIGIN = {
    "r": ((0.05355, -0.0725, 0.41492), (-0.9795, -0.5682, -2.3155)),
    "l": ((0.05355, 0.07250, 0.41492), (0.9781, -0.5716, 2.3180)),
}
_LINKS = ("1", "2", "3", "4", "5", "6", "7")


def _rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _transform(xyz, rpy) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = _rpy_matrix(*rpy)
    t[:3, 3] = xyz
    return t


def _rot_z(q: float) -> np.ndarray:
    t = np.eye(4)
    t[:2, :2] = [[np.cos(q), -np.sin(q)], [np.sin(q), np.cos(q)]]
    return t


def reference_chain(side: str, q: np.ndarray) -> list[np.ndarray]:
    """4x4 poses of yumi_link_1..7 in the yumi_body frame, from the tabulated origins."""
    poses, t = [], np.eye(4)
    for k, (_, xyz, rpy, *_rest) in enumerate(_ARM_REFERENCE):
        if xyz is None:
            xyz, rpy = _JOINT1_ORIGIN[side]
        t = t @ _transform(xyz, rpy) @ _rot_z(q[k])
        poses.append(t.copy())
    return poses


@pytest.fixture(scope="module")
def robot():
    model = mujoco.MjModel.from_xml_path(str(asset_path(ROBOT_XML)))
    return model, mujoco.MjData(model)


def _model_chain(model, data, side):
    body = model.body("yumi_body").id
    r_body = data.xmat[body].reshape(3, 3)
    poses = []
    for link in _LINKS:
        b = model.body(f"yumi_link_{link}_{side}").id
        t = np.eye(4)
        t[:3, :3] = r_body.T @ data.xmat[b].reshape(3, 3)
        t[:3, 3] = r_body.T @ (data.xpos[b] - data.xpos[body])
        poses.append(t)
    return poses


def _angle_between(r1: np.ndarray, r2: np.ndarray) -> float:
    cos = (np.trace(r1.T @ r2) - 1.0) / 2.0
    return float(np.arccos(np.clip(cos, -1.0, 1.0)))


def _set_arm(model, data, side, q):
    for name, value in zip(ARM_JOINTS[side], q):
        data.qpos[model.jnt_qposadr[model.joint(name).id]] = value


@pytest.mark.parametrize("side", SIDES)
@pytest.mark.parametrize("trial", range(6))
def test_forward_kinematics_matches_reference(robot, side, trial):
    model, data = robot
    rng = np.random.default_rng(trial)
    lo = np.array([r[3] for r in _ARM_REFERENCE])
    hi = np.array([r[4] for r in _ARM_REFERENCE])
    q = np.zeros(7) if trial == 0 else rng.uniform(lo, hi)
    data.qpos[:] = 0.0
    _set_arm(model, data, side, q)
    mujoco.mj_kinematics(model, data)
    for link, ref, sim in zip(_LINKS, reference_chain(side, q), _model_chain(model, data, side)):
        assert np.linalg.norm(ref[:3, 3] - sim[:3, 3]) < 1e-3, f"link {link}: position off"
        assert _angle_between(ref[:3, :3], sim[:3, :3]) < 1e-3, f"link {link}: orientation off"


def test_reference_checks_at_zero(robot):
    """The published FK checks: shoulder height, segment lengths, joint-1 axis."""
    model, data = robot
    data.qpos[:] = 0.0
    mujoco.mj_kinematics(model, data)
    for side, sign in (("r", -1.0), ("l", 1.0)):
        chain = _model_chain(model, data, side)
        assert chain[0][2, 3] == pytest.approx(0.415, abs=1e-3)
        axis = chain[0][:3, 2]
        np.testing.assert_allclose(axis, [0.814, sign * 0.342, 0.470], atol=2e-3)
        # The reference's flange is the gripper mount, 7 mm along link 7's z axis.
        flange = chain[6][:3, 3] + 0.007 * chain[6][:3, 2]
        assert np.linalg.norm(flange - chain[0][:3, 3]) == pytest.approx(0.521, abs=1e-3)
        assert flange[0] == pytest.approx(0.568, abs=6e-3)


def test_joint_ranges_and_velocity_limits_match_reference(robot):
    model, _ = robot
    for side in SIDES:
        for (k, *_unused, lo, hi, vel), name in zip(_ARM_REFERENCE, ARM_JOINTS[side]):
            assert name == f"yumi_joint_{k}_{side}"
            j = model.joint(name).id
            np.testing.assert_allclose(model.jnt_range[j], [lo, hi], atol=1e-5)
            a = model.actuator(name).id
            np.testing.assert_allclose(model.actuator_ctrlrange[a], [-vel, vel], atol=1e-4)
            np.testing.assert_allclose(model.actuator_actrange[a], [lo, hi], atol=1e-5)
    np.testing.assert_allclose(ARM_VELOCITY_LIMITS, [r[5] for r in _ARM_REFERENCE], atol=1e-4)


def test_masses_are_realistic(robot):
    model, _ = robot
    yumi = model.body_subtreemass[model.body("yumi_body").id]
    assert yumi == pytest.approx(38.0, abs=1.5)
    for side in SIDES:
        gripper = model.body_subtreemass[model.body(f"gripper_{side}_base").id]
        assert gripper == pytest.approx(0.215, abs=0.01)
    chassis = model.geom("base_chassis").id
    assert model.geom_type[chassis] == mujoco.mjtGeom.mjGEOM_BOX
    np.testing.assert_allclose(2 * model.geom_size[chassis], [0.960, 0.793, 0.216], atol=1e-6)


def test_gripper_geometry(robot):
    """Fingers 0..25 mm each, TCP 114.2 mm from the flange, 20 N per finger."""
    model, data = robot
    for side in SIDES:
        for joint in (f"gripper_{side}_joint", f"gripper_{side}_joint_m"):
            np.testing.assert_allclose(model.jnt_range[model.joint(joint).id], [0.0, 0.025])
        a = model.actuator(f"gripper_{side}").id
        # Tendon force limit 40 N on the mean opening (coefficient 0.5 per finger) = 20 N per finger.
        assert model.actuator_forcerange[a, 1] * 0.5 == pytest.approx(20.0)
    data.qpos[:] = 0.0
    mujoco.mj_kinematics(model, data)
    for side in SIDES:
        flange = data.site(f"yumi_flange_{side}")
        tcp = data.site(f"gripper_{side}_tcp")
        offset = flange.xmat.reshape(3, 3).T @ (tcp.xpos - flange.xpos)
        np.testing.assert_allclose(offset, [0.0, 0.0, 0.1142], atol=1e-6)


def test_home_pose_is_collision_free_and_within_limits(robot):
    model, data = robot
    data.qpos[:] = 0.0
    for side in SIDES:
        _set_arm(model, data, side, HOME_POSE[side])
        for name, q in zip(ARM_JOINTS[side], HOME_POSE[side]):
            lo, hi = model.jnt_range[model.joint(name).id]
            assert lo < q < hi
    mujoco.mj_forward(model, data)
    assert data.ncon == 0
