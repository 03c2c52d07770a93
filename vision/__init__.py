"""Shared vision stack: configuration file, colour spaces, LUT, index image, scan lines,
clusters, object detection, tracking and the pipeline that runs them.

``vision`` imports ``hal``, ``rtdb`` and the ground floor ``common``, nothing else of this
project; the frame server (``vision.serve``) and the scoring (``vision.evaluation``) are its
wings, which the detection core does not import.
"""

from vision.config import ColourClass, Config, Rect, default_config, load_config, save_config
from vision.errors import ConfigError, VisionError
from vision.pipeline import Detections, Pipeline

__all__ = [
    "ColourClass",
    "Config",
    "ConfigError",
    "Detections",
    "Pipeline",
    "Rect",
    "VisionError",
    "default_config",
    "load_config",
    "save_config",
]
