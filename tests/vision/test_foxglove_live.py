"""The live Foxglove server, tried as Foxglove connects to it: subprotocol, channel
advertisements with Foxglove's schema names, subscriptions, and protobuf frames that decode to
the image and the annotations ``vision run`` reports for the same frame."""

from __future__ import annotations

import asyncio
import json
import re
import subprocess
import sys
import threading
import time
from dataclasses import replace

import pytest

pytest.importorskip("foxglove", reason="pip install 'humanoid-vision[foxglove]'")
pytest.importorskip("google.protobuf", reason="decoding needs protobuf")

import hal
from tests.foxglove_client import FoxgloveClient
from vision.config import default_config
from vision.errors import VisionError
from vision.pipeline import Pipeline
from vision.serve.foxglove_live import (
    ANNOTATIONS_TOPIC,
    IMAGE_TOPIC,
    INDEX_TOPIC,
    STATE_TOPIC,
    FoxgloveLive,
)

SCENE = "sim://spl?scenario=walk-to-ball&seed=1"


def _url_from(process: subprocess.Popen, stream) -> str:
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        line = stream.readline()
        if not line:
            raise AssertionError(f"exited {process.poll()} before naming the Foxglove server")
        found = re.search(r"Foxglove on (ws://\S+)", line)
        if found:
            return found.group(1)
    raise AssertionError("no Foxglove URL within 60 s")


async def _first_complete_frame(url: str, topics: tuple[str, ...], frames: int = 40):
    """Messages of ``topics`` grouped by log time; the first time all of them arrived."""
    async with FoxgloveClient(url) as client:
        assert client.server_info["name"] == "humanoid-vision"
        names = {t: client.channels[t]["schemaName"] for t in topics}
        await client.subscribe(*topics)
        seen: dict[int, dict[str, object]] = {}
        for _ in range(frames * len(topics)):
            topic, log_time, message = await client.next_message(timeout=30)
            seen.setdefault(log_time, {})[topic] = message
            if len(seen[log_time]) == len(topics):
                return names, seen[log_time]
    raise AssertionError("no frame arrived on every subscribed channel")


def test_vision_run_serves_frames_and_annotations_that_match_its_own_output():
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "vision.cli",
            "run",
            "--camera",
            SCENE,
            "--frames",
            "30",
            "--json",
            "--foxglove",
            "0",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        url = _url_from(process, process.stderr)
        topics = (IMAGE_TOPIC, ANNOTATIONS_TOPIC, STATE_TOPIC)
        names, frame = asyncio.run(_first_complete_frame(url, topics))
        out, _ = process.communicate(timeout=120)
    finally:
        process.kill()
    assert names == {
        IMAGE_TOPIC: "foxglove.RawImage",
        ANNOTATIONS_TOPIC: "foxglove.ImageAnnotations",
        STATE_TOPIC: names[STATE_TOPIC],  # a JSON channel: any schema name
    }
    image, notes, state = frame[IMAGE_TOPIC], frame[ANNOTATIONS_TOPIC], frame[STATE_TOPIC]
    assert (image.width, image.height, image.encoding) == (640, 480, "yuyv")
    assert len(image.data) == 640 * 480 * 2
    reported = {r["sequence"]: r for r in map(json.loads, out.splitlines())}
    run = reported[state["sequence"]]
    assert state["settings"]["exposure"] >= 0 and "ball" in state["timings_ms"]
    if run["ball"] is None:
        assert not notes.circles
    else:
        (circle,) = notes.circles
        cx, cy = run["ball"]["centre"]
        assert (circle.position.x, circle.position.y) == pytest.approx(
            (2 * cx + 1, 2 * cy + 1), abs=0.01
        )
    bases = [b for goal in run["goals"] for b in goal["posts"]]
    boxes = [p for p in notes.points if p.type == 2]  # LINE_LOOP
    assert len(boxes) == len(bases)
    lines = [p for p in notes.points if p.type == 1]  # POINTS
    assert sum(len(p.points) for p in lines) == run["line_points"]


def test_vision_serve_also_serves_foxglove():
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "vision.cli",
            "serve",
            "--camera",
            SCENE,
            "--port",
            "0",
            "--foxglove",
            "0",
            "--no-camctl",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        url = _url_from(process, process.stdout)
        _names, frame = asyncio.run(_first_complete_frame(url, (INDEX_TOPIC, ANNOTATIONS_TOPIC)))
    finally:
        process.terminate()
        process.wait(timeout=20)
    index = frame[INDEX_TOPIC]
    assert (index.width, index.height, index.encoding) == (320, 240, "rgb8")
    assert len(index.data) == 320 * 240 * 3


def test_only_channels_someone_subscribed_to_are_encoded():
    pipeline = Pipeline(default_config(), "nao-soccer")
    with hal.open_camera(SCENE) as camera:
        frame = camera.capture()
    found = pipeline.process(frame.yuyv, keep_index=True)
    with FoxgloveLive(pipeline.config, 320, port=0) as live:
        for _ in range(3):
            live.offer(frame, found, found.index)
            time.sleep(0.2)
        assert live.sent == 0  # nobody listening: nothing encoded

        async def listen():
            async with FoxgloveClient(live.url) as client:
                await client.subscribe(ANNOTATIONS_TOPIC)
                await asyncio.sleep(0.3)
                live.offer(frame, found, found.index)
                topic, _, message = await client.next_message()
                return topic, message

        topic, message = asyncio.run(listen())
    assert topic == ANNOTATIONS_TOPIC and live.sent == 1
    assert len(message.points) >= 1


def test_a_slow_sender_gets_the_newest_frame_and_the_loop_never_queues(monkeypatch):
    pipeline = Pipeline(default_config(), "nao-soccer")
    with hal.open_camera(SCENE) as camera:
        frame = camera.capture()
    found = pipeline.process(frame.yuyv, keep_index=True)
    with FoxgloveLive(pipeline.config, 320, port=0) as live:
        busy, release, sent = threading.Event(), threading.Event(), []

        def slow_send(frame, detections, index, state):  # a client on a slow link
            sent.append(frame.sequence)
            busy.set()
            release.wait(10)
            return True

        monkeypatch.setattr(live, "_send", slow_send)
        live.offer(replace(frame, sequence=0), found, found.index)
        assert busy.wait(10)
        for k in range(1, 100):  # the vision loop goes on while the sender is stuck
            live.offer(replace(frame, sequence=k), found, found.index)
        release.set()
        deadline = time.monotonic() + 10
        while len(sent) < 2 and time.monotonic() < deadline:
            time.sleep(0.01)
    assert sent == [0, 99]  # the newest, never the 98 in between
    assert live.skipped == 98


def test_a_taken_port_and_a_missing_sdk_are_one_clear_error(monkeypatch):
    with FoxgloveLive(default_config(), 320, port=0) as live:
        with pytest.raises(
            VisionError, match=f"cannot start the Foxglove server on .*:{live.port}"
        ):
            FoxgloveLive(default_config(), 320, port=live.port)
    monkeypatch.setitem(sys.modules, "foxglove", None)
    with pytest.raises(VisionError, match=r"pip install 'humanoid-vision\[foxglove\]'"):
        FoxgloveLive(default_config(), 320, port=0)
