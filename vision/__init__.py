"""Shared vision stack: configuration file, colour spaces and (with later work) the LUT,
index image, scan lines, clusters, object detection and tracking.

``vision`` imports ``hal`` and nothing else of this project.
"""

from vision.config import ColourClass, Config, Rect, default_config, load_config, save_config
from vision.errors import ConfigError, VisionError

__all__ = [
    "ColourClass",
    "Config",
    "ConfigError",
    "Rect",
    "VisionError",
    "default_config",
    "load_config",
    "save_config",
]
