"""Labelling a team's own frames for ``vision eval --frames``: the frames of a recording or of a
folder of frame files, by number, and the ``labels.json`` beside them.

``LabelSource`` is what the frame server's ``/label`` page steps through: the frames of the
camera it serves, when that camera is a ``file://`` recording (each frame by its place in it,
the ``index`` of the label format) or a folder or glob of frame dumps (each file); the labels
live in the recording's folder, or the frames' own. ``LabelStore`` reads and writes that
``labels.json`` (the format of ``vision.evaluation.labelled``): one frame's label at a time,
each save atomic (``common.atomic``), the file before it kept as ``labels.json.bak``, labels of
other files in the folder left as they were.
"""

from __future__ import annotations

import json
import os
from collections import OrderedDict
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import hal
from common.atomic import atomic_write
from hal.raw_frames import PLAIN_SUFFIXES, RawFramesCamera, read_frame_file
from hal.recording import RecordingReader
from hal.replay import ReplayCamera
from vision.errors import VisionError
from vision.evaluation.labelled import LABELS_FILE, LABELS_FORMAT, labelled_ball

#: Frames of a recording kept decoded, so that stepping back and forth is quick.
CACHED_FRAMES = 32


@dataclass(frozen=True, slots=True)
class SourceFrame:
    """One frame a user can label: its file (relative to the labels' folder) and, for a
    recording, its place in it."""

    file: str
    index: int | None = None
    size: tuple[int, int] | None = None  # a plain dump's, as the labels must give it


class LabelSource:
    """The frames of a ``file://`` camera, by number (see the module text).

    Raises
    ------
    VisionError
        The camera is not a recording or frame files (a live camera has nothing to come back
        to: record it first).
    """

    def __init__(self, camera: hal.Camera) -> None:
        if isinstance(camera, ReplayCamera):
            path = Path(camera.reader.path)
            self.directory = path.parent
            count = sum(camera.reader.frame_counts.values())
            self.frames = [SourceFrame(path.name, k) for k in range(count)]
            self._recording: Path | None = path
        elif isinstance(camera, RawFramesCamera):
            files = [Path(f).resolve() for f in camera.files]
            self.directory = Path(os.path.commonpath([f.parent for f in files]))
            size = camera.size if files[0].name.lower().endswith(PLAIN_SUFFIXES) else None
            self.frames = [
                SourceFrame(str(f.relative_to(self.directory)), None, size) for f in files
            ]
            self._recording = None
        else:
            raise VisionError(
                f"{camera.info.uri}: labelling steps through a recording or a folder of frame "
                "files; serve one with --camera file://PATH (record a live camera first)"
            )
        self._cache: OrderedDict[int, np.ndarray] = OrderedDict()
        self._reader: Iterator[hal.Frame] | None = None
        self._next = 0

    def __len__(self) -> int:
        return len(self.frames)

    def yuyv(self, k: int) -> np.ndarray:
        """Frame ``k``'s YUYV bytes (``IndexError`` past the end)."""
        if not 0 <= k < len(self.frames):
            raise IndexError(f"frame {k} of {len(self.frames)}")
        if self._recording is None:
            frame = self.frames[k]
            return read_frame_file(self.directory / frame.file, frame.size).yuyv
        if k in self._cache:
            self._cache.move_to_end(k)
            return self._cache[k]
        if self._reader is None or k < self._next:  # a recording reads forward only
            self._reader, self._next = RecordingReader(self._recording).frames(None), 0
        for frame in self._reader:
            self._keep(self._next, frame.yuyv)
            self._next += 1
            if self._next > k:
                return self._cache[k]
        raise IndexError(f"frame {k}: the recording ended at {self._next}")

    def _keep(self, k: int, yuyv: np.ndarray) -> None:
        self._cache[k] = yuyv
        while len(self._cache) > CACHED_FRAMES:
            self._cache.popitem(last=False)


def check_label(item: Any, goal_colours: Sequence[str]) -> dict[str, Any]:
    """A frame's label as the page sends it, checked and in the file's form: ``{"balls": [{"x",
    "y", "r", "full"}], "goals": [...] or absent}``; ``ValueError`` says what is wrong."""
    if not isinstance(item, dict):
        raise ValueError("a label is an object with balls (and goals)")
    balls = item.get("balls", [])
    if not isinstance(balls, list) or len(balls) > 8:
        raise ValueError("balls: a list of at most 8")
    out_balls = []
    for k, ball in enumerate(balls):
        try:  # the labels file's own check of a ball, so the page saves only what loads
            b = labelled_ball(f"ball {k}", ball)
        except VisionError as exc:
            raise ValueError(str(exc)) from None
        out_balls.append(
            {"x": round(b.x, 1), "y": round(b.y, 1), "r": round(b.r, 1), "full": b.full}
        )
    out: dict[str, Any] = {"balls": out_balls}
    goals = item.get("goals")
    if goals is not None:
        if not isinstance(goals, list) or not set(goals) <= set(goal_colours):
            raise ValueError(f"goals: a list of {', '.join(goal_colours)}")
        out["goals"] = sorted(set(goals))
    return out


class LabelStore:
    """The ``labels.json`` of one folder: read on creation, written on each ``save``.

    Raises
    ------
    VisionError
        An existing file that is not a labels file (it is never overwritten).
    """

    def __init__(self, directory: Path) -> None:
        self.path = directory / LABELS_FILE
        self.labels: dict[tuple[str, int | None], dict[str, Any]] = {}
        if not self.path.exists():
            return
        try:
            data = json.loads(self.path.read_text())
            if data.get("format") != LABELS_FORMAT or data.get("version") != 1:
                raise ValueError("not a humanoid-vision-labels file, version 1")
            for item in data["frames"]:
                self.labels[(item["file"], item.get("index"))] = item
        except (ValueError, KeyError, TypeError, AttributeError, UnicodeDecodeError) as exc:
            raise VisionError(
                f"{self.path}: cannot read it ({exc}); move it away to start new labels"
            ) from None

    def label(self, frame: SourceFrame) -> dict[str, Any] | None:
        return self.labels.get((frame.file, frame.index))

    def save(self, frame: SourceFrame, label: dict[str, Any]) -> None:
        """Set ``frame``'s label (``check_label``'s form) and write the file: atomically, the
        previous file kept as ``labels.json.bak``."""
        item: dict[str, Any] = {"file": frame.file}
        if frame.index is not None:
            item["index"] = frame.index
        if frame.size is not None:
            item["size"] = list(frame.size)
        item.update(label)
        self.labels[(frame.file, frame.index)] = item
        ordered = sorted(self.labels.values(), key=lambda f: (f["file"], f.get("index") or 0))
        text = json.dumps(
            {"format": LABELS_FORMAT, "version": 1, "frames": ordered}, indent=1
        ).encode()
        if self.path.exists():
            atomic_write(self.path.with_name(LABELS_FILE + ".bak"), self.path.read_bytes())
        atomic_write(self.path, text + b"\n")
