"""The broadphase and exact distance helpers every distance query uses."""

import mujoco
import numpy as np

from hoi_assist_env.world import build_world
from hoi_assist_env.world.collision import HUMAN, ROBOT, geoms_in
from hoi_assist_env.world.distance import closest_pair, sphere_gaps


def test_sphere_gaps_bound_the_exact_distances_and_closest_pair_finds_the_minimum():
    world = build_world(1, seed=0)
    m, d = world.model, world.data
    robot, human = geoms_in(m, ROBOT), geoms_in(m, HUMAN)
    pairs = np.array([(r, h) for r in robot[:20] for h in human], dtype=np.int64)
    gaps = sphere_gaps(d, pairs, m.geom_rbound[pairs])
    fromto = np.zeros(6)
    exact = np.array([mujoco.mj_geomDistance(m, d, int(a), int(b), 10.0, fromto) for a, b in pairs])
    assert np.all(gaps <= exact + 1e-9)
    best, k, where = closest_pair(m, d, pairs, 10.0)
    assert best == exact.min() and k == int(np.argmin(exact))
    assert abs(np.linalg.norm(where[:3] - where[3:]) - best) < 1e-9
    capped, none, _ = closest_pair(m, d, pairs, 0.5 * exact.min())
    assert capped == 0.5 * exact.min() and none == -1  # nothing nearer than the cap
