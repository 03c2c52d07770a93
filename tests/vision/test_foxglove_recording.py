"""Recordings Foxglove draws: each frame's detections beside it, as Foxglove's documented ROS 2
schemas, readable by the mcap reader, rosbags and the project's own replay; and ``vision
recording annotate`` adding them to a recording that lacks them."""

from __future__ import annotations

import contextlib
import io
import json
import math

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

import hal
from hal.recording import Recorder
from vision.annotations import LINE_LOOP, LINE_STRIP, POINTS
from vision.cli import main as vision
from vision.config import default_config, save_config
from vision.detection_recording import BALL_TOPIC, annotations_topic, index_topic
from vision.pipeline import Pipeline

SCENE = "sim://spl?scenario=goal-view&seed=1"
FRAMES = 4
NOTE = ("humanoid_vision/msg/Note", "uint32 step\nstring text")


def decoded(path, topic):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [(s.name, m) for s, _, _, m in reader.iter_decoded_messages(topics=[topic])]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """``vision record`` of a goal in view, and what ``vision run --json`` reports on the same
    frames (index-image pixels)."""
    folder = tmp_path_factory.mktemp("fox")
    path, config = folder / "goal.mcap", folder / "field.toml"
    save_config(default_config(), config)  # both apply its camera settings first
    common = ["--camera", SCENE, "--frames", str(FRAMES), "--config", str(config)]
    assert vision(["record", *common, "--out", str(path)]) == 0
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert vision(["run", *common, "--json"]) == 0
    return path, [json.loads(line) for line in out.getvalue().splitlines()]


def test_the_annotations_are_foxglove_image_annotations_in_image_pixels(recorded):
    path, reported = recorded
    messages = decoded(path, annotations_topic("lower"))
    assert len(messages) == FRAMES
    assert {name for name, _ in messages} == {"foxglove_msgs/msg/ImageAnnotations"}
    for (_, message), run in zip(messages, reported, strict=True):
        # a 640x480 frame, a 320x240 index image: image pixel = 2 * index pixel + 1 (centres)
        posts = [base for goal in run["goals"] for base in goal["posts"]]
        assert posts, "goal-view shows a goal"
        boxes = [p for p in message.points if p.type == LINE_LOOP]
        assert len(boxes) == len(posts)
        for box, (x, y) in zip(boxes, posts, strict=True):
            xs = [q.x for q in box.points]
            assert min(xs) < 2 * x + 1 < max(xs)
            assert max(q.y for q in box.points) == pytest.approx(2 * y + 1, abs=0.01)
        kinds = [p.type for p in message.points if p.type != LINE_LOOP]
        assert kinds == ([POINTS] if run["line_points"] else []) + [LINE_STRIP]
        if run["line_points"]:
            lines = next(p for p in message.points if p.type == POINTS)
            assert len(lines.points) == run["line_points"]
        if run["ball"] is not None:
            (circle,) = message.circles
            cx, cy = run["ball"]["centre"]
            assert (circle.position.x, circle.position.y) == pytest.approx(
                (2 * cx + 1, 2 * cy + 1), abs=0.01
            )
            assert circle.diameter == pytest.approx(4 * run["ball"]["radius"], abs=0.05)
        assert any(t.text.endswith("goal") for t in message.texts)


def test_the_index_image_and_the_frames_stamps_pair_them(recorded):
    path, _ = recorded
    images = decoded(path, "/camera/lower/image")
    index = decoded(path, index_topic("lower"))
    notes = decoded(path, annotations_topic("lower"))
    assert len(index) == FRAMES
    for (_, image), (_, painted), (_, note) in zip(images, index, notes, strict=True):
        assert painted.encoding == "rgb8" and (painted.width, painted.height) == (320, 240)
        assert len(painted.data) == 320 * 240 * 3
        stamp = (image.header.stamp.sec, image.header.stamp.nanosec)
        assert (painted.header.stamp.sec, painted.header.stamp.nanosec) == stamp
        assert (note.circles or note.points)[0].timestamp.sec == stamp[0]


def test_readers_still_read_the_frames(recorded):
    path, _ = recorded
    with hal.open_camera(f"file://{path}?rate=fast") as camera:
        replayed = []
        while True:
            try:
                replayed.append(camera.capture())
            except hal.EndOfRecording:
                break
    assert len(replayed) == FRAMES
    rosbags = pytest.importorskip("rosbags.highlevel")
    with rosbags.AnyReader([path]) as reader:
        kinds = {c.topic: c.msgtype for c in reader.connections}
        for c, _, raw in reader.messages():
            reader.deserialize(raw, c.msgtype)  # every channel decodes
    assert kinds[annotations_topic("lower")] == "foxglove_msgs/msg/ImageAnnotations"
    assert kinds[BALL_TOPIC] == "geometry_msgs/msg/PointStamped"


def test_annotate_adds_the_channels_and_keeps_everything_else(tmp_path):
    plain = tmp_path / "plain.mcap"
    frames = []
    with (
        hal.open_camera("sim://spl?scenario=static-ball&seed=2") as camera,
        Recorder(plain, camera.info, topics={"/robot/note": NOTE}) as rec,
    ):
        for step in range(3):
            frames.append(camera.capture())
            rec.write(frames[-1])
            rec.write_message(
                "/robot/note", {"step": step, "text": "kick"}, frames[-1].timestamp_ns
            )
    assert decoded(plain, annotations_topic("lower")) == []
    out = tmp_path / "annotated.mcap"
    assert vision(["recording", "annotate", str(plain), str(out)]) == 0
    with hal.open_camera(f"file://{out}?rate=fast") as camera:
        for frame in frames:
            again = camera.capture()
            assert np.array_equal(again.yuyv, frame.yuyv)
            assert (again.timestamp_ns, again.settings) == (frame.timestamp_ns, frame.settings)
    assert [m.step for _, m in decoded(out, "/robot/note")] == [0, 1, 2]
    circles = [m.circles for _, m in decoded(out, annotations_topic("lower"))]
    pipeline = Pipeline(default_config(), "nao-soccer")
    for frame, drawn in zip(frames, circles, strict=True):
        ball = pipeline.process(frame.yuyv).ball
        assert ball is not None and len(drawn) == 1
        assert (
            math.dist(
                (drawn[0].position.x, drawn[0].position.y),
                (2 * ball.centre[0] + 1, 2 * ball.centre[1] + 1),
            )
            < 1e-6
        )
    # annotating again replaces the channels rather than doubling them
    twice = tmp_path / "twice.mcap"
    assert vision(["recording", "annotate", str(out), str(twice)]) == 0
    assert len(decoded(twice, annotations_topic("lower"))) == 3
    assert len(decoded(twice, "/robot/note")) == 3


def test_annotate_refuses_an_existing_output_and_a_non_recording(tmp_path, capsys):
    bogus = tmp_path / "x.mcap"
    bogus.write_bytes(b"not mcap at all")
    existing = tmp_path / "out.mcap"
    existing.write_bytes(b"keep me")
    assert vision(["recording", "annotate", str(bogus), str(tmp_path / "new.mcap")]) == 1
    assert "not an MCAP recording" in capsys.readouterr().err
    assert vision(["recording", "annotate", str(bogus), str(existing)]) == 1
    assert "never overwritten" in capsys.readouterr().err
    assert existing.read_bytes() == b"keep me"


def test_the_shipped_foxglove_layout_is_current_and_names_the_recorded_topics(recorded):
    """docs/foxglove_recording.json is what docs/make_foxglove_layouts.py makes today, and every
    topic its panels show is one a recording has."""
    pytest.importorskip("foxglove.layouts", reason="pip install 'humanoid-vision[foxglove]'")
    import importlib.util
    from pathlib import Path

    docs = Path(__file__).parents[2] / "docs"
    spec = importlib.util.spec_from_file_location("make_layouts", docs / "make_foxglove_layouts.py")
    assert spec is not None and spec.loader is not None
    maker = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(maker)
    shipped = json.loads((docs / "foxglove_recording.json").read_text())
    made = maker.layout(
        "/camera/lower/image", index_topic("lower"), annotations_topic("lower"), BALL_TOPIC, None
    )
    assert shipped == json.loads(made.to_json()), "run python docs/make_foxglove_layouts.py"
    text = json.dumps(shipped)
    path, _ = recorded
    with open(path, "rb") as f:
        topics = {c.topic for c in make_reader(f).get_summary().channels.values()}
    shown = {t for t in topics if f'"{t}' in text}
    assert shown == {
        "/camera/lower/image",
        index_topic("lower"),
        annotations_topic("lower"),
        BALL_TOPIC,
    }
