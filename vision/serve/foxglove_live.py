"""The robot's view live in Foxglove: a Foxglove WebSocket server (foxglove-sdk) beside the vision
loop (``vision serve --foxglove``, ``vision run --foxglove``).

Channels (protobuf, Foxglove's own schemas, except the JSON state):

=========================  =========================  ===========================================
topic                      schema                     what
=========================  =========================  ===========================================
``/camera/image``          ``foxglove.RawImage``      the frame as captured (``yuyv``: no
                                                      encoding cost)
``/vision/index``          ``foxglove.RawImage``      the painted index image (``rgb8``)
``/vision/annotations``    ``foxglove.ImageAnnotations``  ball, posts, line points, field boundary
                                                      in the camera image's pixels
``/vision/ball``           ``foxglove.Point3InFrame``  the ball on the ground (with a pose), in
                                                      the frame ``robot``
``/vision/state``          JSON                       camera settings, frame rate, colour table
                                                      version, the pipeline's stage times
=========================  =========================  ===========================================

The image and its annotations carry the same timestamp (the capture, on the wall clock), which
is how Foxglove's Image panel pairs them. The same rule as the frame server holds: the vision
loop only hands over its newest frame (``offer`` returns at once and never blocks); a thread of
this module encodes and sends it, at most ``max_rate`` frames a second (30: a camera's rate),
skipping frames it had no time for, and only for the channels some client subscribed to (a
channel without subscribers costs nothing). Bound to loopback by
default: the Foxglove protocol has no authentication, so a robot's view on another address is
anyone's on that network.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Any

import numpy as np

import hal
from vision.annotations import (
    BALL_FRAME,
    LINE_LOOP,
    LINE_STRIP,
    POINTS,
    Rgba,
    Shapes,
    annotation_shapes,
    ball_point,
)
from vision.config import Config
from vision.errors import VisionError
from vision.index_image import paint
from vision.pipeline import Detections

log = logging.getLogger(__name__)

IMAGE_TOPIC = "/camera/image"
INDEX_TOPIC = "/vision/index"
ANNOTATIONS_TOPIC = "/vision/annotations"
BALL_TOPIC = "/vision/ball"
STATE_TOPIC = "/vision/state"
DEFAULT_PORT = 8765  # Foxglove's own default
DEFAULT_RATE = 30.0  # frames a second at most: a camera's rate


def _sdk() -> Any:
    try:
        import foxglove
    except ImportError:
        raise VisionError(
            "--foxglove needs foxglove-sdk: pip install 'humanoid-vision[foxglove]'"
        ) from None
    return foxglove


class FoxgloveLive:
    """A Foxglove WebSocket server fed with the vision loop's newest frame.

    Parameters
    ----------
    config : Config
        Paints the index image.
    index_width : int
        The profile's ``index_width`` (the detections' pixels).
    host, port : str, int
        Where to listen (port 0: any free one; ``port`` then says which).
    max_rate : float
        Most frames a second sent (0: every frame the loop makes). A camera gives 30; a replay
        run as fast as it goes gives hundreds, which no viewer needs and whose encoding would
        take the CPU from the loop.
    """

    def __init__(
        self,
        config: Config,
        index_width: int,
        host: str = "127.0.0.1",
        port: int = DEFAULT_PORT,
        max_rate: float = DEFAULT_RATE,
    ) -> None:
        foxglove = _sdk()
        from foxglove import channels

        self.config = config
        self.index_width = index_width
        try:
            self._server = foxglove.start_server(name="humanoid-vision", host=host, port=port)
        except Exception as exc:  # the SDK raises its own RuntimeError for a taken port
            raise VisionError(f"cannot start the Foxglove server on {host}:{port}: {exc}") from None
        self.host, self.port = host, self._server.port
        self._image = channels.RawImageChannel(IMAGE_TOPIC)
        self._index = channels.RawImageChannel(INDEX_TOPIC)
        self._annotations = channels.ImageAnnotationsChannel(ANNOTATIONS_TOPIC)
        self._ball = channels.Point3InFrameChannel(BALL_TOPIC)
        self._state = foxglove.Channel(STATE_TOPIC, message_encoding="json")
        self._wall_offset_ns = time.time_ns() - time.monotonic_ns()
        self._newest: tuple[hal.Frame, Detections, np.ndarray | None, dict[str, Any]] | None = None
        self._lock = threading.Lock()
        self._ready = threading.Event()
        self._stop = threading.Event()
        self._period = 1.0 / max_rate if max_rate > 0 else 0.0
        self.sent = 0  # frames sent (to at least one channel)
        self.skipped = 0  # frames offered that a newer one replaced before they were sent
        self._thread = threading.Thread(target=self._send_loop, name="foxglove", daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def offer(
        self,
        frame: hal.Frame,
        detections: Detections,
        index: np.ndarray | None,
        state: dict[str, Any] | None = None,
    ) -> None:
        """Hand over the newest frame (called on the vision thread; returns at once). The
        arrays must not change afterwards: the frame's and index's are the caller's copies."""
        with self._lock:
            if self._newest is not None:
                self.skipped += 1
            self._newest = (frame, detections, index, state or {})
        self._ready.set()

    def close(self) -> None:
        self._stop.set()
        self._ready.set()
        self._thread.join(timeout=5.0)
        self._server.stop()

    def __enter__(self) -> FoxgloveLive:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- the sending thread ----------------------------------------------------------------

    def _send_loop(self) -> None:
        while True:
            self._ready.wait()
            if self._stop.is_set():
                return
            with self._lock:
                newest, self._newest = self._newest, None
                self._ready.clear()
            if newest is None:
                continue
            started = time.monotonic()
            try:
                if self._send(*newest):
                    self.sent += 1
            except Exception as exc:  # a frame that cannot be sent must not stop the stream
                log.error("foxglove: frame %d not sent: %s", newest[0].sequence, exc)
            # At most max_rate frames a second: those offered meanwhile give way to the newest.
            rest = self._period - (time.monotonic() - started)
            if rest > 0 and self._stop.wait(rest):
                return

    def _send(
        self,
        frame: hal.Frame,
        detections: Detections,
        index: np.ndarray | None,
        state: dict[str, Any],
    ) -> bool:
        from foxglove import messages as m

        wall = frame.timestamp_ns + self._wall_offset_ns
        stamp = m.Timestamp(sec=wall // 1_000_000_000, nsec=wall % 1_000_000_000)
        sent = False

        def image(channel: Any, pixels: np.ndarray, encoding: str, width: int) -> None:
            channel.log(
                m.RawImage(
                    timestamp=stamp,
                    frame_id=frame.camera,
                    width=width,
                    height=pixels.shape[0],
                    encoding=encoding,
                    step=pixels.shape[1] * (pixels.shape[2] if pixels.ndim == 3 else 1),
                    data=np.ascontiguousarray(pixels).tobytes(),
                ),
                log_time=wall,
            )

        if self._image.has_sinks():  # YUYV as captured: (h, 2w) bytes
            image(self._image, frame.yuyv, "yuyv", frame.width)
            sent = True
        if index is not None and self._index.has_sinks():
            painted = paint(index, self.config)  # (h, w, 3)
            image(self._index, painted, "rgb8", painted.shape[1])
            sent = True
        if self._annotations.has_sinks():
            shapes = annotation_shapes(detections, frame.width, self.index_width)
            self._annotations.log(sdk_image_annotations(shapes, stamp), log_time=wall)
            sent = True
        point = ball_point(detections)
        if point is not None and self._ball.has_sinks():
            self._ball.log(
                m.Point3InFrame(
                    timestamp=stamp, frame_id=BALL_FRAME, point=m.Point3(x=point[0], y=point[1])
                ),
                log_time=wall,
            )
            sent = True
        if self._state.has_sinks():
            self._state.log(
                {
                    "sequence": frame.sequence,
                    "camera": frame.camera,
                    "settings": frame.settings.as_dict(),
                    "timings_ms": {k: round(v, 4) for k, v in detections.timings_ms.items()},
                    **state,
                },
                log_time=wall,
            )
            sent = True
        return sent


def sdk_image_annotations(shapes: Shapes, stamp: Any) -> Any:
    """``shapes`` as foxglove-sdk's ``ImageAnnotations`` (``stamp``: a ``foxglove.messages
    .Timestamp``)."""
    from foxglove import messages as m

    def colour(c: Rgba) -> Any:
        return m.Color(r=c[0], g=c[1], b=c[2], a=c[3])

    kinds = {
        POINTS: m.PointsAnnotationType.Points,
        LINE_LOOP: m.PointsAnnotationType.LineLoop,
        LINE_STRIP: m.PointsAnnotationType.LineStrip,
    }
    return m.ImageAnnotations(
        circles=[
            m.CircleAnnotation(
                timestamp=stamp,
                position=m.Point2(x=c.x, y=c.y),
                diameter=c.diameter,
                thickness=2.0,
                outline_color=colour(c.colour),
            )
            for c in shapes.circles
        ],
        points=[
            m.PointsAnnotation(
                timestamp=stamp,
                type=kinds[p.kind],
                points=[m.Point2(x=x, y=y) for x, y in p.points],
                outline_color=colour(p.colour),
                fill_color=colour(p.colour) if p.kind == POINTS else None,
                thickness=p.thickness,
            )
            for p in shapes.points
        ],
        texts=[
            m.TextAnnotation(
                timestamp=stamp,
                position=m.Point2(x=t.x, y=t.y),
                text=t.text,
                font_size=12.0,
                text_color=colour(t.colour),
                background_color=m.Color(r=0.0, g=0.0, b=0.0, a=0.5),
            )
            for t in shapes.texts
        ],
    )
