"""A Python client of the frame server (``vision serve``): what the browser pages do, from a
script or a notebook.

>>> import asyncio
>>> from vision.serve.frame_client import FrameClient
>>> async def one_ball():
...     async with await FrameClient.connect("http://127.0.0.1:5000") as client:
...         await client.request("subscribe", streams=["index"])
...         frame = await client.next_frame({"index"})
...         return frame.record["detections"]["ball"], frame.index().shape

Every server message is decoded by ``vision.serve.stream_protocol``; replies are matched to their
requests by ``id``, and everything else waits in ``messages`` in the order it came.
"""

from __future__ import annotations

import asyncio
import base64
import contextlib
import itertools
import json
import os
import socket
import time
from dataclasses import dataclass, field
from typing import Any

import aiohttp
import numpy as np

from vision.errors import VisionError
from vision.serve.stream_protocol import Message, MessageType, unpack, unpack_index

#: The stream each image message belongs to.
STREAM_OF = {
    MessageType.RAW_JPEG: "raw",
    MessageType.RAW_PNG: "raw",
    MessageType.INDEX: "index",
    MessageType.PAINTED_PNG: "painted",
}


@dataclass
class ReceivedFrame:
    """One frame's messages: its JSON record and the images of the streams asked for, each
    with the ``time.monotonic_ns()`` it arrived."""

    sequence: int
    timestamp_ns: int
    record: dict[str, Any]
    images: dict[str, Message] = field(default_factory=dict)
    arrived_ns: dict[str, int] = field(default_factory=dict)

    def index(self) -> np.ndarray:
        return unpack_index(self.images["index"].payload)

    def rgb(self, stream: str = "raw") -> np.ndarray:
        """A raw or painted image, decoded (``(h, w, 3)`` uint8)."""
        import io

        from PIL import Image

        return np.asarray(Image.open(io.BytesIO(self.images[stream].payload)).convert("RGB"))


class FrameClient:
    """One WebSocket connection to a frame server; build it with ``connect``."""

    def __init__(self, session: aiohttp.ClientSession, ws: aiohttp.ClientWebSocketResponse):
        self._session = session
        self.ws = ws
        self.hello: dict[str, Any] = {}
        self.messages: asyncio.Queue[tuple[int, Message]] = asyncio.Queue()
        self._replies: dict[int, asyncio.Future[dict[str, Any]]] = {}
        self._ids = itertools.count(1)
        self._reader: asyncio.Task[None] | None = None
        self.closed = asyncio.Event()

    @classmethod
    async def connect(
        cls, url: str, *, token: str | None = None, origin: str | None = None, timeout: float = 10.0
    ) -> FrameClient:
        """Connect to the server at ``url`` (``http://HOST:PORT``) and read its hello;
        ``timeout`` (seconds) bounds the handshake, the hello and the close, never how long the
        connection may stay quiet."""
        base = url.rstrip("/")
        ws_url = base.replace("http://", "ws://", 1).replace("https://", "wss://", 1) + "/ws"
        headers = {"Origin": origin} if origin else {}
        if token:
            headers["Authorization"] = f"token {token}"
        session = aiohttp.ClientSession()
        try:
            # ``timeout`` bounds the handshake and the close, not the wait for a message: a
            # frozen client may hear nothing for minutes, and the server's heartbeat already
            # finds a connection that died.
            ws = await asyncio.wait_for(
                session.ws_connect(
                    ws_url,
                    headers=headers,
                    max_msg_size=0,
                    timeout=aiohttp.ClientWSTimeout(ws_receive=None, ws_close=timeout),
                ),
                timeout,
            )
        except TimeoutError:
            await session.close()
            raise VisionError(f"{url} did not answer within {timeout} s") from None
        except aiohttp.WSServerHandshakeError as exc:
            await session.close()
            raise VisionError(f"{url} refused the connection: {exc.status} {exc.message}") from None
        except (aiohttp.ClientError, OSError) as exc:
            await session.close()
            raise VisionError(f"cannot connect to {url}: {exc}") from None
        client = cls(session, ws)
        first = await asyncio.wait_for(ws.receive(), timeout)
        if first.type is not aiohttp.WSMsgType.BINARY:
            await client.close()
            raise VisionError(f"{url} sent no hello ({first.type.name})")
        hello = unpack(first.data)
        if hello.type is not MessageType.HELLO:
            await client.close()
            raise VisionError(f"{url} began with {hello.type.name}, not HELLO")
        client.hello = hello.payload
        client._reader = asyncio.create_task(client._read())
        return client

    async def __aenter__(self) -> FrameClient:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    async def close(self) -> None:
        if self._reader is not None:
            self._reader.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._reader
        await self.ws.close()
        await self._session.close()

    async def _read(self) -> None:
        try:
            async for raw in self.ws:
                if raw.type is not aiohttp.WSMsgType.BINARY:
                    break
                message = unpack(raw.data)
                now = time.monotonic_ns()
                if message.type is MessageType.REPLY and message.payload.get("id") in self._replies:
                    future = self._replies.pop(message.payload["id"])
                    if not future.done():
                        future.set_result(message.payload)
                else:
                    self.messages.put_nowait((now, message))
        finally:
            self.closed.set()
            for future in self._replies.values():
                if not future.done():
                    future.set_exception(VisionError("the server closed the connection"))

    async def request(self, kind: str, timeout: float = 10.0, **fields: Any) -> dict[str, Any]:
        """Send one request and wait for its reply (``ok`` says whether it was done)."""
        request_id = next(self._ids)
        future: asyncio.Future[dict[str, Any]] = asyncio.get_running_loop().create_future()
        self._replies[request_id] = future
        await self.ws.send_json({"type": kind, "id": request_id, **fields})
        return await asyncio.wait_for(future, timeout)

    async def next_frame(
        self, streams: set[str] | frozenset[str] = frozenset(), timeout: float = 10.0
    ) -> ReceivedFrame:
        """The next frame whose record and every stream in ``streams`` arrived (frames that
        lack one are passed over)."""
        deadline = time.monotonic() + timeout
        frame: ReceivedFrame | None = None
        while True:
            rest = deadline - time.monotonic()
            if rest <= 0:
                raise TimeoutError(f"no complete frame with {sorted(streams)} in {timeout} s")
            arrived, message = await asyncio.wait_for(self.messages.get(), rest)
            if message.type is MessageType.FRAME:
                frame = ReceivedFrame(message.sequence, message.timestamp_ns, message.payload)
                frame.arrived_ns["frame"] = arrived
            elif message.type in STREAM_OF and frame is not None:
                if message.sequence == frame.sequence:
                    stream = STREAM_OF[message.type]
                    frame.images[stream] = message
                    frame.arrived_ns[stream] = arrived
            if frame is not None and streams <= frame.images.keys():
                return frame


def raw_connection(
    url: str, streams: list[str] | None = None, *, receive_buffer: int = 4096
) -> socket.socket:
    """A WebSocket opened by hand, subscribed to ``streams`` (default: every image stream),
    and its bare socket returned: for trying a server against clients that misbehave (one that
    never reads, sends garbage, or goes away mid-frame), which a well-behaved client library
    cannot be made to be. ``receive_buffer`` keeps the kernel from reading much on its behalf.
    """
    host, port = url.removeprefix("http://").rstrip("/").rsplit(":", 1)
    raw = socket.create_connection((host, int(port)), timeout=10)
    raw.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, receive_buffer)
    key = base64.b64encode(os.urandom(16)).decode()
    raw.sendall(
        (
            f"GET /ws HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\n"
            f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
        ).encode()
    )
    answer = b""
    while b"\r\n\r\n" not in answer:
        chunk = raw.recv(1)
        if not chunk:
            raise VisionError(f"{url} closed the connection during the handshake")
        answer += chunk
    status = answer.split(b"\r\n", 1)[0]
    if b" 101 " not in status:
        raw.close()
        raise VisionError(f"{url} refused the WebSocket: {status.decode(errors='replace')}")
    request = {"type": "subscribe", "streams": streams or ["raw", "index", "painted"]}
    send_text_frame(raw, json.dumps(request))
    return raw


def client_frame_header(opcode: int, length: int) -> bytes:
    """A client WebSocket frame's header for a payload of ``length`` bytes (masked, as a
    client must, with a zero key: the payload then goes as it is)."""
    if length < 126:
        head = bytes([0x80 | opcode, 0x80 | length])
    elif length < 1 << 16:
        head = bytes([0x80 | opcode, 0x80 | 126]) + length.to_bytes(2, "big")
    else:
        head = bytes([0x80 | opcode, 0x80 | 127]) + length.to_bytes(8, "big")
    return head + b"\0\0\0\0"


def send_text_frame(raw: socket.socket, text: str) -> None:
    data = text.encode()
    raw.sendall(client_frame_header(0x1, len(data)) + data)
