"""Raw YUYV frame dumps, as teams' logs hold them, read as frames and played back as a camera.

Two formats:

* **NBFRM** (Northern Bites' frame format, ``.NBFRM``): the YUYV 4:2:2 bytes of one frame
  (per macropixel ``Y0 U Y1 V``, rows top to bottom), 320x240 or 640x480, then an ASCII
  trailer: a version number and the robot's joint and sensor values, separated by spaces.
  The image's size is the one whose remaining bytes are such a trailer.
* **Plain dumps** (``.yuv``, ``.raw``): the YUYV bytes alone, nothing before or after. Their
  size is given (``size=WxH``, ``"size": [W, H]`` in a labels file) or, when not, read off the
  byte count among the sizes NAO cameras and webcams deliver (``KNOWN_SIZES``).

``frame_files`` turns a file, a folder (every dump in it) or a glob pattern (``logs/*.NBFRM``)
into the files in natural order (``capture_4`` before ``capture_12``). ``RawFramesCamera`` plays
them back for ``file://`` URIs (``hal.replay``), one file read per capture.

Every failure is one ``FrameFileError`` naming the file and what is wrong with it.
"""

from __future__ import annotations

import glob
import re
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hal.camera import CameraInfo
from hal.errors import CameraSelectError, EndOfRecording, FrameFileError
from hal.frame import Frame
from hal.playback import Playback
from hal.settings import CameraSettings

NBFRM_SUFFIX = ".nbfrm"
PLAIN_SUFFIXES = (".yuv", ".raw")
#: Every suffix (lower case) a frame dump may have.
FRAME_SUFFIXES = (NBFRM_SUFFIX, *PLAIN_SUFFIXES)
#: Image sizes an NBFRM file may hold, tried in this order.
NBFRM_SIZES = ((320, 240), (640, 480))
#: Sizes a plain dump without a stated size may have: its byte count picks one.
KNOWN_SIZES = ((160, 120), (320, 240), (640, 480), (1280, 720), (1280, 960))
#: The NBFRM trailer is short (a version and some 50 numbers); more than this is not one.
MAX_TRAILER_BYTES = 16384


@dataclass(frozen=True, slots=True)
class RawFrame:
    """One frame dump, read.

    Attributes
    ----------
    yuyv : numpy.ndarray
        ``(height, 2 * width)`` uint8, the YUYV bytes as a V4L2 camera delivers them.
    width, height : int
        Image size in pixels.
    trailer : tuple of float
        An NBFRM file's trailer (its version, then the joint and sensor values); empty for a
        plain dump.
    """

    yuyv: np.ndarray
    width: int
    height: int
    trailer: tuple[float, ...] = ()


def is_frame_file(path: str | Path) -> bool:
    """Whether ``path``'s suffix is one of a frame dump (``FRAME_SUFFIXES``, any case)."""
    return Path(path).suffix.lower() in FRAME_SUFFIXES


def parse_size(text: str) -> tuple[int, int]:
    """``"320x240"`` as ``(320, 240)``; a ``ValueError`` for anything that is not an image
    size YUYV can hold (positive, the width even)."""
    match = re.fullmatch(r"\s*(\d{1,5})\s*[xX]\s*(\d{1,5})\s*", text)
    if not match:
        raise ValueError(f"{text!r} is not an image size like 320x240")
    width, height = int(match[1]), int(match[2])
    check_size((width, height))
    return width, height


def check_size(size: Sequence[int]) -> tuple[int, int]:
    """``size`` as ``(width, height)``, or a ``ValueError`` saying why YUYV cannot hold it."""
    if len(size) != 2 or not all(isinstance(v, int) and not isinstance(v, bool) for v in size):
        raise ValueError(f"an image size is two integers, width and height, not {size!r}")
    width, height = size
    if width <= 0 or height <= 0 or width % 2:
        raise ValueError(
            f"{width}x{height} is no YUYV image size (positive, the width even: YUYV pairs pixels)"
        )
    return width, height


def _trailer(data: bytes) -> tuple[float, ...] | None:
    """The numbers of an NBFRM trailer, or None when ``data`` is not one."""
    if not data or len(data) > MAX_TRAILER_BYTES:
        return None
    try:
        words = data.decode("ascii").split()
        values = tuple(float(w) for w in words)
    except (UnicodeDecodeError, ValueError):
        return None
    return values or None


def read_nbfrm(path: str | Path) -> RawFrame:
    """One NBFRM file (see the module docstring)."""
    path = Path(path)
    data = _read(path)
    for width, height in NBFRM_SIZES:
        image = 2 * width * height
        if len(data) > image:
            trailer = _trailer(data[image:])
            if trailer is not None:
                return _frame(data[:image], width, height, trailer)
    sizes = " or ".join(f"{2 * w * h:,} bytes ({w}x{h})" for w, h in NBFRM_SIZES)
    raise FrameFileError(
        f"{path}: not an NBFRM frame ({len(data):,} bytes): expected the YUYV image, "
        f"{sizes}, then an ASCII trailer of numbers"
    )


def read_plain(path: str | Path, size: Sequence[int] | None = None) -> RawFrame:
    """One plain YUYV dump of ``size`` ``(width, height)``, or of the size its byte count
    names among ``KNOWN_SIZES``."""
    path = Path(path)
    data = _read(path)
    if size is None:
        matching = [(w, h) for w, h in KNOWN_SIZES if 2 * w * h == len(data)]
        if not matching:
            known = ", ".join(f"{w}x{h}" for w, h in KNOWN_SIZES)
            raise FrameFileError(
                f"{path}: {len(data):,} bytes is no YUYV frame of a known size ({known}); "
                'give its size (size=WxH in the URI, "size": [W, H] in labels.json)'
            )
        width, height = matching[0]
    else:
        try:
            width, height = check_size(tuple(size))
        except ValueError as exc:
            raise FrameFileError(f"{path}: {exc}") from None
        if len(data) != 2 * width * height:
            raise FrameFileError(
                f"{path}: {len(data):,} bytes, but a {width}x{height} YUYV frame is "
                f"{2 * width * height:,}"
            )
    return _frame(data, width, height, ())


def read_frame_file(path: str | Path, size: Sequence[int] | None = None) -> RawFrame:
    """An NBFRM file or a plain dump, told apart by its suffix (``size``: a plain dump's)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == NBFRM_SUFFIX:
        return read_nbfrm(path)
    if suffix in PLAIN_SUFFIXES:
        return read_plain(path, size)
    raise FrameFileError(
        f"{path}: not a frame dump (the suffixes read are {', '.join(FRAME_SUFFIXES)}, in any case)"
    )


def _read(path: Path) -> bytes:
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise FrameFileError(f"{path}: no such frame file") from None
    except IsADirectoryError:
        raise FrameFileError(f"{path}: a directory, not a frame file") from None
    except OSError as exc:
        raise FrameFileError(f"{path}: cannot be read ({exc.strerror or exc})") from None


def _frame(data: bytes, width: int, height: int, trailer: tuple[float, ...]) -> RawFrame:
    yuyv = np.frombuffer(data, dtype=np.uint8).reshape(height, 2 * width).copy()
    return RawFrame(yuyv, width, height, trailer)


def _natural_key(path: Path) -> list[Any]:
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", str(path))]


def frame_files(spec: str | Path) -> list[Path]:
    """The frame dumps ``spec`` names, in natural order.

    ``spec`` is one file, a folder (its files with a frame dump's suffix, not its
    subfolders) or a glob pattern (``*``, ``?``, ``[...]``; ``**`` reaches into subfolders).
    """
    text = str(spec)
    path = Path(text)
    if glob.has_magic(text):
        files = [Path(p) for p in glob.glob(text, recursive=True) if Path(p).is_file()]
        if not files:
            raise FrameFileError(f"{text}: the pattern matches no file")
        unknown = [p for p in files if not is_frame_file(p)]
        if unknown:
            raise FrameFileError(
                f"{unknown[0]}: matched by {text} but not a frame dump "
                f"({', '.join(FRAME_SUFFIXES)})"
            )
    elif path.is_dir():
        files = [p for p in path.iterdir() if p.is_file() and is_frame_file(p)]
        if not files:
            raise FrameFileError(
                f"{path}: a folder without frame dumps ({', '.join(FRAME_SUFFIXES)})"
            )
    elif path.is_file():
        files = [path]
    else:
        raise FrameFileError(f"{path}: no such frame file or folder")
    return sorted(files, key=_natural_key)


class RawFramesCamera(Playback):
    """Frame dumps played back as a camera: one file per capture, at ``fps`` (or as fast as
    they are read), looping if asked. All frames must have one size: a dump of another size is
    a ``FrameFileError`` when it comes up. A dump has no controls, so ``apply`` refuses any.
    """

    no_controls = "is a set of frame dumps and cannot be re-exposed"

    def __init__(
        self,
        files: Sequence[Path],
        *,
        uri: str,
        size: tuple[int, int] | None = None,
        fps: float = 30.0,
        paced: bool = True,
        loop: bool = False,
    ) -> None:
        if not files:
            raise FrameFileError(f"{uri}: no frame files")
        self.files = list(files)
        self._size = size
        first = read_frame_file(self.files[0], size)
        self.info = CameraInfo(uri, "raw-frames", first.width, first.height, fps, ("file",))
        self.paced, self.loop = paced, loop
        self._next, self._pass = 0, 0
        self._first: RawFrame | None = first
        self._wall_start = time.monotonic()
        self._settings = CameraSettings()

    @property
    def size(self) -> tuple[int, int] | None:
        """The ``(width, height)`` the URI gave plain dumps (None: read off each file)."""
        return self._size

    @property
    def frame_count(self) -> int:
        """Frames in one pass."""
        return len(self.files)

    @property
    def settings(self) -> CameraSettings:
        return self._settings

    @property
    def selected(self) -> str:
        return "file"

    def select(self, name: str) -> None:
        self._check_open()
        if name != "file":
            raise CameraSelectError(f"unknown camera {name!r}; frame dumps have one: file")

    def capture(self, timeout: float = 1.0) -> Frame:
        """The next frame dump (paced at ``fps`` unless ``rate=fast``).

        Raises
        ------
        EndOfRecording
            After the last file (unless looping).
        FrameFileError
            A file is unreadable, short, or of another size than the first.
        """
        self._check_open()
        if self._next == len(self.files):
            if not self.loop:
                raise EndOfRecording(f"{self.info.uri}: end of the frame files")
            self._next, self._pass = 0, self._pass + 1
        k = self._next
        raw = self._first if k == 0 and self._first is not None else None
        self._first = None
        if raw is None:
            raw = read_frame_file(self.files[k], self._size)
        if (raw.width, raw.height) != (self.info.width, self.info.height):
            raise FrameFileError(
                f"{self.files[k]}: {raw.width}x{raw.height}, but the first frame "
                f"({self.files[0]}) is {self.info.width}x{self.info.height}"
            )
        self._next += 1
        count = self._pass * len(self.files) + k
        period_ns = round(1e9 / self.info.fps)
        if self.paced:
            wait = self._wall_start + count * period_ns / 1e9 - time.monotonic()
            if wait > 0:
                time.sleep(min(wait, max(timeout, 0.0)))
        return Frame(
            raw.yuyv, raw.width, raw.height, count * period_ns, count, "file", self._settings
        )
