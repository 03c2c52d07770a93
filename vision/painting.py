"""The painted view of one frame's detections, as ``vision run --save-painted`` writes it and
the frame server's painted stream shows it."""

from __future__ import annotations

import numpy as np

from vision.config import Config
from vision.index_image import draw_circle, draw_cross, paint
from vision.pipeline import Detections


def paint_detections(index: np.ndarray, detections: Detections, config: Config) -> np.ndarray:
    """The painted index image with the detections drawn on it: line points as black
    crosses, post bases red, goal centres green, the ball a black circle (magenta while only
    tracked). ``(h, w, 3)`` uint8, in index-image pixels."""
    image = paint(index, config).copy()
    for x, y in detections.line_points.points:
        draw_cross(image, x, y, 1, (0, 0, 0))
    for goal in detections.goals:
        for post in goal.posts:
            draw_cross(image, *post.base, 3, (255, 0, 0))
        draw_cross(image, *goal.centre, 5, (0, 200, 0))
    if detections.ball is not None:
        b = detections.ball
        draw_circle(image, *b.centre, b.radius, (0, 0, 0) if not b.tracked else (255, 0, 255))
    return image
