"""Camera URIs: parsing, the registry of schemes, and ``open_camera``.

A backend registers its scheme with ``register_scheme``, naming the module and function that
open it, so that importing ``hal`` stays cheap and a backend's dependencies load only when a
URI of its scheme is opened.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from urllib.parse import parse_qsl, urlsplit

from hal.camera import Camera
from hal.errors import CameraUriError


@dataclass(frozen=True, slots=True)
class CameraUri:
    """A parsed camera URI: ``scheme://host/path?key=value&...``."""

    text: str
    scheme: str
    host: str
    path: str
    params: Mapping[str, str]


@dataclass(frozen=True, slots=True)
class _Scheme:
    target: str  # "module:function"
    summary: str


_SCHEMES: dict[str, _Scheme] = {}


def register_scheme(scheme: str, target: str, summary: str) -> None:
    """Register ``scheme`` to be opened by ``target`` (``"package.module:function"``).

    The function is called with a ``CameraUri`` and returns a ``Camera``.
    """
    _SCHEMES[scheme] = _Scheme(target, summary)


def schemes() -> dict[str, str]:
    """The registered schemes and a one-line summary of each."""
    return {name: s.summary for name, s in sorted(_SCHEMES.items())}


def parse_uri(text: str) -> CameraUri:
    """Split a camera URI, refusing what is malformed with a message that shows the form."""
    known = ", ".join(f"{name}://" for name in sorted(_SCHEMES))
    if not isinstance(text, str) or "://" not in text:
        raise CameraUriError(
            f"camera URI {text!r} is malformed: expected SCHEME://..., "
            f"for example sim://spl?scenario=static-ball; known schemes: {known}"
        )
    parts = urlsplit(text)
    if not parts.scheme:
        raise CameraUriError(f"camera URI {text!r} has no scheme; known schemes: {known}")
    if parts.fragment:
        raise CameraUriError(f"camera URI {text!r}: a '#' fragment means nothing here")
    try:
        pairs = parse_qsl(parts.query, keep_blank_values=True, strict_parsing=bool(parts.query))
    except ValueError as exc:
        raise CameraUriError(
            f"camera URI {text!r}: the query must be key=value pairs joined by '&' ({exc})"
        ) from None
    params: dict[str, str] = {}
    for key, value in pairs:
        if key in params:
            raise CameraUriError(f"camera URI {text!r}: parameter {key!r} is given twice")
        params[key] = value
    return CameraUri(text, parts.scheme.lower(), parts.netloc, parts.path, params)


def open_camera(uri: str) -> Camera:
    """Open the camera a URI names.

    Parameters
    ----------
    uri : str
        For example ``sim://spl?scenario=static-ball&seed=1``. See ``schemes()`` for the
        registered schemes.

    Raises
    ------
    CameraUriError
        The URI is malformed, its scheme is unknown, or the backend refuses its parameters.
    """
    parsed = parse_uri(uri)
    scheme = _SCHEMES.get(parsed.scheme)
    if scheme is None:
        known = ", ".join(f"{name}:// ({s})" for name, s in schemes().items())
        raise CameraUriError(
            f"camera URI {uri!r}: unknown scheme {parsed.scheme!r}; known schemes: {known}"
        )
    module_name, _, function_name = scheme.target.partition(":")
    opener: Callable[[CameraUri], Camera] = getattr(
        importlib.import_module(module_name), function_name
    )
    return opener(parsed)


def check_params(uri: CameraUri, accepted: Mapping[str, str]) -> None:
    """Refuse parameters a backend does not know, listing the ones it does with their meaning."""
    unknown = sorted(set(uri.params) - set(accepted))
    if unknown:
        listing = "; ".join(f"{k} ({v})" for k, v in accepted.items())
        raise CameraUriError(
            f"camera URI {uri.text!r}: unknown parameter {', '.join(map(repr, unknown))}; "
            f"accepted: {listing}"
        )
