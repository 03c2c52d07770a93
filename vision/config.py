"""The configuration file (thesis section 3.2 and Appendix A ``Config``).

One file holds the camera settings and, for each colour class, its bit in the index image and
its hue, saturation and value ranges, plus an optional white-reference rectangle (where the
camera calibration looks for white) and regions of the image to ignore. Rectangles are in
pixels of the full-resolution camera image.

Two encodings carry exactly the same content:

* **TOML**, for people (canonical; ``.toml``). Hue is in degrees 0..359 and a range whose
  minimum is above its maximum wraps through 0 (``hue = [340, 20]`` is red); saturation and
  value are 0..255.
* **Binary**, compact, for the robot (``.bin`` or ``.conf``): a versioned header and a CRC-32
  checksum, so a truncated or corrupted file is refused rather than half-read.

The optional ``[calibrated_on]`` table records the camera the settings were calibrated on (its
backend, card and kernel driver, and the ranges of its controls), so a command that applies the
settings to another camera can say so (``vision.camera_fit``). It came with format version 2;
version 1 files, which cannot hold it, still load.

Both decode into the same plain structure and go through one validator, so a file is accepted
in one encoding exactly when it is accepted in the other, and ``TOML -> binary -> TOML`` gives
the same bytes back. Saves are atomic (see ``common.atomic``).
"""

from __future__ import annotations

import re
import struct
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from common.atomic import atomic_write
from common.datafile import Checker, parse_toml, toml_document
from hal.settings import BOOLEAN_CONTROLS, CONTROL_NAMES, CameraSettings
from vision.errors import ConfigError

FORMAT_NAME = "humanoid-vision-config"
FORMAT_VERSION = 2
READABLE_VERSIONS = (1, 2)  # 2 added [calibrated_on] and white_balance_temperature
#: The controls a version 1 binary file stores (a fixed list; version 2 stores them all).
V1_CONTROL_NAMES = CONTROL_NAMES[:14]
MAX_CLASSES = 8  # one bit each in the uint8 index image
TOML_SUFFIXES = (".toml",)
BINARY_SUFFIXES = (".bin", ".conf")

_MAGIC = b"HVCF"
_HEADER = struct.Struct("<4sHHI")  # magic, version, reserved, payload length
_CRC = struct.Struct("<I")
_NAME_RE = re.compile(r"^[a-z][a-z0-9_-]{0,31}$")


@dataclass(frozen=True, slots=True)
class Rect:
    """A rectangle in full-resolution image pixels: top-left corner and size."""

    x: int
    y: int
    width: int
    height: int


def in_hue_window(hue: np.ndarray, window: tuple[int, int]) -> np.ndarray:
    """Where ``hue`` (degrees) lies in ``window`` (inclusive; ``window[0] > window[1]`` wraps
    through 0)."""
    lo, hi = window
    inside: np.ndarray = (hue >= lo) & (hue <= hi) if lo <= hi else (hue >= lo) | (hue <= hi)
    return inside


@dataclass(frozen=True, slots=True)
class ColourClass:
    """A colour of interest: its bit in the index image and its HSV box.

    ``hue`` is in degrees (0..359; ``hue[0] > hue[1]`` wraps through 0), ``saturation`` and
    ``value`` in 0..255; all bounds inclusive.
    """

    name: str
    bit: int
    hue: tuple[int, int]
    saturation: tuple[int, int]
    value: tuple[int, int]

    @property
    def mask(self) -> int:
        """The class's bit as a mask (``1 << bit``)."""
        return 1 << self.bit

    def contains(self, hsv: np.ndarray) -> np.ndarray:
        """Which HSV values ``(..., 3)`` (H degrees, S and V 0..255) fall in this class."""
        h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
        in_hue = in_hue_window(h, self.hue)
        in_s = (s >= self.saturation[0]) & (s <= self.saturation[1])
        inside: np.ndarray = in_hue & in_s & (v >= self.value[0]) & (v <= self.value[1])
        return inside


@dataclass(frozen=True, slots=True)
class CameraRecord:
    """The camera a configuration's settings were calibrated on.

    Attributes
    ----------
    backend : str
        ``hal.CameraInfo.driver``: ``"sim"``, ``"nao"``, ``"uvc"``.
    card : str
        What the device called itself (V4L2's card name).
    driver : str
        The kernel driver's name (empty for the simulator).
    ranges : tuple of (str, int, int)
        Each numeric control's name, minimum and maximum, in ``CONTROL_NAMES`` order.
    """

    backend: str
    card: str = ""
    driver: str = ""
    ranges: tuple[tuple[str, int, int], ...] = ()


@dataclass(frozen=True, slots=True)
class Config:
    """A validated configuration. Build one with ``load_config``, ``from_toml`` or
    ``default_config``; change it with ``dataclasses.replace`` and save with ``save_config``."""

    camera: CameraSettings = field(default_factory=CameraSettings)
    colours: tuple[ColourClass, ...] = ()
    white_reference: Rect | None = None
    ignore: tuple[Rect, ...] = ()
    calibrated_on: CameraRecord | None = None

    def colour(self, name: str) -> ColourClass:
        """The colour class called ``name``."""
        for c in self.colours:
            if c.name == name:
                return c
        raise KeyError(f"no colour class {name!r}; classes: {', '.join(self.names)}")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.colours)


# --- validation: plain data -> Config ----------------------------------------------------------


class _Checker(Checker):
    """The shared checks (``common.datafile.Checker``) raising ``ConfigError``, and rectangles."""

    def __init__(self, source: str) -> None:
        super().__init__(source, ConfigError)

    def rect(self, value: Any, where: str) -> Rect:
        t = self.table(value, where, ("x", "y", "width", "height"))
        missing = [k for k in ("x", "y", "width", "height") if k not in t]
        if missing:
            raise self.fail(
                where,
                f"missing {', '.join(missing)}",
                "a rectangle needs x, y, width and height in pixels",
            )
        return Rect(
            self.integer(t["x"], f"{where}.x", 0, 65535),
            self.integer(t["y"], f"{where}.y", 0, 65535),
            self.integer(t["width"], f"{where}.width", 1, 65535),
            self.integer(t["height"], f"{where}.height", 1, 65535),
        )


_TOP_KEYS = (
    "format",
    "version",
    "camera",
    "calibrated_on",
    "white_reference",
    "ignore",
    "colours",
)
_RECORD_KEYS = ("backend", "card", "driver", "ranges")
_TEXT_MAX = 64
_COLOUR_KEYS = ("bit", "hue", "saturation", "value")


def config_from_data(data: Mapping[str, Any], source: str) -> Config:
    """Validate a decoded configuration (nested dicts and lists) and build a ``Config``.

    Raises
    ------
    ConfigError
        Naming ``source``, the offending field and the fix.
    """
    check = _Checker(source)
    top = check.table(data, "top level", _TOP_KEYS)
    version = _version(check, top)
    record = None
    if "calibrated_on" in top:
        if version < 2:
            raise check.fail(
                "calibrated_on", "needs format version 2", "write version = 2 at the top"
            )
        record = _camera_record(check, top["calibrated_on"])
    # In the file's order, so that of two faults the first is the one named.
    camera = _camera_settings(check, top.get("camera", {}))
    white = top.get("white_reference")
    white_reference = None if white is None else check.rect(white, "white_reference")
    ignore = _ignored_regions(check, top.get("ignore", []))
    colours = _colour_classes(check, top.get("colours", {}))
    return Config(CameraSettings.from_mapping(camera), colours, white_reference, ignore, record)


def _version(check: _Checker, top: Mapping[str, Any]) -> int:
    """The file's format version, once its format is this one's and the version readable."""
    if top.get("format") != FORMAT_NAME:
        raise check.fail(
            "format",
            f"expected {FORMAT_NAME!r}, found {top.get('format')!r}",
            f'start the file with format = "{FORMAT_NAME}"',
        )
    version = top.get("version")
    if isinstance(version, bool) or version not in READABLE_VERSIONS:
        newer = isinstance(version, int) and not isinstance(version, bool) and version > 2
        raise check.fail(
            "version",
            f"unsupported version {version!r}",
            "this file was written by a newer release; upgrade humanoid-vision"
            if newer
            else f"this release reads versions {', '.join(map(str, READABLE_VERSIONS))}",
        )
    return int(version)


def _camera_settings(check: _Checker, data: Any) -> dict[str, int | bool]:
    """The ``[camera]`` table: each control a known one, switches true or false, the rest
    whole numbers."""
    camera_data = check.table(data, "camera", CONTROL_NAMES)
    camera: dict[str, int | bool] = {}
    for name, value in camera_data.items():
        where = f"camera.{name}"
        if name in BOOLEAN_CONTROLS:
            if not isinstance(value, bool):
                raise check.fail(where, f"{value!r} is not true or false", "write true or false")
            camera[name] = value
        else:
            camera[name] = check.integer(value, where, -(2**31), 2**31 - 1)
    return camera


def _ignored_regions(check: _Checker, data: Any) -> tuple[Rect, ...]:
    """The ``[[ignore]]`` rectangles, at most 255."""
    if not isinstance(data, list):
        raise check.fail(
            "ignore", "expected a list of rectangles", "write each region as an [[ignore]] table"
        )
    if len(data) > 255:
        raise check.fail("ignore", f"{len(data)} regions", "use at most 255")
    return tuple(check.rect(r, f"ignore[{i}]") for i, r in enumerate(data))


def _colour_classes(check: _Checker, data: Any) -> tuple[ColourClass, ...]:
    """The ``[colours.NAME]`` tables, each with its own bit, sorted by bit."""
    if not isinstance(data, Mapping):
        raise check.fail(
            "colours",
            f"expected a table of colour classes, found {type(data).__name__}",
            "write each class as a [colours.NAME] table with bit, hue, saturation and value",
        )
    if len(data) > MAX_CLASSES:
        raise check.fail(
            "colours",
            f"{len(data)} classes",
            f"the index image has {MAX_CLASSES} bits: use at most {MAX_CLASSES}",
        )
    colours = []
    seen_bits: dict[int, str] = {}
    for name, spec in data.items():
        colour = _colour_class(check, name, spec, seen_bits)
        seen_bits[colour.bit] = name
        colours.append(colour)
    colours.sort(key=lambda c: c.bit)
    return tuple(colours)


def _colour_class(
    check: _Checker, name: Any, spec: Any, seen_bits: Mapping[int, str]
) -> ColourClass:
    """One ``[colours.NAME]`` table: a valid name, a bit no class before it took, hue,
    saturation and value."""
    where = f"colours.{name}" if str(name).isprintable() else f"colours.{name!r}"
    if not isinstance(name, str) or not _NAME_RE.fullmatch(name):
        raise check.fail(
            where,
            f"{name!r} is not a valid class name",
            "use 1-32 lower-case letters, digits, '-' or '_', starting with a letter",
        )
    t = check.table(spec, where, _COLOUR_KEYS)
    missing = [k for k in _COLOUR_KEYS if k not in t]
    if missing:
        raise check.fail(
            where,
            f"missing {', '.join(missing)}",
            "a colour class needs bit, hue, saturation and value",
        )
    bit = check.integer(t["bit"], f"{where}.bit", 0, MAX_CLASSES - 1)
    if bit in seen_bits:
        raise check.fail(
            f"{where}.bit",
            f"bit {bit} is already used by {seen_bits[bit]!r}",
            "give every class its own bit",
        )
    hue = check.pair(
        t["hue"],
        f"{where}.hue",
        0,
        359,
        " (degrees; [min, max] with min > max wraps through 0)",
    )
    sat = check.pair(t["saturation"], f"{where}.saturation", 0, 255, "")
    val = check.pair(t["value"], f"{where}.value", 0, 255, "")
    for label, (lo, hi) in (("saturation", sat), ("value", val)):
        if lo > hi:
            raise check.fail(
                f"{where}.{label}",
                f"minimum {lo} is above maximum {hi}",
                "swap them (only hue ranges may wrap)",
            )
    return ColourClass(name, bit, hue, sat, val)


def _text(check: Checker, value: Any, where: str) -> str:
    if not isinstance(value, str) or len(value) > _TEXT_MAX or not value.isprintable():
        raise check.fail(
            where, f"{value!r} is not a name", f"give printable text of at most {_TEXT_MAX}"
        )
    return value


def _camera_record(check: Checker, value: Any) -> CameraRecord:
    t = check.table(value, "calibrated_on", _RECORD_KEYS)
    if "backend" not in t:
        raise check.fail("calibrated_on", "missing backend", 'write backend = "nao" (or sim, uvc)')
    ranges_data = check.table(t.get("ranges", {}), "calibrated_on.ranges", CONTROL_NAMES)
    ranges = []
    for name in CONTROL_NAMES:  # canonical order
        if name in ranges_data:
            lo, hi = check.pair(
                ranges_data[name], f"calibrated_on.ranges.{name}", -(2**31), 2**31 - 1, ""
            )
            if lo > hi:
                raise check.fail(
                    f"calibrated_on.ranges.{name}",
                    f"minimum {lo} is above maximum {hi}",
                    "swap them",
                )
            ranges.append((name, lo, hi))
    return CameraRecord(
        _text(check, t["backend"], "calibrated_on.backend"),
        _text(check, t.get("card", ""), "calibrated_on.card"),
        _text(check, t.get("driver", ""), "calibrated_on.driver"),
        tuple(ranges),
    )


def config_to_data(config: Config) -> dict[str, Any]:
    """The plain-data form of a configuration (the inverse of ``config_from_data``)."""
    data: dict[str, Any] = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "camera": config.camera.as_dict(),
    }
    if config.calibrated_on is not None:
        r = config.calibrated_on
        data["calibrated_on"] = {
            "backend": r.backend,
            "card": r.card,
            "driver": r.driver,
            "ranges": {name: [lo, hi] for name, lo, hi in r.ranges},
        }
    if config.white_reference is not None:
        data["white_reference"] = _rect_data(config.white_reference)
    data["ignore"] = [_rect_data(r) for r in config.ignore]
    data["colours"] = {
        c.name: {
            "bit": c.bit,
            "hue": list(c.hue),
            "saturation": list(c.saturation),
            "value": list(c.value),
        }
        for c in sorted(config.colours, key=lambda c: c.bit)  # canonical order: by bit
    }
    return data


def _rect_data(r: Rect) -> dict[str, int]:
    return {"x": r.x, "y": r.y, "width": r.width, "height": r.height}


# --- TOML --------------------------------------------------------------------------------------


def from_toml(text: str, source: str = "<string>") -> Config:
    """A configuration from its TOML text, validated (``common.datafile.parse_toml`` reads the
    TOML; ``from_binary`` is the same for the binary encoding)."""
    return config_from_data(parse_toml(text, source, ConfigError), source)


def to_toml(config: Config) -> str:
    """The canonical TOML text of a configuration (stable: same config, same bytes)."""
    data = config_to_data(config)
    tables = [("camera", data["camera"], "")]
    if "calibrated_on" in data:
        record = dict(data["calibrated_on"])
        ranges = record.pop("ranges")
        tables.append(("calibrated_on", record, "The camera these settings were calibrated on."))
        tables.append(("calibrated_on.ranges", ranges, ""))
    if "white_reference" in data:
        tables.append(
            (
                "white_reference",
                data["white_reference"],
                "Where the camera calibration looks for a white object.",
            )
        )
    tables += [("[ignore]", rect, "") for rect in data["ignore"]]
    tables += [(f"colours.{name}", spec, "") for name, spec in data["colours"].items()]
    return toml_document(
        {"format": FORMAT_NAME, "version": FORMAT_VERSION},
        tables,
        comments=[
            "Vision configuration: camera settings and colour classes (thesis section 3.2).",
            "Colour ranges: hue in degrees 0..359 (min > max wraps through 0), saturation and",
            "value 0..255, bounds inclusive. Rectangles in full-resolution image pixels.",
        ],
    )


# --- binary ------------------------------------------------------------------------------------


def to_binary(config: Config) -> bytes:
    """The compact binary encoding: header, payload, CRC-32 of both."""
    camera = config.camera.as_dict(include_unset=True)
    present = sum(1 << i for i, name in enumerate(CONTROL_NAMES) if camera[name] is not None)
    payload = bytearray(struct.pack("<H", present))
    payload += struct.pack(f"<{len(CONTROL_NAMES)}i", *(int(camera[n] or 0) for n in CONTROL_NAMES))
    payload += struct.pack("<B", len(config.colours))
    for c in config.colours:
        name = c.name.encode()
        payload += struct.pack("<B", len(name)) + name
        payload += struct.pack("<BHHBBBB", c.bit, *c.hue, *c.saturation, *c.value)
    white = [config.white_reference] if config.white_reference else []
    payload += struct.pack("<BB", len(white), len(config.ignore))
    for r in white + list(config.ignore):
        payload += struct.pack("<HHHH", r.x, r.y, r.width, r.height)
    record = config.calibrated_on
    payload += struct.pack("<B", record is not None)
    if record is not None:
        for text in (record.backend, record.card, record.driver):
            encoded = text.encode()
            payload += struct.pack("<B", len(encoded)) + encoded
        payload += struct.pack("<B", len(record.ranges))
        for control, lo, hi in record.ranges:
            payload += struct.pack("<Bii", CONTROL_NAMES.index(control), lo, hi)
    body = _HEADER.pack(_MAGIC, FORMAT_VERSION, 0, len(payload)) + bytes(payload)
    return body + _CRC.pack(zlib.crc32(body))


def from_binary(blob: bytes, source: str = "<bytes>") -> Config:
    """Decode and validate the binary encoding.

    Raises
    ------
    ConfigError
        Wrong magic, unsupported version, bad length or checksum, or invalid content.
    """
    fix = "restore it from its TOML file with 'vision config convert FILE.toml FILE.bin'"
    if len(blob) < _HEADER.size + _CRC.size or blob[:4] != _MAGIC:
        raise ConfigError(
            f"{source}: not a binary vision config (bad magic or too short); "
            "give a .toml file or a file written by 'vision config convert'"
        )
    _, version, _, length = _HEADER.unpack_from(blob)
    if version not in READABLE_VERSIONS:
        raise ConfigError(
            f"{source}: binary config version {version}, this release reads versions "
            f"{', '.join(map(str, READABLE_VERSIONS))}; convert it with the release that wrote it"
        )
    if len(blob) != _HEADER.size + length + _CRC.size:
        raise ConfigError(
            f"{source}: {len(blob)} bytes, the header says "
            f"{_HEADER.size + length + _CRC.size}: the file is truncated or "
            f"padded; {fix}"
        )
    body, (crc,) = blob[: -_CRC.size], _CRC.unpack_from(blob, len(blob) - _CRC.size)
    if zlib.crc32(body) != crc:
        raise ConfigError(f"{source}: checksum mismatch, the file is corrupted; {fix}")
    try:
        data = _decode_payload(memoryview(body)[_HEADER.size :], version)
    except (struct.error, UnicodeDecodeError, IndexError, ValueError) as exc:
        raise ConfigError(f"{source}: malformed payload ({exc}); {fix}") from None
    return config_from_data(data, source)


def _decode_payload(p: memoryview, version: int = FORMAT_VERSION) -> dict[str, Any]:
    pos = 0

    def text() -> str:
        nonlocal pos
        (n,) = take("B")
        raw = bytes(p[pos : pos + n])
        if len(raw) != n:
            raise IndexError("a name runs past the end")
        pos += n
        return raw.decode()

    def take(fmt: str) -> tuple[Any, ...]:
        nonlocal pos
        s = struct.Struct("<" + fmt)
        values = s.unpack_from(p, pos)
        pos += s.size
        return values

    names = CONTROL_NAMES if version >= 2 else V1_CONTROL_NAMES
    (present,) = take("H")
    values = take(f"{len(names)}i")
    camera = {}
    for i, name in enumerate(names):
        if present >> i & 1:
            camera[name] = bool(values[i]) if name in BOOLEAN_CONTROLS else values[i]
    colours = {}
    (count,) = take("B")
    for _ in range(count):
        (n,) = take("B")
        name = bytes(p[pos : pos + n]).decode()
        if len(name) != n:
            raise IndexError("colour name runs past the end")
        pos += n
        bit, h0, h1, s0, s1, v0, v1 = take("BHHBBBB")
        if name in colours:
            raise ValueError(f"colour class {name!r} appears twice")
        colours[name] = {"bit": bit, "hue": [h0, h1], "saturation": [s0, s1], "value": [v0, v1]}
    has_white, n_ignore = take("BB")
    if has_white > 1:
        raise IndexError("white-reference flag is neither 0 nor 1")
    rects = [
        dict(zip(("x", "y", "width", "height"), take("HHHH"), strict=True))
        for _ in range(has_white + n_ignore)
    ]
    record: dict[str, Any] | None = None
    if version >= 2:
        (has_record,) = take("B")
        if has_record > 1:
            raise IndexError("camera-record flag is neither 0 nor 1")
        if has_record:
            ranges: dict[str, list[int]] = {}
            record = {"backend": text(), "card": text(), "driver": text(), "ranges": ranges}
            (n_ranges,) = take("B")
            for _ in range(n_ranges):
                index, lo, hi = take("Bii")
                if index >= len(CONTROL_NAMES):
                    raise IndexError(f"control number {index} is unknown")
                name = CONTROL_NAMES[index]
                if name in ranges:
                    raise ValueError(f"the range of {name} appears twice")
                ranges[name] = [lo, hi]
    if pos != len(p):
        raise IndexError("trailing bytes after the last rectangle")
    data: dict[str, Any] = {"format": FORMAT_NAME, "version": version, "camera": camera}
    if record is not None:
        data["calibrated_on"] = record
    if has_white:
        data["white_reference"] = rects.pop(0)
    data["ignore"] = rects
    data["colours"] = colours
    return data


# --- files -------------------------------------------------------------------------------------


def load_config(path: str | Path) -> Config:
    """Read a configuration file in either encoding (recognised by content, not name)."""
    try:
        path = Path(path)
        blob = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror}); check the path") from None
    except (ValueError, TypeError) as exc:  # a NUL byte in the path, not a path at all
        raise ConfigError(f"{path!r}: not a usable path ({exc})") from None
    if blob.startswith(_MAGIC):
        return from_binary(blob, str(path))
    try:
        text = blob.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(
            f"{path}: neither TOML text nor a binary vision config; "
            "give a .toml file or one written by 'vision config convert'"
        ) from None
    return from_toml(text, str(path))


def encoding_for(path: str | Path) -> str:
    """``"toml"`` or ``"binary"`` from a file name's suffix."""
    suffix = Path(path).suffix.lower()
    if suffix in TOML_SUFFIXES:
        return "toml"
    if suffix in BINARY_SUFFIXES:
        return "binary"
    raise ConfigError(
        f"{path}: unknown config suffix {suffix!r}; use "
        f"{' or '.join(TOML_SUFFIXES + BINARY_SUFFIXES)}"
    )


def encode(config: Config, encoding: str) -> bytes:
    return to_toml(config).encode() if encoding == "toml" else to_binary(config)


def save_config(config: Config, path: str | Path) -> None:
    """Write a configuration atomically, in the encoding its suffix names.

    The old file, if any, stays intact until the new one is completely on disk.
    """
    data = encode(config, encoding_for(path))
    try:
        atomic_write(path, data)
    except OSError as exc:
        raise ConfigError(
            f"{path}: cannot write ({exc.strerror}); the old file, if any, is unchanged"
        ) from None


def default_config_text() -> str:
    """The packaged default configuration, calibrated for the simulated SPL field."""
    return resources.files("vision").joinpath("data/default.toml").read_text()


def default_config() -> Config:
    return from_toml(default_config_text(), "packaged default.toml")
