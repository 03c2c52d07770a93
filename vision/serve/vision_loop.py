"""The frame server's vision loop: one thread that owns the camera and the pipeline.

Each turn it takes the newest colour table it was given (so a calibration change is used from
the next frame), captures, runs the pipeline and publishes a ``Snapshot``: the newest one
replaces the last, and nothing the clients do can make the loop wait. A recording on the
robot (``start_recording``) goes through ``hal.recording`` from a writer thread with a short
queue, so a slow disk drops recorded frames (counted) rather than slowing the loop. A
``file://`` recording that ends plays again from its start, so calibrating on it keeps going.
"""

from __future__ import annotations

import contextlib
import logging
import queue
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

import hal
from hal.geometry import CameraPose
from vision.pipeline import Detections, Pipeline

log = logging.getLogger(__name__)
T = TypeVar("T")

#: Frames the recording writer may fall behind before frames are dropped from the recording.
RECORD_QUEUE = 8


@dataclass(frozen=True, slots=True)
class Snapshot:
    """One processed frame as the clients see it.

    Attributes
    ----------
    sequence : int
        The loop's own count, from 1 (a replayed recording's frames keep rising as it loops).
    ready_ns : int
        ``time.monotonic_ns()`` when the detections were ready.
    frame : hal.Frame
        The captured frame (its YUYV bytes are this snapshot's own).
    index : numpy.ndarray
        ``(h, w)`` uint8 colour masks, this snapshot's own copy.
    detections : Detections
        The pipeline's result, without the index image.
    lut_version : int
        Which colour table classified it (0: the one the loop started with).
    """

    sequence: int
    ready_ns: int
    frame: hal.Frame
    index: np.ndarray
    detections: Detections
    lut_version: int


class _RecordingWriter:
    """A ``vision.detection_recording.DetectionRecorder`` fed from a queue by its own thread:
    each frame with its detections (the channels Foxglove draws)."""

    def __init__(self, path: Path, info: hal.CameraInfo, pipeline: Pipeline) -> None:
        from vision.detection_recording import DetectionRecorder

        self.path = path
        # refuses an existing file before anything starts
        self.recorder = DetectionRecorder(path, info, pipeline.config, pipeline.profile.index_width)
        self.frames = 0
        self.dropped = 0
        self.error: str | None = None
        self._queue: queue.Queue[tuple[hal.Frame, Detections] | None] = queue.Queue(RECORD_QUEUE)
        self._thread = threading.Thread(target=self._write, name="recording", daemon=True)
        self._thread.start()

    def put(self, frame: hal.Frame, detections: Detections) -> None:
        try:
            self._queue.put_nowait((frame, detections))
        except queue.Full:
            self.dropped += 1

    def _write(self) -> None:
        # After a failed write (a full disk) the queue is still emptied, so neither the vision
        # loop nor ``close`` ever waits on it; the file keeps what it has, and says why.
        while (item := self._queue.get()) is not None:
            if self.error is not None:
                continue
            try:
                self.recorder.write(*item)
                self.frames += 1
            except Exception as exc:
                self.error = str(exc)
                log.error("recording %s stopped: %s", self.path, exc)
        try:
            self.recorder.close()
        except Exception as exc:
            self.error = self.error or str(exc)
            log.error("recording %s did not close cleanly: %s", self.path, exc)

    def close(self) -> None:
        self._queue.put(None)
        self._thread.join()

    def status(self) -> dict[str, Any]:
        try:
            size = self.path.stat().st_size
        except OSError:
            size = 0
        return {
            "file": self.path.name,
            "path": str(self.path),
            "bytes": size,
            "frames": self.frames,
            "dropped": self.dropped,
            "error": self.error,
        }


class VisionLoop:
    """Capture and process frames on a thread until ``stop``.

    Parameters
    ----------
    camera_uri : str
        The camera (any ``hal`` URI); it is opened by ``open`` on the caller's thread, so a
        camera that cannot be opened is an error before anything is served.
    pipeline : Pipeline
        The pipeline, owned by the loop from ``start`` on.
    on_frame : callable
        Called on the loop's thread with each new ``Snapshot``; it must return at once.
    pose_of : callable, optional
        The camera's pose for a frame (None: no ground positions).
    max_fps : float
        Most frames a second (0: as fast as the camera gives them).
    before_frame : callable, optional
        Called with each frame and its detections before publishing (the team database).
    """

    def __init__(
        self,
        camera_uri: str,
        pipeline: Pipeline,
        on_frame: Callable[[Snapshot], None],
        *,
        pose_of: Callable[[hal.Frame], CameraPose | None] | None = None,
        max_fps: float = 30.0,
        before_frame: Callable[[hal.Frame, Detections, CameraPose | None], None] | None = None,
    ) -> None:
        self.camera_uri = camera_uri
        self.pipeline = pipeline
        self._on_frame = on_frame
        self._pose_of = pose_of or (lambda frame: None)
        self._period = 1.0 / max_fps if max_fps > 0 else 0.0
        self._before_frame = before_frame
        self._stop = threading.Event()
        self._pending_lut: tuple[np.ndarray, int] | None = None
        self._pending_lock = threading.Lock()
        self._commands: queue.Queue[tuple[Callable[[], Any], queue.Queue[Any]]] = queue.Queue()
        self._camera: hal.Camera | None = None
        self._thread: threading.Thread | None = None
        self._recording: _RecordingWriter | None = None
        self._times: deque[float] = deque(maxlen=61)
        self.lut_version = 0
        self.frames = 0
        self.error: str | None = None
        self.info: hal.CameraInfo | None = None

    # --- life --------------------------------------------------------------------------------

    def open(self) -> hal.CameraInfo:
        self._camera = hal.open_camera(self.camera_uri)
        self.info = self._camera.info
        return self.info

    def start(self, on_failure: Callable[[str], None] | None = None) -> None:
        if self._camera is None:
            self.open()
        self._thread = threading.Thread(
            target=self._run, args=(on_failure,), name="vision-loop", daemon=True
        )
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10.0)
        if self._recording is not None:
            self._recording.close()
            self._recording = None
        if self._camera is not None:
            self._camera.close()
            self._camera = None

    @property
    def camera(self) -> hal.Camera | None:
        """The open camera (the loop's own once started: only its thread may capture)."""
        return self._camera

    # --- what other threads ask ------------------------------------------------------------

    def set_lut(self, lut: np.ndarray, version: int) -> None:
        """Classify with ``lut`` from the next frame on (``version`` marks the frames)."""
        with self._pending_lock:
            self._pending_lut = (lut, version)

    def fps(self) -> float:
        """Frames a second over the last (up to) 60 frames."""
        times = list(self._times)
        if len(times) < 2 or times[-1] <= times[0]:
            return 0.0
        return (len(times) - 1) / (times[-1] - times[0])

    def call(self, action: Callable[[], T], timeout: float = 5.0) -> T:
        """Run ``action`` on the loop's thread between two frames and return its result (its
        exception is raised here)."""
        done: queue.Queue[Any] = queue.Queue()
        self._commands.put((action, done))
        try:
            ok, value = done.get(timeout=timeout)
        except queue.Empty:
            raise TimeoutError(f"the vision loop did not take the request in {timeout} s") from None
        if not ok:
            raise value
        return value  # type: ignore[no-any-return]  # what action returned

    def start_recording(self, path: Path) -> dict[str, Any]:
        """Record every frame from now to ``path`` (a new MCAP file); the status."""

        def begin() -> dict[str, Any]:
            if self._recording is not None:
                raise ValueError(f"already recording to {self._recording.path}")
            assert self._camera is not None
            path.parent.mkdir(parents=True, exist_ok=True)
            self._recording = _RecordingWriter(path, self._camera.info, self.pipeline)
            return self._recording.status()

        return self.call(begin)

    def stop_recording(self) -> dict[str, Any] | None:
        """End the recording (its file is complete and indexed); its last status."""

        def end() -> _RecordingWriter | None:
            writer, self._recording = self._recording, None
            return writer

        writer = self.call(end)
        if writer is None:
            return None
        writer.close()
        return writer.status()

    def recording_status(self) -> dict[str, Any] | None:
        writer = self._recording
        return None if writer is None else writer.status()

    # --- the loop ------------------------------------------------------------------------

    def _run(self, on_failure: Callable[[str], None] | None) -> None:
        try:
            while not self._stop.is_set():
                started = time.monotonic()
                self._take_commands()
                self._turn()
                rest = self._period - (time.monotonic() - started)
                if rest > 0:
                    self._stop.wait(rest)
        except Exception as exc:  # a camera that failed: the server says so and stops
            self.error = f"{self.camera_uri}: {exc}"
            log.error("vision loop stopped: %s", self.error)
            if on_failure is not None:
                on_failure(self.error)

    def _take_commands(self) -> None:
        while not self._commands.empty():
            action, done = self._commands.get()
            try:
                done.put((True, action()))
            except Exception as exc:
                done.put((False, exc))

    def _capture(self) -> hal.Frame:
        assert self._camera is not None
        try:
            return self._camera.capture()
        except hal.EndOfRecording:
            self._camera.close()
            self._camera = None
            self._camera = hal.open_camera(self.camera_uri)
            return self._camera.capture()

    def _turn(self) -> None:
        with self._pending_lock:
            pending, self._pending_lut = self._pending_lut, None
        if pending is not None:
            self.pipeline.lut, self.lut_version = pending
        frame = self._capture()
        if not frame.yuyv.flags.owndata:  # a zero_copy view of a driver buffer: it is reused
            frame = replace(frame, yuyv=frame.yuyv.copy())
        pose = self._pose_of(frame)
        found = self.pipeline.process(frame.yuyv, pose, keep_index=True)
        index = found.index
        assert index is not None
        if self._before_frame is not None:
            self._before_frame(frame, found, pose)
        detections = replace(found, index=None)
        recording = self._recording
        if recording is not None:
            recording.put(frame, replace(found, index=index))
        self.frames += 1
        now = time.monotonic()
        self._times.append(now)
        snapshot = Snapshot(
            self.frames, time.monotonic_ns(), frame, index, detections, self.lut_version
        )
        with contextlib.suppress(RuntimeError):  # the server's event loop closed under us
            self._on_frame(snapshot)
