"""Grid A*: routes around obstacles, through gaps, and None when the goal cannot be reached."""

import numpy as np
import pytest

from hoi_assist_env.robot.navigation import OccupancyGrid


def _grid(blocked: np.ndarray, resolution: float = 0.1) -> OccupancyGrid:
    """A grid whose ``distance`` is the Euclidean distance (m) to the nearest blocked cell."""
    cells = np.argwhere(blocked)
    ii, jj = np.meshgrid(np.arange(blocked.shape[0]), np.arange(blocked.shape[1]), indexing="ij")
    pts = np.stack([ii, jj], axis=-1).reshape(-1, 1, 2)
    dist = np.linalg.norm(pts - cells[None, :, :], axis=-1).min(axis=1).reshape(blocked.shape) * resolution
    return OccupancyGrid(np.zeros(2), resolution, dist)


def _segments_free(grid: OccupancyGrid, route: list[np.ndarray], radius: float) -> bool:
    for a, b in zip(route[:-1], route[1:]):
        for t in np.linspace(0.0, 1.0, 50):
            if not grid.free(a + t * (b - a), radius - 1e-9):
                return False
    return True


def test_open_floor_is_one_straight_segment():
    blocked = np.zeros((40, 30), dtype=bool)
    blocked[0, 0] = True  # one obstacle in a corner
    grid = _grid(blocked)
    route = grid.astar(np.array([1.0, 1.0]), np.array([3.0, 2.5]), radius=0.3)
    assert route is not None and len(route) == 2
    np.testing.assert_allclose(route[0], [1.0, 1.0])
    np.testing.assert_allclose(route[-1], [3.0, 2.5])


def test_the_route_goes_through_the_gap_in_a_wall():
    blocked = np.zeros((40, 40), dtype=bool)
    blocked[20, :] = True
    blocked[20, 30:34] = False  # a gap at y = 3.0..3.3 m
    grid = _grid(blocked)
    start, goal = np.array([1.0, 1.0]), np.array([3.5, 1.0])
    route = grid.astar(start, goal, radius=0.15)
    assert route is not None
    assert _segments_free(grid, route, 0.15)
    crossing = [p for p in route if abs(p[0] - 2.0) < 0.5]
    assert crossing and all(2.9 <= p[1] <= 3.4 for p in crossing), route
    np.testing.assert_allclose(route[-1], goal)


def test_unreachable_goals_give_none():
    blocked = np.zeros((30, 30), dtype=bool)
    blocked[10:20, 10] = blocked[10:20, 19] = blocked[10, 10:20] = blocked[19, 10:20] = True  # a closed box
    grid = _grid(blocked)
    inside, outside = np.array([1.45, 1.45]), np.array([0.3, 0.3])
    assert grid.astar(outside, inside, radius=0.15) is None  # enclosed
    assert grid.astar(outside, np.array([1.0, 1.5]), radius=0.15) is None  # on the wall itself


def test_tall_furniture_is_kept_the_arms_reach_away_and_low_furniture_the_chassis_radius():
    from hoi_assist_env.robot.navigation import ARM_REACH_M, ROBOT_RADIUS_M
    from hoi_assist_env.world import build_world

    world = build_world(1, seed=0, randomize=False)
    grid = OccupancyGrid.from_world(world)
    m, d = world.model, world.data
    pole = d.geom_xpos[m.geom("tripod_pole").id][:2]  # 1.58 m tall, 15 mm radius
    table = d.geom_xpos[m.geom("table_top").id][:2]  # 0.74 m tall, 0.5 m half width in y
    # 0.75 m beyond the pole's footprint on +x: clear for the chassis, not for the tucked arms.
    beside_pole = pole + np.array([0.015 + 0.75, 0.0])
    assert grid.clearance(beside_pole) == pytest.approx(0.75 - (ARM_REACH_M - ROBOT_RADIUS_M), abs=0.03)
    assert not grid.free(beside_pole, ROBOT_RADIUS_M)
    # Beside the table (lower than the arms) only the footprint distance counts.
    beside_table = table + np.array([0.0, -0.5 - 0.70])
    assert grid.clearance(beside_table) == pytest.approx(0.70, abs=0.03)


def test_backing_out_shifts_sideways_only_where_the_straight_line_is_not_clear():
    from hoi_assist_env.robot.navigation import ROBOT_RADIUS_M, plan

    blocked = np.zeros((80, 60), dtype=bool)
    blocked[10, 20:40] = True  # a wall at x = 1.0 m, y = 2.0..3.9 m
    grid = _grid(blocked)
    start = np.array([1.3, 3.0, np.pi])  # facing the wall, inside its margin
    goal = np.array([6.0, 3.0, 0.0])
    straight = plan(grid, start, goal)
    assert straight is not None
    back = straight[0][1]
    assert abs(back[1] - 3.0) < 1e-9 and back[0] > 1.3  # backed straight out along +x
    calls = []

    def clear_only_below(a, b, yaw):  # e.g. something beside the straight line at +y
        calls.append((a, b, yaw))
        return b[1] < 2.88

    shifted = plan(grid, start, goal, leg_clear=clear_only_below)
    assert shifted is not None
    point = shifted[0][1]
    np.testing.assert_allclose(point, back + np.array([0.0, -0.15]))  # the smallest clear shift
    assert grid.free(point, ROBOT_RADIUS_M + 0.05)
    assert all(yaw == np.pi for _, _, yaw in calls) and np.allclose(calls[0][0], start[:2])
    # Nothing clear: the straight line is kept.
    kept = plan(grid, start, goal, leg_clear=lambda a, b, yaw: False)
    np.testing.assert_allclose(kept[0][1], back)
