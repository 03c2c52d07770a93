"""Reading a camera URI's query parameters, with one clear message for a bad value."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from hal.errors import CameraUriError
from hal.uri import CameraUri, emulator

#: The parameters of a device backend's ``emulate=1``: the ``sim://spl`` view its emulated
#: device shows (``hal.emulated.devices`` reads them).
EMULATED_VIEW = {
    "emulate": "0 or 1",
    "scenario": "with emulate=1: the sim://spl scenario",
    "seed": "with emulate=1: the sim://spl seed",
    "sensor": "with emulate=1: the sim://spl sensor (default or nao-v3)",
}


class UriParams:
    """Typed access to ``uri.params``; ``accepted`` maps each name to what it expects."""

    def __init__(self, uri: CameraUri, accepted: Mapping[str, str]) -> None:
        self.uri = uri
        self.accepted = accepted

    def error(self, name: str, expected: str | None = None) -> CameraUriError:
        return CameraUriError(
            f"camera URI {self.uri.text!r}: {name}={self.uri.params.get(name)!r} is not valid; "
            f"expected {expected or self.accepted[name]}"
        )

    def parsed(
        self,
        name: str,
        parse: Callable[[str], Any],
        default: Any,
        valid: Callable[[Any], bool] = lambda _: True,
    ) -> Any:
        text = self.uri.params.get(name)
        if text is None:
            return default
        try:
            value = parse(text)
        except (ValueError, KeyError):
            raise self.error(name) from None
        if not valid(value):
            raise self.error(name)
        return value

    def text(self, name: str, default: str) -> str:
        return self.parsed(name, str, default, bool)

    def integer(self, name: str, default: int, low: int, high: int | None = None) -> int:
        return self.parsed(name, int, default, lambda v: v >= low and (high is None or v <= high))

    def number(self, name: str, default: float, valid: Callable[[float], bool]) -> float:
        return self.parsed(name, float, default, lambda v: math.isfinite(v) and valid(v))

    def flag(self, name: str, default: bool = False) -> bool:
        return self.parsed(name, int, int(default), lambda v: v in (0, 1)) == 1

    def emulated(self, backend: str) -> Any:
        """With ``emulate=1``, the system calls of ``backend``'s emulated kernel
        (``hal.uri.emulator``); else None, refusing the view's parameters (``EMULATED_VIEW``)."""
        if self.flag("emulate"):
            return emulator(backend)(self.uri)
        given = [k for k in EMULATED_VIEW if k != "emulate" and k in self.uri.params]
        if given:
            raise self.error(given[0], "only with emulate=1")
        return None

    def choice(self, name: str, options: Sequence[str], default: str) -> str:
        return self.parsed(name, str, default, lambda v: v in options)

    def stream(self) -> dict[str, Any]:
        """``width``, ``height``, ``fps``, ``buffers`` and ``zero_copy`` of a V4L2 camera."""
        return {
            "width": self.integer("width", 640, 2),
            "height": self.integer("height", 480, 1),
            "fps": self.number("fps", 30.0, lambda v: v > 0),
            "buffers": self.integer("buffers", 4, 2, 32),
            "zero_copy": self.flag("zero_copy"),
        }
