"""Grid A*: routes around obstacles, through gaps, and None when the goal cannot be reached."""

import numpy as np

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
