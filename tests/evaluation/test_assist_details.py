"""The per-episode figures under a closed-loop table, from a hand-made results.json."""

import json

from hoi_assist_env.evaluation.assist_details import details_text, episode_wins, row_details


def _episode(wait, margins=(), causes=None, truncated=False, contacts=0):
    causes = causes or {}
    return {
        "human_wait_s": wait,
        "delivery_margins_s": list(margins),
        "failure_causes": causes,
        "failed_fetches": sum(causes.values()),
        "truncated": truncated,
        "human_contacts": contacts,
    }


def _results():
    markov = [
        _episode(0.0, [3.0, -2.0]),
        _episode(10.0, [-1.0], {"timeout": 1}),
        _episode(580.0, [], {"unreachable": 2, "timeout": 1}, truncated=True),
    ]
    prior = [_episode(5.0, [-5.0]), _episode(10.2, [-1.0]), _episode(590.0, [], truncated=True, contacts=2)]
    return {
        "rows": {"markov": {"per_episode": markov}, "prior": {"per_episode": prior}},
        "paired": {"markov": {"prior": {}}, "prior": {}},
    }


def test_a_row_s_figures_are_counted_from_its_episodes():
    d = row_details(_results()["rows"]["markov"])
    assert (d["deliveries_before_need"], d["deliveries_meeting_a_need"]) == (1, 3)
    assert d["failed_fetches"] == 4 and d["failure_causes"] == {"timeout": 2, "unreachable": 2}
    assert d["at_time_limit"] == [2] and d["contacts"] == 0 and d["contact_episodes"] == []
    assert row_details(_results()["rows"]["prior"])["contact_episodes"] == [2]


def test_waits_within_half_a_second_are_a_tie():
    # markov vs prior: 0 vs 5 (less), 10 vs 10.2 (tie), 580 vs 590 (less)
    assert episode_wins(_results(), "markov", "prior") == (2, 0)
    assert episode_wins(_results(), "prior", "markov") == (0, 2)


def test_the_text_names_every_row_and_its_comparisons():
    text = details_text(_results())
    assert "- markov: 1 of 3 deliveries before the need; 4 failed fetches (timeout 2, unreachable 2)" in text
    assert "vs prior: less in 2, longer in 0" in text
    assert text.count("\n") == 1  # one line per row


def test_compare_details_prints_them_under_the_stored_daily_table(capsys):
    from pathlib import Path

    from hoi_assist_env.cli import main

    stored = Path(__file__).resolve().parents[2] / "docs" / "stored" / "assist_v1_daily"
    assert main(["benchmark", "compare", str(stored), "--details"]) == 0
    out = capsys.readouterr().out
    assert "| policy | human wait (s)" in out
    rows = json.loads((stored / "results.json").read_text())["rows"]
    assert out.count("deliveries before the need") == len(rows) and "vs prior: less in" in out
