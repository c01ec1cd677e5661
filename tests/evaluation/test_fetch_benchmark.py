"""The fetch benchmark: trial layouts, the summary figures, the command line."""

import numpy as np
import pytest

from hoi_assist_env.cli import main
from hoi_assist_env.evaluation.fetch import SHELF_OBJECTS, summarise, trial_layout


def test_trial_layouts_are_seeded_and_keep_the_target_clear():
    a, sa = trial_layout(np.random.default_rng(5), "can")
    b, sb = trial_layout(np.random.default_rng(5), "can")
    assert a.placements == b.placements and sa == sb
    for seed in range(20):
        layout, surface = trial_layout(np.random.default_rng(seed), "cup")
        p = layout.placements["cup"]
        assert p.surface == surface and surface in ("counter", "shelf_low")
        for name, q in layout.placements.items():
            if name != "cup" and q.surface == surface:
                assert np.hypot(p.dx - q.dx, p.dy - q.dy) >= 0.12 - 1e-9
    assert all(trial_layout(np.random.default_rng(s), "mug")[1] == "counter" for s in range(10))
    assert "mug" not in SHELF_OBJECTS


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


def test_cli_refuses_bad_fetch_arguments():
    with pytest.raises(SystemExit):
        main(["benchmark", "fetch", "--trials", "0"])
    with pytest.raises(SystemExit):
        main(["benchmark", "fetch", "--perception", "lidar"])
    with pytest.raises(SystemExit):
        main(["benchmark", "fetch", "--seed", "-1"])
