"""Where to set a fetched object down: free spots in the reach zone, ranked, and the robot's
memory of where it set objects down this episode.

A delivery spot is a point of a 2 cm grid on the reach zone's table top,
:data:`SPOT_EDGE_MARGIN_M` inside its edges. A spot is *free* for ``target`` when the head
camera saw bare table around it and nothing standing on the table within the target's spot
radius (:func:`spot_radius`), nor where the robot set an object down earlier (:meth:`
DeliverySpots.reserved`: the human puts objects back where they took them). Free spots are
ranked by the distance from the holding arm's working point (:func:`arm_point`), favouring spots
farther from the human's torso (up to 0.8 m) and, within 0.35 m, from their hands: a spot next to
a resting hand makes the robot yield to every move of it. Ties are broken by a seeded draw.

Each arm reaches only its own part of the zone (from a side of the table the zone's far half is
0.9-1.4 m ahead of the base), so the arm to fetch with is the one whose part has more room
(:meth:`DeliverySpots.delivering_arm`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hoi_assist_env.robot.grasp import delivery_pose
from hoi_assist_env.world.builder import World
from hoi_assist_env.world.geometry import geom_corners_in_body

#: Distance (m) of delivery spots from the reach zone's edges: a placed object lands up to ~3 cm
#: from its spot (it settles, or turns in the pinch), and its origin must end inside the zone.
SPOT_EDGE_MARGIN_M = 0.05
#: Spacing (m) of the candidate spots' grid.
SPOT_GRID_M = 0.02
#: Bare-table points (of the head camera's view) a spot needs within half its radius.
MIN_BARE_POINTS = 8
#: The arm's working point: this far ahead of the base origin (m) ...
ARM_POINT_AHEAD_M = 0.485
#: ... and this far out to the arm's side (m).
ARM_POINT_OUT_M = 0.2


def spot_radius(target: str | None) -> float:
    """Clearance (m) of a delivery spot for ``target`` from anything standing on the table."""
    return 0.11 if target == "biscuit_box" else 0.06


def arm_point(base_pose: np.ndarray, side: str) -> np.ndarray:
    """Where the ``side`` arm works best (2,), world xy, for the base at ``base_pose`` (x, y,
    yaw): :data:`ARM_POINT_AHEAD_M` ahead of the base origin, :data:`ARM_POINT_OUT_M` out."""
    fwd = np.array([np.cos(base_pose[2]), np.sin(base_pose[2])])
    left = np.array([-fwd[1], fwd[0]])
    return (
        base_pose[:2]
        + ARM_POINT_AHEAD_M * fwd
        + (ARM_POINT_OUT_M if side == "l" else -ARM_POINT_OUT_M) * left
    )


@dataclass(frozen=True)
class RankedSpots:
    """Free delivery spots, best first.

    Attributes:
        xy: (N, 2) world metres.
        forward: (N,) the TCP's offset from the arm's working point along the base's heading, m.
        lateral: (N,) the same offset to the base's left, m.
    """

    xy: np.ndarray
    forward: np.ndarray
    lateral: np.ndarray

    def __len__(self) -> int:
        return len(self.xy)

    def point(self, k: int, z: float) -> np.ndarray:
        """(3,) the ``k``-th spot at height ``z`` (m)."""
        return np.array([self.xy[k, 0], self.xy[k, 1], z])


class DeliverySpots:
    """The reach zone's delivery spots for one episode (see the module docstring).

    Args:
        world: the world (its reach zone; the objects' geoms for their footprints).
    """

    def __init__(self, world: World) -> None:
        self.world = world
        zone = world.reach_zone
        lo = zone.centre[:2] - zone.half_extents + SPOT_EDGE_MARGIN_M
        hi = zone.centre[:2] + zone.half_extents - SPOT_EDGE_MARGIN_M
        xs = np.arange(hi[0], lo[0] - 1e-9, -SPOT_GRID_M)
        ys = np.arange(lo[1], hi[1] + 1e-9, SPOT_GRID_M)
        self.lattice = SpotLattice(xs, ys)
        #: (N, 2) the candidate spots, world xy: x from the zone's far edge down, y up
        self.grid = self.lattice.spots
        #: each object's footprint radius about its origin (m), from its geoms
        self.footprint = {
            name: float(
                np.max(
                    np.linalg.norm(
                        geom_corners_in_body(world.model, world.index.object_geoms(name))[:, :2], axis=1
                    )
                )
            )
            for name in world.index.object_names
        }
        self.reset(0)

    def reset(self, seed: int) -> None:
        """Forget the episode's placements; reseed the tie-breaking draw."""
        self.rng = np.random.default_rng(seed)
        #: object -> where (world xy, m) this robot set it down this episode: its place on the
        #: table while the human holds it (they put objects back where they took them)
        self.placed: dict[str, np.ndarray] = {}

    def remember(self, obj: str, position: np.ndarray) -> None:
        """``obj`` was set down at ``position`` (its world xy, m; more coordinates are ignored)."""
        self.placed[obj] = np.asarray(position, dtype=float)[:2].copy()

    def ranked(
        self,
        target: str | None,
        side: str,
        base_pose: np.ndarray,
        occupied: np.ndarray,
        bare: np.ndarray,
        torso: np.ndarray,
        hands: np.ndarray,
        tcp_offset: np.ndarray | None = None,
    ) -> RankedSpots:
        """The free spots for ``target`` held by ``side``, best first.

        Args:
            target: the object to set down.
            side: the holding arm.
            base_pose: (3,) the base's x, y (m) and yaw (rad).
            occupied: (M, 2) world xy seen standing on the table (the target excluded).
            bare: (B, 2) world xy where bare table top was seen.
            torso: (3,) the perceived human torso, world m.
            hands: (2, 3) the perceived hands, world m.
            tcp_offset: (3,) where the TCP is relative to the object's origin (a mug held by its
                handle): reach is ranked for the TCP.
        """
        occupied = np.concatenate([np.asarray(occupied, dtype=float).reshape(-1, 2), self.reserved(target)])
        radius = spot_radius(target)
        fwd = np.array([np.cos(base_pose[2]), np.sin(base_pose[2])])
        left = np.array([-fwd[1], fwd[0]])
        working = arm_point(base_pose, side)
        offset = np.zeros(2) if tcp_offset is None else np.asarray(tcp_offset[:2])
        grid = self.grid
        free = np.ones(len(grid), dtype=bool)
        if len(occupied):
            free &= self.lattice.count_within(occupied, radius) == 0
        # Only where bare table was actually seen (what the arm hides is not free).
        free &= self.lattice.count_within(np.asarray(bare).reshape(-1, 2), 0.5 * radius) >= MIN_BARE_POINTS
        spots = grid[free]
        rel = spots + offset - working
        human = np.linalg.norm(spots - torso[:2], axis=1)
        hand = np.min(pairwise_distances(spots, hands[:, :2]), axis=1)
        key = (
            np.linalg.norm(rel, axis=1)
            - 0.2 * np.minimum(human, 0.8)
            - 0.5 * np.minimum(hand, 0.35)
            + 1e-6 * self.rng.random(len(spots))
        )
        order = np.lexsort((spots[:, 1], spots[:, 0], key))
        return RankedSpots(spots[order], (rel @ fwd)[order], (rel @ left)[order])

    def best(
        self, spots: RankedSpots, reachable: Callable[[np.ndarray], bool] | None = None, tries: int = 6
    ) -> np.ndarray | None:
        """The best free point (3,) on the reach zone's table top, of ``spots``:
        ``reachable(p)``, when given, vets the best ``tries`` in rank order (if none passes, the
        best-ranked one is returned and the arm tries it for real: the dry runs are strict).
        None when there is no free spot."""
        z = float(self.world.reach_zone.centre[2])
        for k in range(min(tries, len(spots))):
            spot = spots.point(k, z)
            if reachable is None or reachable(spot):
                return spot
        return spots.point(0, z) if len(spots) else None

    def reserved(self, target: str | None) -> np.ndarray:
        """(N, 2) world xy covering the footprint of every object this robot set down this
        episode (but ``target``): where it is, or will be again once the human who took it puts
        it back (placing there while a human held the biscuit box, the box came down on the mug)."""
        angles = np.linspace(0.0, 2 * np.pi, 12, endpoint=False)
        ring = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
        discs = [
            np.vstack([xy, xy + self.footprint[name] * ring, xy + 0.5 * self.footprint[name] * ring])
            for name, xy in self.placed.items()
            if name != target
        ]
        return np.concatenate(discs) if discs else np.zeros((0, 2))

    def zone_room(self, side: str, target: str) -> int:
        """Room for ``target`` on ``side``'s part of the reach zone, as this robot remembers it:
        the number of candidate spots nearer ``side``'s delivery pose than the other arm's, and
        at least ``target``'s spot radius from every object this robot set down."""
        other = "l" if side == "r" else "r"
        mine = np.linalg.norm(self.grid - delivery_pose(self.world, side)[:2], axis=1)
        theirs = np.linalg.norm(self.grid - delivery_pose(self.world, other)[:2], axis=1)
        grid = self.grid[mine < theirs]
        reserved = self.reserved(target)
        if len(reserved):
            grid = grid[np.min(pairwise_distances(grid, reserved), axis=1) >= spot_radius(target)]
        return len(grid)

    def delivering_arm(self, first_arm: str, target: str) -> str:
        """The arm that fetches ``target`` first: ``first_arm``, unless the other arm's part of
        the reach zone has more room (:meth:`zone_room`). The holding arm delivers from its own
        side of the table, so with one arm doing every fetch its part filled up while the other
        part stayed empty, and a third object found no spot within reach."""
        other = "l" if first_arm == "r" else "r"
        return other if self.zone_room(other, target) > self.zone_room(first_arm, target) else first_arm


class SpotLattice:
    """The spots' regular lattice: ``xs`` (I,) by ``ys`` (J,), world m, spot ``i * J + j`` at
    (``xs[i]``, ``ys[j]``); equally spaced (either may run down).

    :meth:`count_within` counts points near each spot looking only at the spots a few lattice
    steps around each point, with the same distance expression as the full (spots, points)
    table: the counts are identical, at a fraction of the cost (a head-camera view holds tens
    of thousands of bare-table points).
    """

    def __init__(self, xs: np.ndarray, ys: np.ndarray) -> None:
        self.xs, self.ys = np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)
        self.spots = np.stack(np.meshgrid(self.xs, self.ys, indexing="ij"), axis=-1).reshape(-1, 2)
        self.step = np.array([_spacing(self.xs), _spacing(self.ys)])

    def count_within(self, points: np.ndarray, radius: float) -> np.ndarray:
        """(I * J,) per spot, the number of ``points`` (N, 2) closer than ``radius`` (m)."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        counts = np.zeros(len(self.spots), dtype=np.int64)
        if not len(points):
            return counts
        n_x, n_y = len(self.xs), len(self.ys)
        # a point's nearest lattice index per axis, and how many steps ``radius`` spans (+1 for
        # the lattice's rounding): every spot closer than ``radius`` lies in that window
        near_i = np.rint((points[:, 0] - self.xs[0]) / self.step[0]).astype(np.int64)
        near_j = np.rint((points[:, 1] - self.ys[0]) / self.step[1]).astype(np.int64)
        reach = np.ceil(radius / np.abs(self.step)).astype(np.int64) + 1
        di = np.arange(-reach[0], reach[0] + 1)
        dj = np.arange(-reach[1], reach[1] + 1)
        i = (near_i[:, None, None] + di[None, :, None]).repeat(len(dj), axis=2)
        j = (near_j[:, None, None] + dj[None, None, :]).repeat(len(di), axis=1)
        inside = (i >= 0) & (i < n_x) & (j >= 0) & (j < n_y)
        which = np.broadcast_to(np.arange(len(points))[:, None, None], inside.shape)[inside]
        spot = i[inside] * n_y + j[inside]
        close = np.linalg.norm(self.spots[spot] - points[which], axis=-1) < radius
        return np.bincount(spot[close], minlength=len(self.spots)).astype(np.int64)


def _spacing(values: np.ndarray) -> float:
    """The step of an equally spaced axis (1.0 for a single value)."""
    return float(values[1] - values[0]) if len(values) > 1 else 1.0


def pairwise_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(len(a), len(b)) Euclidean distances between the rows of ``a`` and ``b``."""
    return np.linalg.norm(a[:, None, :] - b[None, :, :], axis=-1)
