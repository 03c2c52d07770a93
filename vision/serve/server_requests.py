"""What a frame-server client may ask (``vision serve``): the requests of protocol version 1
and their check.

A client's text message is one JSON object with a ``type`` and an optional ``id`` (echoed in
the reply). ``parse_request`` takes it as a request or raises ``Malformed`` saying what is
wrong, and the server then closes that connection. It checks the form only (types, ranges of
the protocol itself); whether a well-formed request can be done (a class the configuration
has, a pixel inside the frame) is the server's to answer with ``ok: false``.
"""

from __future__ import annotations

from typing import Any

from common.datafile import loads_json

#: The streams a client may subscribe to (``frame``, the JSON record, always comes).
STREAMS = ("frame", "raw", "index", "painted")
REQUESTS = (
    "subscribe",
    "freeze",
    "pixel",
    "histograms",
    "set_class",
    "widen",
    "region",
    "auto",
    "save",
    "record",
)


class Malformed(ValueError):
    """A client message that is not a request of this protocol."""


def _int(request: dict[str, Any], key: str, lo: int, hi: int) -> int:
    value = request.get(key)
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise Malformed(f"{request['type']}: {key} must be a whole number {lo}..{hi}")
    return value


def _pair(value: Any, what: str) -> tuple[int, int]:
    if (
        not isinstance(value, list)
        or len(value) != 2
        or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)
    ):
        raise Malformed(f"{what} must be [min, max] as whole numbers")
    return value[0], value[1]


def parse_request(text: str) -> dict[str, Any]:
    """A client's text message as a request, or ``Malformed`` saying what is wrong with it."""
    try:
        request = loads_json(text)
    except ValueError as exc:
        raise Malformed(f"not JSON ({exc})") from None
    if not isinstance(request, dict):
        raise Malformed(f"a request is a JSON object, got {type(request).__name__}")
    kind = request.get("type")
    if kind not in REQUESTS:
        raise Malformed(f"unknown request type {kind!r}; types: {', '.join(REQUESTS)}")
    if "name" in request and not isinstance(request["name"], str):
        raise Malformed(f"{kind}: name must be text")
    if kind == "subscribe":
        streams = request.get("streams", [])
        if not isinstance(streams, list) or not all(s in STREAMS for s in streams):
            raise Malformed(f"subscribe: streams must be a list of {', '.join(STREAMS)}")
        if request.get("raw_format", "jpeg") not in ("jpeg", "png"):
            raise Malformed("subscribe: raw_format must be jpeg or png")
        if "quality" in request:
            _int(request, "quality", 1, 100)
        if "max_fps" in request:
            _int(request, "max_fps", 0, 120)
    elif kind in ("freeze", "record"):
        if not isinstance(request.get("on"), bool):
            raise Malformed(f"{kind}: on must be true or false")
    elif kind in ("pixel", "widen") or (kind == "auto" and request.get("what") == "ball"):
        _int(request, "x", 0, 65535)
        _int(request, "y", 0, 65535)
    if kind == "set_class":
        for key in ("hue", "saturation", "value"):
            if key in request:
                _pair(request[key], f"set_class: {key}")
    elif kind == "region":
        rect = request.get("rect")
        if (
            not isinstance(rect, list)
            or len(rect) != 4
            or not all(isinstance(v, int) and not isinstance(v, bool) for v in rect)
        ):
            raise Malformed("region: rect must be [x0, y0, x1, y1] as whole numbers")
    elif kind == "auto" and request.get("what") not in ("field", "white", "ball", "all"):
        raise Malformed("auto: what must be field, white, ball or all")
    if kind in ("set_class", "widen", "region") and "name" not in request:
        raise Malformed(f"{kind}: name the colour class")
    return request
