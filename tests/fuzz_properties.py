"""Properties every input from outside must keep, with the inputs to try them on.

Shared by the suite (``tests/test_fuzz_inputs.py``, bounded) and ``benchmarks/fuzz.py`` (as
long as one likes). The rule: an input ends in the project's own error type with a one-line
message, never another exception; what is accepted round-trips.
"""

from __future__ import annotations

import functools
import tempfile

import hypothesis.strategies as st

import hal
from vision.config import ConfigError, from_binary, from_toml, to_binary, to_toml

# --- strategies ----------------------------------------------------------------------------------

_KEYS = [
    "format",
    "version",
    "camera",
    "colours",
    "white_reference",
    "ignore",
    "bit",
    "hue",
    "saturation",
    "value",
    "exposure",
    "gain",
    "auto_exposure",
    "x",
    "y",
    "width",
    "height",
]
_SCALARS = (
    st.integers(-(2**40), 2**40)
    | st.booleans()
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=12)
    | st.sampled_from(["humanoid-vision-config", "ball", "white", "green"])
)


def _toml_value(depth: int = 0):
    if depth >= 2:
        return _SCALARS
    return _SCALARS | st.lists(_toml_value(depth + 1), max_size=3)


def _scalar_text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return {float("inf"): "inf", float("-inf"): "-inf"}.get(
            value, "nan" if value != value else repr(value)
        )
    if isinstance(value, int):
        return str(value)
    if isinstance(value, list):
        return "[" + ", ".join(_scalar_text(v) for v in value) + "]"
    return '"' + value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


@st.composite
def config_texts(draw):
    """Mostly-valid TOML near the config's shape, with random breakage, or raw text."""
    from vision.config import default_config_text

    kind = draw(st.integers(0, 3))
    if kind == 0:
        return draw(st.text(max_size=200))
    base = default_config_text()
    if kind == 1:  # the real config with a slice cut out or text spliced in
        i = draw(st.integers(0, len(base)))
        j = draw(st.integers(i, min(len(base), i + 40)))
        return base[:i] + draw(st.text(max_size=20)) + base[j:]
    lines = ['format = "humanoid-vision-config"', "version = 1"]
    for _ in range(draw(st.integers(0, 6))):
        table = draw(
            st.sampled_from(
                [
                    "camera",
                    "colours.ball",
                    'colours."x\\ny"',
                    "white_reference",
                    "[ignore]",
                    "colours",
                    "colours.Ball",
                    "camera.sub",
                ]
            )
        )
        lines.append(f"[{table}]")
        for _ in range(draw(st.integers(0, 4))):
            key = draw(st.sampled_from(_KEYS))
            lines.append(f"{key} = {_scalar_text(draw(_toml_value()))}")
    return "\n".join(lines) + "\n"


@st.composite
def binary_config_bytes(draw):
    """The binary encoding of a real config with bytes flipped, cut, or appended."""
    from vision.config import default_config

    blob = bytearray(to_binary(default_config()))
    for _ in range(draw(st.integers(0, 4))):
        i = draw(st.integers(0, len(blob) - 1))
        blob[i] = draw(st.integers(0, 255))
    cut = draw(st.integers(0, len(blob)))
    tail = draw(st.binary(max_size=8))
    if draw(st.booleans()):  # re-seal the checksum, so the payload decoder is reached
        import zlib

        body = bytes(blob[:-4])
        blob = bytearray(body + zlib.crc32(body).to_bytes(4, "little"))
        return bytes(blob)
    return bytes(blob[:cut]) + tail


@st.composite
def uris(draw):
    """Camera URIs: known schemes with random hosts, paths and parameters."""
    scheme = draw(st.sampled_from(["sim", "nao", "uvc", "file", "SIM", "x", ""]))
    host = draw(
        st.sampled_from(["spl", "maze", "", "[spl", "spl＃", "spl:1", "spl:99999999"])
        | st.text(max_size=6)
    )
    if scheme.lower() == "file":
        host = ""
        path = draw(st.sampled_from([f"{_tmp()}/none.mcap", f"{_tmp()}", f"{_tmp()}/../"]))
    else:
        path = draw(st.sampled_from(["", "/", "/dev/null", "/dev/video9"]) | st.text(max_size=5))
    keys = [
        "scenario",
        "seed",
        "light",
        "temperature",
        "flicker",
        "mains",
        "delay",
        "camera",
        "hold",
        "realtime",
        "view",
        "emulate",
        "layout",
        "width",
        "height",
        "fps",
        "buffers",
        "zero_copy",
        "opencv",
        "rate",
        "loop",
        "x",
    ]
    values = st.sampled_from(
        [
            "-1",
            "0",
            "1",
            "2",
            "nan",
            "inf",
            "1e309",
            "dim",
            "static-ball",
            "upper",
            "v4",
            "",
            "%00",
            "１",
            "99999999999999999999",
        ]
    )
    params = draw(
        st.lists(st.tuples(st.sampled_from(keys), values | st.text(max_size=4)), max_size=4)
    )
    query = "&".join(f"{k}={v}" for k, v in params)
    if scheme.lower() in ("nao", "uvc") and draw(st.booleans()):
        query = "emulate=1" + ("&" + query if query else "")
    return f"{scheme}://{host}{path}" + (f"?{query}" if query else "")


@functools.cache
def _tmp() -> str:
    return tempfile.mkdtemp(prefix="fuzz-uri-")


control_names = st.sampled_from(list(hal.CONTROL_NAMES)) | st.text(max_size=8) | st.integers()
control_values = (
    st.none()
    | st.booleans()
    | st.integers(-(2**70), 2**70)
    | st.floats()
    | st.text(max_size=4)
    | st.lists(st.integers(), max_size=2)
)


def control_updates():
    return st.dictionaries(control_names, control_values, max_size=4)


# --- properties ----------------------------------------------------------------------------------


def _one_line(exc: BaseException) -> None:
    text = str(exc)
    assert text and "\n" not in text, f"not one line: {text!r}"


def check_config_text(text: str) -> None:
    try:
        config = from_toml(text, "fuzz.toml")
    except ConfigError as exc:
        _one_line(exc)
        return
    again = from_toml(to_toml(config), "again.toml")
    assert again == config
    assert from_binary(to_binary(config), "again.bin") == config


def check_binary_config(blob: bytes) -> None:
    try:
        config = from_binary(blob, "fuzz.bin")
    except ConfigError as exc:
        _one_line(exc)
        return
    assert from_binary(to_binary(config), "again.bin") == config


def check_uri(text: str) -> None:
    try:
        camera = hal.open_camera(text)
    except hal.HalError as exc:
        _one_line(exc)
        return
    camera.close()


@functools.cache
def _camera():
    return hal.open_camera("sim://spl")


def check_control_values(update) -> None:
    camera = _camera()
    try:
        camera.apply(update)
    except hal.HalError as exc:
        _one_line(exc)


# --- the servo emulator, recordings, the daemon -------------------------------------------------


def check_servo_input(bus, garbage: bytes) -> None:
    """After any bytes, the running emulator answers a PING of servo 1."""
    import serial

    from hal.emulated.dynamixel import packet

    with serial.Serial(bus.port, 1_000_000, timeout=0.05) as s:
        s.write(garbage)
        for _ in range(4):
            s.write(packet(1, 1))
            if s.read(6) == packet(1, 0):
                return
            s.reset_input_buffer()
    raise AssertionError(f"no answer to a PING after {garbage.hex(' ')}")


def make_recording(directory, frames: int = 6):
    """A small recording and its frames by sequence."""
    from pathlib import Path

    from hal.recording import Recorder

    path = Path(directory) / "fuzz.mcap"
    if path.exists():
        path.unlink()
    originals = {}
    with hal.open_camera("sim://spl?scenario=walk-to-ball&seed=2") as camera:
        with Recorder(path, camera.info) as recorder:
            for _ in range(frames):
                frame = camera.capture()
                originals[frame.sequence] = frame
                recorder.write(frame)
    return path.read_bytes(), originals


def check_damaged_recording(directory, data: bytes, originals, flips) -> None:
    """Flipped bytes: no wrong frame ever comes back, at most one frame lost per flip."""
    from pathlib import Path

    import numpy as np

    from hal.recording import RecordingReader

    damaged = bytearray(data)
    for where, mask in flips:
        damaged[min(int(where * len(data)), len(data) - 1)] ^= mask
    path = Path(directory) / "flipped.mcap"
    path.write_bytes(damaged)
    try:
        frames = list(RecordingReader(path).frames(None))
    except hal.RecordingError as exc:
        _one_line(exc)
        assert damaged[:8] != data[:8], "refused though the magic bytes are intact"
        return
    for frame in frames:
        assert np.array_equal(frame.yuyv, originals[frame.sequence].yuyv), "a wrong frame"
    assert len(frames) >= len(originals) - len(flips), "an intact frame was lost"


def recording_flips():
    return st.lists(st.tuples(st.floats(0, 1), st.integers(1, 255)), min_size=1, max_size=3)


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20),
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=8), children, max_size=4)
    ),
    max_leaves=12,
)
daemon_requests = (
    st.dictionaries(st.sampled_from(["command", "control", "value", "x"]), json_values, max_size=4)
    | json_values
)


# --- team comm, RtDB, the frame server -----------------------------------------------------------

TEAM_KEY = b"the team's shared key, 32 bytes!"


@functools.cache
def team_schema():
    from rtdb import parse_schema

    return parse_schema(
        {
            "rtdb": {"name": "fuzz", "agents": 4},
            "record": [
                {"id": 1, "name": "ball", "format": "<?ff", "period_ms": 100},
                {"id": 2, "name": "state", "format": "<BB", "period_ms": 500},
                {
                    "id": 3,
                    "name": "walls",
                    "dtype": [["x", "f4", 4], ["n", "u1"]],
                    "period_ms": 200,
                },
            ],
        }
    )


def _signed(body: bytes) -> bytes:
    """``body`` with the tag a team-mate holding the key would put on it: what the fuzzing
    below needs to get past authentication to the parsing behind it."""
    import hashlib
    import hmac

    from rtdb.wire import TAG_BYTES

    return body + hmac.new(TEAM_KEY, body, hashlib.sha256).digest()[:TAG_BYTES]


@st.composite
def team_datagrams(draw):
    """Datagrams a receiver on team 7 may get: noise; authentic frames (the key is right)
    whose header and body are anything; and a real frame of agent 2 with bytes changed,
    inserted or cut, signed again."""
    import struct

    from rtdb.wire import MAGIC

    kind = draw(st.sampled_from(["noise", "authentic", "changed"]))
    if kind == "noise":
        return ("noise", draw(st.binary(max_size=1500)))
    if kind == "authentic":
        header = struct.pack(
            "<4sBBBBQI",
            draw(st.sampled_from([MAGIC, b"HVT1", b"\0\0\0\0"])),
            draw(st.sampled_from([7, 8])),
            draw(st.integers(0, 255)),
            draw(st.integers(0, 255)),
            draw(st.integers(0, 255)),
            draw(st.integers(0, 2**64 - 1)),
            draw(st.integers(0, 2**32 - 1)),
        )
        return ("authentic", _signed(header + draw(st.binary(max_size=200))))
    edits = draw(
        st.lists(
            st.tuples(
                st.sampled_from(["set", "insert", "cut"]),
                st.floats(0, 1),
                st.binary(min_size=1, max_size=4),
            ),
            min_size=1,
            max_size=3,
        )
    )
    return ("changed", edits)


def _team() -> tuple:
    """Agents 1 and 2 of team 7 that have heard each other, and a frame of 2 that 1 takes."""
    from rtdb.wire import FrameReader, FrameWriter

    schema = team_schema()
    pair = []
    for n in (1, 2):
        writer = FrameWriter(team=7, agent=n, key=TEAM_KEY)
        pair.append((writer, FrameReader(schema, 7, writer)))
    (w1, r1), (w2, r2) = pair
    for _ in range(2):
        r2.read(w1.encode([], r1.echoes()))
        r1.read(w2.encode([], r2.echoes()))
    ball, state = schema.records[0], schema.records[1]
    good = w2.encode(
        [(ball, ball.pack((True, 1.0, 2.0)), 5.0), (state, state.pack((1, 2)), 0.0)], r2.echoes()
    )
    return r1, good


def check_team_datagram(case) -> None:
    """A receiver never raises: each datagram is taken whole (every record the size its
    declaration says) or dropped and counted once."""
    from rtdb.wire import TAG_BYTES

    reader, good = _team()
    kind, value = case
    if kind == "changed":
        body = bytearray(good[:-TAG_BYTES])
        for edit, where, data in value:
            at = int(where * len(body))
            if edit == "set":
                body[at : at + len(data)] = data
            elif edit == "insert":
                body[at:at] = data
            else:
                del body[at : at + len(data)]
        datagram = _signed(bytes(body))
    else:
        datagram = value
    before = sum(reader.dropped.values())
    frame = reader.read(datagram)
    if frame is None:
        assert sum(reader.dropped.values()) == before + 1, "dropped without a reason counted"
        return
    sizes = {r.name: r.size for r in team_schema().records}
    for name, data, age_ms in frame.records:
        assert len(data) == sizes[name] and age_ms >= 0, (name, data, age_ms)


@st.composite
def rtdb_damage(draw):
    """What can happen to a database's block file: bytes changed (mostly in the header and the
    declaration, where the parsing is), the file cut short, or grown."""
    flips = draw(
        st.lists(
            st.tuples(st.integers(0, 4095), st.integers(1, 255)),
            max_size=6,
        )
    )
    cut = draw(st.none() | st.integers(0, 8192))
    grown = draw(st.binary(max_size=64))
    return flips, cut, grown


def check_damaged_block(directory, damage) -> None:
    """Opening a damaged block is an ``RtdbError`` in one line, or it opens and works."""
    from pathlib import Path

    from rtdb import RtDB, RtdbError

    good, name = good_block(directory)
    flips, cut, grown = damage
    block = bytearray(good)
    for at, mask in flips:
        block[at % len(block)] ^= mask
    if cut is not None:
        del block[cut:]
    block += grown
    path = Path(directory) / "block"
    path.mkdir(exist_ok=True)
    target = path / name
    target.write_bytes(bytes(block))
    try:
        with RtDB.open(team_schema(), 1, directory=path) as db:
            db.put("ball", (True, 1.0, 2.0))
            value = db.get(1, "ball")
            assert value is not None and tuple(value.value) == (True, 1.0, 2.0)
    except RtdbError as exc:
        _one_line(exc)
    finally:
        target.unlink(missing_ok=True)


@functools.cache
def good_block(directory) -> tuple[bytes, str]:
    """A healthy block file of ``team_schema()`` as one process leaves it, and its name."""
    from pathlib import Path

    from rtdb import RtDB

    where = Path(directory) / "good"
    where.mkdir(exist_ok=True)
    with RtDB.open(team_schema(), 1, directory=where) as db:
        return db.path.read_bytes(), db.path.name


rtdb_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**70), 2**70)
    | st.floats()
    | st.text(max_size=4)
    | st.binary(max_size=8),
    lambda children: st.lists(children, max_size=5) | st.tuples(children, children),
    max_leaves=10,
)


def check_rtdb_put(db, name: str, value) -> None:
    """Any value put is stored and read back as packed, or an ``RtdbError`` in one line
    that leaves what was there."""
    from rtdb import RtdbError

    before = db.get_raw(1, name)
    try:
        db.put(name, value)
    except RtdbError as exc:
        _one_line(exc)
        assert db.get_raw(1, name) == before, "a refused put changed the record"
        return
    assert db.get(1, name) is not None


#: Request kinds the frame server knows, with their fields, and a few it does not.
_SERVER_KINDS = {
    "subscribe": ["streams", "raw_format", "quality", "max_fps"],
    "freeze": ["on"],
    "pixel": ["x", "y"],
    "histograms": [],
    "set_class": ["name", "hue", "saturation", "value"],
    "widen": ["name", "x", "y"],
    "region": ["name", "rect"],
    "auto": ["what", "x", "y"],
    "save": [],
    "record": ["on"],
    "shutdown": [],
    "": ["id"],
}
_PAIR = st.lists(st.integers(-10, 370), min_size=2, max_size=2)
#: Each field of a request, mostly of its own type and range (so that most requests get past
#: the check to the work behind it), else any JSON.
_SERVER_FIELDS = {
    "id": st.integers(0, 2**53) | st.text(max_size=5),
    "streams": st.lists(st.sampled_from(["raw", "index", "painted", "frame", "x"]), max_size=4),
    "raw_format": st.sampled_from(["jpeg", "png", "gif"]),
    "quality": st.integers(-5, 120),
    "max_fps": st.integers(-1, 130) | st.floats(-1, 200),
    "on": st.booleans(),
    "x": st.integers(-10, 700),
    "y": st.integers(-10, 500),
    "name": st.sampled_from(["orange", "green", "white", "yellow", "sky_blue", "red", "nope"]),
    "hue": _PAIR,
    "saturation": _PAIR,
    "value": _PAIR,
    "rect": st.lists(st.integers(-10, 700), min_size=4, max_size=4),
    "what": st.sampled_from(["field", "white", "ball", "goal"]),
}


@st.composite
def server_messages(draw):
    """Text a WebSocket client may send the frame server: requests of every kind with fields
    of any JSON, any JSON, any text, nesting past the parser's limit, and sizes about 64 KiB."""
    import json

    kind = draw(st.sampled_from(["request"] * 6 + ["json", "text", "deep", "size"]))
    if kind == "request":
        kind = draw(st.sampled_from(sorted(_SERVER_KINDS)))
        # Mostly the fields of its kind, sometimes one missing or one of another kind's.
        names = [n for n in _SERVER_KINDS[kind] if draw(st.integers(0, 7))]
        names += draw(st.lists(st.sampled_from(sorted(_SERVER_FIELDS)), max_size=1))
        fields = {n: draw(_SERVER_FIELDS[n]) for n in names}
        if names and not draw(st.integers(0, 3)):  # a field of any JSON
            fields[draw(st.sampled_from(names))] = draw(json_values)
        return json.dumps({"type": kind, **fields})
    if kind == "json":
        return json.dumps(draw(json_values))
    if kind == "text":
        return draw(st.text(max_size=200))
    if kind == "deep":
        depth = draw(st.integers(900, 5000))
        return "[" * depth + "]" * depth
    size = draw(st.integers(65536 - 2, 65536 + 2))
    head = '{"type":"pixel","x":1,"y":1,"name":"'
    return head + "a" * max(0, size - len(head) - 2) + '"}'


#: The close codes ``docs/frame_server.md`` gives for a message that is not a request.
DOCUMENTED_CLOSE_CODES = {1003, 1008, 1009}


async def send_server_message(url: str, text: str) -> tuple[str, object]:
    """Send ``text`` on a new WebSocket; ``("reply", payload)`` or ``("closed", code)``."""
    import aiohttp

    from vision.serve.stream_protocol import MessageType, unpack

    async with (
        aiohttp.ClientSession() as session,
        session.ws_connect(url.replace("http://", "ws://") + "/ws", max_msg_size=0) as ws,
    ):
        await ws.send_str(text)
        while True:
            raw = await ws.receive(timeout=60)
            if raw.type is aiohttp.WSMsgType.BINARY:
                message = unpack(raw.data)
                if message.type is MessageType.REPLY:
                    return ("reply", message.payload)
            else:
                return ("closed", ws.close_code)


def check_server_message(running, text: str) -> None:
    """A message is answered (``ok`` says whether it was done, with a one-line ``error`` if
    not) or closes its connection with a documented code; the vision loop runs on."""
    import asyncio

    what, value = asyncio.run(send_server_message(running.url, text))
    if what == "reply":
        assert isinstance(value, dict) and isinstance(value.get("ok"), bool), value
        if not value["ok"]:
            assert "\n" not in value["error"], value
    else:
        assert value in DOCUMENTED_CLOSE_CODES, f"closed with {value}"
    assert running.server.vision.error is None, running.server.vision.error
