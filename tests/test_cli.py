"""The hoi-assist command line: info, render-scene, demo."""

import json
import subprocess
import sys

import imageio.v2 as imageio
import pytest

from hoi_assist_env.cli import main


def test_info_prints_the_model_summary(capsys):
    assert main(["info", "--subject", "2"]) == 0
    out = capsys.readouterr().out
    for needle in (
        "bodies",
        "joints",
        "actuators",
        "cameras",
        "objects",
        "yumi_joint_7_l",
        "observer",
        "mug",
    ):
        assert needle in out
    assert "subject 2" in out


@pytest.mark.parametrize("mode", ["rgb", "depth", "segmentation"])
def test_render_scene_writes_a_png(tmp_path, mode, capsys):
    out = tmp_path / "sub" / f"{mode}.png"
    assert (
        main(
            [
                "render-scene",
                "--camera",
                "observer",
                "--out",
                str(out),
                "--mode",
                mode,
                "--width",
                "160",
                "--height",
                "120",
            ]
        )
        == 0
    )
    image = imageio.imread(out)
    assert image.shape[:2] == (120, 160)
    assert image.std() > 0
    assert str(out) in capsys.readouterr().out


def test_render_scene_refuses_bad_input(tmp_path, capsys):
    assert main(["render-scene", "--camera", "ceiling", "--out", str(tmp_path / "a.png")]) == 2
    assert "valid cameras" in capsys.readouterr().err
    assert main(["render-scene", "--camera", "observer", "--out", str(tmp_path / "a.jpg")]) == 2
    assert ".png" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # argparse's own choices check
        main(["render-scene", "--camera", "observer", "--out", str(tmp_path / "a.png"), "--subject", "9"])


def test_console_script_runs_from_another_directory(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "hoi_assist_env.cli", "info"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=True,
    )
    assert "mobile_base" in result.stdout


@pytest.mark.slow
def test_demo_writes_a_video_and_a_rerun_file(tmp_path, capsys):
    out, rrd = tmp_path / "demo.mp4", tmp_path / "demo.rrd"
    args = ["demo", "--predictor", "oracle", "--out", str(out), "--rerun", str(rrd), "--max-seconds", "4"]
    assert main([*args, "--width", "160", "--height", "120", "--quiet"]) == 0
    reader = imageio.get_reader(out)
    assert reader.count_frames() == 121  # the reset frame + 4 s at 30 Hz: the time limit ends it
    assert rrd.stat().st_size > 10_000
    printed = capsys.readouterr().out
    assert (
        "human wait" in printed and "truncated: time limit (4 s)" in printed and str(out.resolve()) in printed
    )


def test_benchmark_assist_writes_results(tmp_path, capsys):
    out = tmp_path / "run"
    args = [
        "benchmark",
        "assist",
        "--predictor",
        "oracle",
        "--episodes",
        "2",
        "--seed",
        "5",
        "--out",
        str(out),
    ]
    fast = ["--scenario", "v0", "--max-seconds", "3", "--train-episodes", "1", "--no-figures"]
    assert main([*args, *fast]) == 0
    results = json.loads((out / "results.json").read_text())
    assert results["benchmark"] == "assist" and results["episodes"] == 2 and results["complete"]
    assert results["row_names"] == ["oracle", "reactive", "fetch_all", "prior"]  # the baselines always run
    oracle = results["rows"]["oracle"]
    assert [e["subject_id"] for e in oracle["per_episode"]] == [1, 2]
    assert set(oracle["summary"]) >= {
        "human_wait_s",
        "delivery_margin_s",
        "wrong_fetches",
        "time_per_fetch_s",
    }
    assert set(results["paired"]["oracle"]) == {"reactive", "fetch_all", "prior"}
    assert results["paired"]["oracle"]["reactive"]["n"] == 2
    printed = capsys.readouterr().out
    assert "| oracle (privileged) |" in printed and "| fetch_all (blind) |" in printed
    assert main(["benchmark", "compare", str(out)]) == 0
    assert "| prior (blind) |" in capsys.readouterr().out
    # a finished run is not overwritten; a new directory for a bad request
    assert main([*args, *fast]) == 2
    assert "--resume to complete it" in capsys.readouterr().err
    assert (
        main(["benchmark", "assist", "--predictor", "nope", "--episodes", "1", "--out", str(tmp_path / "a")])
        == 2
    )
    assert "unknown predictor 'nope'" in capsys.readouterr().err
    assert main([*args[:-1], str(tmp_path / "b"), "--scenario", "v0", "--train-episodes", "0"]) == 2
    assert "--train-episodes must be a positive integer" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--scenario", "v9"], "error: unknown scenario 'v9'; valid: v0, v1"),
        (["--workers", "0"], "error: --workers must be a positive integer, got 0"),
        (["--ray", "127.0.0.1:9"], "error: cannot reach a Ray cluster at 127.0.0.1:9"),
        (["--policy", "dqn"], "error: unknown policy 'dqn'; available policies: ['fetch_all', 'ppo']"),
        (
            ["--policy", "ppo"],
            "error: policy 'ppo' plays a trained agent: give its checkpoint (--checkpoint ppo=DIR",
        ),
        (["--policy", "ppo", "--checkpoint", "."], "error: . holds no trained PPO agent (missing ppo.zip"),
    ],
)
def test_benchmark_assist_refuses_bad_input_in_one_line(tmp_path, capsys, extra, message):
    if extra[0] == "--ray":
        pytest.importorskip("ray")
    code = main(["benchmark", "assist", "--episodes", "1", "--out", str(tmp_path / "x"), *extra])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.startswith(message) and "\n" not in err, err
    assert not (tmp_path / "x").exists(), "nothing is written for a refused run"


def test_resume_takes_the_settings_of_the_run(tmp_path, capsys):
    assert main(["benchmark", "assist", "--out", str(tmp_path / "none"), "--resume"]) == 2
    assert "holds no benchmark run to resume" in capsys.readouterr().err
    assert main(["benchmark", "assist", "--out", str(tmp_path), "--resume", "--episodes", "3"]) == 2
    err = capsys.readouterr().err
    assert "--resume takes the episodes and environment from" in err and "drop --episodes" in err
    assert "only rows may be added: --predictor" in err


def test_dataset_command_writes_and_refuses_to_overwrite(tmp_path, capsys):
    out = tmp_path / "ds"
    args = [
        "dataset",
        "--out",
        str(out),
        "--subjects",
        "1",
        "--episodes-per-subject",
        "1",
        "--activities-per-episode",
        "1",
    ]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "x real time" in printed and "MB per hour" in printed
    assert (out / "metadata.json").is_file() and len(list((out / "episodes").glob("*.npz"))) == 1
    assert main(args) == 2
    assert "not empty" in capsys.readouterr().err
    assert main([*args, "--overwrite", "--noise", "clean"]) == 0


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--subject", "0"], "error: --subject must be one of [1, 2, 3, 4, 5, 6], got 0"),
        (["--predictor", "crystal_ball"], "error: unknown predictor 'crystal_ball'; valid:"),
        (["--seed", "-3"], "error: --seed must be a non-negative integer"),
        (["--max-seconds", "0"], "error: --max-seconds must be a positive number"),
        (["--width", "0"], "error: --width and --height must be at least 16 pixels"),
        (["--out", "video.gif"], "error: --out must name an .mp4 file"),
    ],
)
def test_demo_refuses_bad_options_before_fitting_anything(tmp_path, capsys, monkeypatch, extra, message):
    import hoi_assist_env.evaluation.assistance as assistance

    monkeypatch.setattr(assistance, "make_policy", lambda *a, **k: pytest.fail("a predictor was fitted"))
    assert main(["demo", "--out", str(tmp_path / "d.mp4"), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(message) and "\n" not in err, err
