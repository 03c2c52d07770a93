"""The ``vision`` command: what it writes, and one clear line with a non-zero exit on errors."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from vision.cli import main
from vision.config import default_config, load_config, save_config, to_toml


def test_capture_writes_png_and_ground_truth_per_frame(tmp_path, capsys):
    out = tmp_path / "frames"
    assert (
        main(
            [
                "capture",
                "--camera",
                "sim://spl?scenario=static-ball&seed=2",
                "--frames",
                "3",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert "wrote 3 frames" in capsys.readouterr().out
    for i in range(3):
        image = np.asarray(Image.open(out / f"frame_{i:04d}.png"))
        assert image.shape == (480, 640, 3)
        record = json.loads((out / f"frame_{i:04d}.json").read_text())
        assert record["sequence"] == i
        assert record["settings"] == default_config().camera.as_dict()
        ball = record["truth"]["ball"]
        assert ball["visible"] and ball["distance_m"] == pytest.approx(0.4, abs=0.1)
        lines = np.asarray(Image.open(out / record["line_mask"]))
        assert lines.sum() // 255 == record["truth"]["line_pixels"]
        # The ball is where the truth says: orange-ish at its centre.
        u, v = (round(c) for c in ball["center_px"])
        r, g, b = image[v, u].astype(int)
        assert r > g > b


def test_capture_in_auto_mode_keeps_the_camera_auto(tmp_path):
    assert main(["capture", "--frames", "1", "--auto", "--out", str(tmp_path)]) == 0
    record = json.loads((tmp_path / "frame_0000.json").read_text())
    assert record["settings"]["auto_exposure"] is True


def test_capture_without_out_uses_the_next_free_numbered_directory(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["capture", "--frames", "1"]) == 0
    assert main(["capture", "--frames", "1"]) == 0
    assert sorted(p.name for p in (tmp_path / "captures").iterdir()) == ["001", "002"]
    assert "to captures/002/" in capsys.readouterr().out.splitlines()[-1]


def test_capture_refuses_to_overwrite_a_capture(tmp_path, capsys):
    assert main(["capture", "--frames", "1", "--out", str(tmp_path)]) == 0
    before = (tmp_path / "frame_0000.png").read_bytes()
    assert main(["capture", "--frames", "1", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("vision: error: ") and "already holds a capture" in err
    assert (tmp_path / "frame_0000.png").read_bytes() == before


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["capture", "--camera", "sim://spl?scenario=penalty"], "scenario='penalty' is not valid"),
        (["capture", "--camera", "webcam"], "malformed"),
        (["config", "show", "/nonexistent/nao.toml"], "cannot read"),
    ],
)
def test_errors_are_one_line_and_exit_1(args, message, capsys, tmp_path):
    code = main([*args, "--out", str(tmp_path)] if args[0] == "capture" else args)
    err = capsys.readouterr().err
    assert code == 1
    assert err.count("\n") == 1 and message in err and "Traceback" not in err


def test_bad_config_values_reach_the_user_as_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(to_toml(default_config()).replace("bit = 0", "bit = 12"))
    assert main(["capture", "--config", str(bad), "--out", str(tmp_path / "o")]) == 1
    assert "bad.toml: colours.orange.bit: 12 is out of range 0..7" in capsys.readouterr().err


def test_camera_settings_out_of_the_devices_range_are_refused(tmp_path, capsys):
    config = default_config()
    cfg = tmp_path / "c.toml"
    save_config(type(config)(config.camera.replace(contrast=200), config.colours), cfg)
    assert main(["capture", "--config", str(cfg), "--out", str(tmp_path / "o")]) == 1
    assert "control 'contrast': 200 is out of range 0..127" in capsys.readouterr().err


def test_frames_must_be_positive(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["capture", "--frames", "0"])
    assert exit_.value.code == 2
    assert "expected a whole number >= 1" in capsys.readouterr().err


def test_config_convert_and_show(tmp_path, capsys):
    save_config(default_config(), tmp_path / "nao.toml")
    assert main(["config", "convert", str(tmp_path / "nao.toml"), str(tmp_path / "nao.bin")]) == 0
    assert "binary" in capsys.readouterr().out
    assert load_config(tmp_path / "nao.bin") == default_config()
    assert main(["config", "show", str(tmp_path / "nao.bin")]) == 0
    shown = capsys.readouterr().out
    assert shown.split("\n", 1)[1] == to_toml(default_config())


def test_config_convert_refuses_unknown_suffix_without_writing(tmp_path, capsys):
    save_config(default_config(), tmp_path / "nao.toml")
    assert main(["config", "convert", str(tmp_path / "nao.toml"), str(tmp_path / "n.ini")]) == 1
    assert "unknown config suffix '.ini'" in capsys.readouterr().err
    assert not (tmp_path / "n.ini").exists()


def test_the_installed_command_runs():
    result = subprocess.run(
        [sys.executable, "-m", "vision.cli", "config", "show", "nope.bin"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 1
    assert result.stderr.startswith("vision: error: nope.bin: cannot read")


def test_run_prints_detections_and_the_frame_rate(capsys, tmp_path):
    assert (
        main(
            [
                "run",
                "--camera",
                "sim://spl?scenario=ball-toward&seed=1",
                "--frames",
                "3",
                "--save-painted",
                str(tmp_path),
            ]
        )
        == 0
    )
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 4 and all(line.startswith("frame") for line in out[:3])
    assert "ball (" in out[0] and "frames/s" in out[-1]
    painted = np.asarray(Image.open(tmp_path / "painted_0000.png"))
    assert painted.shape == (240, 320, 3)


def test_run_json_is_one_object_per_frame(capsys):
    assert (
        main(
            ["run", "--camera", "sim://spl?scenario=static-ball&seed=1", "--frames", "2", "--json"]
        )
        == 0
    )
    captured = capsys.readouterr()
    records = [json.loads(line) for line in captured.out.splitlines()]
    assert [r["sequence"] for r in records] == [0, 1]
    assert records[0]["ball"]["distance_m"] > 0 and "index_image" in records[0]["timings_ms"]
    assert "frames/s" in captured.err


def test_eval_scores_a_scenario(capsys):
    assert main(["eval", "--scenario", "ball-toward", "--frames", "12", "--json"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["frames"] == 12 and figures["ball_should_be_seen_frames"] == 12
    assert figures["ball_detection_rate"] == 1.0
    assert figures["ball_false_positives_per_frame"] == 0.0
    assert figures["ball_centre_error_px_median"] < 1.5


def test_eval_scores_a_scenario_at_the_nao_v3_s_qvga_size(capsys):
    args = ["eval", "--scenario", "static-ball", "--size", "320x240", "--frames", "12", "--json"]
    assert main(args) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["ball_detection_rate"] == 1.0 and figures["ball_centre_error_px_median"] < 0.5


def test_eval_refuses_a_size_the_simulated_camera_lacks(capsys):
    assert main(["eval", "--scenario", "static-ball", "--size", "100x100"]) == 1
    assert "width='100' is not valid; expected 640, 320 or 160" in capsys.readouterr().err
    with pytest.raises(SystemExit) as refused:
        main(["eval", "--scenario", "static-ball", "--size", "big"])
    assert refused.value.code == 2
    assert "'big' is not an image size like 320x240" in capsys.readouterr().err


def test_eval_refuses_an_unknown_scenario(capsys):
    assert main(["eval", "--scenario", "penalty-shootout"]) == 1
    assert "unknown scenario 'penalty-shootout'; known: static-ball" in capsys.readouterr().err
