"""Grasp and placement geometry: where the base parks, where the gripper goes.

Frames: world z up. A grasp is the TCP pose at the closed position, given as the object's
``<name>_grasp`` site (z = approach direction, x = closing direction) placed on the estimated
object pose. Objects that are round about their vertical axis (can, cup, bottle) may be grasped
at any rotation about it; every grasp may be turned by pi about its approach axis (the fingers are
symmetric); of those, the one closest to a reference orientation is used.

On a shelf the board above leaves no room to come from above, so round objects are taken from
the side there: the approach is horizontal, from the robot toward the object's axis, at the
grasp site's height. Other objects on a shelf have no grasp the gripper can reach and are
reported unreachable.

Parking: the base faces the surface's open side (``SURFACE_HEADINGS``), as close as its
chassis and torso allow (:data:`PARK_GAP_M` from the furniture), shifted sideways so that the
object lies in front of the arm that will grasp it. Other objects seen near the target are
obstacles too: the robot's collision geoms as they stand now (the arms tucked for driving: the
right elbow then reaches 0.60 m ahead of the base origin, 1 cm above a counter top) must stop
:data:`OBJECT_GAP_M` short of every seen point of them (``obstacles``). While the controller drives
the base the IK holds it, so nothing else keeps a tucked elbow off a mug standing next to the
target. Deliveries are made from the table's side (:func:`delivery_pose`).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from hoi_assist_env.world.builder import World
from hoi_assist_env.world.collision import FURNITURE, ROBOT, geoms_in
from hoi_assist_env.world.geometry import rot_z
from hoi_assist_env.world.layout import SURFACES
from hoi_assist_env.world.objects import OBJECTS

#: Heading (rad) the base faces when working at each surface: toward its open side.
SURFACE_HEADINGS: dict[str, float] = {
    "counter": 0.0,
    "shelf_low": np.pi / 2,
    "shelf_high": np.pi / 2,
    "table": np.pi,
}
#: Objects whose shape is round about the vertical axis.
ROUND = ("can", "cup", "bottle", "test_tube")
#: Robot layers (z range in m, front of the layer ahead of the base origin in m, half width in m).
_LAYERS = (
    ((0.03, 0.53), 0.48, 0.3965),  # chassis and pedestal
    ((0.528, 0.628), 0.475, 0.24),  # YuMi's base
    ((0.628, 0.89), 0.365, 0.15),  # YuMi's torso
    ((0.98, 1.30), 0.62, 0.40),  # the tucked arms (elbows out and up, grippers down)
)
#: Lateral offset (m) of an arm's working point from the base's centre line (right arm: -).
ARM_LATERAL_M = 0.20
#: Distance (m) kept between the robot and furniture when parked.
PARK_GAP_M = 0.05
#: Distance (m) kept, ahead of the robot, between its geoms and seen points of other objects
#: when parked; and the margin (m) sideways and in height within which a point is in a geom's way.
OBJECT_GAP_M = 0.03
OBJECT_MARGIN_M = 0.02


@dataclass(frozen=True)
class GraspPlan:
    """TCP poses for one grasp (world frame): pre-grasp, grasp and lift positions, one rotation."""

    side: str
    pre: np.ndarray
    grasp: np.ndarray
    lift: np.ndarray
    rotation: np.ndarray
    kind: str  # "top" or "side"


def surface_of(
    world: World, position: np.ndarray, tolerance_m: float = 0.08, lowest_z: float | None = None
) -> str | None:
    """The surface (``table``, ``counter``, ``shelf_low``, ``shelf_high``) an object origin rests on.

    ``tolerance_m`` in height: the surfaces differ by 15 cm or more where their footprints are
    near (table 0.74 m, counter 0.90, shelf boards 0.75 and 1.10 m, 2 m apart), and a head-camera
    estimate from across the room can be 6 cm low (an object at the image's top edge shows its
    lower part only; at 4 cm such objects were refused as resting on no surface). With
    ``lowest_z`` (the lowest object point a camera saw: the origin is at most that high), a surface
    under the footprint between the estimate and ``lowest_z`` is accepted too: a bottle 1.5 m away
    at the image's top edge came out 8.6 cm low, and its fetch was refused before the robot moved.
    """
    m = world.model
    for name in SURFACES:
        site = world.index.site(f"surface_{name}")
        centre, half = world.data.site_xpos[site], m.site_size[site][:2]
        if np.all(np.abs(position[:2] - centre[:2]) <= half + 0.05) and (
            abs(position[2] - centre[2]) < tolerance_m
            or (lowest_z is not None and position[2] - tolerance_m < centre[2] < lowest_z + 0.01)
        ):
            return name
    return None


def park_distance(
    world: World, heading: float, lateral_point: np.ndarray, surface_point: np.ndarray
) -> float:
    """How far behind ``surface_point`` (along ``heading``) the base origin can stand (m).

    Every furniture geom is projected on the heading; for each robot layer that overlaps it in
    height and sideways, the layer's front must stay :data:`PARK_GAP_M` short of the geom.
    """
    m, d = world.model, world.data
    fwd = np.array([np.cos(heading), np.sin(heading)])
    side = np.array([-fwd[1], fwd[0]])
    best = np.inf  # largest allowed advance of the base beyond the reference point
    ref = np.asarray(lateral_point[:2], dtype=float)
    for g in range(m.ngeom):
        if m.geom_contype[g] != FURNITURE or int(m.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_PLANE):
            continue
        rot = d.geom_xmat[g].reshape(3, 3)
        if int(m.geom_type[g]) != int(mujoco.mjtGeom.mjGEOM_BOX):
            r = m.geom_size[g][0]
            half = np.array([r, r, m.geom_size[g][1]])
        else:
            half = np.abs(rot) @ m.geom_size[g]
        c = d.geom_xpos[g]
        z0, z1 = c[2] - half[2], c[2] + half[2]
        rel = c[:2] - ref
        extent_f = abs(fwd[0]) * half[0] + abs(fwd[1]) * half[1]
        extent_s = abs(side[0]) * half[0] + abs(side[1]) * half[1]
        near_face = rel @ fwd - extent_f
        lateral = rel @ side
        if near_face < -0.05:  # behind the reference point: not in the way
            continue
        for (lz0, lz1), front, half_w in _LAYERS:
            if z1 <= lz0 or z0 >= lz1:
                continue
            if abs(lateral) - extent_s >= half_w + 0.01:
                continue
            best = min(best, near_face - front - PARK_GAP_M)
    del surface_point
    return best


def robot_boxes(world: World) -> np.ndarray:
    """Axis-aligned boxes (G, 6) of the robot's collision geoms in the base frame as they stand:
    x0, x1 (ahead of the base origin), y0, y1 (left), z0, z1 (above the floor), metres."""
    m, d = world.model, world.data
    geoms = geoms_in(m, ROBOT)
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    local = m.geom_aabb[geoms, None, :3] + signs[None] * m.geom_aabb[geoms, None, 3:]  # (G, 8, 3)
    rot = d.geom_xmat[geoms].reshape(-1, 3, 3)
    corners = np.einsum("gij,gkj->gki", rot, local) + d.geom_xpos[geoms, None, :]
    base = world.index.body("mobile_base")
    in_base = (corners - d.xpos[base]) @ d.xmat[base].reshape(3, 3)  # row-vector R^T p
    lo, hi = in_base.min(axis=1), in_base.max(axis=1)
    return np.stack([lo[:, 0], hi[:, 0], lo[:, 1], hi[:, 1], lo[:, 2], hi[:, 2]], axis=1)


def obstacle_advance(
    boxes: np.ndarray, heading: float, reference: np.ndarray, obstacles: np.ndarray
) -> float:
    """How far the base origin may advance from ``reference`` (xy, m) along ``heading`` before
    one of the robot's ``boxes`` (:func:`robot_boxes`) comes within :data:`OBJECT_GAP_M` of a
    point of ``obstacles`` (N, 3) in its way (``inf``: none in the way).

    A point is in a box's way when it lies within :data:`OBJECT_MARGIN_M` of the box's lateral
    and height ranges and is not behind ``reference``.
    """
    points = np.asarray(obstacles, dtype=float).reshape(-1, 3)
    if not len(points) or not len(boxes):
        return float("inf")
    fwd = np.array([np.cos(heading), np.sin(heading)])
    side = np.array([-fwd[1], fwd[0]])
    rel = points[:, :2] - np.asarray(reference, dtype=float)[:2]
    ahead, lateral, z = rel @ fwd, rel @ side, points[:, 2]
    x1, y0, y1, z0, z1 = (boxes[:, k, None] for k in (1, 2, 3, 4, 5))
    in_way = (
        (lateral >= y0 - OBJECT_MARGIN_M)
        & (lateral <= y1 + OBJECT_MARGIN_M)
        & (z >= z0 - OBJECT_MARGIN_M)
        & (z <= z1 + OBJECT_MARGIN_M)
        & (ahead >= 0.0)
    )  # (G, N)
    if not in_way.any():
        return float("inf")
    return float(np.min(np.where(in_way, ahead - x1 - OBJECT_GAP_M, np.inf)))


def park_pose(
    world: World, surface: str, target_xy: np.ndarray, side: str, obstacles: np.ndarray | None = None
) -> np.ndarray:
    """Base pose (x, y, yaw) for working on ``target_xy`` at ``surface`` with arm ``side``.

    ``obstacles``: seen points (N, 3) world metres of other objects near the target; the robot
    as it stands now parks :data:`OBJECT_GAP_M` short of them (:func:`obstacle_advance`).
    """
    heading = SURFACE_HEADINGS[surface]
    fwd = np.array([np.cos(heading), np.sin(heading)])
    left = np.array([-fwd[1], fwd[0]])
    lateral = -ARM_LATERAL_M if side == "r" else ARM_LATERAL_M
    if surface == "table":
        lateral = 0.0  # between the table legs; the arm reaches sideways
    line = np.asarray(target_xy, dtype=float) - lateral * left
    if surface == "table":
        line = np.array([line[0], 0.0])
    # Start far behind and advance as far as the furniture allows.
    start = line - 1.5 * fwd
    advance = park_distance(world, heading, start, line)
    if obstacles is not None and len(obstacles):
        advance = min(advance, obstacle_advance(robot_boxes(world), heading, start, obstacles))
    xy = start + min(advance, 1.5) * fwd
    return np.array([xy[0], xy[1], heading])


#: Where along the zone's x the holding arm's working point is put when delivering (m from the
#: zone's centre, + away from the human).
DELIVERY_ARM_X_M = 0.03


def delivery_pose(world: World, side: str) -> np.ndarray:
    """Base pose (x, y, yaw) for placing an object held by ``side`` into the human's reach zone.

    The robot delivers from the table's **side**, not from the far end: seen from the far end the
    zone's near edge is 0.8 m ahead of the base origin (the torso stops the base at the table
    top's edge), the limit of YuMi's reach, and most spots in the zone were out of reach; from
    the side its nearest row is 0.64 m ahead. The right arm delivers from the +y side (facing
    -y, the arm toward the human), the left arm from the -y side, so the chassis always stands
    on the table's far half, away from the human's chair. The holding arm's working point is
    lined up with the zone's centre (:data:`DELIVERY_ARM_X_M` farther from the human), and the
    base advances until its chassis is :data:`PARK_GAP_M` from the table.
    """
    zone = world.reach_zone
    heading = -np.pi / 2 if side == "r" else np.pi / 2
    fwd = np.array([np.cos(heading), np.sin(heading)])
    left = np.array([-fwd[1], fwd[0]])
    lateral = -ARM_LATERAL_M if side == "r" else ARM_LATERAL_M
    target = np.array([zone.centre[0] + DELIVERY_ARM_X_M, zone.centre[1]])
    line = target - lateral * left
    start = line - 1.5 * fwd
    advance = park_distance(world, heading, start, line)
    xy = start + min(advance, 1.5) * fwd
    return np.array([xy[0], xy[1], heading])


def grasp_plan(
    world: World,
    name: str,
    position: np.ndarray,
    yaw: float,
    side: str,
    surface: str | None,
    base_pose: np.ndarray,
    reference: np.ndarray | None = None,
) -> list[GraspPlan] | None:
    """Candidate TCP poses to grasp object ``name`` at (``position``, ``yaw``) with arm ``side``.

    Ordered by closeness to ``reference`` (3, 3), the arm's current TCP rotation: the grasp and
    its turn by pi about the approach axis, for round objects up to four turns about the vertical.
    ``None`` when no grasp fits (a non-round object on a shelf).
    """
    m = world.model
    site = world.index.site(f"{name}_grasp")
    local_pos = m.site_pos[site].copy()
    local_rot = np.zeros(9)
    mujoco.mju_quat2Mat(local_rot, m.site_quat[site])
    local_rot = local_rot.reshape(3, 3)
    obj_rot = rot_z(yaw)
    grasp = position + obj_rot @ local_pos
    heading = float(base_pose[2])
    if surface is not None and surface.startswith("shelf"):
        if name not in ROUND:
            return None
        z = np.array([np.cos(heading), np.sin(heading), 0.0])  # straight in, along the base heading
        grasp = np.array([position[0], position[1], grasp[2]])
        plans = []
        for sign in (1.0, -1.0):
            x = sign * np.array([-z[1], z[0], 0.0])
            rot = np.column_stack([x, np.cross(z, x), z])
            lift = grasp + np.array([0, 0, 0.03]) - 0.10 * z
            plans.append(GraspPlan(side, grasp - 0.10 * z, grasp, lift, rot, "side"))
        if reference is not None:
            plans.sort(key=lambda p: -np.trace(reference.T @ p.rotation))
        return plans
    rot = obj_rot @ local_rot
    if reference is None:  # fingers closing across the robot's forward direction, pointing down
        c, s = np.cos(heading), np.sin(heading)
        reference = np.array([[-s, c, 0.0], [c, s, 0.0], [0.0, 0.0, -1.0]])
    candidates = []
    angles = np.linspace(0, 2 * np.pi, 24, endpoint=False) if name in ROUND else np.array([0.0, np.pi])
    for a in angles:
        spin = rot_z(a)  # about the grasp's own z
        r = rot @ spin
        angle = np.arccos(np.clip((np.trace(reference.T @ r) - 1.0) / 2.0, -1.0, 1.0))
        candidates.append((angle, r))
    candidates.sort(key=lambda t: t[0])
    picked = candidates[:: max(1, len(candidates) // 4)][:4] if name in ROUND else candidates
    plans = []
    for _, rot in sorted(picked, key=lambda t: t[0]):
        approach = rot[:, 2]
        plans.append(
            GraspPlan(side, grasp - 0.10 * approach, grasp, grasp + np.array([0.0, 0.0, 0.15]), rot, "top")
        )
    return plans


def object_height(world: World, name: str) -> float:
    """Height (m) of the grasp site above the object's origin."""
    return float(world.model.site_pos[world.index.site(f"{name}_grasp")][2])


def fetch_target(name: str | None) -> tuple[str | None, str | None]:
    """What the robot carries for a request of ``name``, or why it cannot.

    Returns (object to carry, None) or (None, reason). An object kept in a fetchable holder is
    fetched in it (the test tube in its rack: a tube cannot stand on its own); one kept in a
    holder that is not fetchable (the phone in its stand) is refused.
    """
    if name is None:
        return None, "the label names no object"
    if name not in OBJECTS:
        return None, f"unknown object {name!r}; valid objects: {list(OBJECTS)}"
    info = OBJECTS[name]
    if not info.fetchable:
        return None, f"{name} is not fetchable: {info.grasp_part}"
    if info.holder is not None:
        holder = OBJECTS[info.holder]
        if holder.fetchable:
            return holder.name, None
        return None, (
            f"{name} is kept in its {info.holder}, which is not fetchable ({holder.grasp_part}); "
            f"taking {name} out of it is not supported"
        )
    return name, None
