"""The calibration page's state on the robot: the configuration being edited, its colour table,
and saving it.

Every change to a class goes through the configuration's own validator before it is taken, so
what the page edits is always a configuration ``vision run --config`` would load. The table
follows through a ``vision.lut.LutEditor`` (built once, on the first change: about 0.3 s and
80 MiB), whose class update reruns only that class's comparisons; changes that arrive while one
is being applied are merged, so a fast slider costs one update per table, not one per step.

Saving writes only the file the server was started with: validated, atomically, after copying
the previous file to ``NAME.bak``.
"""

from __future__ import annotations

import threading
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from common.atomic import atomic_write
from vision.config import (
    ColourClass,
    Config,
    config_from_data,
    config_to_data,
    encode,
    encoding_for,
    save_config,
)
from vision.errors import ConfigError, VisionError
from vision.lut import LutEditor


def class_json(colour: ColourClass) -> dict[str, Any]:
    return {
        "name": colour.name,
        "bit": colour.bit,
        "hue": list(colour.hue),
        "saturation": list(colour.saturation),
        "value": list(colour.value),
    }


class LiveCalibration:
    """The configuration the calibration page edits.

    Parameters
    ----------
    config : Config
        The configuration the server started with.
    path : Path, optional
        Its file, the only one ``save`` writes (None: saving is refused).
    """

    def __init__(self, config: Config, path: Path | None) -> None:
        self.config = config
        self.path = path
        self.version = 0  # of the classes; the table of version v classifies frames marked v
        self._lock = threading.Lock()
        self._editor: LutEditor | None = None
        self._editor_lock = threading.Lock()
        self._pending: dict[str, ColourClass] = {}

    def colour(self, name: str) -> ColourClass:
        try:
            return self.config.colour(name)
        except KeyError as exc:
            raise VisionError(str(exc.args[0])) from None

    def change(self, colour: ColourClass) -> int:
        """Take a class's new ranges (refused with ``ConfigError`` if the file would be
        invalid); the version whose table holds them."""
        data = config_to_data(self.config)
        data["colours"][colour.name] = {
            "bit": colour.bit,
            "hue": list(colour.hue),
            "saturation": list(colour.saturation),
            "value": list(colour.value),
        }
        checked = config_from_data(data, f"class {colour.name!r}")
        with self._lock:
            self.config = checked
            self.version += 1
            self._pending[colour.name] = checked.colour(colour.name)
            return self.version

    def apply(self) -> tuple[np.ndarray, int] | None:
        """Bring the table up to date with the changes so far (on a worker thread): the new
        table and its version, or None when another call already did."""
        with self._editor_lock:
            with self._lock:
                pending, self._pending = list(self._pending.values()), {}
                version, config = self.version, self.config
            if not pending:
                return None
            if self._editor is None:
                self._editor = LutEditor(config)  # holds every change so far
            else:
                for colour in pending:
                    self._editor.set_class(colour)
            return self._editor.lut.copy(), version

    def save(self) -> dict[str, Any]:
        """Write the configuration to its file; what was written where."""
        if self.path is None:
            raise VisionError(
                "this server was started on the packaged configuration: restart it with "
                "--config FILE to save a calibration"
            )
        config = self.config
        encoding = encoding_for(self.path)
        data = encode(config, encoding)
        backup = None
        if self.path.exists():
            backup = self.path.with_name(self.path.name + ".bak")
            try:
                atomic_write(backup, self.path.read_bytes())
            except OSError as exc:
                raise ConfigError(
                    f"{backup}: cannot keep the previous file ({exc.strerror}); nothing saved"
                ) from None
        save_config(config, self.path)
        return {
            "path": str(self.path),
            "backup": None if backup is None else str(backup),
            "bytes": len(data),
            "encoding": encoding,
            "version": self.version,
        }

    def with_ranges(self, name: str, ranges: dict[str, Any]) -> ColourClass:
        """Class ``name`` with the ranges given (any of hue, saturation, value)."""
        colour = self.colour(name)
        hue, saturation, value = (
            tuple(ranges.get(key, getattr(colour, key))) for key in ("hue", "saturation", "value")
        )
        return replace(colour, hue=hue, saturation=saturation, value=value)
