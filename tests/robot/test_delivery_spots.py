"""Delivery spots: free where bare table was seen and nothing stands, ranked by reach, away from
the human, seeded; the memory of where the robot set objects down."""

import numpy as np
import pytest

from hoi_assist_env.robot.delivery_spots import (
    SPOT_EDGE_MARGIN_M,
    DeliverySpots,
    RankedSpots,
    arm_point,
    spot_radius,
)
from hoi_assist_env.robot.grasp import delivery_pose
from hoi_assist_env.world import build_world


@pytest.fixture(scope="module")
def world():
    return build_world(1, seed=0)


def _bare(spots: DeliverySpots) -> np.ndarray:
    """Bare table seen everywhere: a 1 cm raster over the zone."""
    zone = spots.world.reach_zone
    lo, hi = zone.centre[:2] - zone.half_extents, zone.centre[:2] + zone.half_extents
    xs, ys = np.arange(lo[0], hi[0], 0.01), np.arange(lo[1], hi[1], 0.01)
    return np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)


def _rank(spots, world, occupied=None, bare=None, hands=None, side="r"):
    pose = delivery_pose(world, side)
    occupied = np.zeros((0, 2)) if occupied is None else occupied
    far = np.array([10.0, 10.0, 1.0])
    hands = np.array([far, far]) if hands is None else hands
    return spots.ranked("can", side, pose, occupied, _bare(spots) if bare is None else bare, far, hands)


def test_the_grid_lies_inside_the_zone_and_free_spots_keep_clear_of_what_stands(world):
    spots = DeliverySpots(world)
    zone = world.reach_zone
    inside = np.abs(spots.grid - zone.centre[:2]) <= zone.half_extents - SPOT_EDGE_MARGIN_M + 1e-9
    assert inside.all()
    ranked = _rank(spots, world)
    assert isinstance(ranked, RankedSpots) and len(ranked) == len(spots.grid)  # all bare, nothing standing
    mug = zone.centre[:2].copy()
    ranked = _rank(spots, world, occupied=mug[None])
    assert np.min(np.linalg.norm(ranked.xy - mug, axis=1)) >= spot_radius("can")
    # where no bare table was seen, nothing is free
    assert len(_rank(spots, world, bare=np.zeros((0, 2)))) == 0


def test_spots_are_ranked_by_reach_and_away_from_the_hands(world):
    spots = DeliverySpots(world)
    pose = delivery_pose(world, "r")
    ranked = _rank(spots, world)
    reach = np.linalg.norm(ranked.xy - arm_point(pose, "r"), axis=1)
    assert reach[0] == pytest.approx(reach.min(), abs=1e-5)  # nobody near: the nearest first
    fwd = np.array([np.cos(pose[2]), np.sin(pose[2])])
    assert np.allclose(ranked.forward, (ranked.xy - arm_point(pose, "r")) @ fwd)
    # a hand resting on the best spot pushes it down the ranking
    hand = np.array([*ranked.xy[0], 0.8])
    again = _rank(spots, world, hands=np.array([hand, hand]))
    assert np.linalg.norm(again.xy[0] - ranked.xy[0]) > 0.05


def test_the_ranking_is_seeded_and_best_vets_in_rank_order(world):
    spots = DeliverySpots(world)
    spots.reset(7)
    first = _rank(spots, world)
    spots.reset(7)
    assert np.array_equal(_rank(spots, world).xy, first.xy)
    z = world.reach_zone.centre[2]
    assert np.allclose(spots.best(first), [*first.xy[0], z])
    tried = []
    pick = spots.best(first, lambda p: tried.append(p) or len(tried) == 3, tries=5)
    assert np.allclose(pick, [*first.xy[2], z]) and len(tried) == 3
    # none passes: the best-ranked one is tried for real; no spot at all: None
    assert np.allclose(spots.best(first, lambda p: False), [*first.xy[0], z])
    assert spots.best(RankedSpots(np.zeros((0, 2)), np.zeros(0), np.zeros(0))) is None


def test_a_placed_object_reserves_its_footprint_and_the_roomier_arm_fetches(world):
    spots = DeliverySpots(world)
    zone = world.reach_zone
    assert spots.delivering_arm("r", "can") == "r"  # equal room: the preferred arm
    spots.remember("mug", np.array([zone.centre[0], zone.centre[1] + 0.3, 0.8]))
    assert np.allclose(spots.placed["mug"], [zone.centre[0], zone.centre[1] + 0.3])
    assert spots.reserved("mug").shape == (0, 2)  # its own place is not reserved against it
    assert spots.reserved("can").shape == (25, 2)
    assert spots.delivering_arm("r", "can") == "l"  # the right arm's part (+y) has less room
    ranked = _rank(spots, world)
    assert np.min(np.linalg.norm(ranked.xy - spots.placed["mug"], axis=1)) >= spot_radius("can") - 1e-9
    spots.reset(0)
    assert spots.placed == {} and spots.delivering_arm("r", "can") == "r"


def test_the_lattice_counts_exactly_what_the_full_distance_table_counts():
    """SpotLattice.count_within looks at a window of spots around each point; the counts must
    equal the full (spots, points) table's, boundary cases (points at the radius) included."""
    from hoi_assist_env.robot.delivery_spots import SPOT_GRID_M, SpotLattice, pairwise_distances

    rng = np.random.default_rng(3)
    for _ in range(40):
        lo = rng.uniform(-1, 1, 2)
        hi = lo + rng.uniform(0.0, 0.5, 2)
        lattice = SpotLattice(
            np.arange(hi[0], lo[0] - 1e-9, -SPOT_GRID_M), np.arange(lo[1], hi[1] + 1e-9, SPOT_GRID_M)
        )
        points = rng.uniform(lo - 0.2, hi + 0.2, size=(int(rng.integers(0, 800)), 2))
        k = rng.integers(0, len(lattice.spots), 30)
        angle = rng.uniform(0, 2 * np.pi, 30)
        ring = lattice.spots[k] + 0.03 * np.stack([np.cos(angle), np.sin(angle)], axis=1)
        points = np.vstack([points, ring, lattice.spots[k]])
        for radius in (0.03, 0.06, 0.11):
            full = np.count_nonzero(pairwise_distances(lattice.spots, points) < radius, axis=1)
            assert np.array_equal(lattice.count_within(points, radius), full)
    assert not lattice.count_within(np.zeros((0, 2)), 0.06).any()
