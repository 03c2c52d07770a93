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
from vision.config import ConfigError, from_binary, parse_toml, to_binary, to_toml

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
        config = parse_toml(text, "fuzz.toml")
    except ConfigError as exc:
        _one_line(exc)
        return
    again = parse_toml(to_toml(config), "again.toml")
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
