"""Recordings of camera frames as MCAP, the robotics log format Foxglove opens and ROS 2 tools
convert (``ros2 bag`` reads MCAP natively).

Layout (profile ``ros2``, every message CDR-encoded with a ``ros2msg`` schema, written with
``mcap-ros2-support``):

=============================  =====================================  ============================
topic                          schema                                 when
=============================  =====================================  ============================
``/camera/description``        ``humanoid_vision/msg/CameraDescription``  once, first
``/camera/<name>/settings``    ``humanoid_vision/msg/CameraSettings``     before each frame
``/camera/<name>/image``       ``sensor_msgs/msg/Image``                  each frame
=============================  =====================================  ============================

``<name>`` is the camera that took the frame (``lower``, ``upper``, ``webcam``). Images are the
raw bytes as captured, encoding ``yuv422_yuy2`` (V4L2's YUYV; Foxglove shows it as is), with
``header.frame_id`` the camera and ``header.stamp`` the capture time on the monotonic clock;
each message's MCAP ``log_time`` is the same time and its ``sequence`` the frame's sequence
number. The settings message lists the controls in effect (``controls`` names from
``hal.CONTROL_NAMES``, ``values`` their integers, switches 0 / 1).

Crash safety: every message is its own zstd-compressed chunk, flushed to the operating system
as it is written and synced to disk at least once a second, so a recording cut off by a crash
or power loss keeps every frame written before the last sync. ``RecordingReader`` reads such a
file up to its last complete record and says how many bytes at the end it skipped.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer

from hal.camera import CameraInfo
from hal.errors import RecordingError
from hal.frame import Frame
from hal.settings import BOOLEAN_CONTROLS, CameraSettings

_TIME = """
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""

IMAGE_SCHEMA = (
    "sensor_msgs/msg/Image",
    """std_msgs/Header header
uint32 height
uint32 width
string encoding
uint8 is_bigendian
uint32 step
uint8[] data
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id"""
    + _TIME,
)

SETTINGS_SCHEMA = (
    "humanoid_vision/msg/CameraSettings",
    """builtin_interfaces/Time stamp
uint32 sequence
string camera
string[] controls
int32[] values"""
    + _TIME,
)

DESCRIPTION_SCHEMA = (
    "humanoid_vision/msg/CameraDescription",
    """string uri
string driver
uint32 width
uint32 height
float64 fps
string[] cameras""",
)

DESCRIPTION_TOPIC = "/camera/description"
YUYV_ENCODING = "yuv422_yuy2"


def image_topic(camera: str) -> str:
    return f"/camera/{camera}/image"


def settings_topic(camera: str) -> str:
    return f"/camera/{camera}/settings"


def _stamp(ns: int) -> dict[str, int]:
    sec, nanosec = divmod(ns, 1_000_000_000)
    return {"sec": sec, "nanosec": nanosec}


class Recorder:
    """Write frames to a new MCAP file (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The file; an existing file is never overwritten.
    info : CameraInfo
        The camera's description, written first.
    sync_interval_s : float
        Longest time between syncs to disk.

    Raises
    ------
    RecordingError
        The file exists or cannot be created.
    """

    def __init__(self, path: str | Path, info: CameraInfo, *, sync_interval_s: float = 1.0):
        self.path = Path(path)
        try:
            self._file = open(self.path, "xb")
        except FileExistsError:
            raise RecordingError(
                f"{self.path} exists; a recording is never overwritten: choose another name"
            ) from None
        except OSError as exc:
            raise RecordingError(f"cannot create {self.path}: {exc.strerror}") from None
        # chunk_size=1 closes a chunk after every message: each frame reaches the file whole.
        self._writer = Writer(self._file, chunk_size=1)
        self._schemas = {
            name: self._writer.register_msgdef(name, text)
            for name, text in (IMAGE_SCHEMA, SETTINGS_SCHEMA, DESCRIPTION_SCHEMA)
        }
        self._sync_interval_s = sync_interval_s
        self._last_sync = time.monotonic()
        self.frames = 0
        now = time.monotonic_ns()
        self._writer.write_message(
            DESCRIPTION_TOPIC,
            self._schemas[DESCRIPTION_SCHEMA[0]],
            {
                "uri": info.uri,
                "driver": info.driver,
                "width": info.width,
                "height": info.height,
                "fps": float(info.fps),
                "cameras": list(info.cameras),
            },
            log_time=now,
            publish_time=now,
        )
        self._flush()

    def write(self, frame: Frame) -> None:
        """Append one frame and the settings it was taken with."""
        settings = frame.settings.as_dict()
        stamp = _stamp(frame.timestamp_ns)
        t, seq = frame.timestamp_ns, frame.sequence
        self._writer.write_message(
            settings_topic(frame.camera),
            self._schemas[SETTINGS_SCHEMA[0]],
            {
                "stamp": stamp,
                "sequence": seq,
                "camera": frame.camera,
                "controls": list(settings),
                "values": [int(v) for v in settings.values()],
            },
            log_time=t,
            publish_time=t,
            sequence=seq,
        )
        self._writer.write_message(
            image_topic(frame.camera),
            self._schemas[IMAGE_SCHEMA[0]],
            {
                "header": {"stamp": stamp, "frame_id": frame.camera},
                "height": frame.height,
                "width": frame.width,
                "encoding": YUYV_ENCODING,
                "is_bigendian": 0,
                "step": 2 * frame.width,
                "data": np.ascontiguousarray(frame.yuyv).tobytes(),
            },
            log_time=t,
            publish_time=t,
            sequence=seq,
        )
        self.frames += 1
        self._flush()

    def close(self) -> None:
        """Write the summary and footer, sync and close (idempotent)."""
        if self._file.closed:
            return
        try:
            self._writer.finish()
            self._file.flush()
            os.fsync(self._file.fileno())
        finally:
            self._file.close()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _flush(self) -> None:
        self._file.flush()
        now = time.monotonic()
        if now - self._last_sync >= self._sync_interval_s:
            os.fsync(self._file.fileno())
            self._last_sync = now


class RecordingReader:
    """Read a recording's frames, tolerating a cut-off end (see the module docstring).

    After a full pass (``scan`` or iterating ``frames`` to the end): ``description`` (the
    camera's), ``cameras`` (those with frames or settings), ``frame_counts`` per camera,
    ``complete`` (the file ended with its footer) and ``skipped_bytes`` (the unreadable end).

    Raises
    ------
    RecordingError
        The file cannot be read or is not MCAP.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.description: dict[str, Any] = {}
        self.cameras: list[str] = []
        self.frame_counts: dict[str, int] = {}
        self.complete, self.skipped_bytes = False, 0
        try:
            with open(self.path, "rb") as f:
                magic = f.read(8)
        except OSError as exc:
            raise RecordingError(f"cannot read recording {self.path}: {exc.strerror}") from None
        if magic != b"\x89MCAP0\r\n":
            raise RecordingError(f"{self.path} is not an MCAP recording (bad magic bytes)")
        self._decoders = DecoderFactory()

    def scan(self) -> RecordingReader:
        """Read the whole file once: description, cameras, frame counts, completeness."""
        for _ in self.frames(None):
            pass
        return self

    def frames(self, camera: str | None) -> Iterator[Frame]:
        """The frames of ``camera`` (all cameras if None), in recorded order."""
        schemas: dict[int, Any] = {}
        channels: dict[int, Any] = {}
        decoders: dict[int, Any] = {}
        pending: dict[tuple[str, int], CameraSettings] = {}
        counts: dict[str, int] = {}
        for record in self._records():
            kind = type(record).__name__
            if kind == "Schema":
                schemas[record.id] = record
            elif kind == "Channel":
                channels[record.id] = record
                decoders[record.id] = self._decoders.decoder_for(
                    record.message_encoding, schemas.get(record.schema_id)
                )
            elif kind == "Message" and record.channel_id in channels:
                topic = channels[record.channel_id].topic
                decode = decoders[record.channel_id]
                if topic == DESCRIPTION_TOPIC:
                    d = decode(record.data)
                    self.description = {
                        "uri": d.uri,
                        "driver": d.driver,
                        "width": d.width,
                        "height": d.height,
                        "fps": d.fps,
                        "cameras": list(d.cameras),
                    }
                    continue
                name = topic.split("/")[2] if topic.count("/") == 3 else None
                if name is None:
                    continue
                if name not in self.cameras:
                    self.cameras.append(name)
                if camera is not None and name != camera:
                    continue
                if topic.endswith("/settings"):
                    m = decode(record.data)
                    pending[(name, m.sequence)] = _settings(m.controls, m.values)
                elif topic.endswith("/image"):
                    counts[name] = counts.get(name, 0) + 1
                    m = decode(record.data)
                    settings = pending.pop((name, record.sequence), CameraSettings())
                    yield _frame(m, record, settings)
        if camera is None:  # a pass over one camera counts only that camera's frames
            self.frame_counts = counts

    def _records(self) -> Iterator[Any]:
        size = self.path.stat().st_size
        with open(self.path, "rb") as f:
            records = StreamReader(f, skip_magic=False).records
            good = 0
            while True:
                try:
                    record = next(records)
                except StopIteration:
                    break
                except Exception:  # a cut-off or garbled tail: end of the readable part
                    break
                good = f.tell()
                if type(record).__name__ == "Footer":
                    self.complete = True
                yield record
            self.skipped_bytes = 0 if self.complete else max(0, size - good)


def _settings(controls: list[str], values: list[int]) -> CameraSettings:
    return CameraSettings(
        **{
            name: bool(value) if name in BOOLEAN_CONTROLS else int(value)
            for name, value in zip(controls, values, strict=True)
        }
    )


def _frame(image: Any, record: Any, settings: CameraSettings) -> Frame:
    if image.encoding != YUYV_ENCODING:
        raise RecordingError(f"image encoding {image.encoding!r}; only {YUYV_ENCODING} is read")
    data = np.frombuffer(image.data, np.uint8)
    yuyv = data.reshape(image.height, image.step)[:, : 2 * image.width]
    stamp = image.header.stamp.sec * 1_000_000_000 + image.header.stamp.nanosec
    return Frame(
        yuyv,
        image.width,
        image.height,
        stamp,
        record.sequence,
        image.header.frame_id,
        settings,
    )
