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


def test_render_scene_refuses_bad_input(tmp_path):
    with pytest.raises(SystemExit, match="valid cameras"):
        main(["render-scene", "--camera", "ceiling", "--out", str(tmp_path / "a.png")])
    with pytest.raises(SystemExit, match=".png"):
        main(["render-scene", "--camera", "observer", "--out", str(tmp_path / "a.jpg")])
    with pytest.raises(SystemExit):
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
    out = tmp_path / "oracle"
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
    assert main([*args, "--max-seconds", "3", "--no-figures"]) == 0
    results = json.loads((out / "results.json").read_text())
    assert results["benchmark"] == "assist" and results["episodes"] == 2
    assert [e["subject_id"] for e in results["per_episode"]] == [1, 2]
    assert set(results["overall"]) >= {
        "human_wait_s",
        "delivery_margin_s",
        "wrong_fetches",
        "time_per_fetch_s",
    }
    assert "| oracle (privileged) |" in capsys.readouterr().out
    assert main(["benchmark", "compare", str(out)]) == 0
    assert main(["benchmark", "assist", "--predictor", "nope", "--episodes", "1", "--out", str(out)]) == 2
    capsys.readouterr()
    assert main([*args, "--train-episodes", "0"]) == 2
    assert "train_episodes_per_subject must be >= 1" in capsys.readouterr().err


def test_assist_training_size_reaches_the_fit(monkeypatch):
    from hoi_assist_env.evaluation import assistance

    seen = {}

    def fake_make_policy(predictor, checkpoint, config, activity_set, train_episodes_per_subject, progress):
        seen["n"] = train_episodes_per_subject
        raise RuntimeError("stop here")

    monkeypatch.setattr(assistance, "make_policy", fake_make_policy)
    with pytest.raises(RuntimeError, match="stop here"):
        assistance.benchmark_assist("markov", episodes=1, train_episodes_per_subject=3)
    assert seen["n"] == 3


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
