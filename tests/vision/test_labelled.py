"""``vision eval --frames DIR``: a user's own labelled frames, scored as the simulator is."""

from __future__ import annotations

import json

import numpy as np
import pytest

import hal
from vision.cli import main
from vision.colorspace import rgb_to_yuyv, yuyv_to_rgb
from vision.config import default_config, load_config
from vision.evaluation.labelled import load_labels


def _labels(frames):
    return {"format": "humanoid-vision-labels", "version": 1, "frames": frames}


@pytest.fixture(scope="module")
def frames_dir(tmp_path_factory):
    """Real-looking frames a user might label: PNGs of the nao-v3 sensor, one recording."""
    from PIL import Image

    directory = tmp_path_factory.mktemp("labelled")
    frames = []
    config = default_config()
    uri = "sim://spl?scenario=far-ball&seed=2"
    with hal.open_camera(uri) as camera:
        camera.apply(config.camera)
        for i in range(100):
            frame = camera.capture()
            if i % 10:
                continue
            name = f"{i:04d}.png"
            Image.fromarray(yuyv_to_rgb(frame.yuyv)).save(directory / name)
            (x, y), r = frame.truth.ball_center_px, frame.truth.ball_radius_px
            frames.append({"file": name, "balls": [{"x": x, "y": y, "r": r}]})
    with hal.open_camera("sim://spl?scenario=no-ball&seed=2") as camera:
        camera.apply(config.camera)
        for i in range(3):
            Image.fromarray(yuyv_to_rgb(camera.capture().yuyv)).save(directory / f"none{i}.png")
            frames.append({"file": f"none{i}.png", "balls": []})
    assert (
        main(
            [
                "record",
                "--camera",
                "sim://spl?scenario=ball-at-feet&seed=2",
                "--out",
                str(directory / "feet.mcap"),
                "--frames",
                "3",
            ]
        )
        == 0
    )
    with hal.open_camera("sim://spl?scenario=ball-at-feet&seed=2") as camera:
        camera.apply(config.camera)
        truth = [camera.capture().truth for _ in range(3)]
    (x, y), r = truth[2].ball_center_px, truth[2].ball_radius_px
    frames.append({"file": "feet.mcap", "index": 2, "balls": [{"x": x, "y": y, "r": r}]})
    (directory / "labels.json").write_text(json.dumps(_labels(frames)))
    return directory


def test_rgb_to_yuyv_inverts_the_thesis_conversion():
    rgb = np.random.default_rng(1).integers(30, 220, (8, 16, 3), dtype=np.uint8)
    rgb[:, 1::2] = rgb[:, 0::2]  # pairs of equal pixels: their shared chroma is exact
    back = yuyv_to_rgb(rgb_to_yuyv(rgb)).astype(int)
    assert np.abs(back - rgb).max() <= 2


def test_eval_frames_scores_png_and_recorded_frames(frames_dir, capsys):
    assert main(["eval", "--frames", str(frames_dir), "--json"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["frames"] == 14 and figures["balls_fully_visible"] == 11
    assert figures["frames_without_ball"] == 3
    # PNG round trips lose a little (8-bit RGB, chroma averaged again): still every far ball.
    assert figures["ball_detection_rate"] >= 0.9
    assert figures["false_balls"] == 0
    assert figures["ball_centre_error_px_median"] < 1.0


def test_a_ball_reported_where_none_is_labelled_is_a_false_ball(frames_dir, tmp_path, capsys):
    labels = json.loads((frames_dir / "labels.json").read_text())
    for frame in labels["frames"]:
        frame["file"] = str(frames_dir / frame["file"])
        frame["balls"] = []  # the labeller saw no ball anywhere
    (tmp_path / "labels.json").write_text(json.dumps(labels))
    assert main(["eval", "--frames", str(tmp_path), "--json"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["balls_fully_visible"] == 0 and figures["ball_detection_rate"] is None
    assert figures["false_balls"] >= 10
    assert figures["false_ball_rate_without_ball"] == pytest.approx(
        figures["false_balls"] / 14, abs=1e-4
    )


def test_goals_are_scored_in_frames_labelled_for_them(tmp_path, capsys):
    """Frames showing the yellow goal and frames of the centre circle showing none; the
    labeller's word is all the score has (no ground truth, no pose)."""
    from PIL import Image

    config = default_config()
    frames = []
    for uri, goals, keep in (
        ("sim://spl?scenario=goal-view&seed=1", ["yellow"], range(50, 90, 8)),
        ("sim://spl?scenario=centre-circle&seed=1", [], range(0, 50, 10)),  # it has no goal
    ):
        with hal.open_camera(uri) as camera:
            camera.apply(config.camera)
            for i in range(max(keep) + 1):
                frame = camera.capture()
                if i in keep:
                    name = f"{frame.truth.scenario}-{i}.png"
                    Image.fromarray(yuyv_to_rgb(frame.yuyv)).save(tmp_path / name)
                    frames.append({"file": name, "goals": goals})
    frames.append({"file": frames[0]["file"]})  # not labelled for goals: not scored
    (tmp_path / "labels.json").write_text(json.dumps(_labels(frames)))
    assert main(["eval", "--frames", str(tmp_path), "--json"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["frames_with_goal"] == 5 and figures["frames_without_goal"] == 5
    assert figures["goal_detection_rate"] == 1.0
    assert figures["false_goal_frames"] == 0 and figures["false_goal_rate_without_goal"] == 0.0
    for frame in frames[:5]:
        frame["goals"] = ["sky_blue"]  # labelled wrong: the yellow goal is then false
    (tmp_path / "labels.json").write_text(json.dumps(_labels(frames)))
    assert main(["eval", "--frames", str(tmp_path), "--json"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["goal_detection_rate"] == 0.0 and figures["false_goal_frames"] == 5


@pytest.mark.parametrize(
    ("labels", "message"),
    [
        (None, "labels.json: not found"),
        ("{not json", "not JSON"),
        (_labels([]), '"frames" must be a non-empty list'),
        (_labels([{"file": "missing.png"}]), "'missing.png' is not a file"),
        (_labels([{"file": "a.png", "balls": [{"x": 1, "y": 2}]}]), "needs numbers x, y and r"),
        (_labels([{"file": "a.png", "when": 3}]), "unknown key 'when'"),
        (_labels([{"file": "a.png", "goals": "yellow"}]), '"goals" must be a list of colour'),
        (_labels([{"file": "a.png", "goals": ["skyblue"]}]), "'skyblue' is not a colour class"),
        (_labels([{"file": "a.png", "balls": [{"x": 1, "y": 2, "r": -3}]}]), "radius > 0"),
        ({"format": "other"}, '"format": "humanoid-vision-labels"'),
    ],
)
def test_bad_labels_are_one_clear_line_and_exit_1(labels, message, tmp_path, capsys):
    (tmp_path / "a.png").write_bytes(b"")
    if labels is not None:
        text = labels if isinstance(labels, str) else json.dumps(labels)
        (tmp_path / "labels.json").write_text(text)
    assert main(["eval", "--frames", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "Traceback" not in err


def test_a_frame_that_is_not_an_image_is_named(tmp_path, capsys):
    (tmp_path / "a.png").write_bytes(b"not a png")
    (tmp_path / "labels.json").write_text(json.dumps(_labels([{"file": "a.png"}])))
    assert main(["eval", "--frames", str(tmp_path)]) == 1
    assert "a.png: not a readable PNG" in capsys.readouterr().err


def test_eval_wants_a_scenario_or_frames(capsys):
    assert main(["eval"]) == 1
    assert "give --scenario NAME (the simulator) or --frames DIR" in capsys.readouterr().err


def half_resolution(yuyv: np.ndarray) -> np.ndarray:
    """A 640x480 frame as a camera run at 320x240 delivers it: every other row and every other
    macropixel (luma pairs kept together with their chroma)."""
    h, w2 = yuyv.shape
    return np.ascontiguousarray(yuyv[::2].reshape(h // 2, w2 // 4, 4)[:, ::2].reshape(h // 2, -1))


@pytest.fixture(scope="module")
def dumps_dir(tmp_path_factory):
    """320x240 NBFRM and .yuv dumps of far balls, labelled in their own pixels."""
    directory = tmp_path_factory.mktemp("dumps")
    frames = []
    with hal.open_camera("sim://spl?scenario=far-ball&seed=3") as camera:
        camera.apply(default_config().camera)
        for i in range(40):
            frame = camera.capture()
            if i % 8:
                continue
            small = half_resolution(frame.yuyv)
            (x, y), r = frame.truth.ball_center_px, frame.truth.ball_radius_px
            ball = {"x": x / 2, "y": y / 2, "r": r / 2}
            if i % 16:
                name = f"capture_{i}.NBFRM"
                (directory / name).write_bytes(small.tobytes() + b"0 0.000000 0.000000")
                frames.append({"file": name, "balls": [ball]})
            else:
                name = f"frame_{i}.yuv"
                (directory / name).write_bytes(small.tobytes())
                frames.append({"file": name, "size": [320, 240], "balls": [ball]})
    (directory / "labels.json").write_text(json.dumps(_labels(frames)))
    return directory, frames


def test_eval_frames_reads_dumps_at_their_own_resolution(dumps_dir, capsys):
    directory, frames = dumps_dir
    assert main(["eval", "--frames", str(directory), "--json"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["frames"] == len(frames) == 5
    # classified at 320x240 (index = frame pixels): the far balls are found where labelled
    assert figures["ball_detection_rate"] == 1.0 and figures["false_balls"] == 0


def test_why_names_the_rule_and_the_measures(dumps_dir, tmp_path, capsys):
    directory, frames = dumps_dir
    moved = json.loads(json.dumps(frames))
    ball = moved[0]["balls"][0]
    ball["x"] = (ball["x"] + 150) % 320  # where no ball is: missed there, false where it is
    for item in moved:
        (tmp_path / item["file"]).write_bytes((directory / item["file"]).read_bytes())
    (tmp_path / "labels.json").write_text(json.dumps(_labels(moved)))
    assert main(["eval", "--frames", str(tmp_path), "--why", "--json"]) == 0
    figures = json.loads(capsys.readouterr().out)
    reasons = [r for r in figures["why"] if r["file"] == moved[0]["file"]]
    assert {r["kind"] for r in reasons} == {"missed_ball", "false_ball"}
    missed = next(r for r in reasons if r["kind"] == "missed_ball")
    assert missed["rule"] == "no_candidate" and missed["measures"]["ball_colour_in_disc"] == 0
    false = next(r for r in reasons if r["kind"] == "false_ball")
    assert false["rule"] == "accepted" and false["measures"]["fill"] >= 0.8
    assert figures["why_counts"]["missed_ball"] == {"no_candidate": 1}
    assert main(["eval", "--frames", str(tmp_path), "--why"]) == 0
    text = capsys.readouterr().out
    assert (
        f"{moved[0]['file']}: missed ball at" in text and "false balls by rule: accepted 1" in text
    )


def test_why_is_for_labelled_frames(capsys):
    assert main(["eval", "--scenario", "far-ball", "--why"]) == 1
    assert "--why explains misses on labelled frames" in capsys.readouterr().err


def test_a_short_dump_in_the_labels_is_named(tmp_path, capsys):
    (tmp_path / "cut.yuv").write_bytes(bytes(1000))
    labels = _labels([{"file": "cut.yuv", "balls": []}])
    (tmp_path / "labels.json").write_text(json.dumps(labels))
    assert main(["eval", "--frames", str(tmp_path)]) == 1
    assert "cut.yuv: 1,000 bytes is no YUYV frame of a known size" in capsys.readouterr().err


def _field_dumps(tmp_path, field_name, uri, count, every, goals=True):
    """Every ``every``-th of ``count`` frames of ``uri`` as half-resolution NBFRM dumps in
    ``tmp_path / field_name``, and their labels: the ball, and the goals in view (unless
    ``goals`` is false: then none is labelled)."""
    (tmp_path / field_name).mkdir()
    frames = []
    with hal.open_camera(uri) as camera:
        camera.apply(default_config().camera)
        for i in range(count):
            frame = camera.capture()
            if i % every:
                continue
            name = f"{field_name}/capture_{i}.NBFRM"
            (tmp_path / name).write_bytes(half_resolution(frame.yuyv).tobytes() + b"0 0.0")
            (x, y), r = frame.truth.ball_center_px, frame.truth.ball_radius_px
            label = {"file": name, "balls": [{"x": x / 2, "y": y / 2, "r": r / 2}]}
            if goals:
                seen = {p.goal.replace("-", "_") for p in frame.truth.posts if p.visible}
                label["goals"] = sorted(seen)
            frames.append(label)
    return frames


def _real_frames_module():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parents[2] / "benchmarks" / "real_frames.py"
    spec = importlib.util.spec_from_file_location("real_frames", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_real_frames_benchmark_presses_auto_all_on_each_frame_it_may(tmp_path, capsys):
    """--auto-frames: how far one press of auto: all gets depends on the frame frozen, so the
    benchmark can press it on each frame that shows a ball and a goal and score each
    proposal on every frame of the field."""
    module = _real_frames_module()
    frames = _field_dumps(tmp_path, "A", "sim://spl?scenario=walk-to-ball&seed=2", 30, 10)
    (tmp_path / "labels.json").write_text(json.dumps(_labels(frames)))
    labels = load_labels(tmp_path)
    shown = module.auto_all_frames(labels)
    assert len(shown) == sum(1 for f in frames if f["goals"]) >= 2
    each = module.auto_all_spread(tmp_path, labels, 0)
    assert [r["row"] for r in each] == [f.file for f in shown]
    first = module.row(
        "", module.score(tmp_path, module.auto_all_field(tmp_path, labels)[0], labels)
    )
    assert {k: v for k, v in each[0].items() if k not in ("row", "pipeline_ms_median")} == {
        k: v for k, v in first.items() if k not in ("row", "pipeline_ms_median")
    }
    assert len(module.auto_all_spread(tmp_path, labels, 1)) == 1
    assert all(r["balls"] is not None and 0 <= r["balls"] <= 1 for r in each)
    with pytest.raises(SystemExit):
        module.main([str(tmp_path), "--auto-frames", "-1"])
    assert "--auto-frames" in capsys.readouterr().err


def test_the_real_frames_benchmark_calibrates_each_field_and_scores_it(tmp_path, capsys):
    """benchmarks/real_frames.py on two simulated "fields" of dumps: each calibrated from the
    packaged config by the scripted clicks, then scored, then the venue calibration, as it is
    and with the carpet read again on the other field."""
    frames = []
    for field_name, seed in (("A", 5), ("B", 6)):
        uri = f"sim://spl?scenario=static-ball&seed={seed}"
        frames += _field_dumps(tmp_path, field_name, uri, 24, 6, goals=False)
    (tmp_path / "labels.json").write_text(json.dumps(_labels(frames)))
    module = _real_frames_module()
    assert module.main([str(tmp_path), "--json", "--save", str(tmp_path / "cal")]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert [r["row"] for r in rows][2:4] == [
        "field B, field A's calibration",
        "field B, A's, carpet read on B",
    ]
    assert [r["row"].split(",")[0] for r in rows] == [
        "field A",
        "field B",
        *["field B"] * 2,
        "all fields",
    ]
    # each field's calibration kept, as vision eval --config reads it (no auto: all row here:
    # no frame shows a goal, so no proposal is kept either), and the venue's with B's carpet
    saved = sorted(p.name for p in (tmp_path / "cal").iterdir())
    assert saved == ["A.toml", "B-from-A.toml", "B.toml"]
    venue, reread = (load_config(tmp_path / "cal" / n) for n in ("A.toml", "B-from-A.toml"))
    assert reread.colour("orange") == venue.colour("orange")  # the ball's class as A's
    assert reread.colour("green") == load_config(tmp_path / "cal" / "B.toml").colour("green")
    assert load_config(tmp_path / "cal" / "A.toml").colour("orange") is not None
    own = rows[0]
    assert own["steps"][0].startswith("auto: field") and own["steps"][1].startswith("auto: white")
    assert any(s.startswith("auto: ball") for s in own["steps"])
    assert own["balls"] >= 0.75 and own["false_balls"] == 0
    assert module.main([str(tmp_path / "A")]) == 1
    assert "labels.json: not found" in capsys.readouterr().err
