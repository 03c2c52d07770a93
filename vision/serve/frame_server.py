"""The frame server (thesis chapter 3 and Appendix B): the vision loop, served to browsers.

``vision serve`` runs a ``vision.serve.vision_loop.VisionLoop`` and an aiohttp server beside it:

* ``/`` the viewer page, ``/calib`` the colour-calibration page, ``/label`` the labelling page
  (over a ``file://`` camera's frames: ``vision.serve.label_desk``), ``/static/...`` their scripts;
* ``/ws`` the WebSocket both pages and the Python client (``vision.serve.frame_client``) speak
  (``vision.serve.stream_protocol``, ``docs/frame_server.md``);
* ``/status`` the loop's frame count and rate, as JSON (monitoring and the benchmark).

aiohttp is the asyncio server here because it does HTTP, WebSocket (with a message-size
limit, heartbeats and per-connection back-pressure) and static pages in one well-kept
package, with no framework on top.

Each client gets the newest frame only. Its sender waits for the next snapshot, encodes the
streams it subscribed to (in a thread pool, never on the vision thread, and once per frame
however many clients want the same stream) and sends them; while a client is slow, the frames
it could not take are skipped and counted (``dropped``), and a client that stops reading
blocks only its own sender.

Requests (``vision.serve.server_requests``): ``subscribe`` and ``freeze`` are the client's
own; ``pixel``, ``histograms``, ``set_class``, ``widen``, ``region``, ``auto`` and ``save`` go to
``vision.serve.calibration_edits``, ``record`` to ``vision.serve.recording_control``; the
calibration daemon's state comes from ``vision.serve.camctl_link``. Pixel coordinates are the
camera frame's. A request that is not of the protocol closes its connection (logged); one that
is well formed but cannot be done (an unknown class, a range outside 0..255) is answered with
``ok: false`` and the reason. Who may connect: ``vision.serve.server_security``. What each stream's
payload is: ``vision.serve.stream_encoding``.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import secrets
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from aiohttp import WSMsgType, web

import hal
from hal.geometry import CameraPose
from vision.errors import VisionError
from vision.index_image import classify, palette
from vision.pipeline import Detections, Pipeline
from vision.profile import Profile
from vision.serve.calibration_edits import CalibrationEdits, roles
from vision.serve.camctl_link import CamctlLink
from vision.serve.label_desk import LabelDesk
from vision.serve.live_calibration import LiveCalibration, class_json
from vision.serve.recording_control import RecordingControl
from vision.serve.server_limits import (
    ExpensiveWork,
    GuardedSite,
    Limits,
    LogThrottle,
    quiet_accept_errors,
)
from vision.serve.server_requests import STREAMS, Malformed, parse_request
from vision.serve.server_security import guard, is_loopback, same_origin
from vision.serve.stream_encoding import ENCODERS
from vision.serve.stream_protocol import (
    MAX_CLIENT_MESSAGE,
    VERSION,
    MessageType,
    pack,
    pack_json,
)
from vision.serve.vision_loop import Snapshot, VisionLoop

log = logging.getLogger(__name__)

PAGES = {"/": "viewer.html", "/calib": "calib.html", "/label": "label.html"}
STATIC = ("common.js", "viewer.js", "calib.js", "label.js", "style.css")
#: Encoded images kept for clients that ask for the same frame a moment later.
ENCODED_CACHE = 24
#: A client silent this long (no pong) is closed: heartbeats find dead laptops.
HEARTBEAT_S = 20.0
#: How long a closing connection waits for the client's own close frame before it is cut:
#: a client that misbehaves holds nothing of the robot's for longer.
CLOSE_TIMEOUT_S = 2.0
#: How long a request that needs a frame waits for the camera's first one.
FIRST_FRAME_S = 10.0
#: The requests that cost the server real work (``vision.serve.server_limits.ExpensiveWork``).
EXPENSIVE = frozenset({"auto", "region", "widen", "histograms", "save"})


@dataclass(eq=False)
class _Client:
    ws: web.WebSocketResponse
    peer: str
    streams: frozenset[str] = frozenset({"frame"})
    raw_format: str = "jpeg"
    quality: int = 75
    max_fps: int = 0
    frozen: Snapshot | None = None
    sent_sequence: int = 0
    sent_lut: int = -1
    sent_at: float = 0.0
    dropped: int = 0
    wake: asyncio.Event = field(default_factory=asyncio.Event)
    #: requests read and not yet answered (at most ``Limits.per_client``)
    requests: asyncio.Queue[dict[str, Any]] = field(default_factory=asyncio.Queue)
    send_lock: asyncio.Lock = field(default_factory=asyncio.Lock)


def _busy(request: dict[str, Any]) -> dict[str, Any]:
    reply = {"type": request["type"], "ok": False, "busy": True}
    if "id" in request:
        reply["id"] = request["id"]
    reply["error"] = "busy: this client's earlier requests are still being done; wait for them"
    return reply


class FrameServer:
    """The web side of ``vision serve``.

    Parameters
    ----------
    loop : VisionLoop
        The vision loop, opened (its camera's description is known), not yet started.
    calibration : LiveCalibration
        The configuration the calibration page edits and saves.
    profile : Profile
        The detection profile (which classes are the field, the lines and the ball).
    host, port : str, int
        Where to listen (port 0: any free port; ``port`` holds it after ``start``).
    require_token : bool, optional
        Default: when ``host`` is not a loopback address.
    token : str, optional
        Default: a new random one.
    record_dir : Path
        Where recordings started from the viewer go.
    camctl_socket : Path, optional
        The calibration daemon's socket whose state the viewer shows (None: none).
    limits : Limits, optional
        Connection caps, timeouts and the per-client queue (``vision.serve.server_limits``).
    """

    def __init__(
        self,
        loop: VisionLoop,
        calibration: LiveCalibration,
        profile: Profile,
        *,
        host: str = "127.0.0.1",
        port: int = 5000,
        require_token: bool | None = None,
        token: str | None = None,
        record_dir: Path = Path("recordings"),
        camctl_socket: Path | None = None,
        limits: Limits | None = None,
    ) -> None:
        self.vision = loop
        self.calibration = calibration
        self.profile = profile
        self.host, self.port = host, port
        self.loopback = is_loopback(host)
        self.require_token = (not self.loopback) if require_token is None else require_token
        self.token = token or secrets.token_urlsafe(24)
        self.recording = RecordingControl(loop, record_dir)
        camera_uri = None if loop.info is None else loop.info.uri
        self.camctl_link = None if camctl_socket is None else CamctlLink(camctl_socket, camera_uri)
        self.limits = limits or Limits()
        self.throttle = LogThrottle(log, self.limits.log_interval_s)
        self.expensive = ExpensiveWork()
        self.site: GuardedSite | None = None
        self.clients: set[_Client] = set()
        self.latest: Snapshot | None = None
        self.edits = CalibrationEdits(
            calibration,
            profile,
            loop.pipeline.lut,
            loop.pipeline.prepare_lut,
            self._run,
            self._new_table,
        )
        self.failure: str | None = None
        self._palette = palette(calibration.config)
        self._encoded: OrderedDict[tuple[Any, ...], asyncio.Future[bytes]] = OrderedDict()
        self._frame_json: tuple[int, int, dict[str, Any]] | None = None
        self._pool = ThreadPoolExecutor(max_workers=2, thread_name_prefix="encode")
        self._aio: asyncio.AbstractEventLoop | None = None
        self._runner: web.AppRunner | None = None
        self._tasks: list[asyncio.Task[Any]] = []
        self.stopped = asyncio.Event()
        self._first_frame = asyncio.Event()
        self._restore_handler: Callable[[], None] | None = None
        assert loop.camera is not None, "the vision loop's camera is opened first"
        self.labels = LabelDesk(
            loop.camera,
            profile,
            lambda: (self.calibration.config, self.lut, self.lut_version),
            self._run,
        )

    # --- the app ------------------------------------------------------------------------------

    def app(self) -> web.Application:
        checked = guard(
            loopback=self.loopback,
            require_token=self.require_token,
            token=self.token,
            throttle=self.throttle,
        )
        app = web.Application(middlewares=[checked], client_max_size=MAX_CLIENT_MESSAGE)
        for route in PAGES:
            app.router.add_get(route, self._page)
        app.router.add_get("/static/{name}", self._static)
        app.router.add_get("/status", self._status)
        app.router.add_get("/ws", self._websocket)
        self.labels.add_routes(app)
        return app

    async def start(self) -> None:
        """Start the vision loop and listen; ``VisionError`` if the port cannot be had."""
        self._aio = asyncio.get_running_loop()
        self._runner = web.AppRunner(
            self.app(),
            access_log=None,
            handle_signals=False,
            # The keep-alive timer runs from a connection's start until its request's header
            # is in: the header timeout. A body no route reads is drained this long at most.
            keepalive_timeout=self.limits.header_timeout_s,
            lingering_time=self.limits.body_timeout_s,
        )
        await self._runner.setup()
        site = GuardedSite(self._runner, self.host, self.port, self.limits, self.throttle)
        self.site = site
        try:
            await site.start()
        except OSError as exc:
            await self._runner.cleanup()
            raise VisionError(
                f"cannot listen on {self.host}:{self.port} ({exc.strerror}); "
                "give another --port or --host"
            ) from None
        if self.port == 0:  # the port the system chose
            self.port = int(self._runner.addresses[0][1])
        aio = self._aio

        def failed(why: str) -> None:  # called on the vision thread
            aio.call_soon_threadsafe(self._fail, why)

        self._restore_handler = quiet_accept_errors(self._aio, self.throttle)
        self.vision.start(on_failure=failed)
        self._tasks.append(asyncio.create_task(self._flush_logs()))
        if self.camctl_link is not None:
            self._tasks.append(asyncio.create_task(self.camctl_link.poll()))

    async def stop(self) -> None:
        for task in self._tasks:
            task.cancel()
        for client in list(self.clients):
            with contextlib.suppress(Exception):
                await asyncio.wait_for(client.ws.close(), 1.0)
        await asyncio.get_running_loop().run_in_executor(None, self.vision.stop)
        if self._runner is not None:
            await self._runner.cleanup()
        self._pool.shutdown(wait=False, cancel_futures=True)
        self.edits.close()
        self.throttle.flush(everything=True)
        if self._restore_handler is not None:
            self._restore_handler()

    async def _flush_logs(self) -> None:
        while True:
            await asyncio.sleep(self.limits.log_interval_s)
            self.throttle.flush()

    def url(self, page: str = "/") -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        if host in ("0.0.0.0", "[::]"):
            host = "127.0.0.1"
        address = f"http://{host}:{self.port}{page}"
        return f"{address}?token={self.token}" if self.require_token else address

    def publish(self, snapshot: Snapshot) -> None:
        """The vision loop's ``on_frame``: hand the snapshot to the event loop's thread."""
        assert self._aio is not None
        self._aio.call_soon_threadsafe(self._new_snapshot, snapshot)

    def _new_snapshot(self, snapshot: Snapshot) -> None:
        self.latest = snapshot
        self._first_frame.set()
        for client in self.clients:
            client.wake.set()

    def _fail(self, why: str) -> None:
        self.failure = why
        self.stopped.set()

    # --- pages ---------------------------------------------------------------------------

    @staticmethod
    def _web_file(name: str) -> bytes:
        return resources.files("vision.serve").joinpath(f"web/{name}").read_bytes()

    async def _page(self, request: web.Request) -> web.Response:
        body = self._web_file(PAGES[request.path])
        return web.Response(
            body=body,
            content_type="text/html",
            charset="utf-8",
            headers={
                "Cache-Control": "no-store",
                "X-Frame-Options": "DENY",
                # Only the server's own scripts and connections; the pages set inline styles.
                "Content-Security-Policy": "default-src 'self'; img-src 'self' data:; "
                "style-src 'self' 'unsafe-inline'; connect-src 'self'; frame-ancestors 'none'",
            },
        )

    async def _static(self, request: web.Request) -> web.Response:
        name = request.match_info["name"]
        if name not in STATIC:
            raise web.HTTPNotFound()
        kind = "text/css" if name.endswith(".css") else "text/javascript"
        return web.Response(body=self._web_file(name), content_type=kind, charset="utf-8")

    async def _status(self, request: web.Request) -> web.Response:
        return web.json_response(
            {
                "frames": self.vision.frames,
                "monotonic_s": time.monotonic(),
                "loop_fps": round(self.vision.fps(), 2),
                "clients": len(self.clients),
                "lut_version": self.lut_version,
                "error": self.failure,
            }
        )

    # --- WebSocket --------------------------------------------------------------------------

    async def _websocket(self, request: web.Request) -> web.WebSocketResponse:
        if not same_origin(request):
            raise web.HTTPForbidden(text="a WebSocket from another site is refused\n")
        ws = web.WebSocketResponse(
            # aiohttp refuses a message of exactly max_msg_size; the protocol allows it
            max_msg_size=MAX_CLIENT_MESSAGE + 1,
            heartbeat=HEARTBEAT_S,
            timeout=CLOSE_TIMEOUT_S,
            compress=False,
        )
        await ws.prepare(request)
        client = _Client(ws, peer=str(request.remote))
        self.clients.add(client)
        tasks: list[asyncio.Task[None]] = []
        try:
            with contextlib.suppress(ConnectionError):  # the client went away mid-write
                await self._send(client, [pack_json(MessageType.HELLO, self._hello())])
                tasks.append(asyncio.create_task(self._send_frames(client)))
                tasks.append(asyncio.create_task(self._quietly(self._work(client))))
                await self._read_requests(client)
        finally:
            for task in tasks:
                task.cancel()
            self.clients.discard(client)
        return ws

    @staticmethod
    async def _quietly(job: Any) -> None:
        with contextlib.suppress(ConnectionError, asyncio.CancelledError):
            await job

    async def _read_requests(self, client: _Client) -> None:
        """Answer the client's requests until it closes, or close it on a bad message."""
        ws = client.ws
        async for message in ws:
            if message.type == WSMsgType.TEXT:
                if len(message.data.encode()) > MAX_CLIENT_MESSAGE:  # whatever aiohttp allows
                    self.throttle.warning(
                        "closed clients", "closed %s: an oversized message", client.peer
                    )
                    await ws.close(code=1009, message=b"message too big")
                    return
                try:
                    request = parse_request(message.data)
                except Malformed as exc:
                    self.throttle.warning("closed clients", "closed %s: %s", client.peer, exc)
                    await ws.close(code=1008, message=b"malformed request")
                    return
                if client.requests.qsize() >= self.limits.per_client:
                    # Not read further into memory, and answered now: the client slows down.
                    self.expensive.refused += 1
                    await self._send(client, [pack_json(MessageType.REPLY, _busy(request))])
                    continue
                client.requests.put_nowait(request)
            elif message.type == WSMsgType.BINARY:
                self.throttle.warning(
                    "closed clients",
                    "closed %s: a binary message (requests are JSON text)",
                    client.peer,
                )
                await ws.close(code=1003, message=b"requests are JSON text")
                return
            elif message.type == WSMsgType.ERROR:
                self.throttle.warning(
                    "closed clients", "closed %s: %s", client.peer, ws.exception()
                )
                return

    async def _work(self, client: _Client) -> None:
        """Answer the client's requests in the order they came, one at a time."""
        while True:
            request = await client.requests.get()
            reply = await self._answer(client, request)
            await self._send(client, [pack_json(MessageType.REPLY, reply)])

    async def _send(self, client: _Client, messages: list[bytes]) -> None:
        async with client.send_lock:
            for data in messages:
                await client.ws.send_bytes(data)

    def _hello(self) -> dict[str, Any]:
        info = self.vision.info
        return {
            "protocol": VERSION,
            "camera": None if info is None else info.uri,
            "frame_size": None if info is None else [info.width, info.height],
            "classes": [class_json(c) for c in self.calibration.config.colours],
            "palette": self._palette.tolist(),
            "roles": roles(self.profile),
            "streams": list(STREAMS),
            "can_save": self.calibration.path is not None,
            "config_path": None if self.calibration.path is None else str(self.calibration.path),
            "lut_version": self.lut_version,
        }

    # --- frames to one client ----------------------------------------------------------------

    async def _send_frames(self, client: _Client) -> None:
        try:
            await self._send_loop(client)
        except (ConnectionError, asyncio.CancelledError):
            return  # the client went away, or the server is closing its connection
        except Exception:  # a fault of ours: this client is closed, the others go on
            log.exception("stopped sending to %s", client.peer)
            with contextlib.suppress(Exception):
                await client.ws.close(code=1011, message=b"server error")

    async def _send_loop(self, client: _Client) -> None:
        while not client.ws.closed:
            await client.wake.wait()
            client.wake.clear()
            if client.max_fps:
                rest = client.sent_at + 1.0 / client.max_fps - time.monotonic()
                if rest > 0:
                    await asyncio.sleep(rest)
            snapshot = await self._snapshot_for(client)
            if snapshot is None:
                continue
            messages = await self._messages(client, snapshot)
            if client.frozen is None and snapshot.sequence > client.sent_sequence + 1:
                client.dropped += snapshot.sequence - client.sent_sequence - 1
            client.sent_sequence = snapshot.sequence
            client.sent_lut = snapshot.lut_version
            client.sent_at = time.monotonic()
            await self._send(client, messages)

    async def _snapshot_for(self, client: _Client) -> Snapshot | None:
        """The newest frame, or the frozen one reclassified with the newest table; None when
        the client already has it."""
        frozen = client.frozen
        if frozen is None:
            latest = self.latest
            if latest is None or (
                latest.sequence <= client.sent_sequence and latest.lut_version <= client.sent_lut
            ):
                return None
            return latest
        if frozen.lut_version == self.lut_version and client.sent_lut == frozen.lut_version:
            return None
        if frozen.lut_version != self.lut_version:
            lut, version = self.lut, self.lut_version
            index = await self._run(classify, frozen.frame.yuyv, lut, self.profile.index_width)
            frozen = replace(frozen, index=index, lut_version=version)
            client.frozen = frozen
        return frozen

    async def _messages(self, client: _Client, snap: Snapshot) -> list[bytes]:
        seq, ts = snap.sequence, snap.ready_ns
        out = []
        if "frame" in client.streams:
            record = dict(self._record(snap))
            record["dropped"] = client.dropped
            record["frozen"] = client.frozen is not None
            out.append(pack_json(MessageType.FRAME, record, seq, ts))
        if "raw" in client.streams:
            kind = MessageType.RAW_PNG if client.raw_format == "png" else MessageType.RAW_JPEG
            quality = client.quality if kind is MessageType.RAW_JPEG else 0
            out.append(pack(kind, await self._encode(snap, "raw", kind, quality), seq, ts))
        if "index" in client.streams:
            data = await self._encode(snap, "index", MessageType.INDEX, 0)
            out.append(pack(MessageType.INDEX, data, seq, ts))
        if "painted" in client.streams:
            data = await self._encode(snap, "painted", MessageType.PAINTED_PNG, 0)
            out.append(pack(MessageType.PAINTED_PNG, data, seq, ts))
        return out

    def _record(self, snap: Snapshot) -> dict[str, Any]:
        """The frame's JSON record, built once per frame and table."""
        cached = self._frame_json
        if cached is not None and cached[:2] == (snap.sequence, snap.lut_version):
            return cached[2]
        found, frame = snap.detections, snap.frame
        boundary = found.boundary
        record = {
            "sequence": snap.sequence,
            "camera_sequence": frame.sequence,
            "capture_ns": frame.timestamp_ns,
            "camera": frame.camera,
            "index_size": [snap.index.shape[1], snap.index.shape[0]],
            "frame_size": [frame.yuyv.shape[1] // 2, frame.yuyv.shape[0]],
            "detections": found.to_json(),
            "line_points": np.round(found.line_points.points, 1).tolist(),
            # every 4th column's boundary row (index pixels), enough to draw it
            "boundary": None if boundary is None else np.round(boundary[::4], 1).tolist(),
            "boundary_step": 4,
            "timings_ms": {k: round(v, 3) for k, v in found.timings_ms.items()},
            "loop_fps": round(self.vision.fps(), 2),
            "settings": frame.settings.as_dict(),
            "lut_version": snap.lut_version,
            "recording": self.vision.recording_status(),
            "camctl": self.camctl,
            "clients": len(self.clients),
        }
        self._frame_json = (snap.sequence, snap.lut_version, record)
        return record

    async def _encode(self, snap: Snapshot, stream: str, kind: MessageType, quality: int) -> bytes:
        # The raw frame is the same whichever table classified it.
        version = 0 if stream == "raw" else snap.lut_version
        key = (snap.sequence, version, stream, kind, quality)
        future = self._encoded.get(key)
        if future is None:
            future = asyncio.ensure_future(
                self._run(ENCODERS[stream], snap, kind, quality, self.calibration.config)
            )
            self._encoded[key] = future
            while len(self._encoded) > ENCODED_CACHE:
                self._encoded.popitem(last=False)
        return await asyncio.shield(future)

    async def _run(self, job: Callable[..., Any], *args: Any) -> Any:
        return await asyncio.get_running_loop().run_in_executor(self._pool, job, *args)

    # --- requests ---------------------------------------------------------------------------

    async def _answer(self, client: _Client, request: dict[str, Any]) -> dict[str, Any]:
        kind = request["type"]
        reply: dict[str, Any] = {"type": kind, "ok": True}
        if "id" in request:
            reply["id"] = request["id"]
        try:
            if kind in EXPENSIVE:
                done = await self.expensive.run(lambda: self._do(client, kind, request))
            else:
                done = await self._do(client, kind, request)
            reply.update(done)
        except (VisionError, hal.HalError, ValueError, OSError, TimeoutError) as exc:
            reply.update(ok=False, error=str(exc))
        except Exception as exc:  # a fault of ours: said and logged, and the server goes on
            log.exception("%s request from %s failed", kind, client.peer)
            reply.update(ok=False, error=f"the server failed: {type(exc).__name__}: {exc}")
        return reply

    async def _frame_of(self, client: _Client) -> Snapshot:
        """The client's frozen frame, else the newest (waiting for the first one)."""
        if client.frozen is None and self.latest is None:
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._first_frame.wait(), FIRST_FRAME_S)
        snap = client.frozen or self.latest
        if snap is None:
            raise VisionError(f"the camera gave no frame in {FIRST_FRAME_S:.0f} s")
        return snap

    async def _do(self, client: _Client, kind: str, request: dict[str, Any]) -> dict[str, Any]:
        if kind == "subscribe":
            client.streams = frozenset(request.get("streams", ())) | {"frame"}
            client.raw_format = request.get("raw_format", "jpeg")
            client.quality = request.get("quality", client.quality)
            client.max_fps = request.get("max_fps", client.max_fps)
            client.sent_sequence = 0 if client.frozen is None else client.sent_sequence
            client.sent_lut = -1
            client.wake.set()
            return {"streams": sorted(client.streams)}
        if kind == "freeze":
            client.frozen = await self._frame_of(client) if request["on"] else None
            client.sent_lut = -1
            client.wake.set()
            return {"frozen": request["on"]}
        if kind == "record":
            return await self.recording.switch(request["on"])
        return await self._edit(client, kind, request)

    async def _edit(self, client: _Client, kind: str, request: dict[str, Any]) -> dict[str, Any]:
        """A calibration request, on the client's frozen frame or the newest."""
        edits = self.edits
        if kind == "set_class":
            return await edits.set_class(request["name"], request)
        if kind == "save":
            return await edits.save()
        if kind == "auto" and request["what"] == "all":
            return await edits.auto_all((await self._frame_of(client)).frame.yuyv)
        if kind == "auto":
            what = request["what"]
            colour = edits.auto_class(what, request.get("name"))
            yuyv = (await self._frame_of(client)).frame.yuyv
            at = pixel_in(yuyv, request) if what == "ball" else None
            return await edits.auto(yuyv, what, colour, at)
        yuyv = (await self._frame_of(client)).frame.yuyv
        if kind == "histograms":
            return await edits.histograms(yuyv)
        if kind == "region":
            return await edits.region(yuyv, request["name"], request["rect"])
        x, y = pixel_in(yuyv, request)
        if kind == "pixel":
            return await edits.pixel(yuyv, x, y)
        assert kind == "widen"
        return await edits.widen(yuyv, x, y, request["name"])

    # --- a new colour table ----------------------------------------------------------------

    @property
    def camctl(self) -> dict[str, Any] | None:
        """The calibration daemon's state as last asked (``CamctlLink``); None without one."""
        return None if self.camctl_link is None else self.camctl_link.state

    @property
    def lut(self) -> np.ndarray:
        """The colour table in force (``CalibrationEdits`` keeps it)."""
        return self.edits.lut

    @property
    def lut_version(self) -> int:
        return self.edits.version

    async def _new_table(self, lut: np.ndarray, version: int) -> None:
        self.vision.set_lut(lut, version)
        # The newest frame is reclassified at once, not at the next capture: the slider's
        # answer need not wait up to a frame period. Its detections stay those of its table.
        latest = self.latest
        if latest is not None and latest.lut_version < version:
            index = await self._run(classify, latest.frame.yuyv, lut, self.profile.index_width)
            if self.latest is latest:
                self.latest = replace(latest, index=index, lut_version=version)
        for client in self.clients:
            client.wake.set()


def pixel_in(yuyv: np.ndarray, request: dict[str, Any]) -> tuple[int, int]:
    """The request's pixel ``x``, ``y``; ``VisionError`` when it lies outside the frame."""
    h, w2 = yuyv.shape
    x, y = request["x"], request["y"]
    if not (0 <= x < w2 // 2 and 0 <= y < h):
        raise VisionError(f"pixel ({x}, {y}) is outside the {w2 // 2}x{h} frame")
    return x, y


# --- running it -----------------------------------------------------------------------------


def make_server(
    camera_uri: str,
    pipeline: Pipeline,
    calibration: LiveCalibration,
    *,
    max_fps: float = 30.0,
    pose_of: Callable[[hal.Frame], CameraPose | None] | None = None,
    before_frame: Callable[[hal.Frame, Detections, CameraPose | None], None] | None = None,
    also_publish: Callable[[Snapshot], None] | None = None,
    **options: Any,
) -> FrameServer:
    """A ``FrameServer`` over a new ``VisionLoop`` whose camera is open (so a camera that
    cannot be opened fails here, before anything listens); ``options`` go to ``FrameServer``.
    ``also_publish`` is handed each snapshot too, on the vision thread (the Foxglove server's
    ``offer``: it must return at once).
    """
    server: FrameServer | None = None

    def publish(snapshot: Snapshot) -> None:
        assert server is not None
        server.publish(snapshot)
        if also_publish is not None:
            also_publish(snapshot)

    loop = VisionLoop(
        camera_uri, pipeline, publish, pose_of=pose_of, max_fps=max_fps, before_frame=before_frame
    )
    loop.open()
    try:
        server = FrameServer(loop, calibration, pipeline.profile, **options)
    except BaseException:
        loop.stop()
        raise
    return server


class BackgroundServer:
    """A ``FrameServer`` on its own thread and event loop, for scripts, notebooks, tests and
    benchmarks: ``with BackgroundServer(server) as running: running.url`` (port 0 picks a
    free one)."""

    def __init__(self, server: FrameServer, timeout: float = 30.0) -> None:
        self.server = server
        self._timeout = timeout
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._aio: asyncio.AbstractEventLoop | None = None
        self._thread = threading.Thread(target=self._run, name="frame-server", daemon=True)

    def _run(self) -> None:
        async def main() -> None:
            self._aio = asyncio.get_running_loop()
            await serve_until_stopped(self.server, lambda _: self._ready.set(), signals=False)

        try:
            asyncio.run(main())
        except BaseException as exc:  # it could not listen, or its camera failed
            self._error = exc
            self._ready.set()

    def __enter__(self) -> BackgroundServer:
        self._thread.start()
        if not self._ready.wait(self._timeout):
            raise TimeoutError(f"the frame server did not start in {self._timeout} s")
        if self._error is not None:
            self.server.vision.stop()
            raise self._error
        return self

    def __exit__(self, *exc: object) -> None:
        if self._aio is not None and self._thread.is_alive():
            self._aio.call_soon_threadsafe(self.server.stopped.set)
        self._thread.join(self._timeout)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server.port}"

    def call(self, action: Callable[[], Any]) -> Any:
        """Run ``action`` on the server's event loop thread and return its result."""
        assert self._aio is not None

        async def run() -> Any:
            return action()

        return asyncio.run_coroutine_threadsafe(run(), self._aio).result(self._timeout)


async def serve_until_stopped(
    server: FrameServer, announce: Callable[[FrameServer], None], *, signals: bool = True
) -> None:
    """Start ``server``, call ``announce`` once it listens, and run until ``server.stopped``
    is set (by SIGINT and SIGTERM too, with ``signals``, which only the main thread may
    handle) or its camera fails (``VisionError``)."""
    import signal

    await server.start()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM) if signals else ():
        with contextlib.suppress(NotImplementedError, RuntimeError):
            loop.add_signal_handler(sig, server.stopped.set)
    try:
        announce(server)
        await server.stopped.wait()
    finally:
        await server.stop()
    if server.failure is not None:
        raise VisionError(f"the vision loop stopped: {server.failure}")
