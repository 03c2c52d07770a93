"""Replay of a recording or of frame dumps: ``file://`` URIs.

``file://run.mcap`` (relative to the working directory) or ``file:///abs/path/run.mcap`` plays
back a recording made by ``vision record`` (``hal.recording``) as a camera: the same frames, with
their timestamps, sequence numbers and the settings they were taken with.

``file://logs/field_a`` (a folder), ``file://logs/*.NBFRM`` (a glob; ``?`` starts the query,
so match one character with ``[...]``) or ``file://frame.yuv?size=320x240`` plays back raw
YUYV frame dumps instead (``hal.raw_frames``: NBFRM, ``.yuv``, ``.raw``), one file a frame in
natural order, at ``fps``.

============  ============================================================  ==============
parameter     meaning                                                       default
============  ============================================================  ==============
rate          ``recorded`` (paced as recorded, dumps at ``fps``) or         ``recorded``
              ``fast`` (no waiting)
loop          1: start again after the last frame (timestamps and           ``0``
              sequence numbers keep increasing)
size          frame dumps only: ``WxH`` of a plain ``.yuv``/``.raw`` dump   from its bytes
fps           frame dumps only: frames a second                             ``30``
============  ============================================================  ==============

``select(name)`` replays one camera's frames of a recording that switched cameras. Nothing can
be re-exposed, so a recording has no controls: ``apply`` refuses any control. A recording cut
off by a crash replays every complete frame; ``skipped_bytes`` says how much at the end was
unreadable, and the end of the frames raises ``hal.EndOfRecording`` saying so.
"""

from __future__ import annotations

import glob
import time
from collections.abc import Iterator
from pathlib import Path

from hal.camera import CameraInfo
from hal.errors import (
    CameraSelectError,
    CameraUriError,
    CaptureTimeoutError,
    EndOfRecording,
    FrameFileError,
    RecordingError,
)
from hal.frame import Frame
from hal.playback import Playback
from hal.raw_frames import RawFramesCamera, frame_files, is_frame_file, parse_size
from hal.recording import RecordingReader
from hal.settings import CameraSettings
from hal.uri import CameraUri, check_params
from hal.uri_params import UriParams

URI_PARAMETERS = {"rate": "recorded or fast", "loop": "0 or 1"}
#: Frame dumps take these too.
DUMP_PARAMETERS = {
    **URI_PARAMETERS,
    "size": "WxH of a plain .yuv/.raw dump, e.g. 320x240 (default: from its byte count)",
    "fps": "frames a second, > 0 (default 30)",
}


class ReplayCamera(Playback):
    """A recording played back as a camera (see the module docstring)."""

    no_controls = "is a recording and its frames cannot be re-exposed"

    def __init__(self, path: str | Path, *, uri: str, paced: bool = True, loop: bool = False):
        self.reader = RecordingReader(path).scan()
        if not self.reader.frame_counts:
            raise RecordingError(f"{path} holds no frames")
        self.paced, self.loop = paced, loop
        d = self.reader.description
        cameras = tuple(self.reader.frame_counts)
        self.info = CameraInfo(
            uri, "replay", d.get("width", 0), d.get("height", 0), d.get("fps", 30.0), cameras
        )
        self._camera = cameras[0]
        self._restart()

    @property
    def complete(self) -> bool:
        """Whether the recording ended properly (False: cut off by a crash)."""
        return self.reader.complete

    @property
    def skipped_bytes(self) -> int:
        return self.reader.skipped_bytes

    @property
    def frame_count(self) -> int:
        """Frames of the selected camera in one pass."""
        return self.reader.frame_counts[self._camera]

    def close(self) -> None:
        super().close()
        self._frames = iter(())

    @property
    def settings(self) -> CameraSettings:
        return self._last_settings

    @property
    def selected(self) -> str:
        return self._camera

    def select(self, name: str) -> None:
        self._check_open()
        if name not in self.info.cameras:
            raise CameraSelectError(
                f"unknown camera {name!r}; this recording has {', '.join(self.info.cameras)}"
            )
        if name != self._camera:
            self._camera = name
            self._restart()

    def capture(self, timeout: float = 1.0) -> Frame:
        """The next recorded frame, paced as recorded unless ``rate=fast``.

        Raises
        ------
        EndOfRecording
            After the last frame (unless looping).
        """
        self._check_open()
        frame = self._held if self._held is not None else self._next_frame()
        self._held = None
        if self.paced:
            due = self._wall_start + (frame.timestamp_ns - self._first_ns) / 1e9
            wait = due - time.monotonic()
            if wait > timeout:
                self._held = frame
                time.sleep(max(0.0, timeout))
                raise CaptureTimeoutError(
                    f"{self.info.uri}: the next recorded frame is {wait:.3f} s away"
                )
            if wait > 0:
                time.sleep(wait)
        self._last_settings = frame.settings
        return frame

    # --- internals ------------------------------------------------------------------------

    def _next_frame(self) -> Frame:
        frame = next(self._frames, None)
        if frame is None:
            if not self.loop:
                cut = (
                    f"; it was cut off: the last {self.skipped_bytes} bytes were unreadable"
                    if not self.complete
                    else ""
                )
                raise EndOfRecording(f"{self.info.uri}: end of the recording{cut}")
            self._pass += 1
            self._frames = self._pass_frames()
            frame = next(self._frames)
        return self._shifted(frame)

    def _restart(self) -> None:
        self._pass = 0
        self._held: Frame | None = None
        self._frames = self._pass_frames()
        first = next(self.reader.frames(self._camera))
        self._first_ns, self._first_sequence = first.timestamp_ns, first.sequence
        self._last_settings = first.settings
        self._wall_start = time.monotonic()
        # One pass lasts from the first frame to one period after the last (set at its end).
        self._span_ns, self._span_frames = 0, 0

    def _pass_frames(self) -> Iterator[Frame]:
        last = None
        for frame in self.reader.frames(self._camera):
            last = frame
            yield frame
        if last is not None:
            period = round(1e9 / self.info.fps) if self.info.fps else 0
            self._span_ns = last.timestamp_ns - self._first_ns + period
            self._span_frames = last.sequence - self._first_sequence + 1

    def _shifted(self, frame: Frame) -> Frame:
        if self._pass == 0:
            return frame
        return Frame(
            frame.yuyv,
            frame.width,
            frame.height,
            frame.timestamp_ns + self._pass * self._span_ns,
            frame.sequence + self._pass * self._span_frames,
            frame.camera,
            frame.settings,
        )


def _names_dumps(path: str) -> bool:
    return glob.has_magic(path) or Path(path).is_dir() or is_frame_file(path)


def open_replay(uri: CameraUri) -> ReplayCamera | RawFramesCamera:
    """Open a ``file://`` URI (see the module docstring)."""
    path = uri.host + uri.path
    if not path:
        raise CameraUriError(f"camera URI {uri.text!r} names no file; e.g. file://run.mcap")
    if _names_dumps(path):
        check_params(uri, DUMP_PARAMETERS)
        p = UriParams(uri, DUMP_PARAMETERS)
        size = p.parsed("size", parse_size, None)
        try:
            files = frame_files(path)
        except FrameFileError as exc:
            raise CameraUriError(f"camera URI {uri.text!r}: {exc}") from None
        return RawFramesCamera(
            files,
            uri=uri.text,
            size=size,
            fps=p.number("fps", 30.0, lambda v: v > 0),
            paced=p.choice("rate", ("recorded", "fast"), "recorded") == "recorded",
            loop=p.flag("loop"),
        )
    check_params(uri, URI_PARAMETERS)
    p = UriParams(uri, URI_PARAMETERS)
    if not Path(path).exists():
        raise CameraUriError(f"camera URI {uri.text!r}: no such recording {path}")
    return ReplayCamera(
        path,
        uri=uri.text,
        paced=p.choice("rate", ("recorded", "fast"), "recorded") == "recorded",
        loop=p.flag("loop"),
    )
