"""The frame server's WebSocket protocol, version 1 (``vision serve``; ``docs/frame_server.md``).

The server sends only binary messages, each a 28-byte little-endian header and a payload:

=========  =======  ===============================================================
offset     type     field
=========  =======  ===============================================================
0          4 bytes  magic ``HVWS``
4          uint8    protocol version (``VERSION``)
5          uint8    message type (``MessageType``)
6          uint16   reserved, 0
8          uint64   sequence number of the frame the message belongs to (0: none)
16         int64    server ``CLOCK_MONOTONIC`` in ns when the frame's detections were ready
24         uint32   payload length in bytes
=========  =======  ===============================================================

Payloads by type: ``HELLO``, ``FRAME`` and ``REPLY`` carry UTF-8 JSON; ``RAW_JPEG`` and
``RAW_PNG`` the frame's RGB as an image file; ``PAINTED_PNG`` the painted index image with
the detections drawn on it; ``INDEX`` two uint16 (width, height) and the index image's colour
masks, one byte a pixel, row by row, zlib-compressed (the browser's ``DecompressionStream
("deflate")`` reads it). A frame's ``FRAME`` message comes before its images.

The client sends only text messages: one JSON object each, at most ``MAX_CLIENT_MESSAGE``
bytes, with a ``type`` (``vision.serve.frame_server`` lists them). Anything else closes the
connection.
"""

from __future__ import annotations

import enum
import json
import struct
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from common.datafile import loads_json

MAGIC = b"HVWS"
VERSION = 1
HEADER = struct.Struct("<4sBBHQqI")
#: The longest text message a client may send (a request is a few hundred bytes).
MAX_CLIENT_MESSAGE = 64 * 1024
_INDEX_SIZE = struct.Struct("<HH")


class MessageType(enum.IntEnum):
    HELLO = 1
    FRAME = 2
    RAW_JPEG = 3
    RAW_PNG = 4
    INDEX = 5
    PAINTED_PNG = 6
    REPLY = 7


JSON_TYPES = (MessageType.HELLO, MessageType.FRAME, MessageType.REPLY)


class ProtocolError(ValueError):
    """A message that is not protocol version 1: the text says what is wrong."""


@dataclass(frozen=True, slots=True)
class Message:
    """One server message, decoded: ``payload`` is a dict for the JSON types, bytes else."""

    type: MessageType
    sequence: int
    timestamp_ns: int
    payload: Any


def pack(kind: MessageType, payload: bytes, sequence: int = 0, timestamp_ns: int = 0) -> bytes:
    """A message of type ``kind``: the header, then ``payload``."""
    return HEADER.pack(MAGIC, VERSION, kind, 0, sequence, timestamp_ns, len(payload)) + payload


def pack_json(kind: MessageType, value: Any, sequence: int = 0, timestamp_ns: int = 0) -> bytes:
    return pack(kind, json.dumps(value, separators=(",", ":")).encode(), sequence, timestamp_ns)


def unpack(data: bytes) -> Message:
    """Decode one server message; ``ProtocolError`` for anything that is not version 1."""
    if len(data) < HEADER.size:
        raise ProtocolError(f"a message has a {HEADER.size}-byte header, got {len(data)} bytes")
    magic, version, kind, _, sequence, timestamp_ns, length = HEADER.unpack_from(data)
    if magic != MAGIC:
        raise ProtocolError(f"not a frame-server message (magic {magic!r}, not {MAGIC!r})")
    if version != VERSION:
        raise ProtocolError(f"protocol version {version}; this client speaks {VERSION}")
    if length != len(data) - HEADER.size:
        raise ProtocolError(
            f"the header says {length} payload bytes, the message has {len(data) - HEADER.size}"
        )
    try:
        message_type = MessageType(kind)
    except ValueError:
        raise ProtocolError(f"unknown message type {kind}") from None
    payload: Any = bytes(data[HEADER.size :])
    if message_type in JSON_TYPES:
        try:
            payload = loads_json(payload)
        except ValueError as exc:
            raise ProtocolError(f"a {message_type.name} message holds no JSON ({exc})") from None
    return Message(message_type, sequence, timestamp_ns, payload)


def pack_index(index: np.ndarray) -> bytes:
    """The ``INDEX`` payload of a ``(h, w)`` uint8 index image (fast zlib: it is sent live)."""
    h, w = index.shape
    return _INDEX_SIZE.pack(w, h) + zlib.compress(np.ascontiguousarray(index).tobytes(), 1)


def unpack_index(payload: bytes) -> np.ndarray:
    """The ``(h, w)`` uint8 index image of an ``INDEX`` payload."""
    if len(payload) < _INDEX_SIZE.size:
        raise ProtocolError("an INDEX payload starts with its width and height")
    w, h = _INDEX_SIZE.unpack_from(payload)
    try:
        raw = zlib.decompress(payload[_INDEX_SIZE.size :])
    except zlib.error as exc:
        raise ProtocolError(f"an INDEX payload that does not inflate ({exc})") from None
    if len(raw) != w * h:
        raise ProtocolError(f"an INDEX payload of {len(raw)} bytes for {w}x{h} pixels")
    return np.frombuffer(raw, dtype=np.uint8).reshape(h, w)
