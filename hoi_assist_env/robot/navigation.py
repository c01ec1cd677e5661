"""Base navigation: an occupancy grid of the room and A* paths around furniture.

The grid (5 cm cells over the room's floor) marks every furniture geom's footprint -- walls,
table, chair, counter, shelf, tripod pole (geoms wholly below the chassis' 3 cm ground
clearance, like the tripod's foot, do not block) -- and the seated human's footprint grown by
the safety clearance, and furniture taller than the tucked arms' lowest point (walls, counter,
shelf, tripod pole) grown by how far those arms reach beyond the chassis (:data:`ARM_REACH_M`).
Cells closer to an obstacle than the robot's circumscribed radius (0.62 m, half the chassis
diagonal) plus a margin are not traversable, so the base may turn anywhere on a path, its arms
included. Goals next to furniture (grasping at the counter, delivering at the table) lie inside
that margin: :func:`plan` ends the grid path at a *staging* pose and the last leg is a straight
line at the goal's heading, which the caller chose collision free.

:class:`~hoi_assist_env.robot.path_follower.PathFollower` drives the waypoints.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from hoi_assist_env.world.builder import World
from hoi_assist_env.world.collision import FURNITURE, HUMAN, geoms_in

#: Half the chassis diagonal (0.96 x 0.793 m), metres.
ROBOT_RADIUS_M = 0.5 * float(np.hypot(0.96, 0.793))
#: Chassis ground clearance: geoms entirely below it do not block the base (m).
GROUND_CLEARANCE_M = 0.03
#: Horizontal reach (m) from the base origin of the tucked arms and a carried object while
#: driving (measured: at most 0.782 m in the drives of four assistance episodes), and the height
#: (m) below which no part of them reaches beyond the chassis' radius (measured: 0.866 m).
#: Furniture whose top is above :data:`ARM_LOW_Z_M` (walls, counter, shelf, the observer
#: tripod's pole) is kept :data:`ARM_REACH_M` from the base origin, not only the chassis radius.
ARM_REACH_M = 0.79
ARM_LOW_Z_M = 0.85


@dataclass
class OccupancyGrid:
    """A 2D grid over the floor.

    Attributes:
        origin: (2,) world xy of cell (0, 0)'s centre, metres.
        resolution: cell size, metres.
        distance: (nx, ny) distance from each cell centre to the nearest obstacle footprint, m.
    """

    origin: np.ndarray
    resolution: float
    distance: np.ndarray

    @classmethod
    def from_world(
        cls,
        world: World,
        resolution: float = 0.05,
        human_clearance_m: float = 0.15,
        human_footprints: np.ndarray | None = None,
    ) -> OccupancyGrid:
        """The room's grid: furniture footprints (tall ones grown by the arms' reach) and the
        human's, grown by ``human_clearance_m``. ``human_footprints``: (F, 2, 2) x-y boxes (lo,
        hi, world metres) of the human as the robot perceives them
        (:meth:`~hoi_assist_env.robot.human_model.PerceivedHuman.footprints`); None reads the
        avatar's own geoms (privileged)."""
        m, d = world.model, world.data
        lo, hi = np.array([-2.5, -3.0]), np.array([4.5, 3.0])
        for g in range(m.ngeom):  # room extent from the walls
            if m.geom(g).name.startswith("wall_"):
                lo = np.minimum(lo, d.geom_xpos[g][:2])
                hi = np.maximum(hi, d.geom_xpos[g][:2])
        xs = np.arange(lo[0], hi[0] + 1e-9, resolution)
        ys = np.arange(lo[1], hi[1] + 1e-9, resolution)
        cx, cy = np.meshgrid(xs, ys, indexing="ij")
        dist = np.full(cx.shape, np.inf)
        boxes = []
        for g in range(m.ngeom):
            if m.geom_contype[g] != FURNITURE or int(m.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_PLANE):
                continue
            box = footprint(m, d, g)
            if box is not None:  # tall furniture grown by the arms' reach beyond the chassis
                boxes.append((box[:2], ARM_REACH_M - ROBOT_RADIUS_M if box[2] > ARM_LOW_Z_M else 0.0))
        if human_footprints is None:  # the avatar's own geoms (privileged)
            human_footprints = [
                box[:2] for g in geoms_in(m, HUMAN) if (box := footprint(m, d, g)) is not None
            ]
        for box in human_footprints:  # the human, grown by the clearance
            if np.all(np.isfinite(box)):
                boxes.append((np.asarray(box), human_clearance_m))
        for (blo, bhi), grow in boxes:
            dx = np.maximum(np.maximum(blo[0] - cx, cx - bhi[0]), 0.0)
            dy = np.maximum(np.maximum(blo[1] - cy, cy - bhi[1]), 0.0)
            dist = np.minimum(dist, np.hypot(dx, dy) - grow)
        return cls(np.array([xs[0], ys[0]]), resolution, dist)

    def cell(self, xy: np.ndarray) -> tuple[int, int]:
        i = np.clip(
            np.round((np.asarray(xy) - self.origin) / self.resolution).astype(int),
            0,
            np.array(self.distance.shape) - 1,
        )
        return int(i[0]), int(i[1])

    def xy(self, cell: tuple[int, int]) -> np.ndarray:
        return self.origin + self.resolution * np.asarray(cell, dtype=float)

    def clearance(self, xy: np.ndarray) -> float:
        """Distance (m) from ``xy`` to the nearest obstacle footprint (cell accuracy)."""
        return float(self.distance[self.cell(xy)])

    def free(self, xy: np.ndarray, radius: float) -> bool:
        return self.clearance(xy) >= radius

    def nearest_free(self, xy: np.ndarray, radius: float) -> np.ndarray | None:
        """The free cell centre closest to ``xy`` (None if there is none)."""
        ok = self.distance >= radius
        if not ok.any():
            return None
        cells = np.argwhere(ok)
        centres = self.origin + self.resolution * cells
        return centres[int(np.argmin(np.linalg.norm(centres - np.asarray(xy)[:2], axis=1)))]

    def astar(self, start: np.ndarray, goal: np.ndarray, radius: float) -> list[np.ndarray] | None:
        """8-connected A* from ``start`` to ``goal`` (xy) through cells at least ``radius`` clear.

        The start cell is allowed to be inside the margin (the robot may begin next to
        furniture); cells get cheaper the farther they are from obstacles. Returns world
        waypoints (line-of-sight shortcut), or None when the goal cannot be reached.
        """
        ok = self.distance >= radius
        s, g = self.cell(start), self.cell(goal)
        if not ok[g]:
            return None
        nx, ny = ok.shape
        # The search runs on flat Python lists (cell k = i * ny + j): indexing NumPy arrays
        # element by element cost ~90 ms per plan. The arithmetic is the same as on the arrays
        # (move lengths and the heuristic from np.hypot, float64 throughout).
        free = ok.ravel().tolist()
        dist = self.distance.ravel().tolist()
        cell_cost = (1.0 + 0.5 / np.maximum(self.distance, 0.2)).ravel().tolist()
        heuristic = np.hypot(g[0] - np.arange(nx)[:, None], g[1] - np.arange(ny)[None, :]).ravel().tolist()
        moves = [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)]
        lengths = [float(np.hypot(dx, dy)) for dx, dy in moves]
        start_k, goal_k = s[0] * ny + s[1], g[0] * ny + g[1]
        cost = {start_k: 0.0}
        parent_k: dict[int, int | None] = {start_k: None}
        heap = [(0.0, s)]
        while heap:
            _, c = heapq.heappop(heap)
            ck = c[0] * ny + c[1]
            if ck == goal_k:
                break
            c_free, c_dist, c_cost = free[ck], dist[ck], cost[ck]
            for (dx, dy), length in zip(moves, lengths):
                i, j = c[0] + dx, c[1] + dy
                if not (0 <= i < nx and 0 <= j < ny):
                    continue
                k = i * ny + j
                if not free[k] and not (not c_free and dist[k] >= c_dist):
                    continue  # leave the margin only by moving away from the obstacle
                new = c_cost + length * cell_cost[k]
                if new < cost.get(k, np.inf):
                    cost[k] = new
                    parent_k[k] = ck
                    heapq.heappush(heap, (new + heuristic[k], (i, j)))
        if goal_k not in parent_k:
            return None
        chain = [goal_k]
        while parent_k[chain[-1]] is not None:
            chain.append(parent_k[chain[-1]])
        cells = [(k // ny, k % ny) for k in reversed(chain)]
        return self._shortcut(cells, ok)

    def _shortcut(self, cells: list[tuple[int, int]], ok: np.ndarray) -> list[np.ndarray]:
        out = [cells[0]]
        i = 0
        while i < len(cells) - 1:
            j = len(cells) - 1
            while j > i + 1 and not self._line_free(cells[i], cells[j], ok):
                j -= 1
            out.append(cells[j])
            i = j
        return [self.xy(c) for c in out]

    @staticmethod
    def _line_free(a: tuple[int, int], b: tuple[int, int], ok: np.ndarray) -> bool:
        n = int(max(abs(b[0] - a[0]), abs(b[1] - a[1]))) * 2 + 1
        xs = np.round(np.linspace(a[0], b[0], n)).astype(int)
        ys = np.round(np.linspace(a[1], b[1], n)).astype(int)
        return bool(ok[xs[1:], ys[1:]].all()) if n > 1 else True


def footprint(m: mujoco.MjModel, d: mujoco.MjData, g: int) -> tuple[np.ndarray, np.ndarray, float] | None:
    """World xy bounding box (lo, hi) of geom ``g`` and its top's height (m), if any of it lies
    above the ground clearance."""
    size = m.geom_size[g]
    rot = d.geom_xmat[g].reshape(3, 3)
    t = int(m.geom_type[g])
    if t == int(mujoco.mjtGeom.mjGEOM_BOX):
        half = np.abs(rot) @ size
    elif t in (int(mujoco.mjtGeom.mjGEOM_CYLINDER), int(mujoco.mjtGeom.mjGEOM_CAPSULE)):
        r, h = size[0], size[1] + (size[0] if t == int(mujoco.mjtGeom.mjGEOM_CAPSULE) else 0.0)
        half = np.abs(rot[:, 2]) * h + r * np.sqrt(np.maximum(1.0 - rot[:, 2] ** 2, 0.0))
    elif t == int(mujoco.mjtGeom.mjGEOM_ELLIPSOID):
        half = np.sqrt((rot**2) @ (size**2))
    elif t == int(mujoco.mjtGeom.mjGEOM_SPHERE):
        half = np.full(3, size[0])
    else:
        half = np.full(3, m.geom_rbound[g])
    centre = d.geom_xpos[g]
    if centre[2] + half[2] <= GROUND_CLEARANCE_M:
        return None
    return centre[:2] - half[:2], centre[:2] + half[:2], float(centre[2] + half[2])


#: Sideways shifts (m) of a back-out point tried when the straight line to it is not clear.
BACK_OUT_SHIFTS_M = tuple(np.round(np.arange(0.1, 0.401, 0.05), 2))


def _clear_back_out(
    grid: OccupancyGrid,
    start_xy: np.ndarray,
    point: np.ndarray,
    yaw: float,
    radius: float,
    leg_clear: Callable[[np.ndarray, np.ndarray, float], bool] | None,
) -> np.ndarray:
    """``point``, or the nearest sideways shift of it (free cell, clear line from ``start_xy``)
    when the straight back-out line to it is not ``leg_clear``; ``point`` if none is."""
    if leg_clear is None or leg_clear(start_xy, point, yaw):
        return point
    lateral = np.array([-np.sin(yaw), np.cos(yaw)])
    for shift in BACK_OUT_SHIFTS_M:
        for sign in (1.0, -1.0):
            shifted = point + sign * shift * lateral
            if grid.free(shifted, radius) and leg_clear(start_xy, shifted, yaw):
                return shifted
    return point


def plan(
    grid: OccupancyGrid,
    start: np.ndarray,
    goal: np.ndarray,
    stage_offset_m: float = 0.5,
    margin_m: float = 0.05,
    leg_clear: Callable[[np.ndarray, np.ndarray, float], bool] | None = None,
) -> tuple[list[np.ndarray], np.ndarray] | None:
    """Waypoints from ``start`` (x, y, yaw) to ``goal`` (x, y, yaw), through a staging point.

    The staging point lies ``stage_offset_m`` behind the goal along its heading (or the nearest
    cell that is clear for turning); the path reaches it on the grid, then runs straight to the
    goal. A start inside the furniture margin first backs straight out along its heading to the
    first cell clear for turning; ``leg_clear(start_xy, end_xy, yaw)``, when given, vets that
    line with the robot as it stands (the grid knows footprints, not arms), and where it is not
    clear the end point is moved sideways by the smallest of :data:`BACK_OUT_SHIFTS_M` that is.
    Returns (waypoints, staging xy), or None if no path exists.
    """
    radius = ROBOT_RADIUS_M + margin_m
    heading = np.array([np.cos(goal[2]), np.sin(goal[2])])
    goal_xy = np.asarray(goal[:2], dtype=float)
    stage = goal_xy
    if not grid.free(goal_xy, radius):
        # The first point behind the goal on its heading line that is clear for turning.
        for offset in np.arange(stage_offset_m, 2.0 + 1e-9, 0.05):
            stage = goal_xy - offset * heading
            if grid.free(stage, radius):
                break
        else:
            stage = grid.nearest_free(goal_xy - stage_offset_m * heading, radius)
            if stage is None:
                return None
    start_xy = np.asarray(start[:2], dtype=float)
    head = [start_xy]
    if not grid.free(start_xy, radius):
        # Back straight out of the margin first (the robot faces the furniture it stands at).
        back = np.array([np.cos(start[2]), np.sin(start[2])])
        for offset in np.arange(0.1, 2.0 + 1e-9, 0.05):
            point = start_xy - offset * back
            if grid.free(point, radius):
                head.append(_clear_back_out(grid, start_xy, point, float(start[2]), radius, leg_clear))
                break
    path = grid.astar(head[-1], stage, radius)
    if path is None:
        return None
    path = head + path[1:]
    if np.linalg.norm(path[-1] - goal_xy) > 1e-6:
        path.append(goal_xy)
    return path, stage
