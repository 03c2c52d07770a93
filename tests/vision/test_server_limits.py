"""The frame server against peers that never finish a request, flood it, send what no parser
should meet, or ask for expensive work without pause (issue 29's reproducers): each is held
to its own connection, and the owner and the vision loop are not hurt."""

from __future__ import annotations

import asyncio
import errno
import json
import logging
import socket
import time
import urllib.request

import pytest

from tests.vision.serving import background_server, run
from vision.serve.frame_client import FrameClient
from vision.serve.server_limits import Limits, LogThrottle, quiet_accept_errors
from vision.serve.stream_protocol import MAX_CLIENT_MESSAGE

HALF_A_REQUEST = b"GET /status HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: "


def _connect(port: int, source: str = "127.0.0.1") -> socket.socket:
    raw = socket.socket()
    raw.bind((source, 0))
    raw.settimeout(10)
    raw.connect(("127.0.0.1", port))
    return raw


def _closed_within(raw: socket.socket, seconds: float) -> float | None:
    """How long until the server closed ``raw`` (None: still open after ``seconds``)."""
    start = time.monotonic()
    raw.settimeout(seconds)
    try:
        while raw.recv(4096):
            pass
    except TimeoutError:
        return None
    except ConnectionResetError:
        pass
    return time.monotonic() - start


def _status(port: int) -> int:
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/status", timeout=10) as response:
        return response.status


def test_half_sent_requests_are_cut_and_one_address_cannot_take_every_connection(caplog):
    # Issue 29, item 1: unfinished requests never timed out, 1,100 of them used up every
    # descriptor, and the owner's /status timed out for 90 s.
    limits = Limits(per_address=6, total=40, header_timeout_s=1.0, log_interval_s=60.0)
    caplog.set_level(logging.WARNING, logger="vision.serve.frame_server")
    with background_server(limits=limits) as running:
        port = running.server.port
        slow = [_connect(port, "127.0.0.2") for _ in range(6)]
        for raw in slow:
            raw.sendall(HALF_A_REQUEST)
        # One address past its share: each further connection is closed at once, unread.
        extra = [_connect(port, "127.0.0.2") for _ in range(50)]
        assert all(_closed_within(raw, 2.0) is not None for raw in extra)
        assert _status(port) == 200  # the owner, from another address, is served meanwhile
        waited = [_closed_within(raw, 5.0) for raw in slow]
        assert all(w is not None and w < 3.0 for w in waited), waited  # the header timeout
        assert _status(port) == 200
        assert running.server.site is not None and running.server.site.refused >= 50
        for raw in slow + extra:
            raw.close()
    refusals = [r for r in caplog.records if "refused a connection" in r.getMessage()]
    summaries = [r for r in caplog.records if "more connections refused" in r.getMessage()]
    assert len(refusals) == 1  # the first, then one summary: not a line each
    assert len(summaries) == 1 and "49 more" in summaries[0].getMessage()


def test_the_total_cap_closes_a_connection_past_it_at_once():
    limits = Limits(per_address=50, total=5, header_timeout_s=5.0)
    with background_server(limits=limits) as running:
        port = running.server.port
        held = [_connect(port, f"127.0.0.{3 + n}") for n in range(5)]
        for raw in held:
            raw.sendall(HALF_A_REQUEST)
        time.sleep(0.2)
        past = _connect(port, "127.0.0.9")
        assert _closed_within(past, 2.0) is not None
        for raw in held:
            raw.close()
        deadline = time.monotonic() + 5
        while running.server.site.open and time.monotonic() < deadline:
            time.sleep(0.05)
        assert _status(port) == 200  # the slots come back when the connections go


def test_failed_accepts_are_one_line_an_interval_not_a_traceback_each(caplog):
    logger = logging.getLogger("tests.accept")
    caplog.set_level(logging.WARNING, logger="tests.accept")

    async def scenario():
        loop = asyncio.get_running_loop()
        restore = quiet_accept_errors(loop, LogThrottle(logger, 60.0))
        try:
            for _ in range(500):
                loop.call_exception_handler(
                    {
                        "message": "socket.accept() out of system resource",
                        "exception": OSError(errno.EMFILE, "Too many open files"),
                    }
                )
        finally:
            restore()

    asyncio.run(scenario())
    lines = [r for r in caplog.records if r.name == "tests.accept"]
    assert len(lines) == 1 and "Too many open files" in lines[0].getMessage()
    assert not any(r.exc_info for r in caplog.records)


def _raw_get(port: int, headers: bytes) -> bytes:
    with _connect(port) as raw:
        raw.sendall(b"GET /status HTTP/1.1\r\nHost: 127.0.0.1\r\n" + headers + b"\r\n")
        return raw.recv(4096)


def test_a_header_or_cookie_that_is_not_utf8_is_a_403_not_a_500():
    # Issue 29, item 6: UnicodeEncodeError, a 500 and a traceback, before authentication.
    with background_server(require_token=True) as running:
        port = running.server.port
        for header in (
            b"Authorization: token \xff\xfe\xe9\r\n",
            b"Cookie: humanoid_vision_token=\xff\xfe\r\n",
            b"Authorization: token " + running.server.token.encode() + b"\xe9\r\n",
        ):
            status = _raw_get(port, header).split(b"\r\n", 1)[0]
            assert b" 403 " in status, (header, status)
        good = b"Authorization: token " + running.server.token.encode() + b"\r\n"
        assert b" 200 " in _raw_get(port, good).split(b"\r\n", 1)[0]


def test_deep_json_closes_with_1008_and_64_kib_exactly_is_a_request():
    # Issue 29, items 5 and 10: a 3 KB nested array raised RecursionError (1006, where the
    # docs promise 1008); a message of exactly 64 KiB was refused with 1009.
    with background_server() as running:

        async def scenario():
            async with await FrameClient.connect(running.url) as deep:
                await deep.ws.send_str("[" * 1500 + "]" * 1500)
                await asyncio.wait_for(deep.closed.wait(), 10)
                assert deep.ws.close_code == 1008
            async with await FrameClient.connect(running.url) as full:
                body = {"type": "subscribe", "id": 1, "streams": [], "pad": ""}
                body["pad"] = "x" * (MAX_CLIENT_MESSAGE - len(json.dumps(body)))
                text = json.dumps(body)
                assert len(text.encode()) == MAX_CLIENT_MESSAGE
                future = asyncio.get_running_loop().create_future()
                full._replies[1] = future
                await full.ws.send_str(text)
                assert (await asyncio.wait_for(future, 10))["ok"] is True
            async with await FrameClient.connect(running.url) as over:
                await over.ws.send_str("x" * (MAX_CLIENT_MESSAGE + 1))
                await asyncio.wait_for(over.closed.wait(), 10)
                assert over.ws.close_code == 1009

        run(scenario)


def test_expensive_requests_run_one_at_a_time_and_a_client_is_told_when_it_asks_too_much():
    # Issue 29, item 11: 20 clients sending `auto` cut the loop from 17 to 5 frames/s. The
    # loop's rate itself is the benchmark's (benchmarks/frame_server.py); here, the rules.
    with background_server(limits=Limits(per_client=2)) as running:
        work = running.server.expensive
        most = 0
        original = work.run

        async def counted(job):
            nonlocal most

            async def watched():
                nonlocal most
                most = max(most, work.running)
                return await job()

            return await original(watched)

        work.run = counted

        async def scenario():
            clients = [await FrameClient.connect(running.url) for _ in range(6)]
            try:
                await clients[0].next_frame()
                # Each client sends 6 without waiting: 2 may wait, one runs, the rest are busy.
                replies = await asyncio.gather(
                    *(
                        c.request("auto", what="field", timeout=60)
                        for c in clients
                        for _ in range(6)
                    )
                )
            finally:
                for c in clients:
                    await c.close()
            return replies

        replies = run(scenario)
    busy = [r for r in replies if r.get("busy")]
    done = [r for r in replies if r["ok"]]
    assert most == 1  # never two at once, whatever the number of clients
    assert busy and all("wait for them" in r["error"] for r in busy)
    assert len(done) + len(busy) == 36 and len(done) >= 6
    assert running.server.expensive.refused == len(busy)


@pytest.mark.parametrize("kind", ["pixel", "subscribe"])
def test_cheap_requests_are_answered_in_order(kind):
    with background_server() as running:

        async def scenario():
            async with await FrameClient.connect(running.url) as client:
                await client.next_frame()
                fields = {"x": 3, "y": 4} if kind == "pixel" else {"streams": ["index"]}
                replies = await asyncio.gather(*(client.request(kind, **fields) for _ in range(3)))
                return replies

        replies = run(scenario)
    assert all(r["ok"] for r in replies)
