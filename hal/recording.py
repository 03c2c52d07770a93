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
``header.frame_id`` the camera and ``header.stamp`` the capture time on the monotonic clock (what
``hal.Frame.timestamp_ns`` is, so a replay keeps the recorded timing); each message's MCAP
``log_time`` is that time on the wall clock (UNIX nanoseconds, as Foxglove and ``ros2 bag``
expect) and its ``sequence`` the frame's sequence number. Every channel carries the
``offered_qos_profiles`` metadata ``ros2 bag play`` reads (reliable, volatile; the description
transient-local), and a ``humanoid_vision`` metadata record maps each channel id to its topic and
schema, so frames stay readable when the chunk that first defined their channel is damaged.
The settings message lists the controls in effect (``controls`` names from
``hal.CONTROL_NAMES``, ``values`` their integers, switches 0 / 1).

Crash safety: every message is its own zstd-compressed chunk, flushed to the operating system
as it is written and synced to disk at least once a second, so a recording cut off by a crash
or power loss keeps every frame written before the last sync. ``RecordingReader`` reads such a
file up to its last complete record and says how many bytes at the end it skipped.

Damage: ``RecordingReader`` checks every chunk's CRC (a frame with a flipped byte is never
returned) and, past a damaged or unreadable record, resynchronises on the next chunk, so it
loses only what was damaged; ``damaged_bytes`` counts what it skipped on the way.
``repair_recording`` writes the readable frames of a damaged or cut-off file to a new, complete
and indexed file (``vision recording repair``).
"""

from __future__ import annotations

import io
import json
import mmap
import os
import struct
import time
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile
from mcap.records import Chunk, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer

from hal import errors as hal_errors
from hal.camera import CameraInfo
from hal.errors import RecordingError
from hal.frame import Frame
from hal.settings import BOOLEAN_CONTROLS, CameraSettings

#: The ``builtin_interfaces/Time`` definition a ros2msg schema that stamps its messages ends with.
TIME_DEFINITION = """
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
    + TIME_DEFINITION,
)

SETTINGS_SCHEMA = (
    "humanoid_vision/msg/CameraSettings",
    """builtin_interfaces/Time stamp
uint32 sequence
string camera
string[] controls
int32[] values"""
    + TIME_DEFINITION,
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


MAGIC = b"\x89MCAP0\r\n"
CHANNEL_MAP = "humanoid_vision"  # name of the metadata record mapping channel ids to topics
_CHUNK, _FOOTER = 0x06, 0x02
#: A zstd chunk's compression field, at a fixed offset from its record's start.
_ZSTD_FIELD, _ZSTD_FIELD_OFFSET = b"\x04\x00\x00\x00zstd", 1 + 8 + 8 + 8 + 8 + 4
_QOS = """- history: 3
  depth: 0
  reliability: 1
  durability: {durability}
  deadline:
    sec: 2147483647
    nsec: 4294967295
  lifespan:
    sec: 2147483647
    nsec: 4294967295
  liveliness: 1
  liveliness_lease_duration:
    sec: 2147483647
    nsec: 4294967295
  avoid_ros_namespace_conventions: false
"""
SCHEMAS = {name: text for name, text in (IMAGE_SCHEMA, SETTINGS_SCHEMA, DESCRIPTION_SCHEMA)}


def image_topic(camera: str) -> str:
    return f"/camera/{camera}/image"


def settings_topic(camera: str) -> str:
    return f"/camera/{camera}/settings"


def camera_of(topic: str) -> str | None:
    """The camera whose own channel ``topic`` is (``/camera/<name>/...``), or None."""
    parts = topic.split("/")
    return parts[2] if len(parts) == 4 and parts[1] == "camera" else None


def ros_time(ns: int) -> dict[str, int]:
    """``builtin_interfaces/Time`` of a time in nanoseconds, for the CDR writer."""
    sec, nanosec = divmod(int(ns), 1_000_000_000)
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
    wall_offset_ns : int, optional
        Wall clock minus the frames' clock, for the log times (default: now; a repaired copy
        keeps its original's).
    topics : mapping of str to (str, str), optional
        More channels beside the camera's: topic to ``(schema name, ros2msg text)``, for what
        the robot believed when it took the frames (``write_message``). ``frames()`` passes
        over them; any ROS 2 MCAP reader decodes them.

    Raises
    ------
    RecordingError
        The file exists or cannot be created.
    """

    def __init__(
        self,
        path: str | Path,
        info: CameraInfo,
        *,
        sync_interval_s: float = 1.0,
        wall_offset_ns: int | None = None,
        topics: Mapping[str, tuple[str, str]] | None = None,
    ):
        self.path = Path(path)
        extra = dict(topics or {})
        for topic in extra:
            if topic == DESCRIPTION_TOPIC or topic.startswith("/camera/"):
                raise RecordingError(f"topic {topic} is the camera's own: choose another")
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
            for name, text in (IMAGE_SCHEMA, SETTINGS_SCHEMA, DESCRIPTION_SCHEMA, *extra.values())
        }
        self._topic_schemas = {topic: name for topic, (name, _) in extra.items()}
        self._copied_schemas: dict[tuple[str, str, bytes], int] = {}
        self._copied_channels: dict[str, int] = {}
        self._sync_interval_s = sync_interval_s
        self._last_sync = time.monotonic()
        self.frames = 0
        # log_time is wall-clock time; a frame's own stamp stays on the monotonic clock.
        self._wall_offset_ns = (
            time.time_ns() - time.monotonic_ns() if wall_offset_ns is None else wall_offset_ns
        )
        channel_schemas = {DESCRIPTION_TOPIC: DESCRIPTION_SCHEMA[0]}
        for camera in info.cameras:
            channel_schemas[settings_topic(camera)] = SETTINGS_SCHEMA[0]
            channel_schemas[image_topic(camera)] = IMAGE_SCHEMA[0]
        channel_schemas.update(self._topic_schemas)
        channels = {t: self._register(t, schema) for t, schema in channel_schemas.items()}
        self._writer.add_metadata(
            CHANNEL_MAP,
            {
                "channels": json.dumps(
                    {str(i): [t, channel_schemas[t]] for t, i in channels.items()}
                )
            },
        )
        now = time.time_ns()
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

    def _register(self, topic: str, schema_name: str) -> int | None:
        """Register ``topic``'s channel up front, with the QoS ``ros2 bag play`` wants. Uses the
        ROS 2 writer's channel table (mcap-ros2-support has no public way to pass channel
        metadata); without it the channel is registered on first use, without QoS."""
        inner, ids = (
            getattr(self._writer, "_writer", None),
            getattr(self._writer, "_channel_ids", None),
        )
        if inner is None or not isinstance(ids, dict):
            return None
        durability = 1 if topic == DESCRIPTION_TOPIC else 2  # transient local / volatile
        ids[topic] = inner.register_channel(
            topic=topic,
            message_encoding="cdr",
            schema_id=self._schemas[schema_name].id,
            metadata={"offered_qos_profiles": _QOS.format(durability=durability)},
        )
        return ids[topic]

    def write(self, frame: Frame) -> None:
        """Append one frame and the settings it was taken with."""
        settings = frame.settings.as_dict()
        stamp = ros_time(frame.timestamp_ns)
        t, seq = frame.timestamp_ns + self._wall_offset_ns, frame.sequence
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

    def write_message(self, topic: str, message: Mapping[str, Any], timestamp_ns: int) -> None:
        """Append one message on one of the ``topics`` given at creation, stamped on the
        frames' clock (a frame's ``timestamp_ns`` ties it to that frame)."""
        try:
            schema = self._schemas[self._topic_schemas[topic]]
        except KeyError:
            raise RecordingError(
                f"no topic {topic} in this recording; it has {', '.join(self._topic_schemas)}"
            ) from None
        t = timestamp_ns + self._wall_offset_ns
        self._writer.write_message(topic, schema, dict(message), log_time=t, publish_time=t)
        self._flush()

    def copy_message(self, schema: Schema, channel: Any, message: Any) -> None:
        """Append a message of another recording as it is (its schema, its channel's topic,
        encoding and metadata, its encoded bytes and times), for copies that add channels to a
        recording and keep what it had (``vision recording annotate``). The channel is made on
        its first message; a topic the recorder writes itself is refused."""
        if channel.topic == DESCRIPTION_TOPIC or channel.topic in self._topic_schemas:
            raise RecordingError(f"topic {channel.topic} is written by this recording itself")
        if camera_of(channel.topic) is not None:
            raise RecordingError(f"topic {channel.topic} is the camera's own: write the frame")
        inner = self._writer._writer  # mcap-ros2's writer has no raw access of its own
        key = (schema.name, schema.encoding, bytes(schema.data))
        if key not in self._copied_schemas:
            self._copied_schemas[key] = inner.register_schema(
                name=schema.name, encoding=schema.encoding, data=bytes(schema.data)
            )
        if channel.topic not in self._copied_channels:
            self._copied_channels[channel.topic] = inner.register_channel(
                topic=channel.topic,
                message_encoding=channel.message_encoding,
                schema_id=self._copied_schemas[key],
                metadata=dict(channel.metadata),
            )
        inner.add_message(
            channel_id=self._copied_channels[channel.topic],
            log_time=message.log_time,
            data=bytes(message.data),
            publish_time=message.publish_time,
            sequence=message.sequence,
        )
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
        self.complete, self.skipped_bytes, self.damaged_bytes = False, 0, 0
        self.wall_offset_ns: int | None = None  # log time minus frame time, of the first frame
        try:
            if not self.path.is_file():
                raise RecordingError(f"{self.path} is not a regular file")
            with open(self.path, "rb") as f:
                magic = f.read(8)
        except OSError as exc:
            raise RecordingError(f"cannot read recording {self.path}: {exc.strerror}") from None
        if magic != MAGIC:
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
        topics: dict[int, str] = {}  # from the channel records, else the recorder's map
        fallback: dict[int, tuple[str, str]] = {}
        for record in self._records():
            kind = type(record).__name__
            if kind == "Schema":
                schemas[record.id] = record
            elif kind == "Channel":
                channels[record.id] = record
                topics[record.id] = record.topic
                decoders[record.id] = self._decoder(
                    record.message_encoding, schemas.get(record.schema_id)
                )
            elif kind == "Metadata" and record.name == CHANNEL_MAP:
                fallback = _channel_map(record.metadata)
            elif kind == "Message":
                if record.channel_id not in topics and record.channel_id in fallback:
                    # The chunk that defined this channel was damaged: the recorder's map and
                    # the schemas this module writes stand in for it.
                    topic, schema_name = fallback[record.channel_id]
                    topics[record.channel_id] = topic
                    decoders[record.channel_id] = self._decoder(
                        "cdr",
                        Schema(  # an id of its own: the decoder factory caches by id
                            id=(1 << 32) + list(SCHEMAS).index(schema_name),
                            name=schema_name,
                            encoding="ros2msg",
                            data=SCHEMAS[schema_name].encode(),
                        ),
                    )
                if record.channel_id not in topics or decoders.get(record.channel_id) is None:
                    continue
                topic = topics[record.channel_id]
                decode = decoders[record.channel_id]
                try:
                    message = decode(record.data)
                except Exception:  # a message its CRC-checked chunk holds but its schema cannot
                    continue
                if topic == DESCRIPTION_TOPIC:
                    d = message
                    self.description = {
                        "uri": d.uri,
                        "driver": d.driver,
                        "width": d.width,
                        "height": d.height,
                        "fps": d.fps,
                        "cameras": list(d.cameras),
                    }
                    continue
                name = camera_of(topic)
                if name is None:
                    continue
                if name not in self.cameras:
                    self.cameras.append(name)
                if camera is not None and name != camera:
                    continue
                if topic.endswith("/settings"):
                    try:
                        pending[(name, message.sequence)] = _settings(
                            message.controls, message.values
                        )
                    except (TypeError, ValueError, hal_errors.ControlError):
                        continue
                elif topic.endswith("/image"):
                    settings = pending.pop((name, record.sequence), CameraSettings())
                    try:
                        frame = _frame(message, record, settings)
                    except (TypeError, ValueError):  # sizes that do not fit the data
                        continue
                    counts[name] = counts.get(name, 0) + 1
                    if self.wall_offset_ns is None:
                        self.wall_offset_ns = record.log_time - frame.timestamp_ns
                    yield frame
        if camera is None:  # a pass over one camera counts only that camera's frames
            self.frame_counts = counts

    def other_messages(self) -> Iterator[tuple[Any, Any, Any]]:
        """Every readable message that is not a frame, its settings or the description
        (notes, beliefs, detections), with its schema and channel records: ``(schema, channel,
        message)``, in file order (messages of a channel whose record was damaged are
        skipped: their schema is not known)."""
        schemas: dict[int, Any] = {}
        channels: dict[int, Any] = {}
        for record in self._records():
            kind = type(record).__name__
            if kind == "Schema":
                schemas[record.id] = record
            elif kind == "Channel":
                channels[record.id] = record
            elif kind == "Message" and record.channel_id in channels:
                channel = channels[record.channel_id]
                if channel.topic == DESCRIPTION_TOPIC or camera_of(channel.topic) is not None:
                    continue
                if channel.schema_id in schemas:
                    yield schemas[channel.schema_id], channel, record

    def _decoder(self, encoding: str, schema: Any):
        try:
            return self._decoders.decoder_for(encoding, schema)
        except Exception:  # a schema the decoder cannot parse: its messages are skipped
            return None

    def _records(self) -> Iterator[Any]:
        """Every readable record, in file order: a record that does not parse, or a chunk whose
        CRC fails, is skipped and the scan resynchronises on the next chunk."""
        size = self.path.stat().st_size
        damaged = skipped = 0
        complete = False
        if size > len(MAGIC):
            with (
                open(self.path, "rb") as f,
                mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as data,
            ):
                pos = len(MAGIC)
                while pos < size:
                    parsed = _record_at(data, pos, size)
                    if parsed is None:
                        resume = _next_chunk(data, pos + 1, size)
                        if resume is None:  # nothing readable after here: a cut-off end
                            skipped = size - pos
                            break
                        damaged += resume - pos
                        pos = resume
                        continue
                    records, pos = parsed
                    for record in records:
                        if type(record).__name__ == "Footer":
                            complete = True
                        yield record
        # Only a whole pass knows these (a pass that stops early leaves them as they were).
        self.complete, self.damaged_bytes = complete, damaged
        self.skipped_bytes = 0 if complete else skipped


def repair_recording(source: str | Path, target: str | Path) -> tuple[int, RecordingReader]:
    """Write every readable frame of ``source`` (damaged, cut off, or whole) to a new, complete
    and indexed recording ``target``, keeping frames, settings, stamps and log times.

    Returns the number of frames written and the reader (its ``damaged_bytes`` and
    ``skipped_bytes`` say what was lost).

    Raises
    ------
    RecordingError
        ``source`` is not a recording, holds no readable frame, or ``target`` exists.
    """
    reader = RecordingReader(source).scan()
    if not reader.frame_counts:
        raise RecordingError(f"{source} holds no readable frame; nothing to repair")
    d = reader.description
    cameras = tuple(d.get("cameras") or reader.frame_counts)
    first = next(reader.frames(None))
    info = CameraInfo(
        d.get("uri", str(source)),
        d.get("driver", "replay"),
        d.get("width", first.width),
        d.get("height", first.height),
        d.get("fps", 30.0),
        cameras,
    )
    written = 0
    with Recorder(target, info, sync_interval_s=60.0, wall_offset_ns=reader.wall_offset_ns) as out:
        for frame in reader.frames(None):
            out.write(frame)
            written += 1
    return written, reader


def _record_at(data: Any, pos: int, size: int) -> tuple[list[Any], int] | None:
    """The records of the top-level record at ``pos`` (a chunk's, CRC-checked) and where the
    next one starts, or None if it is not a readable record."""
    if pos + 9 > size:
        return None
    opcode = data[pos]
    (length,) = struct.unpack_from("<Q", data, pos + 1)
    end = pos + 9 + length
    if end > size or not 0x01 <= opcode <= 0x10:
        return None
    body = bytes(data[pos:end])
    try:
        if opcode == _CHUNK:
            stream = ReadDataStream(io.BytesIO(body[9:]))
            chunk = Chunk.read(stream)
            if stream.count != length:
                return None
            return breakup_chunk(chunk, validate_crc=True), end
        if opcode == _FOOTER and data[end : end + len(MAGIC)] != MAGIC:
            return None
        records = _one_record(body)
    except Exception:  # any parse failure: not a readable record
        return None
    return (records, end) if records else None


def _one_record(body: bytes) -> list[Any]:
    """Parse the single top-level record ``body`` (mcap's stream reader, which then finds the
    end of its input where it expected the next record)."""
    records: list[Any] = []
    reader = StreamReader(io.BytesIO(body), skip_magic=True).records
    try:
        for record in reader:
            records.append(record)
    except EndOfFile:
        pass
    return records


def _next_chunk(data: Any, start: int, size: int) -> int | None:
    """Where the next readable chunk (or the footer) starts at or after ``start``."""
    search = start + _ZSTD_FIELD_OFFSET
    while True:
        found = data.find(_ZSTD_FIELD, search)
        if found < 0:
            break
        candidate = found - _ZSTD_FIELD_OFFSET
        if data[candidate] == _CHUNK and _record_at(data, candidate, size) is not None:
            return candidate
        search = found + 1
    footer = size - len(MAGIC) - 29  # a footer record is 9 + 20 bytes, then the magic
    if footer >= start and _record_at(data, footer, size) is not None:
        return footer
    return None


def _channel_map(metadata: dict[str, str]) -> dict[int, tuple[str, str]]:
    try:
        table = json.loads(metadata.get("channels", "{}"))
        return {
            int(k): (str(topic), str(schema))
            for k, (topic, schema) in table.items()
            if schema in SCHEMAS
        }
    except (ValueError, TypeError):
        return {}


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
