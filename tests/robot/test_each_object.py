"""A fetch of each object type succeeds and ends upright in the reach zone (benchmark trials).

Each case is one seeded trial of the fetch benchmark (``evaluation/fetch.py``): random robot start,
object out of the camera's first view, head-camera perception, physical grasp and placement.
"""

import pytest

from hoi_assist_env.evaluation.fetch import run_trial

#: (seed, object, surface) of benchmark trials covering every object type and both grasp kinds.
CASES = [
    (37, "can", "counter"),
    (27, "can", "shelf_low"),
    (38, "bottle", "shelf_low"),
    (1, "cup", "counter"),
    (28, "mug", "counter"),
    (3, "biscuit_box", "counter"),
    (0, "tube_rack", "counter"),
]


@pytest.mark.slow
@pytest.mark.parametrize(("seed", "obj", "surface"), CASES)
def test_fetch_of_each_object_type_ends_upright_in_the_reach_zone(seed, obj, surface):
    record = run_trial(seed)
    assert (record["object"], record["surface"]) == (obj, surface)
    assert record["success"], (record["failure"], record["events"])
    assert record["upright"] and record["in_zone"]
    assert record["human_contacts"] == 0
    assert record["time_s"] < 45.0
