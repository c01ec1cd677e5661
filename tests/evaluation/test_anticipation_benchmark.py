"""The anticipation benchmark end to end: results.json, figures, Markdown, compare, refusals."""

import json

import numpy as np
import pytest

from hoi_assist_env.cli import main
from hoi_assist_env.evaluation.anticipation import benchmark_anticipation, run_forecasts, write_results
from hoi_assist_env.evaluation.prediction import compare
from hoi_assist_env.predictors import NEED_HORIZONS_S, BasePredictor, Prediction
from hoi_assist_env.vocabulary import FETCHABLE_OBJECTS


@pytest.fixture(scope="module")
def results(small_dataset, tmp_path_factory):
    out = {}
    for name in ("oracle", "prior", "markov", "random"):
        res, runs = benchmark_anticipation(name, {}, small_dataset, progress=False)
        out[name] = write_results(res, runs, tmp_path_factory.mktemp(name))
    return out


def _load(path):
    return json.loads((path / "results.json").read_text())


def test_the_oracle_s_forecast_is_the_truth(results):
    res = _load(results["oracle"])
    assert res["privileged"] and res["lead_s"] == 30.0 and res["horizons_s"] == list(NEED_HORIZONS_S)
    for h in NEED_HORIZONS_S:
        mean = res["overall"]["mean_over_objects"][f"{h:g}s"]
        assert mean["objects"] >= 1 and mean["ap"] == 1.0 and mean["brier"] == 0.0
    lead = res["overall"]["need_lead_time"]
    assert lead["boundaries"] > 0 and lead["miss_rate"] == 0.0
    long_term = res["overall"]["long_term"]  # the oracle rolls out the truth
    assert set(long_term) == {"observe 20%", "observe 30%"}
    assert all(v == 100.0 for row in long_term.values() for v in row.values())


def test_results_hold_every_figure_and_learners_sit_below_the_oracle(results):
    for name in ("prior", "markov", "random"):
        res = _load(results[name])
        assert len(res["folds"]) == 3 and res["protocol"] == "loso" and not res["privileged"]
        for obj, per_h in res["overall"]["per_object"].items():
            assert obj in FETCHABLE_OBJECTS and set(per_h) == {f"{h:g}s" for h in NEED_HORIZONS_S}
            for v in per_h.values():
                assert v["evaluated"] >= v["positives"] >= 0
                assert v["brier"] is None or 0.0 <= v["brier"] <= 1.0
        assert res["overall"]["mean_over_objects"]["30s"]["ap"] < 1.0
        assert (
            len(res["overall"]["need_lead_time"]["values_s"])
            == res["overall"]["need_lead_time"]["boundaries"]
        )
        for figure in ("need_ap_vs_horizon.png", "need_lead_hist.png"):
            assert (results[name] / figure).stat().st_size > 0
    assert (results["markov"] / "results.md").read_text().startswith("| predictor | need AP")
    markov, prior = _load(results["markov"]), _load(results["prior"])
    assert all(0.0 <= v <= 100.0 for row in markov["overall"]["long_term"].values() for v in row.values())
    assert prior["overall"]["long_term"] is None  # prior cannot roll out


def test_compare_puts_every_predictor_in_one_table_and_one_figure(results, tmp_path):
    table = compare([results[n] for n in ("random", "markov", "oracle", "prior")], figures=tmp_path / "fig")
    rows = [line for line in table.splitlines() if line.startswith("| ") and "need AP" not in line]
    assert rows[0].startswith("| oracle (privileged upper bound)") and len(rows) == 4
    assert (tmp_path / "fig" / "need_ap_vs_horizon.png").is_file()
    assert (tmp_path / "fig" / "need_lead_hist.png").is_file()


class _Decreasing(BasePredictor):
    name = "decreasing"

    def _observe(self, frame):
        probs = np.tile(np.linspace(1.0, 0.0, len(NEED_HORIZONS_S)), (len(FETCHABLE_OBJECTS), 1))
        return Prediction(-1, -1, 0.0, need_probs=probs.astype(np.float32))


class _Silent(BasePredictor):
    name = "silent"

    def _observe(self, frame):
        return Prediction(-1, -1, 0.0)


def test_a_malformed_or_missing_forecast_is_refused_naming_the_predictor(small_dataset):
    episode = small_dataset.episodes[0]
    with pytest.raises(ValueError, match=r"predictor 'decreasing'.*frame 0: need_probs must not decrease"):
        run_forecasts(_Decreasing(), episode)
    with pytest.raises(ValueError, match=r"predictor 'silent' gives no need forecast.*markov"):
        run_forecasts(_Silent(), episode)


def test_cli_refusals_are_one_line(tmp_path, capsys, small_dataset):
    base = ["benchmark", "anticipation", "--data", str(small_dataset.path), "--out", str(tmp_path / "r")]
    assert main([*base, "--predictor", "reactive"]) == 2
    err = capsys.readouterr().err
    assert "'reactive' gives no need forecast" in err and "oracle" in err and len(err.splitlines()) == 1
    assert main([*base, "--predictor", "crystal_ball"]) == 2
    assert "unknown predictor 'crystal_ball'; valid:" in capsys.readouterr().err
    assert main([*base, "--predictor", "prior", "--lead-s", "-1"]) == 2
    assert "--lead-s must be a positive" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_rank_agreement_with_the_closed_loop():
    from hoi_assist_env.evaluation.anticipation import rank_agreement, rank_correlation

    assert rank_correlation([1, 2, 3], [10, 20, 30]) == pytest.approx(1.0)
    assert rank_correlation([1, 2, 3], [3, 2, 1]) == pytest.approx(-1.0)
    assert rank_correlation([1, 1, 2], [1, 2, 3]) == pytest.approx(1.5 / np.sqrt(3.0))  # tied ranks
    assert np.isnan(rank_correlation([1, 1], [1, 2]))

    def offline(name, ap, activity_set="daily", **options):
        return {
            "predictor": name,
            "options": options,
            "dataset": {"scenario": "v1", "activity_set": activity_set},
            "overall": {"mean_over_objects": {"30s": {"ap": ap}}},
        }

    assist = {
        "env": {"scenario": "v1", "activity_set": "daily"},
        "rows": {
            n: {"summary": {"human_wait_s": {"mean": w}}}
            for n, w in (("oracle", 5), ("markov", 40), ("prior", 60))
        },
    }
    agreement = rank_agreement(
        [offline("oracle", 1.0), offline("prior", 0.2), offline("markov", 0.4)], assist
    )
    assert agreement["spearman"] == pytest.approx(1.0) and agreement["predictors"] == [
        "oracle",
        "prior",
        "markov",
    ]
    assert rank_agreement([offline("oracle", 1.0), offline("gwr", 0.3)], assist) is None  # one in common
    # a forecast recorded on another activity set is not ranked against this closed loop
    lab = [offline("oracle", 1.0), offline("prior", 0.5, "lab"), offline("markov", 0.4)]
    assert rank_agreement(lab, assist)["predictors"] == ["oracle", "markov"]
    assert rank_agreement([offline("oracle", 1.0, "lab"), offline("markov", 0.4, "lab")], assist) is None
    with pytest.raises(ValueError, match=r"more than one anticipation result for \['markov'\]"):
        rank_agreement([offline("oracle", 1.0), offline("markov", 0.4), offline("markov", 0.3)], assist)
    # a result run with other options is not the closed loop's row of that predictor
    other = [offline("oracle", 1.0), offline("markov", 0.4), offline("markov", 0.3, order=2)]
    assert rank_agreement(other, assist)["predictors"] == ["oracle", "markov"]
    assert rank_agreement(other, assist)["ap"] == [1.0, 0.4]


def test_a_result_run_with_options_is_named_by_them(results, small_dataset, tmp_path):
    from hoi_assist_env.evaluation.provenance import result_name

    assert _load(results["markov"])["options"] == {}
    assert result_name(_load(results["markov"])) == "markov"
    res, runs = benchmark_anticipation("random", {"seed": 3}, small_dataset, progress=False)
    assert res["options"] == {"seed": 3} and result_name(res) == "random (seed=3)"
    write_results(res, runs, tmp_path / "seeded", figures=False)
    assert "| random (seed=3) |" in (tmp_path / "seeded" / "results.md").read_text()
    table = compare([results["random"], tmp_path / "seeded"], figures=None)
    assert "| random |" in table and "| random (seed=3) |" in table


def test_a_result_with_options_is_ranked_as_the_closed_loop_s_labelled_row_of_them():
    from hoi_assist_env.evaluation.anticipation import closed_loop_row, rank_agreement

    def offline(name, ap, **options):
        return {
            "predictor": name,
            "options": options,
            "dataset": {"scenario": "v1", "activity_set": "daily"},
            "overall": {"mean_over_objects": {"30s": {"ap": ap}}},
        }

    def row(wait, **config):
        return {"kind": "predictor", "config": config, "summary": {"human_wait_s": {"mean": wait}}}

    assist = {
        "env": {"scenario": "v1", "activity_set": "daily"},
        "rows": {
            "oracle": row(5),
            "gwr": row(40),
            "gwr-next_links": row(30, need_readout="next_links"),
            "fetch_all": {"kind": "policy", "config": {}, "summary": {"human_wait_s": {"mean": 90}}},
        },
    }
    chained = offline("gwr", 0.35, need_readout="next_links")
    assert closed_loop_row(chained, assist) == "gwr-next_links"
    assert closed_loop_row(offline("gwr", 0.3), assist) == "gwr"
    assert (
        closed_loop_row(offline("gwr", 0.3, need_readout="labels"), assist) is None
    )  # not the row's options
    agreement = rank_agreement([offline("oracle", 1.0), offline("gwr", 0.3), chained], assist)
    assert agreement["predictors"] == ["oracle", "gwr", "gwr-next_links"] and agreement[
        "spearman"
    ] == pytest.approx(1.0)
