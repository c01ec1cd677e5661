"""The fetch benchmark: trial layouts, the summary figures, the command line."""

import numpy as np
import pytest

from hoi_assist_env.cli import main
from hoi_assist_env.envs.scenario import footprint_radii
from hoi_assist_env.evaluation.fetch import (
    BENCH_OBJECTS,
    SHELF_OBJECTS,
    check_no_overlap,
    summarise,
    trial_layout,
)
from hoi_assist_env.world import build_world


def test_trial_layouts_are_seeded_and_keep_the_target_clear():
    a, sa = trial_layout(np.random.default_rng(5), "can")
    b, sb = trial_layout(np.random.default_rng(5), "can")
    assert a.placements == b.placements and sa == sb
    radii = footprint_radii()
    for seed in range(20):
        layout, surface = trial_layout(np.random.default_rng(seed), "cup")
        p = layout.placements["cup"]
        assert p.surface == surface and surface in ("counter", "shelf_low")
        for name, q in layout.placements.items():
            if name != "cup" and q.surface == surface and name not in ("phone", "test_tube"):
                assert np.hypot(p.dx - q.dx, p.dy - q.dy) >= radii["cup"] + radii[name] + 0.03 - 1e-9
    assert all(trial_layout(np.random.default_rng(s), "mug")[1] == "counter" for s in range(10))
    assert "mug" not in SHELF_OBJECTS


@pytest.mark.parametrize("seed", [3, 10, 21])
def test_trial_worlds_start_at_rest(seed):
    """No object starts inside another (the solver would fling it out at the first step)."""
    rng = np.random.default_rng(seed)
    obj = BENCH_OBJECTS[int(rng.integers(len(BENCH_OBJECTS)))]
    layout, _ = trial_layout(rng, obj)
    world = build_world(1, layout=layout, seed=seed)
    start = {n: world.object_position(n).copy() for n in world.index.object_names}
    for _ in range(30):
        world.step(np.zeros(world.model.nu))
    moved = {n: float(np.linalg.norm(world.object_position(n) - start[n])) for n in start}
    assert max(moved.values()) < 0.005, moved


def test_overlapping_layout_is_refused():
    from hoi_assist_env.world.layout import Placement

    with pytest.raises(ValueError, match="overlap"):
        check_no_overlap(
            {
                "laptop": Placement("counter", dx=0.1, dy=0.38),
                "phone_stand": Placement("counter", dx=-0.05, dy=0.35),
            }
        )


def _record(success, failure=None, t=30.0, obj="can"):
    return {
        "object": obj,
        "success": success,
        "failure": failure,
        "time_s": t,
        "wall_s": 10.0,
        "recoveries": {"spin_search": 1, "other_arm": 0, "regrasp": 0},
        "human_contacts": 0,
        "human_contact_peak_n": 0.0,
        "ik_solve_ms": [1.0, 2.0, 3.0],
    }


def test_summary_counts_successes_failures_and_times():
    records = [_record(True, t=20.0), _record(True, t=40.0), _record(False, "unreachable", obj="mug")]
    r = summarise(records, perception="oracle", seed=0, timeout_s=90.0)
    assert r["success_rate"] == pytest.approx(2 / 3)
    assert r["time_per_fetch_s"]["median"] == pytest.approx(30.0)
    assert r["time_per_fetch_s"]["std"] == pytest.approx(10.0)
    assert r["failures"]["unreachable"] == 1 and r["failures"]["timeout"] == 0
    assert r["recoveries"]["spin_search"] == 3
    assert r["per_object"] == {"can": {"trials": 2, "successes": 2}, "mug": {"trials": 1, "successes": 0}}
    assert r["ik_solve_ms"]["median"] == pytest.approx(2.0)
    assert r["real_time_factor"] == pytest.approx(90.0 / 30.0)


def test_cli_refuses_bad_fetch_arguments(capsys):
    assert main(["benchmark", "fetch", "--trials", "0"]) == 2
    assert "error:" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # argparse's choices
        main(["benchmark", "fetch", "--perception", "lidar"])
    assert main(["benchmark", "fetch", "--seed", "-1"]) == 2
    assert "--seed must be a non-negative integer" in capsys.readouterr().err
    assert main(["benchmark", "fetch", "--ik-rate-hz", "20"]) == 2
    err = capsys.readouterr().err
    assert (
        "--ik-rate-hz must be the control rate (30 Hz) divided by a whole number" in err and "15, 10" in err
    )
