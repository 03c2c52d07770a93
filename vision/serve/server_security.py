"""Who the frame server answers (``vision serve``; ``docs/frame_server.md``).

* Bound to a loopback address, it answers only requests addressed to a loopback name: a web
  page elsewhere cannot reach it by pointing a name of its own at 127.0.0.1 (DNS rebinding).
* Bound elsewhere, every page, stream and action needs the token printed at start, as Jupyter
  does: ``?token=`` in the address (the page then keeps it in an HttpOnly, SameSite=Strict
  cookie), an ``Authorization: token ...`` header, or that cookie; compared in constant time.
* A WebSocket upgrade that carries an ``Origin`` must come from the server's own origin, so a
  page on another site cannot drive the robot through the laptop's browser.

Every refusal is a 403 with one line saying what to do, and a line in the server's log.
"""

from __future__ import annotations

import hmac
import ipaddress
import logging
from collections.abc import Awaitable, Callable

from aiohttp import web

from vision.serve.server_limits import Limits, LogThrottle

log = logging.getLogger("vision.serve.frame_server")

TOKEN_COOKIE = "humanoid_vision_token"
LOOPBACK_NAMES = ("localhost", "127.0.0.1", "::1")

Handler = Callable[[web.Request], Awaitable[web.StreamResponse]]


def is_loopback(host: str) -> bool:
    if host in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def host_name(host_header: str) -> str:
    """The name in a ``Host`` header, without its port (``[::1]:5000`` -> ``::1``)."""
    if host_header.startswith("["):
        return host_header[1 : host_header.find("]")]
    return host_header.rsplit(":", 1)[0] if host_header.count(":") == 1 else host_header


def guard(
    *, loopback: bool, require_token: bool, token: str, throttle: LogThrottle | None = None
) -> Callable[..., Awaitable[web.StreamResponse]]:
    """The aiohttp middleware that holds the rules above for a server bound to a loopback
    address (``loopback``) or not, with ``token`` required or not; refusals are logged through
    ``throttle`` (default: one of its own)."""
    throttle = throttle or LogThrottle(log, Limits.log_interval_s)
    expected = token.encode()

    @web.middleware
    async def checked(request: web.Request, handler: Handler) -> web.StreamResponse:
        if loopback and not is_loopback(host_name(request.host)):
            throttle.warning(
                "refusals",
                "refused %s %s: Host %r is not loopback",
                request.remote,
                request.path,
                request.host,
            )
            raise web.HTTPForbidden(text="this server answers only on its loopback address\n")
        if require_token:
            given = (
                request.query.get("token")
                or request.cookies.get(TOKEN_COOKIE)
                or request.headers.get("Authorization", "").removeprefix("token ").strip()
            )
            # Bytes of a header that are not UTF-8 come as lone surrogates, which encode as
            # "?": just a wrong token (the real one is URL-safe ASCII).
            if not given or not hmac.compare_digest(given.encode("utf-8", "replace"), expected):
                throttle.warning(
                    "refusals",
                    "refused %s %s: %s token",
                    request.remote,
                    request.path,
                    "wrong" if given else "no",
                )
                raise web.HTTPForbidden(
                    text="this server needs its token: open the address it printed at start\n"
                )
        response = await handler(request)
        if (
            require_token
            and "token" in request.query
            and not isinstance(response, web.WebSocketResponse)
        ):
            response.set_cookie(TOKEN_COOKIE, token, httponly=True, samesite="Strict")
        return response

    return checked


def same_origin(request: web.Request) -> bool:
    """Whether a WebSocket upgrade may go ahead: no ``Origin`` (not a browser; the token, if
    any, was checked already) or the server's own."""
    origin = request.headers.get("Origin")
    if origin is None or origin == f"{request.scheme}://{request.host}":
        return True
    log.warning("refused a WebSocket from %s: origin %r", request.remote, origin)
    return False
