"""Camera controls: one vocabulary for every backend, and the per-device ranges.

Every backend speaks the same control names (the thesis's camera parameters plus the usual
V4L2 ones). Values are in the device's own units (for instance exposure 0-255 on the simulated
NAO camera, 0-1023 on a real NAO V3): each backend says what its ranges are through
``control_info()``, and ``check_settings`` refuses a value outside them with a message naming
the control, the value and the range.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from hal.errors import ControlError

#: The control names, in the order they are shown and stored.
CONTROL_NAMES: tuple[str, ...] = (
    "exposure",
    "gain",
    "red_balance",
    "blue_balance",
    "brightness",
    "contrast",
    "saturation",
    "hue",
    "sharpness",
    "auto_exposure",
    "auto_white_balance",
    "auto_gain",
    "hflip",
    "vflip",
    "white_balance_temperature",  # kelvin; a webcam's or NAO V4's manual white balance
)

#: Controls that are switches rather than numbers.
BOOLEAN_CONTROLS: frozenset[str] = frozenset(
    {"auto_exposure", "auto_white_balance", "auto_gain", "hflip", "vflip"}
)


def _refuse_unknown(names: Mapping[str, Any]) -> None:
    unknown = sorted(repr(n) for n in set(names) - set(CONTROL_NAMES))
    if unknown:
        raise ControlError(
            f"unknown camera control {', '.join(unknown)}; "
            f"known controls: {', '.join(CONTROL_NAMES)}"
        )


@dataclass(frozen=True, slots=True)
class CameraSettings:
    """The camera's controls. ``None`` means "not set": the device keeps its current value.

    Numeric controls are integers in the device's units (see ``ControlInfo``); switches are
    booleans.
    """

    exposure: int | None = None
    gain: int | None = None
    red_balance: int | None = None
    blue_balance: int | None = None
    brightness: int | None = None
    contrast: int | None = None
    saturation: int | None = None
    hue: int | None = None
    sharpness: int | None = None
    auto_exposure: bool | None = None
    auto_white_balance: bool | None = None
    auto_gain: bool | None = None
    hflip: bool | None = None
    vflip: bool | None = None
    white_balance_temperature: int | None = None

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> CameraSettings:
        """Build settings from a mapping of control name to value, refusing unknown names."""
        _refuse_unknown(values)
        return cls(**dict(values))

    def as_dict(self, *, include_unset: bool = False) -> dict[str, int | bool | None]:
        """The controls as a dict in ``CONTROL_NAMES`` order (unset ones left out by default)."""
        items = ((name, getattr(self, name)) for name in CONTROL_NAMES)
        return {k: v for k, v in items if include_unset or v is not None}

    def replace(self, **changes: Any) -> CameraSettings:
        """A copy with some controls changed; unknown names raise ``ControlError``."""
        _refuse_unknown(changes)
        return dataclasses.replace(self, **changes)

    def merged_over(self, base: CameraSettings) -> CameraSettings:
        """These settings where set, ``base`` where these are unset."""
        changes: dict[str, Any] = self.as_dict()
        return dataclasses.replace(base, **changes)


@dataclass(frozen=True, slots=True)
class ControlInfo:
    """What a device accepts for one control.

    Attributes
    ----------
    name : str
        The control's name (one of ``CONTROL_NAMES``).
    minimum, maximum : int
        Inclusive range in the device's units (0 and 1 for switches).
    step : int
        Granularity: valid values are ``minimum + k * step``.
    default : int
        The value the device starts with.
    unit : str
        What one step means physically, for people (for example ``"1/255 frame"``).
    """

    name: str
    minimum: int
    maximum: int
    step: int = 1
    default: int = 0
    unit: str = ""

    @property
    def is_boolean(self) -> bool:
        return self.name in BOOLEAN_CONTROLS

    def describe_range(self) -> str:
        if self.is_boolean:
            return "true or false"
        text = f"{self.minimum}..{self.maximum}"
        return text if self.step == 1 else f"{text} in steps of {self.step}"

    def check(self, value: object) -> int | bool:
        """Return ``value`` if this control accepts it, else raise ``ControlError``."""
        if self.is_boolean:
            if not isinstance(value, bool):
                raise ControlError(f"control {self.name!r} takes true or false, not {value!r}")
            return value
        if isinstance(value, bool) or not isinstance(value, int):
            raise ControlError(
                f"control {self.name!r} takes an integer in {self.describe_range()}, not {value!r}"
            )
        if not self.minimum <= value <= self.maximum:
            raise ControlError(
                f"control {self.name!r}: {value} is out of range {self.describe_range()}"
            )
        if (value - self.minimum) % self.step:
            raise ControlError(
                f"control {self.name!r}: {value} is not on the grid {self.describe_range()}"
            )
        return value


def check_settings(
    settings: CameraSettings, infos: Mapping[str, ControlInfo], device: str
) -> CameraSettings:
    """Validate every set control of ``settings`` against a device's ``infos``.

    Raises
    ------
    ControlError
        If a set control is one the device lacks, or its value is out of range. The message
        names the device, the control and what it accepts.
    """
    for name, value in settings.as_dict().items():
        info = infos.get(name)
        if info is None:
            raise ControlError(
                f"{device} has no control {name!r}; its controls are: {', '.join(infos)}"
            )
        info.check(value)
    return settings


def coerce_settings(settings: CameraSettings | Mapping[str, Any]) -> CameraSettings:
    """Accept either ``CameraSettings`` or a mapping of control names (a partial update)."""
    if isinstance(settings, CameraSettings):
        return settings
    if isinstance(settings, Mapping):
        return CameraSettings.from_mapping(settings)
    raise ControlError(
        f"camera settings must be CameraSettings or a mapping of control names, "
        f"not {type(settings).__name__}"
    )


def refuse_writes(settings: CameraSettings | Mapping[str, Any], why: str) -> None:
    """For a camera without controls: accept an empty update, refuse any control, saying
    ``why`` (for example ``"file://run.mcap is a recording"``)."""
    update = coerce_settings(settings).as_dict()
    if update:
        raise ControlError(f"{why}: {', '.join(update)} cannot be set")
