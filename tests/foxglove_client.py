"""A Foxglove WebSocket client as Foxglove itself is one, for the tests and the frame-server
benchmark: the ``foxglove.sdk.v1`` subprotocol (or the older ``foxglove.websocket.v1``), the
server's channel advertisements, subscriptions by channel id, binary message frames (opcode 1,
subscription id, timestamp, payload), and protobuf payloads decoded with the schema the server
advertised (a base64 ``FileDescriptorSet``), JSON ones as JSON."""

from __future__ import annotations

import asyncio
import base64
import json
import struct
from typing import Any

import aiohttp

SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
MESSAGE_DATA = 0x01


def _decoder(channel: dict[str, Any]):
    if channel["encoding"] == "json":
        return lambda payload: json.loads(payload)
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    files = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
    pool = descriptor_pool.DescriptorPool()
    for file in files.file:
        pool.Add(file)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))
    return cls.FromString


class FoxgloveClient:
    """Connected with ``async with FoxgloveClient(url) as client``; ``channels`` by topic."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.channels: dict[str, dict[str, Any]] = {}
        self.server_info: dict[str, Any] = {}
        self._subscriptions: dict[int, tuple[str, Any]] = {}

    async def __aenter__(self) -> FoxgloveClient:
        self._session = aiohttp.ClientSession()
        self.ws = await self._session.ws_connect(self.url, protocols=SUBPROTOCOLS)
        while not self.channels:
            message = json.loads((await self.ws.receive(timeout=10)).data)
            if message["op"] == "serverInfo":
                self.server_info = message
            elif message["op"] == "advertise":
                self.channels.update({c["topic"]: c for c in message["channels"]})
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.ws.close()
        await self._session.close()

    async def subscribe(self, *topics: str) -> None:
        subscriptions = []
        for topic in topics:
            channel = self.channels[topic]
            sub = len(self._subscriptions) + 1
            self._subscriptions[sub] = (topic, _decoder(channel))
            subscriptions.append({"id": sub, "channelId": channel["id"]})
        await self.ws.send_str(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))

    async def next_message(self, timeout: float = 10.0) -> tuple[str, int, Any]:
        """The next message of a subscribed channel: ``(topic, log time ns, decoded)``."""
        loop = asyncio.get_running_loop()
        end = loop.time() + timeout
        while True:
            message = await self.ws.receive(timeout=max(end - loop.time(), 0.01))
            if message.type != aiohttp.WSMsgType.BINARY:
                if message.type in (aiohttp.WSMsgType.CLOSE, aiohttp.WSMsgType.CLOSED):
                    raise ConnectionError("the Foxglove server closed the connection")
                continue  # advertisements of channels made later, status messages
            data = message.data
            if data[0] != MESSAGE_DATA:
                continue
            sub, log_time = struct.unpack_from("<IQ", data, 1)
            topic, decode = self._subscriptions[sub]
            return topic, log_time, decode(data[13:])
