"""The results page and the README's headline table come from results.json files alone."""

import json

import pytest

from hoi_assist_env.cli import main
from hoi_assist_env.evaluation.assist_results import summarise_run
from hoi_assist_env.evaluation.report import HEADLINE_BEGIN, HEADLINE_END, report


def _episode(subject: int, wait: float) -> dict:
    return {
        "subject_id": subject,
        "human_wait_s": wait,
        "deliveries": 1,
        "delivery_margins_s": [2.0],
        "drops": 0,
        "failed_fetches": 0,
        "failure_causes": {},
        "fetch_times_s": [30.0],
        "human_asks": 1,
        "human_contact_peak_n": 0.0,
        "human_contacts": 0,
        "min_clearance_m": 0.3,
        "recoveries": {},
        "truncated": False,
        "wrong_fetches": 0,
    }


def _assist_results(tmp_path):
    rows = ("oracle", "reactive", "fetch_all", "prior")
    manifest = {
        "row_names": list(rows),
        "episodes": 6,
        "seed": 0,
        "env": {
            "scenario": "v1",
            "activity_set": "daily",
            "perception": "camera",
            "noise": "default",
            "max_episode_seconds": 600.0,
        },
    }
    specs = {r: {"kind": "policy", "config": {}, "training": None} for r in rows}
    episodes = {r: {i: _episode(1 + i, 10.0 * k + i) for i in range(6)} for k, r in enumerate(rows)}
    out = tmp_path / "assist"
    out.mkdir()
    (out / "results.json").write_text(json.dumps(summarise_run(manifest, specs, episodes, [])))
    return out


def _fetch_results(tmp_path):
    out = tmp_path / "fetch"
    out.mkdir()
    results = {
        "benchmark": "fetch",
        "trials": 10,
        "seed": 200,
        "perception": "camera",
        "success_rate": 0.9,
        "time_per_fetch_s": {"median": 28.6},
        "human_contacts": 0,
        "human_contact_peak_n": 0.0,
        "machine": "x86_64, Python 3.11.7",
        "package_version": "0.1.0",
        "measured_utc": "2026-12-22",
    }
    (out / "results.json").write_text(json.dumps(results))
    return out


def test_the_page_is_generated_from_the_results_alone_and_stamped(tmp_path, capsys):
    assist, fetch = _assist_results(tmp_path), _fetch_results(tmp_path)
    page = tmp_path / "docs" / "results.md"
    assert main(["benchmark", "report", str(assist), str(fetch), "--out", str(page)]) == 0
    text = page.read_text()
    assert "## Closed loop: hoi_assist_env/HOIAssist-v1, `daily`" in text
    assert "| oracle (privileged) | 2.5 [" in text  # the mean of waits 0..5
    assert "## Fetch benchmark" in text and "| 10 | 200..209 | camera | 90% | 28.6 | 0 (0) |" in text
    assert "seeds 200..209, machine x86_64, Python 3.11.7, measured 2026-12-22" in text
    assert main(["benchmark", "report", str(assist), str(fetch), "--out", str(page)]) == 0
    assert page.read_text() == text, "rerunning on the same results writes the same bytes"


def test_several_fetch_runs_share_one_table(tmp_path):
    first = _fetch_results(tmp_path)
    second = tmp_path / "fetch_5000"
    second.mkdir()
    results = json.loads((first / "results.json").read_text())
    results.update(seed=5000, trials=100, success_rate=1.0)
    (second / "results.json").write_text(json.dumps(results))
    page = tmp_path / "results.md"
    assert main(["benchmark", "report", str(first), str(second), "--out", str(page)]) == 0
    text = page.read_text()
    assert text.count("## Fetch benchmark") == 1
    assert "| 10 | 200..209 | camera | 90% |" in text and "| 100 | 5000..5099 | camera | 100% |" in text


def test_the_readme_headline_is_replaced_between_its_markers_only(tmp_path):
    assist = _assist_results(tmp_path)
    readme = tmp_path / "README.md"
    readme.write_text(f"# Title\n\nbefore\n\n{HEADLINE_BEGIN}\nold table\n{HEADLINE_END}\n\nafter\n")
    page = tmp_path / "results.md"
    assert main(["benchmark", "report", str(assist), "--out", str(page), "--readme", str(readme)]) == 0
    text = readme.read_text()
    assert text.startswith("# Title\n\nbefore\n\n" + HEADLINE_BEGIN + "\n| policy |")
    assert "old table" not in text and text.endswith(HEADLINE_END + "\n\nafter\n")
    assert report([assist], "cmd").count("| oracle (privileged) |") == 1


def test_bad_input_is_refused_naming_the_problem(tmp_path, capsys):
    page = tmp_path / "results.md"
    assert main(["benchmark", "report", str(tmp_path / "none"), "--out", str(page)]) == 2
    assert "has no results.json" in capsys.readouterr().err
    readme = tmp_path / "README.md"
    readme.write_text("no markers here\n")
    assist = _assist_results(tmp_path)
    assert main(["benchmark", "report", str(assist), "--out", str(page), "--readme", str(readme)]) == 2
    assert "must hold the lines" in capsys.readouterr().err
    assert readme.read_text() == "no markers here\n" and not page.exists(), "nothing is written"
    with pytest.raises(ValueError, match="unknown benchmark"):
        (tmp_path / "odd").mkdir()
        (tmp_path / "odd" / "results.json").write_text(json.dumps({"benchmark": "poetry"}))
        report([tmp_path / "odd"], "cmd")


def test_every_row_is_paired_against_the_oracle_when_it_ran(tmp_path):
    from hoi_assist_env.evaluation.assist_results import markdown_table

    results = json.loads((_assist_results(tmp_path) / "results.json").read_text())
    # waits: oracle i, reactive 10 + i, fetch_all 20 + i, prior 30 + i
    assert results["paired"]["prior"]["oracle"]["mean"] == pytest.approx(30.0)
    assert "oracle" not in results["paired"]["oracle"]
    table = markdown_table(results).splitlines()
    assert table[0].startswith(
        "| policy | human wait (s) | vs reactive | vs fetch_all | vs prior | vs oracle |"
    )
    assert table[2].split(" | ")[5] == "(baseline)" and "**+30.0 [+30.0, +30.0]**" in table[-1]
    assert {len(line.split("|")) for line in table} == {len(table[0].split("|"))}, "every line has every cell"
    without = {
        **results,
        "paired": {n: {b: p for b, p in v.items() if b != "oracle"} for n, v in results["paired"].items()},
    }
    assert "vs oracle" not in markdown_table(without), "a run without the oracle has no oracle column"


def test_offline_forecasts_are_ranked_against_the_closed_loop_of_their_own_setting(tmp_path):
    from pathlib import Path

    stored = Path(__file__).resolve().parents[2] / "docs" / "stored"
    daily = [stored / f"anticipation_v1_daily_{p}" for p in ("oracle", "markov", "prior")]
    page = report([*daily, stored / "assist_v1_daily"], "cmd")
    section = page.split("Offline against the closed loop (`")[1]
    assert section.startswith(f"{stored / 'assist_v1_daily'}`): Spearman's rank correlation **+1.00**")
    rows = [line for line in section.splitlines() if line.startswith("| ") and "rank" not in line]
    assert [r.split(" | ")[0] for r in rows[:3]] == ["| oracle", "| markov", "| prior"]
    # the stored run's values: the closed-loop table's paired interval seen from the other side
    # (markov vs oracle +16.6 [-2.0, +28.9], not bold: it does not separate them)
    assert rows[0].endswith("| 1.00 | 1 | 21.1 | 1 | -16.6 [-28.9, +2.0] (markov) |")
    assert rows[1].endswith("| 37.7 | 2 | **-23.9 [-46.5, -7.6]** (prior) |")
    assert rows[2].endswith("| 61.6 | 3 | - |")  # the last in the closed loop's order
    # every pair the closed loop separates is checked against the offline order, and only those
    assert (
        "Of the 3 pairs, the closed loop separates 2 (paired interval excluding 0) and the offline AP "
        "orders 2 of them the same way: oracle before prior, markov before prior."
    ) in section
    # the lab closed loop does not rank the daily forecasts
    assert "Offline against the closed loop" not in report([*daily, stored / "assist_v1_lab"], "cmd")


def test_a_pair_the_closed_loop_separates_against_the_offline_order_is_named():
    from hoi_assist_env.evaluation.report import separated_pairs

    def row(waits):
        return {"per_episode": [{"seed": s, "human_wait_s": w} for s, w in enumerate(waits)]}

    assist = {
        "rows": {"a": row([10.0 + i % 3 for i in range(20)]), "b": row([30.0 + i % 2 for i in range(20)])}
    }
    assist["rows"]["c"] = row([30.0 + (i % 2) * 0.5 for i in range(20)])
    # a waits 20 s less than b and c in every episode: separated; offline, b is ranked above a
    pairs, agreeing = separated_pairs(["a", "b", "c"], [0.2, 0.5, 0.1], assist)
    assert ("a", "b", False) in pairs and ("a", "c", True) in pairs
    assert agreeing == sum(ok for _, _, ok in pairs)
    same = {"rows": {"a": row([5.0] * 10), "b": row([5.0] * 10)}}
    assert separated_pairs(["a", "b"], [0.9, 0.1], same) == ([], 0)


def test_a_run_measured_over_several_invocations_says_so():
    from hoi_assist_env.evaluation.report import stamp

    base = {"package_version": "0.1.0", "machine": "B, 2 cores", "measured_utc": "2026-12-25"}
    assert stamp(base, "d").endswith("machine B, 2 cores, measured 2026-12-25.")
    old = {**base, "timing": {"earlier": [{"episodes_run": 5}]}}
    assert (
        "measured 2026-12-25 (the last of 2 invocations; the earlier ones' machines and dates were not recorded)"
        in stamp(old, "d")
    )
    parts = [{"episodes_run": 5, "machine": "A, 2 cores", "measured_utc": "2026-12-24"}]
    new = {**base, "timing": {"earlier": parts * 2}}
    assert stamp(new, "d").endswith(
        "machine A, 2 cores; B, 2 cores, measured 2026-12-24 to 2026-12-25 in 3 invocations."
    )


def _prediction_results(
    predictor: str, f1: float, options: dict | None = None, privileged: bool = False
) -> dict:
    scores = {"precision": f1, "recall": f1, "f1": f1}
    f1s = {f"f1@{k}_{avg}": 100 * f1 for k in (10, 25, 50) for avg in ("pooled", "sequence")}
    results = {
        "benchmark": "prediction",
        "predictor": predictor,
        "privileged": privileged,
        "evaluation": "online",
        "dataset": {"id": "abc123", "seed": 0, "activity_set": "daily", "episodes": 3},
        "overall": {
            "detection": {**f1s, "edit": 50.0},
            "prediction": {**f1s, "edit": 40.0},
            "predicted_at_500ms": {"frame_accuracy": 100 * f1},
            "per_class": {
                "idle": {"support_frames": 90, "classified": scores, "predicted_500ms": scores},
                "drink mug": {"support_frames": 300, "classified": scores, "predicted_500ms": scores},
            },
            "lead_time": {"median_s": 0.5, "mean_s": 1.0, "miss_rate": 0.25},
            "false_commit_rate": 0.1,
            "latency_ms": {"median": 0.1, "p99": 0.2},
        },
    }
    if options is not None:
        results["options"] = options
    return results


def test_prediction_rows_are_named_by_their_options_and_tabled_per_label(tmp_path):
    dirs = []
    for name, results in {
        "oracle": _prediction_results("oracle", 1.0, privileged=True),
        "gwr": _prediction_results("gwr", 0.5),
        "gwr_beam": _prediction_results("gwr", 0.25, {"readout": "beam"}),
    }.items():
        (tmp_path / name).mkdir()
        (tmp_path / name / "results.json").write_text(json.dumps(results))
        dirs.append(tmp_path / name)
    text = report(dirs, "cmd")
    assert "| gwr (readout=beam) | 25.0 / 25.0 / 25.0 |" in text, "options name the row"
    assert "| gwr | 50.0 / 50.0 / 50.0 |" in text and "| oracle (privileged upper bound) |" in text
    table = text.split("the first paper's protocol):\n\n")[1].split("\n\n")[0]
    assert table.splitlines()[0] == "| label | test frames | gwr | gwr (readout=beam) |", (
        "the oracle left out"
    )
    assert "| idle | 90 | 0.50 / 0.50 | 0.25 / 0.25 |" in table
    assert table.index("| idle |") < table.index("| drink mug |"), "vocabulary order"
    assert table.splitlines()[-1] == "| frames right at 500 ms | | 50.0% | 25.0% |"


def test_speed_figures_are_tabled_with_their_command_once_per_script(tmp_path):
    dirs = []
    for name, command, figures in (
        ("spots", "python benchmarks/spots_speed.py", [["spot counts", "8 ms vs 390 ms"]]),
        ("world", "python benchmarks/world_speed.py", [["mj_step", "1 steps/s"], ["b", "2"]]),
    ):
        (tmp_path / name).mkdir()
        results = {"benchmark": "speed", "command": command, "figures": figures, "tables": {}}
        results.update(package_version="0.1.0", machine="x86_64", measured_utc="2026-12-25")
        if name == "world":
            results["tables"] = {"segment durations": "| label |\n|---|\n| idle |"}
        (tmp_path / name / "results.json").write_text(json.dumps(results))
        dirs.append(tmp_path / name)
    text = report(dirs, "cmd")
    assert "## Speed and resources" in text
    assert "| spot counts | 8 ms vs 390 ms | `python benchmarks/spots_speed.py` |" in text
    assert (
        "| mj_step | 1 steps/s | `python benchmarks/world_speed.py` |" in text and "| b | 2 | same |" in text
    )
    assert "segment durations (`python benchmarks/world_speed.py`):\n\n| label |" in text
    assert text.count("Source: `") == 2
