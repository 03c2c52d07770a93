"""What the frame server holds back from a careless or hostile peer (``docs/frame_server.md``).

None of this needs the token: it is what stops a peer that never authenticates from taking
the server down, and a client that does from slowing the vision loop.

* **Connections.** At most ``per_address`` open connections from one address and ``total``
  in all; one more is closed at once (``GuardedSite``). A connection must finish its request's
  header within ``header_timeout_s`` of connecting or of its previous response, else it is
  closed (aiohttp's keep-alive timer, which runs from the connection's start). A request's
  body, which no route here reads, is drained for at most ``body_timeout_s``.
* **Logs.** A flood of refusals is not a flood of log lines: ``LogThrottle`` writes the first
  line of each kind in an interval and then one summary of how many more there were; a failed
  ``accept`` (file descriptors used up) is one such line, never a traceback each.
* **Expensive requests.** ``auto``, ``region``, ``widen``, ``histograms`` and ``save`` run one
  at a time for the whole server (``ExpensiveWork``), each followed by a rest as long as it
  took, so they use at most half of one core whatever the number of clients. A client's
  requests are answered in order, one at a time; it may have ``per_client`` of them read and
  waiting, and one more is answered at once with ``ok: false`` and ``busy: true``.
"""

from __future__ import annotations

import asyncio
import errno
import logging
import time
from collections import Counter
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from typing import Any, TypeVar

from aiohttp import web

T = TypeVar("T")


@dataclass(frozen=True)
class Limits:
    """The numbers above (connections, seconds, requests)."""

    per_address: int = 32
    total: int = 256
    header_timeout_s: float = 10.0
    body_timeout_s: float = 5.0
    log_interval_s: float = 10.0
    per_client: int = 4


class LogThrottle:
    """Log lines of one kind at most once per ``interval_s``, then one summary of the rest."""

    def __init__(self, logger: logging.Logger, interval_s: float) -> None:
        self.logger, self.interval_s = logger, interval_s
        self._last: dict[str, float] = {}
        self._held: Counter[str] = Counter()

    def warning(self, kind: str, text: str, *args: Any) -> None:
        now = time.monotonic()
        last = self._last.get(kind)
        if last is not None and now - last < self.interval_s:
            self._held[kind] += 1
            return
        self._summarise(kind, now)
        self._last[kind] = now
        self.logger.warning(text, *args)

    def flush(self, *, everything: bool = False) -> None:
        """Write the summaries of every kind whose interval has passed (called periodically,
        so a flood that stops is still counted), or of every kind (``everything``: stopping)."""
        now = time.monotonic()
        for kind in list(self._held):
            if everything or now - self._last.get(kind, 0.0) >= self.interval_s:
                self._summarise(kind, now)

    def _summarise(self, kind: str, now: float) -> None:
        held = self._held.pop(kind, 0)
        if held:
            since = now - self._last.get(kind, now)
            self.logger.warning("... and %d more %s in the last %.0f s", held, kind, since)


class _Counted(asyncio.Protocol):
    """One connection's protocol (aiohttp's request handler) behind the connection caps."""

    def __init__(self, inner: asyncio.Protocol, site: GuardedSite) -> None:
        self.inner, self.site = inner, site
        self.address: str | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        peer = transport.get_extra_info("peername")
        address = str(peer[0]) if peer else "?"
        if not self.site.admit(address):
            transport.abort()  # nothing read, nothing sent: the descriptor is free again
            return
        self.address = address
        self.inner.connection_made(transport)

    def data_received(self, data: bytes) -> None:
        self.inner.data_received(data)

    def eof_received(self) -> bool | None:
        return self.inner.eof_received()

    def pause_writing(self) -> None:
        self.inner.pause_writing()

    def resume_writing(self) -> None:
        self.inner.resume_writing()

    def connection_lost(self, exc: Exception | None) -> None:
        if self.address is None:
            return  # refused: aiohttp never saw it
        self.site.release(self.address)
        self.inner.connection_lost(exc)


class GuardedSite(web.TCPSite):
    """``web.TCPSite`` whose connections pass the caps of ``limits`` first."""

    def __init__(
        self,
        runner: web.BaseRunner,
        host: str,
        port: int,
        limits: Limits,
        throttle: LogThrottle,
    ) -> None:
        super().__init__(runner, host, port)
        self.limits, self.throttle = limits, throttle
        self.open: Counter[str] = Counter()
        self.refused = 0

    def admit(self, address: str) -> bool:
        total = sum(self.open.values())
        if self.open[address] >= self.limits.per_address or total >= self.limits.total:
            self.refused += 1
            which = "from one address" if self.open[address] >= self.limits.per_address else ""
            self.throttle.warning(
                "connections refused",
                "refused a connection from %s: %d open %s (the limit is %d)",
                address,
                self.open[address] if which else total,
                which or "in all",
                self.limits.per_address if which else self.limits.total,
            )
            return False
        self.open[address] += 1
        return True

    def release(self, address: str) -> None:
        self.open[address] -= 1
        if self.open[address] <= 0:
            del self.open[address]

    async def start(self) -> None:
        # TCPSite.start, with the factory wrapped (aiohttp has no hook for the caps).
        await web.BaseSite.start(self)
        loop = asyncio.get_running_loop()
        server = self._runner.server
        assert server is not None
        self._server = await loop.create_server(
            lambda: _Counted(server(), self), self._host, self._port
        )
        if self._server.sockets:
            self._bound_port = self._server.sockets[0].getsockname()[1]


def quiet_accept_errors(
    loop: asyncio.AbstractEventLoop, throttle: LogThrottle
) -> Callable[[], None]:
    """Route the event loop's reports of failed ``accept`` calls (descriptors used up) to
    ``throttle``, one line per interval instead of a traceback each; what else it reports
    goes where it went. Returns the function that puts the old handler back."""
    before = loop.get_exception_handler()

    def handler(loop: asyncio.AbstractEventLoop, context: dict[str, Any]) -> None:
        exc = context.get("exception")
        if isinstance(exc, OSError) and exc.errno in (errno.EMFILE, errno.ENFILE, errno.ENOBUFS):
            throttle.warning(
                "failed accepts",
                "cannot accept a connection: %s; open connections hold every descriptor",
                exc.strerror,
            )
        elif before is not None:
            before(loop, context)
        else:
            loop.default_exception_handler(context)

    loop.set_exception_handler(handler)
    return lambda: loop.set_exception_handler(before)


class ExpensiveWork:
    """The server's expensive requests, one at a time, each followed by a rest as long as it
    took (module docstring)."""

    def __init__(self) -> None:
        self._one = asyncio.Lock()
        self.done = 0
        self.refused = 0  # requests answered busy (counted by the server)
        self.running = 0  # at most 1: what the tests check

    async def run(self, work: Callable[[], Awaitable[T]]) -> T:
        """Do ``work`` in its turn; the answer goes out at once, the next starts after the
        rest."""
        await self._one.acquire()
        started = time.monotonic()
        self.running += 1
        try:
            return await work()
        finally:
            self.running -= 1
            self.done += 1
            # The vision loop's share: the next one starts only as long again after this one
            # ended.
            rest = time.monotonic() - started
            asyncio.get_running_loop().call_later(rest, self._one.release)
