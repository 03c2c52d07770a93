"""Recordings that carry what the robot saw: beside each frame, the channels Foxglove draws.

``DetectionRecorder`` writes a ``hal.recording`` file (frames, settings, description, all as
before) and, per frame, three more ROS 2 channels:

==============================  ======================================  ====================
topic                           schema                                  what
==============================  ======================================  ====================
``/vision/<camera>/annotations``  ``foxglove_msgs/msg/ImageAnnotations``  ball, posts, line
                                                                        points, boundary, in
                                                                        the image's pixels
``/vision/<camera>/index``      ``sensor_msgs/msg/Image`` (``rgb8``)    the painted index
                                                                        image
``/vision/ball``                ``geometry_msgs/msg/PointStamped``      the ball on the
                                                                        ground (with a pose)
==============================  ======================================  ====================

Each message is stamped with its frame's capture time, as the frame's image is, so Foxglove's
Image panel (image ``/camera/<camera>/image``, annotations ``/vision/<camera>/annotations``)
draws the ball and posts on the frame they were found in. Being ROS 2 messages with their
definitions in the file, they stay readable by every ROS 2 MCAP reader, and the project's own
replay passes over them.

``annotate_recording`` adds the channels to an existing recording (``vision recording
annotate``): a new file with every frame, the detections of the given pipeline, and every
other channel of the original copied as it was.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import hal
from hal.errors import RecordingError
from hal.recording import IMAGE_SCHEMA, Recorder, RecordingReader, ros_time
from vision.annotations import (
    BALL_FRAME,
    IMAGE_ANNOTATIONS_SCHEMA,
    POINT_STAMPED_SCHEMA,
    annotation_shapes,
    ball_point,
    ros2_image_annotations,
)
from vision.config import Config
from vision.index_image import paint
from vision.pipeline import Detections, Pipeline

BALL_TOPIC = "/vision/ball"


def annotations_topic(camera: str) -> str:
    return f"/vision/{camera}/annotations"


def index_topic(camera: str) -> str:
    return f"/vision/{camera}/index"


def detection_topics(cameras: tuple[str, ...]) -> dict[str, tuple[str, str]]:
    """The detection channels of a recording of ``cameras``: topic to (schema, definition)."""
    topics = {BALL_TOPIC: POINT_STAMPED_SCHEMA}
    for camera in cameras:
        topics[annotations_topic(camera)] = IMAGE_ANNOTATIONS_SCHEMA
        topics[index_topic(camera)] = IMAGE_SCHEMA
    return topics


class DetectionRecorder:
    """A ``hal.recording.Recorder`` that also writes each frame's detections (module text).

    Parameters
    ----------
    path : str or Path
        The new file (never overwritten).
    info : hal.CameraInfo
        The camera's description.
    config : Config
        Paints the index image (the class colours).
    index_width : int
        The profile's ``index_width`` (detections are in index-image pixels).
    **recorder_options
        Passed on to ``Recorder`` (``sync_interval_s``, ``wall_offset_ns``).
    """

    def __init__(
        self,
        path: str | Path,
        info: hal.CameraInfo,
        config: Config,
        index_width: int,
        **recorder_options: int | float | None,
    ) -> None:
        self.recorder = Recorder(
            path, info, topics=detection_topics(tuple(info.cameras)), **recorder_options
        )
        self.path = self.recorder.path
        self.config = config
        self.index_width = index_width

    @property
    def frames(self) -> int:
        return self.recorder.frames

    def write(self, frame: hal.Frame, detections: Detections) -> None:
        """Append ``frame`` and what the pipeline found in it (``detections.index`` kept, for
        the index channel; without it that channel is left out for this frame)."""
        rec = self.recorder
        rec.write(frame)
        stamp = frame.timestamp_ns
        shapes = annotation_shapes(detections, frame.width, self.index_width)
        rec.write_message(
            annotations_topic(frame.camera), ros2_image_annotations(shapes, stamp), stamp
        )
        if detections.index is not None:
            painted = np.ascontiguousarray(paint(detections.index, self.config))
            h, w = painted.shape[:2]
            rec.write_message(
                index_topic(frame.camera),
                {
                    "header": {"stamp": ros_time(stamp), "frame_id": frame.camera},
                    "height": h,
                    "width": w,
                    "encoding": "rgb8",
                    "is_bigendian": 0,
                    "step": 3 * w,
                    "data": painted.tobytes(),
                },
                stamp,
            )
        point = ball_point(detections)
        if point is not None:
            rec.write_message(
                BALL_TOPIC,
                {
                    "header": {"stamp": ros_time(stamp), "frame_id": BALL_FRAME},
                    "point": {"x": point[0], "y": point[1], "z": 0.0},
                },
                stamp,
            )

    def close(self) -> None:
        self.recorder.close()

    def __enter__(self) -> DetectionRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def annotate_recording(
    source: str | Path, target: str | Path, pipeline: Pipeline, progress=None
) -> int:
    """Write ``source`` to the new file ``target`` with the detection channels of
    ``pipeline`` added (any the source had are replaced); returns the frames written.

    ``progress``, if given, has ``update()`` called once per frame.

    Raises
    ------
    RecordingError
        ``source`` is not a recording or has no readable frame; ``target`` exists.
    """
    if Path(target).exists():  # before the (long) scan of the source
        raise RecordingError(f"{target} exists; a recording is never overwritten")
    reader = RecordingReader(source).scan()
    if not reader.frame_counts:
        raise RecordingError(f"{source} holds no readable frame; nothing to annotate")
    d = reader.description
    first = next(reader.frames(None))
    info = hal.CameraInfo(
        d.get("uri", str(source)),
        d.get("driver", "replay"),
        d.get("width", first.width),
        d.get("height", first.height),
        d.get("fps", 30.0),
        tuple(d.get("cameras") or reader.frame_counts),
    )
    written = 0
    ours = set(detection_topics(info.cameras))
    with DetectionRecorder(
        target,
        info,
        pipeline.config,
        pipeline.profile.index_width,
        sync_interval_s=60.0,
        wall_offset_ns=reader.wall_offset_ns,
    ) as out:
        for frame in reader.frames(None):
            out.write(frame, pipeline.process(frame.yuyv, keep_index=True))
            written += 1
            if progress is not None:
                progress.update()
        for schema, channel, message in reader.other_messages():
            if channel.topic not in ours:
                out.recorder.copy_message(schema, channel, message)
    return written
