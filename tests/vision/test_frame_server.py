"""The frame server (``vision serve``) through its WebSocket protocol, as a Python client or a
page would use it: streams, calibration requests, saving, recording, security and faults."""

from __future__ import annotations

import asyncio
import json
import os
import socket
import struct
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import hal
from tests.vision.serving import (
    background_server,
    blind_start,
    calibrate_on_a_frozen_frame,
    record_frames,
    run,
)
from vision.colorspace import yuv_to_hsv, yuyv_to_yuv444
from vision.config import default_config, load_config, to_toml
from vision.errors import VisionError
from vision.index_image import index_image
from vision.lut import build_lut
from vision.serve.frame_client import (
    FrameClient,
    client_frame_header,
    raw_connection,
    send_text_frame,
)
from vision.serve.server_requests import Malformed, parse_request
from vision.serve.stream_protocol import (
    HEADER,
    MAX_CLIENT_MESSAGE,
    MessageType,
    ProtocolError,
    pack,
    pack_index,
    pack_json,
    unpack,
    unpack_index,
)

# --- the protocol ---------------------------------------------------------------------------


def test_messages_round_trip_and_anything_else_is_refused_with_a_reason():
    m = unpack(pack_json(MessageType.FRAME, {"a": [1, 2]}, sequence=7, timestamp_ns=-5))
    assert (m.type, m.sequence, m.timestamp_ns, m.payload) == (
        MessageType.FRAME,
        7,
        -5,
        {"a": [1, 2]},
    )
    index = np.random.default_rng(1).integers(0, 256, (24, 32), dtype=np.uint8)
    assert np.array_equal(unpack_index(pack_index(index)), index)
    good = pack(MessageType.RAW_JPEG, b"\xff\xd8", 1, 2)
    for bad, why in [
        (good[:10], "header"),
        (b"XXXX" + good[4:], "magic"),
        (good[:4] + b"\x02" + good[5:], "version"),
        (good + b"!", "payload bytes"),
        (good[:5] + b"\x63" + good[6:], "unknown message type"),
        (pack(MessageType.HELLO, b"{nope"), "no JSON"),
    ]:
        with pytest.raises(ProtocolError, match=why):
            unpack(bad)
    with pytest.raises(ProtocolError, match="inflate"):
        unpack_index(struct.pack("<HH", 2, 2) + b"garbage")


@pytest.mark.parametrize(
    "text, why",
    [
        ("{", "not JSON"),
        ("[1]", "JSON object"),
        ('{"type": "reboot"}', "unknown request type"),
        ('{"type": "subscribe", "streams": ["video"]}', "streams"),
        ('{"type": "subscribe", "quality": 500}', "quality"),
        ('{"type": "pixel", "x": -1, "y": 3}', "x must be"),
        ('{"type": "freeze", "on": "yes"}', "on must be"),
        ('{"type": "set_class", "name": "ball", "hue": [1, "2"]}', r"\[min, max\]"),
        ('{"type": "set_class", "hue": [1, 2]}', "name the colour class"),
        ('{"type": "region", "name": "orange", "rect": [1, 2, 3]}', "rect"),
        ('{"type": "auto", "what": "robots"}', "field, white, ball or all"),
    ],
)
def test_a_request_that_is_not_of_the_protocol_is_malformed(text, why):
    with pytest.raises(Malformed, match=why):
        parse_request(text)


# --- streams ----------------------------------------------------------------------------


def test_each_client_gets_the_streams_it_asked_for_and_frames_that_change():
    with background_server() as running:

        async def scenario():
            async with await FrameClient.connect(running.url) as client:
                hello = client.hello
                assert hello["protocol"] == 1 and hello["camera"].startswith("sim://spl")
                assert {c["name"] for c in hello["classes"]} >= {"orange", "green", "white"}
                assert len(hello["palette"]) == 256
                reply = await client.request(
                    "subscribe", streams=["raw", "index", "painted"], quality=60
                )
                assert reply["ok"], reply
                first = await client.next_frame({"raw", "index", "painted"})
                second = await client.next_frame({"raw", "index", "painted"})
                assert second.sequence > first.sequence
                assert first.images["raw"].type is MessageType.RAW_JPEG
                assert first.rgb("raw").shape == (480, 640, 3)
                assert first.rgb("painted").shape == (240, 320, 3)
                assert first.index().shape == (240, 320)
                assert first.index().any()
                record = first.record
                assert record["sequence"] == first.sequence
                assert set(record["timings_ms"]) >= {"index_image", "ball", "goals"}
                assert "exposure" in record["settings"]
                assert len(record["boundary"]) == 80
                # A client asking for the index image only is sent no other image, and the
                # server encodes nothing for it but that stream.
                await client.request("subscribe", streams=["index"])
                await client.next_frame({"index"})
                images = set()
                for _ in range(5):
                    frame = await client.next_frame({"index"})
                    images |= frame.images.keys()
                assert images == {"index"}

        run(scenario)


def test_only_the_streams_someone_asked_for_are_encoded():
    with background_server() as running:

        async def scenario():
            async with await FrameClient.connect(running.url) as client:
                await client.request("subscribe", streams=["index"])
                for _ in range(4):
                    await client.next_frame({"index"})

        run(scenario)
        encoded = running.call(lambda: {key[2] for key in running.server._encoded})
        assert encoded == {"index"}


def test_a_png_raw_frame_is_the_camera_frame_exactly(tmp_path):
    frames = record_frames(tmp_path / "rec.mcap", 3)
    with background_server(f"file://{tmp_path / 'rec.mcap'}") as running:

        async def scenario():
            async with await FrameClient.connect(running.url) as client:
                await client.request("subscribe", streams=["raw", "index"], raw_format="png")
                frame = await client.next_frame({"raw", "index"})
                original = frames[frame.record["camera_sequence"]]
                from vision.colorspace import yuyv_to_rgb

                assert np.array_equal(frame.rgb("raw"), yuyv_to_rgb(original.yuyv))
                lut = running.server.vision.pipeline.lut
                assert np.array_equal(frame.index(), index_image(original.yuyv, lut))

        run(scenario)


@pytest.mark.parametrize(
    "uri",
    [
        "nao:///dev/video0?emulate=1&scenario=walk-to-ball",
        "uvc:///dev/video0?emulate=1&scenario=static-ball",
    ],
)
def test_the_real_backends_serve_like_the_simulator(uri):
    """The NAO and webcam backends through the real V4L2 structures on emulated kernel
    devices: frames, their settings and a calibration change, as on the simulator."""
    with background_server(uri) as running:

        async def scenario():
            async with await FrameClient.connect(running.url) as client:
                assert client.hello["camera"] == uri
                await client.request("subscribe", streams=["raw", "index"])
                first = await client.next_frame({"raw", "index"})
                assert first.rgb().shape == (480, 640, 3)
                assert "exposure" in first.record["settings"]
                reply = await client.request("set_class", name="green", hue=[0, 359])
                assert reply["ok"]
                changed = await _frame_with_table(client, reply["lut_version"])
                assert changed.sequence >= first.sequence

        run(scenario)


# --- calibration ----------------------------------------------------------------------------


async def _freeze(client, frames) -> np.ndarray:
    """Freeze the client's frame; the YUYV bytes of the recorded frame it froze."""
    assert (await client.request("freeze", on=True))["ok"]
    frame = await client.next_frame()
    return frames[frame.record["camera_sequence"]].yuyv


async def _frame_with_table(client, version, streams=frozenset({"index"})):
    """The first frame classified by table ``version`` or a later one."""
    while True:
        frame = await client.next_frame(streams)
        if frame.record["lut_version"] >= version:
            return frame


def test_a_class_change_reaches_the_classification_of_the_next_frames():
    with background_server() as running:

        async def scenario():
            async with await FrameClient.connect(running.url) as client:
                await client.request("subscribe", streams=["index"])
                orange = 1 << next(
                    c["bit"] for c in client.hello["classes"] if c["name"] == "orange"
                )
                before = await client.next_frame({"index"})
                assert not (before.index() & orange).all()
                reply = await client.request(
                    "set_class", name="orange", hue=[0, 359], saturation=[0, 255], value=[0, 255]
                )
                assert reply["ok"], reply
                assert reply["class"]["hue"] == [0, 359]
                after = await _frame_with_table(client, reply["lut_version"])
                assert (after.index() & orange).all()
                assert not after.record["frozen"]
                # A range the file could not hold is refused, and nothing changes.
                bad = await client.request("set_class", name="orange", saturation=[0, 300])
                assert not bad["ok"] and "saturation" in bad["error"]
                unknown = await client.request("set_class", name="purple", hue=[0, 10])
                assert not unknown["ok"] and "purple" in unknown["error"]

        run(scenario)


def test_a_frozen_frame_stays_and_is_reclassified_by_each_change(tmp_path):
    frames = record_frames(tmp_path / "rec.mcap", 4)
    with background_server(f"file://{tmp_path / 'rec.mcap'}") as running:

        async def scenario():
            async with await FrameClient.connect(running.url) as client:
                await client.request("subscribe", streams=["index"])
                await client.next_frame({"index"})
                await client.request("freeze", on=True)
                frozen = await client.next_frame({"index"})
                assert frozen.record["frozen"]
                reply = await client.request(
                    "set_class", name="green", value=[0, 255], saturation=[0, 255]
                )
                changed = await _frame_with_table(client, reply["lut_version"])
                assert changed.sequence == frozen.sequence  # the same frame, reclassified
                original = frames[changed.record["camera_sequence"]].yuyv
                config = running.server.calibration.config
                assert np.array_equal(changed.index(), index_image(original, build_lut(config)))
                await client.request("freeze", on=False)
                live = await client.next_frame({"index"})
                assert live.sequence > frozen.sequence

        run(scenario)


def test_a_client_that_hears_nothing_for_a_while_stays_connected():
    # A frozen client is sent nothing until a table changes. The client's connect timeout
    # was also the reader's receive timeout: after that long without a message its reader
    # died, its next request failed and closing it raised TimeoutError.
    with background_server() as running:

        async def scenario():
            async with await FrameClient.connect(running.url, timeout=0.5) as client:
                await client.request("subscribe", streams=[])
                await client.request("freeze", on=True)
                frame = await client.next_frame()
                while not frame.record["frozen"]:  # sent before the freeze took effect
                    frame = await client.next_frame()
                while not client.messages.empty():
                    client.messages.get_nowait()
                await asyncio.sleep(1.5)  # three timeouts of silence
                assert client.messages.empty()
                reply = await client.request("pixel", x=10, y=10)
                assert reply["ok"], reply
                assert not client.closed.is_set()

        run(scenario)


def test_hovering_reports_what_vision_colorspace_computes_and_which_classes_hold_it(tmp_path):
    frames = record_frames(tmp_path / "rec.mcap", 3)
    with background_server(f"file://{tmp_path / 'rec.mcap'}") as running:

        async def scenario():
            async with await FrameClient.connect(running.url) as client:
                yuv = yuyv_to_yuv444(await _freeze(client, frames))
                config = running.server.calibration.config
                for x, y in [(0, 0), (321, 400), (639, 479), (101, 37)]:
                    reply = await client.request("pixel", x=x, y=y)
                    assert reply["yuv"] == yuv[y, x].tolist()
                    hsv = yuv_to_hsv(yuv[y, x])
                    assert reply["hsv"] == hsv.tolist()
                    assert reply["classes"] == [c.name for c in config.colours if c.contains(hsv)]
                outside = await client.request("pixel", x=640, y=0)
                assert not outside["ok"] and "outside" in outside["error"]

        run(scenario)


def test_widening_takes_the_pixel_and_a_region_sets_the_class_from_its_pixels(tmp_path):
    frames = record_frames(tmp_path / "rec.mcap", 2)
    with background_server(f"file://{tmp_path / 'rec.mcap'}") as running:

        async def scenario():
            async with await FrameClient.connect(running.url) as client:
                hsv = yuv_to_hsv(yuyv_to_yuv444(await _freeze(client, frames)))
                # a pixel no ball colour holds: the field near the bottom
                x, y = 320, 470
                assert "orange" not in (await client.request("pixel", x=x, y=y))["classes"]
                reply = await client.request("widen", name="orange", x=x, y=y)
                assert reply["ok"], reply
                assert "orange" in (await client.request("pixel", x=x, y=y))["classes"]
                region = await client.request("region", name="yellow", rect=[200, 400, 440, 479])
                assert region["ok"], region
                colour = running.server.calibration.config.colour("yellow")
                held = colour.contains(hsv[400:479, 200:440]).mean()
                assert held > 0.9
                tiny = await client.request("region", name="yellow", rect=[5, 5, 5, 9])
                assert not tiny["ok"] and "2x2" in tiny["error"]

        run(scenario)


def test_save_writes_a_config_vision_run_loads_and_keeps_the_previous_file(tmp_path, capsys):
    from vision.cli import main

    path = tmp_path / "field.toml"
    path.write_text(to_toml(default_config()))
    previous = path.read_bytes()
    with background_server(config=load_config(path), config_path=path) as running:

        async def scenario():
            async with await FrameClient.connect(running.url) as client:
                assert client.hello["can_save"]
                await client.request("set_class", name="orange", hue=[5, 30])
                saved = await client.request("save")
                assert saved["ok"], saved
                assert saved["backup"] == str(path) + ".bak"

        run(scenario)
    assert Path(str(path) + ".bak").read_bytes() == previous
    assert load_config(path).colour("orange").hue == (5, 30)
    capsys.readouterr()
    assert main(["run", "--config", str(path), "--frames", "2"]) == 0
    assert "2 frames from sim://spl" in capsys.readouterr().out


def test_a_server_without_a_config_file_refuses_to_save_and_says_how():
    with background_server() as running:

        async def scenario():
            async with await FrameClient.connect(running.url) as client:
                assert not client.hello["can_save"]
                reply = await client.request("save")
                assert not reply["ok"] and "--config FILE" in reply["error"]

        run(scenario)


def test_the_auto_proposals_find_the_field_the_lines_and_a_clicked_ball():
    truth_uri = "sim://spl?scenario=lighting-step&seed=3"
    with hal.open_camera(truth_uri) as camera:
        truth = camera.capture().truth
    bx, by = (round(c) for c in truth.ball_center_px)
    with background_server(truth_uri) as running:

        async def scenario():
            async with await FrameClient.connect(running.url) as client:
                await client.request("freeze", on=True)
                await client.next_frame()
                field = await client.request("auto", what="field")
                assert field["ok"] and field["class"]["name"] == "green", field
                white = await client.request("auto", what="white")
                assert white["ok"] and white["class"]["name"] == "white", white
                ball = await client.request("auto", what="ball", x=bx, y=by)
                assert ball["ok"] and ball["class"]["name"] == "orange", ball
                assert "orange" in (await client.request("pixel", x=bx, y=by))["classes"]

        run(scenario)


def test_a_recording_started_from_the_viewer_replays_with_file(tmp_path):
    with background_server(record_dir=tmp_path / "recordings") as running:

        async def scenario():
            async with await FrameClient.connect(running.url) as client:
                started = await client.request("record", on=True)
                assert started["ok"], started
                again = await client.request("record", on=True)
                assert not again["ok"] and "already recording" in again["error"]
                seen = 0
                while seen < 2:
                    frame = await client.next_frame()
                    status = frame.record["recording"]
                    seen = 0 if status is None else status["frames"]
                assert status["bytes"] > 0 and status["file"].endswith(".mcap")
                return await client.request("record", on=False)

        stopped = run(scenario)
    assert stopped["ok"] and stopped["recording"]["frames"] >= 2
    path = stopped["recording"]["path"]
    with hal.open_camera(f"file://{path}") as camera:
        assert camera.capture().yuyv.shape == (480, 1280)


def test_a_recording_that_fills_the_disk_says_so_and_stops_nothing(tmp_path, monkeypatch):
    from hal.recording import Recorder

    written = []

    def write(self, frame):
        if len(written) >= 2:
            raise OSError(28, "No space left on device")
        written.append(frame)

    monkeypatch.setattr(Recorder, "write", write)
    with background_server(record_dir=tmp_path) as running:

        async def scenario():
            async with await FrameClient.connect(running.url) as client:
                await client.request("subscribe", streams=["index"])
                assert (await client.request("record", on=True))["ok"]
                while True:
                    status = (await client.next_frame()).record["recording"]
                    if status and status["error"]:
                        break
                assert "No space left" in status["error"] and status["frames"] == 2
                await _still_served(running, client, frames=12)  # past the writer's queue
                return await client.request("record", on=False)

        stopped = run(scenario)
    assert stopped["ok"] and stopped["recording"]["frames"] == 2


def test_the_viewer_shows_the_calibration_daemon_on_the_same_camera(tmp_path):
    import threading

    from camera_ctl.continuous import ContinuousCalibration
    from camera_ctl.service import serve
    from camera_ctl.tuning import load_tuning

    uri = "sim://spl?seed=3"
    sock = tmp_path / "camctl.sock"
    stop = threading.Event()
    with hal.open_camera(uri) as camera:
        daemon = threading.Thread(
            target=serve,
            args=(
                camera,
                ContinuousCalibration(camera.control_info(), default_config(), load_tuning()),
                sock,
            ),
            kwargs={"stop": stop},
            daemon=True,
        )
        daemon.start()
        try:
            with background_server(uri, camctl_socket=sock) as running:

                async def scenario():
                    async with await FrameClient.connect(running.url) as client:
                        deadline = time.monotonic() + 20
                        while time.monotonic() < deadline:
                            state = (await client.next_frame()).record["camctl"]
                            if state is not None:
                                return state
                        raise AssertionError("the daemon's state never came")

                state = run(scenario)
                # The same state goes to Foxglove's /vision/state (vision serve --foxglove),
                # encoded as JSON there: plain data, not the link that asks the daemon.
                shown = running.call(lambda: running.server.camctl)
                assert json.loads(json.dumps(shown))["camera"] == uri
        finally:
            stop.set()
            daemon.join(10)
    assert state["same_camera"] and state["camera"] == uri
    assert state["state"] in ("searching", "converged", "failed")


# --- security --------------------------------------------------------------------------------


def _get(url: str, headers: dict[str, str] | None = None) -> tuple[int, dict[str, str]]:
    request = urllib.request.Request(url, headers=headers or {})
    try:
        with urllib.request.urlopen(request, timeout=10) as response:
            return response.status, dict(response.headers)
    except urllib.error.HTTPError as exc:
        return exc.code, dict(exc.headers)


def test_with_a_token_every_page_stream_and_action_needs_it():
    with background_server(require_token=True) as running:
        token = running.server.token
        url = running.url
        assert _get(f"{url}/")[0] == 403
        assert _get(f"{url}/calib?token=wrong")[0] == 403
        assert _get(f"{url}/static/calib.js")[0] == 403
        assert _get(f"{url}/status")[0] == 403
        status, headers = _get(f"{url}/calib?token={token}")
        assert status == 200 and "HttpOnly" in headers["Set-Cookie"]
        assert (
            _get(f"{url}/static/calib.js", {"Cookie": f"humanoid_vision_token={token}"})[0] == 200
        )

        async def scenario():
            with pytest.raises(VisionError, match="403"):
                await FrameClient.connect(url)
            with pytest.raises(VisionError, match="403"):
                await FrameClient.connect(url, token="wrong")
            async with await FrameClient.connect(url, token=token) as client:
                assert (await client.request("subscribe", streams=["index"]))["ok"]

        run(scenario)


def test_a_websocket_from_another_origin_and_a_foreign_host_name_are_refused():
    with background_server() as running:
        url = running.url
        assert _get(f"{url}/", {"Host": "attacker.example:5000"})[0] == 403
        assert _get(f"{url}/", {"Host": f"localhost:{running.server.port}"})[0] == 200

        async def scenario():
            with pytest.raises(VisionError, match="403"):
                await FrameClient.connect(url, origin="http://attacker.example")
            async with await FrameClient.connect(url, origin=url) as client:
                assert client.hello["protocol"] == 1

        run(scenario)


# --- faults -------------------------------------------------------------------------------


def _handshake(port: int) -> socket.socket:
    """A raw WebSocket connection that has subscribed to every stream, for clients that then
    misbehave."""
    return raw_connection(f"http://127.0.0.1:{port}")


def _closed(raw: socket.socket, timeout: float = 10.0) -> bool:
    """Whether the server closed the connection (a close frame or the end of the stream)."""
    raw.settimeout(timeout)
    deadline = time.monotonic() + timeout
    with raw:
        while time.monotonic() < deadline:
            try:
                chunk = raw.recv(65536)
            except (ConnectionResetError, BrokenPipeError):
                return True
            except TimeoutError:
                return False
            if not chunk:
                return True
    return False


async def _still_served(running, client: FrameClient, frames: int = 5) -> None:
    """The loop goes on making frames and ``client`` keeps getting new ones."""
    wanted = running.server.vision.frames + frames
    # Frames already on their way, or queued at the client, are older than wanted.
    sequence = 0
    while sequence < wanted:
        sequence = (await client.next_frame({"index"})).sequence


def test_clients_that_stall_send_garbage_or_huge_messages_or_vanish_hurt_no_one_else():
    with background_server() as running:
        port = running.server.port

        async def scenario():
            async with await FrameClient.connect(running.url) as good:
                await good.request("subscribe", streams=["index", "raw"])
                stalled = _handshake(port)  # never reads a byte again
                # garbage text, a binary message, and a 100 MB message: each closes its own
                # connection, which the server logs.
                garbage = _handshake(port)
                send_text_frame(garbage, "this is not JSON")
                binary = _handshake(port)
                binary.sendall(client_frame_header(0x2, 3) + b"abc")
                huge = _handshake(port)
                size = 100 * 1024 * 1024
                with pytest.raises(OSError):  # the server hangs up long before 100 MB
                    huge.sendall(client_frame_header(0x1, size))
                    chunk = b" " * (1 << 20)
                    for _ in range(size // len(chunk)):
                        huge.sendall(chunk)
                    huge.settimeout(5)
                    if not huge.recv(1):
                        raise ConnectionResetError("closed")
                # mid-frame: a client that goes away while its frames are being sent
                vanishing = _handshake(port)
                vanishing.recv(1000)
                vanishing.close()
                closed = await asyncio.gather(
                    asyncio.to_thread(_closed, garbage), asyncio.to_thread(_closed, binary)
                )
                assert closed == [True, True]
                await _still_served(running, good, frames=10)
                assert len(running.server.clients) == 2  # the good one and the stalled one
                stalled.close()

        run(scenario)


def test_an_oversized_request_closes_only_that_connection():
    with background_server() as running:

        async def scenario():
            async with await FrameClient.connect(running.url) as good:
                await good.request("subscribe", streams=["index"])
                async with await FrameClient.connect(running.url) as greedy:
                    await greedy.ws.send_str("x" * (MAX_CLIENT_MESSAGE + 1))
                    await asyncio.wait_for(greedy.closed.wait(), 10)
                    assert greedy.ws.close_code == 1009
                await _still_served(running, good)

        run(scenario)


# --- the command ---------------------------------------------------------------------------


def test_vision_serve_refuses_what_it_could_never_save_and_a_taken_port(tmp_path, capsys):
    from vision.cli import main

    assert main(["serve", "--config", str(tmp_path / "field.yaml"), "--no-camctl"]) == 1
    assert "unknown config suffix" in capsys.readouterr().err
    assert main(["serve", "--config", str(tmp_path / "no" / "field.toml"), "--no-camctl"]) == 1
    assert "is not a directory" in capsys.readouterr().err
    for option, value, why in [
        ("--port", "70000", "a port 0..65535"),
        ("--max-fps", "-3", "frames a second >= 0"),
    ]:
        with pytest.raises(SystemExit) as stopped:
            main(["serve", option, value])
        assert stopped.value.code == 2 and why in capsys.readouterr().err
    taken = socket.socket()
    taken.bind(("127.0.0.1", 0))
    taken.listen()
    port = taken.getsockname()[1]
    with taken:
        assert main(["serve", "--port", str(port), "--no-camctl"]) == 1
    err = capsys.readouterr().err
    assert f"cannot listen on 127.0.0.1:{port}" in err and "--port" in err


def test_the_protocol_header_is_the_documented_28_bytes():
    assert HEADER.size == 28
    text = Path(__file__).parents[2].joinpath("docs", "frame_server.md").read_text()
    assert "28-byte" in text and "HVWS" in text


def test_vision_serve_prints_where_publishes_to_the_team_and_stops_cleanly(tmp_path):
    """The command as a user runs it: it says where the pages are, serves them, publishes
    what it sees to the robot's database (--rtdb) and ends with status 0 on SIGTERM."""
    import re
    import signal
    import subprocess
    import sys

    from rtdb import RtDB, load_schema, team_schema_path

    env = {**os.environ, "HUMANOID_RTDB_DIR": str(tmp_path)}
    with RtDB.open(load_schema(team_schema_path()), 2, directory=tmp_path) as mate:
        server = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "vision.cli",
                "serve",
                "--port",
                "0",
                "--no-camctl",
                "--camera",
                "sim://spl?scenario=static-ball&seed=1",
                "--rtdb",
                "1",
                "--config",
                str(tmp_path / "field.toml"),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
        try:
            assert server.stdout is not None
            lines = [server.stdout.readline() for _ in range(3)]
            url = re.search(r"viewer on (http://\S+)/", lines[0]).group(1)
            assert lines[1].strip().endswith(f"{url}/calib")
            assert "Ctrl-C stops" in lines[2]

            async def one_frame():
                async with await FrameClient.connect(url) as client:
                    return await client.next_frame()

            frame = run(one_frame)
            deadline = time.monotonic() + 10
            while mate.get(1, "ball") is None and time.monotonic() < deadline:
                time.sleep(0.1)
            ball = mate.get(1, "ball")
            assert ball is not None and ball.value[0] and frame.record["detections"]["ball"]
        finally:
            server.send_signal(signal.SIGTERM)
            _, err = server.communicate(timeout=20)
    assert server.returncode == 0, err
    assert "does not exist yet" in err  # --config FILE that saving will create


def test_calibrating_from_a_wrong_start_with_three_proposals_finds_the_ball(tmp_path):
    """What a user does on a new field, through the protocol: a config whose field, white
    and ball classes are nowhere near their colours; on one frozen frame of the harder nao-v3
    sensor, auto field, auto white and auto ball (a click on it); save. The saved file then
    finds the ball and the goals in another scenario, with no false ball, where the wrong start
    found none."""
    from vision.evaluation.evaluate import evaluate
    from vision.pipeline import Pipeline

    wrong = blind_start(("orange", "green", "white"))
    path = tmp_path / "field.toml"
    uri = "sim://spl?scenario=lighting-step&seed=3&sensor=nao-v3"
    with hal.open_camera(uri) as camera:
        camera.apply(default_config().camera)
        for _ in range(3):
            truth = camera.capture().truth
    x, y = (round(c) for c in truth.ball_center_px)
    asked = [{"type": "auto", "what": "field"}, {"type": "auto", "what": "white"}]
    asked.append({"type": "auto", "what": "ball", "x": x, "y": y})
    for request, reply in zip(
        asked, calibrate_on_a_frozen_frame(uri, wrong, path, asked), strict=True
    ):
        assert reply["ok"], request
    elsewhere = "sim://spl?scenario=walk-to-ball&seed=1&sensor=nao-v3"
    before = evaluate(Pipeline(wrong), elsewhere, 10).figures()
    after = evaluate(Pipeline(load_config(path)), elsewhere, 40).figures()
    assert before["ball_detection_rate"] == 0.0
    assert after["ball_detection_rate"] >= 0.9
    assert after["ball_false_positives_per_frame"] == 0.0
    # the goals' own classes were right all along; they need the field at the posts' feet
    assert after["goal_detection_rate"] >= 0.9 and after["goal_false_frames"] == 0
