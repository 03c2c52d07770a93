"""Camera URIs: parsing, the registry of schemes, and ``open_camera``.

A backend registers its scheme with ``register_scheme``, naming the module and function that
open it, so that importing ``hal`` stays cheap and a backend's dependencies load only when a
URI of its scheme is opened. ``hal``'s own backends (``nao``, ``uvc``, ``file``) register in
``hal/__init__.py``. Code that ``hal`` must not import — the simulator — registers itself
through package metadata instead: an entry point in the group ``humanoid_vision.cameras``
whose object is a ``(scheme, "module:function", summary)`` triple, read the first time a URI is
parsed. The ``emulate=1`` parameter of a real backend is served the same way, by an entry point
in ``humanoid_vision.emulators`` named after the backend (``emulator``).
"""

from __future__ import annotations

import importlib
import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any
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
_discovered = False

#: Entry-point groups through which code outside ``hal`` plugs into it.
CAMERA_PLUGINS = "humanoid_vision.cameras"
EMULATOR_PLUGINS = "humanoid_vision.emulators"


def _discover() -> None:
    """Register the schemes installed packages declare (once; explicit registrations win)."""
    global _discovered
    if _discovered:
        return
    _discovered = True
    for point in entry_points(group=CAMERA_PLUGINS):
        try:
            scheme, target, summary = point.load()
        except Exception as exc:  # a broken plugin must not break every other scheme
            logging.getLogger(__name__).warning("camera plugin %s: %r", point.value, exc)
            continue
        _SCHEMES.setdefault(scheme, _Scheme(target, summary))


def emulator(backend: str) -> Callable[[CameraUri], Any]:
    """The ``emulate=1`` hook installed for ``backend`` (``"nao"``, ``"uvc"``): called with the
    URI, it returns the ``hal.syscalls.Syscalls`` layer with that backend's emulated devices."""
    for point in entry_points(group=EMULATOR_PLUGINS):
        if point.name == backend:
            hook: Callable[[CameraUri], Any] = point.load()
            return hook
    raise CameraUriError(
        f"emulate=1: no emulator for {backend}:// is installed (entry point group "
        f"{EMULATOR_PLUGINS!r}); reinstall the package"
    )


def register_scheme(scheme: str, target: str, summary: str) -> None:
    """Register ``scheme`` to be opened by ``target`` (``"package.module:function"``).

    The function is called with a ``CameraUri`` and returns a ``Camera``.
    """
    _SCHEMES[scheme] = _Scheme(target, summary)


def schemes() -> dict[str, str]:
    """The registered schemes and a one-line summary of each."""
    _discover()
    return {name: s.summary for name, s in sorted(_SCHEMES.items())}


def parse_uri(text: str) -> CameraUri:
    """Split a camera URI, refusing what is malformed with a message that shows the form."""
    _discover()
    known = ", ".join(f"{name}://" for name in sorted(_SCHEMES))
    if not isinstance(text, str) or "://" not in text:
        raise CameraUriError(
            f"camera URI {text!r} is malformed: expected SCHEME://..., "
            f"for example sim://spl?scenario=static-ball; known schemes: {known}"
        )
    try:
        parts = urlsplit(text)
        parts.port  # noqa: B018 - parses the host part, which can be malformed
    except ValueError as exc:
        raise CameraUriError(f"camera URI {text!r} is malformed: {exc}") from None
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
