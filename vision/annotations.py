"""What the pipeline saw in one frame, as shapes Foxglove's Image panel draws over the camera
image: the ball's circle, a box per goal post, the line points and the field boundary.

One description, two encodings: ``annotation_shapes`` turns ``Detections`` (index-image
pixels) into plain shapes in the camera image's own pixels (the origin at the top-left corner
of the top-left pixel, as Foxglove's ``ImageAnnotations`` wants); ``ros2_image_annotations``
makes them the ``foxglove_msgs/msg/ImageAnnotations`` message recordings carry (ROS 2 CDR, so
every ROS 2 MCAP reader keeps reading the file), and ``vision.serve.foxglove_live`` the
``foxglove.ImageAnnotations`` the live server sends (protobuf, through foxglove-sdk).

Colours: the ball orange (magenta while only tracked), posts in their goal's colour, line
points white, the field boundary green; each label names what it marks.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from hal.recording import TIME_DEFINITION, ros_time
from vision.index_image import subsampling
from vision.pipeline import Detections

#: RGBA, 0..1, as Foxglove's ``Color``.
Rgba = tuple[float, float, float, float]

BALL_COLOUR: Rgba = (1.0, 0.55, 0.0, 1.0)
TRACKED_COLOUR: Rgba = (1.0, 0.0, 1.0, 1.0)
LINE_COLOUR: Rgba = (1.0, 1.0, 1.0, 1.0)
BOUNDARY_COLOUR: Rgba = (0.2, 0.9, 0.2, 1.0)
POST_COLOURS: dict[str, Rgba] = {"yellow": (1.0, 0.9, 0.0, 1.0), "sky_blue": (0.3, 0.75, 1.0, 1.0)}
#: A post of a goal colour not listed above.
OTHER_POST_COLOUR: Rgba = (1.0, 0.2, 0.2, 1.0)
NO_COLOUR: Rgba = (0.0, 0.0, 0.0, 0.0)

#: Where the ball's ground position is given: the frame of the camera pose (the robot's feet).
BALL_FRAME = "robot"

# foxglove_msgs' PointsAnnotation types.
POINTS, LINE_LOOP, LINE_STRIP = 1, 2, 3


@dataclass(frozen=True, slots=True)
class Circle:
    x: float
    y: float
    diameter: float
    colour: Rgba


@dataclass(frozen=True, slots=True)
class Points:
    kind: int  # POINTS, LINE_LOOP or LINE_STRIP
    points: tuple[tuple[float, float], ...]
    colour: Rgba
    thickness: float


@dataclass(frozen=True, slots=True)
class Text:
    x: float
    y: float
    text: str
    colour: Rgba


@dataclass(frozen=True, slots=True)
class Shapes:
    """One frame's annotations, in the camera image's pixels."""

    circles: tuple[Circle, ...]
    points: tuple[Points, ...]
    texts: tuple[Text, ...]


def annotation_shapes(detections: Detections, frame_width: int, index_width: int) -> Shapes:
    """The shapes that mark ``detections`` on a camera image ``frame_width`` pixels wide.

    Parameters
    ----------
    detections : Detections
        One frame's result (index-image pixels).
    frame_width : int
        The camera image's width, pixels.
    index_width : int
        The profile's ``index_width`` the detections were measured at.
    """
    s = float(subsampling(frame_width, index_width))

    def at(x: float, y: float) -> tuple[float, float]:
        # index pixel centres -> image coordinates whose origin is the top-left pixel's corner
        return ((x + 0.5) * s, (y + 0.5) * s)

    circles: list[Circle] = []
    points: list[Points] = []
    texts: list[Text] = []
    ball = detections.ball
    if ball is not None:
        x, y = at(*ball.centre)
        colour = TRACKED_COLOUR if ball.tracked else BALL_COLOUR
        circles.append(Circle(x, y, 2.0 * ball.radius * s, colour))
        label = "ball (tracked)" if ball.tracked else "ball"
        if ball.distance_m is not None:
            label += f" {ball.distance_m:.2f} m"
        texts.append(Text(x + ball.radius * s + 2.0, y, label, colour))
    for goal in detections.goals:
        colour = POST_COLOURS.get(goal.colour, OTHER_POST_COLOUR)
        for post in goal.posts:
            half = max(post.width, 1.0) / 2.0
            (x0, y0), (x1, y1) = (
                at(post.base[0] - half, post.top),
                at(post.base[0] + half, post.base[1]),
            )
            points.append(Points(LINE_LOOP, ((x0, y0), (x1, y0), (x1, y1), (x0, y1)), colour, 2.0))
        x, y = at(*goal.centre)
        texts.append(Text(x, y + 4.0 * s, f"{goal.colour} goal", colour))
    if len(detections.line_points):
        marks = tuple(at(float(x), float(y)) for x, y in detections.line_points.points)
        points.append(Points(POINTS, marks, LINE_COLOUR, 3.0))
    boundary = detections.boundary
    if boundary is not None and len(boundary):
        h = _index_rows(detections, frame_width, index_width)
        seen = [(x, float(row)) for x, row in enumerate(boundary) if row < h]
        if len(seen) >= 2:
            points.append(
                Points(LINE_STRIP, tuple(at(x, y) for x, y in seen), BOUNDARY_COLOUR, 1.5)
            )
    return Shapes(tuple(circles), tuple(points), tuple(texts))


def _index_rows(detections: Detections, frame_width: int, index_width: int) -> float:
    """The index image's height: a boundary row of it (or more) means no field there."""
    if detections.index is not None:
        return float(detections.index.shape[0])
    width = frame_width // subsampling(frame_width, index_width)
    return float(width * 3 // 4)


# --- ROS 2 (recordings) ------------------------------------------------------------------

_TIME = TIME_DEFINITION.rstrip("\n")  # more definitions follow it here
_COLOR = """
================================================================================
MSG: foxglove_msgs/Color
float64 r
float64 g
float64 b
float64 a"""
_POINT2 = """
================================================================================
MSG: foxglove_msgs/Point2
float64 x
float64 y"""

#: Foxglove's ImageAnnotations in its ROS 2 form (the field order of ``foxglove_msgs``).
IMAGE_ANNOTATIONS_SCHEMA = (
    "foxglove_msgs/msg/ImageAnnotations",
    """foxglove_msgs/CircleAnnotation[] circles
foxglove_msgs/PointsAnnotation[] points
foxglove_msgs/TextAnnotation[] texts
================================================================================
MSG: foxglove_msgs/CircleAnnotation
builtin_interfaces/Time timestamp
foxglove_msgs/Point2 position
float64 diameter
float64 thickness
foxglove_msgs/Color fill_color
foxglove_msgs/Color outline_color
================================================================================
MSG: foxglove_msgs/PointsAnnotation
uint8 UNKNOWN=0
uint8 POINTS=1
uint8 LINE_LOOP=2
uint8 LINE_STRIP=3
uint8 LINE_LIST=4
builtin_interfaces/Time timestamp
uint8 type
foxglove_msgs/Point2[] points
foxglove_msgs/Color outline_color
foxglove_msgs/Color[] outline_colors
foxglove_msgs/Color fill_color
float64 thickness
================================================================================
MSG: foxglove_msgs/TextAnnotation
builtin_interfaces/Time timestamp
foxglove_msgs/Point2 position
string text
float64 font_size
foxglove_msgs/Color text_color
foxglove_msgs/Color background_color"""
    + _TIME
    + _POINT2
    + _COLOR,
)

#: The ball's place on the ground as a standard ROS 2 point, which Foxglove's 3D panel draws.
POINT_STAMPED_SCHEMA = (
    "geometry_msgs/msg/PointStamped",
    """std_msgs/Header header
geometry_msgs/Point point
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: geometry_msgs/Point
float64 x
float64 y
float64 z"""
    + _TIME,
)


def _colour(c: Rgba) -> dict[str, float]:
    return {"r": c[0], "g": c[1], "b": c[2], "a": c[3]}


def ros2_image_annotations(shapes: Shapes, stamp_ns: int) -> dict[str, Any]:
    """``shapes`` as a ``foxglove_msgs/msg/ImageAnnotations`` message (a dict for the CDR
    writer), stamped ``stamp_ns`` (the frame's own time, so the panel pairs them)."""
    t = ros_time(stamp_ns)
    return {
        "circles": [
            {
                "timestamp": t,
                "position": {"x": c.x, "y": c.y},
                "diameter": c.diameter,
                "thickness": 2.0,
                "fill_color": _colour(NO_COLOUR),
                "outline_color": _colour(c.colour),
            }
            for c in shapes.circles
        ],
        "points": [
            {
                "timestamp": t,
                "type": p.kind,
                "points": [{"x": x, "y": y} for x, y in p.points],
                "outline_color": _colour(p.colour),
                "outline_colors": [],
                "fill_color": _colour(p.colour if p.kind == POINTS else NO_COLOUR),
                "thickness": p.thickness,
            }
            for p in shapes.points
        ],
        "texts": [
            {
                "timestamp": t,
                "position": {"x": x.x, "y": x.y},
                "text": x.text,
                "font_size": 12.0,
                "text_color": _colour(x.colour),
                "background_color": _colour((0.0, 0.0, 0.0, 0.5)),
            }
            for x in shapes.texts
        ],
    }


def ball_point(detections: Detections) -> tuple[float, float] | None:
    """The ball's ground position in the pose's frame (metres), when the pose gave one."""
    ball = detections.ball
    if ball is None or ball.position_m is None:
        return None
    return (float(ball.position_m[0]), float(ball.position_m[1]))
