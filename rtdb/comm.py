"""The comm process: replicates the shared areas of the team's RtDBs (thesis section 3.5).

Once a round, in its TDMA slot (``rtdb.tdma.Round``), the process reads the records of its own
agent's area that are due, by a rate-monotonic schedule of their declared periods (shortest
period first; a record is due one period after it was last sent), packs them into one
authenticated frame (``rtdb.wire``) of at most 1400 bytes and sends it to the team. What it
hears from team-mates goes into their areas of its own RtDB, with the age each record had
when sent. A per-team bandwidth budget (500 kbit/s by default) bounds each slot's bytes: this
agent's share is the budget over the agents running; records that do not fit wait for the
next round, longest period first, and ``Stats`` reports the rate actually sent.

Two transports: UDP multicast on a group (a robot on the team's 802.11 network), or, for
tests and for several agents on one machine, unicast to one loopback port per agent
(``Loopback``): the loopback transport never sends outside 127.0.0.0/8.
"""

from __future__ import annotations

import contextlib
import select
import socket
import struct
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

from rtdb.db import RtDB
from rtdb.errors import RtdbError
from rtdb.tdma import Round
from rtdb.wire import MAX_DATAGRAM, RECORD_HEADER_BYTES, FrameReader, FrameWriter, frame_bytes

DEFAULT_GROUP = "239.255.42.99"
DEFAULT_PORT = 5099
DEFAULT_BUDGET_KBIT = 500.0
#: IP and UDP headers of each datagram, counted against the budget.
DATAGRAM_OVERHEAD = 28


class Multicast:
    """UDP multicast on ``group:port`` through the interface with address ``interface``."""

    def __init__(self, group: str, port: int, interface: str = "0.0.0.0", ttl: int = 1) -> None:
        self.address = (group, port)
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(("", port))
        membership = struct.pack("4s4s", socket.inet_aton(group), socket.inet_aton(interface))
        sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, membership)
        sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton(interface))
        sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, ttl)
        sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
        self.sock = sock

    def send(self, datagram: bytes) -> None:
        self.sock.sendto(datagram, self.address)

    def close(self) -> None:
        self.sock.close()


class Loopback:
    """Agent ``agent`` of ``agents`` on 127.0.0.1, port ``base_port + agent``; each frame goes to
    every other agent's port."""

    def __init__(self, agent: int, agents: int, base_port: int) -> None:
        self.peers = [("127.0.0.1", base_port + a) for a in range(1, agents + 1) if a != agent]
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
        try:
            sock.bind(("127.0.0.1", base_port + agent))
        except OSError as exc:
            sock.close()
            raise RtdbError(f"cannot bind 127.0.0.1:{base_port + agent}: {exc.strerror}") from None
        self.sock = sock

    def send(self, datagram: bytes) -> None:
        for peer in self.peers:
            # Refused: that agent is not running; it is the others' frames that count.
            with contextlib.suppress(ConnectionRefusedError):
                self.sock.sendto(datagram, peer)

    def close(self) -> None:
        self.sock.close()


@dataclass
class Stats:
    """What a comm process did: frames and bytes sent and heard, datagrams dropped and why,
    records that waited for the budget, each of its slot starts (monotonic ns), and the
    latest a frame went out after its slot began (ms): a receiver takes a frame to have left
    at its slot's start, so the ages it gives this agent's records may be over by that much
    besides the flight (a machine too busy to send on time)."""

    sent: int = 0
    sent_bytes: int = 0
    heard: int = 0
    dropped: Counter[str] = field(default_factory=Counter)
    deferred: int = 0
    slots_ns: list[int] = field(default_factory=list)
    late_ms_max: float = 0.0
    started_ns: int = field(default_factory=time.monotonic_ns)

    def rate_kbit(self, now_ns: int | None = None) -> float:
        elapsed = ((now_ns or time.monotonic_ns()) - self.started_ns) / 1e9
        return self.sent_bytes * 8 / 1000 / max(elapsed, 1e-9)


class Comm:
    """One agent's comm process (module docstring)."""

    def __init__(
        self,
        db: RtDB,
        transport: Multicast | Loopback,
        *,
        team: int,
        key: bytes,
        period_ms: int = 100,
        silent_rounds: int = 10,
        budget_kbit: float = DEFAULT_BUDGET_KBIT,
        lose: Callable[[], bool] | None = None,
    ) -> None:
        self.db, self.transport = db, transport
        self.writer = FrameWriter(team, db.agent, key)
        # A frame is fresh when its sender heard this agent within the schedule's timeout:
        # a team-mate silent that long comes back only with frames made after it heard us.
        self.reader = FrameReader(db.schema, team, self.writer, fresh_frames=silent_rounds)
        now = time.monotonic_ns()
        self.round = Round(db.agent, period_ms * 1_000_000, silent_rounds, start_ns=now)
        self.budget_kbit = budget_kbit
        self.lose = lose  # a test's way to lose a share of the frames heard
        self.stats = Stats()
        self.reader.dropped = self.stats.dropped  # one count of every datagram dropped
        shared = [r for r in db.schema.records if r.shared]
        self._records = sorted(shared, key=lambda r: (r.period_ms, r.id))  # rate-monotonic
        self._due_ns = {r.name: 0 for r in self._records}

    def run(
        self, duration_s: float | None = None, stop: Callable[[], bool] = lambda: False
    ) -> Stats:
        """Send in each slot and take in what is heard until ``duration_s`` passed or ``stop``
        says so."""
        end = None if duration_s is None else time.monotonic_ns() + int(duration_s * 1e9)
        send_at = self.round.next_send_ns(time.monotonic_ns())
        while not stop() and (end is None or time.monotonic_ns() < end):
            wait = max(0.0, (send_at - time.monotonic_ns()) / 1e9)
            ready, _, _ = select.select([self.transport.sock], [], [], min(wait, 0.05))
            if ready:
                self._receive()
                continue
            now = time.monotonic_ns()
            if now >= send_at:
                self.stats.late_ms_max = max(self.stats.late_ms_max, (now - send_at) / 1e6)
                self._send(now)
                self.round.advance()
                send_at = self.round.next_send_ns(now + 1)
        return self.stats

    def _receive(self) -> None:
        try:
            datagram = self.transport.sock.recv(MAX_DATAGRAM + 1)
        except OSError:
            return
        self.take(datagram, time.monotonic_ns())

    def take(self, datagram: bytes, now: int) -> bool:
        """Take in one datagram heard at ``now`` (monotonic ns): its records into the
        sender's area when it passes every check (``rtdb.wire``); whether it did."""
        if self.lose is not None and self.lose():
            self.stats.dropped["lost (test)"] += 1
            return False
        frame = self.reader.read(datagram)  # counts what it drops in stats.dropped
        if frame is None:
            return False
        self.stats.heard += 1
        # The ages were the sender's when it sent; add the frame's time in flight, which the
        # round's phase gives (the clocks of two robots are not the same clock).
        flight_ms = self.round.since_slot_ns(frame.agent, now) / 1e6
        self.round.heard(frame.agent, now)
        for name, data, age_ms in frame.records:
            self.db.put_from(frame.agent, name, data, age_ms + flight_ms)
        return True

    def _send(self, now: int) -> None:
        running = len(self.round.active(now))
        share = self.budget_kbit * 1000 / 8 * (self.round.period_ns / 1e9) / running
        room = min(MAX_DATAGRAM, int(share) - DATAGRAM_OVERHEAD)
        heard = self.reader.echoes()
        chosen, size = [], frame_bytes(len(heard))
        for record in self._records:
            if self._due_ns[record.name] > now:
                continue
            got = self.db.get_raw(self.db.agent, record.name)
            if got is None:
                continue
            if size + RECORD_HEADER_BYTES + record.size > room:
                self.stats.deferred += 1
                continue
            data, stamp = got
            chosen.append((record, data, (now - stamp) / 1e6))
            size += RECORD_HEADER_BYTES + record.size
            self._due_ns[record.name] = now + record.period_ms * 1_000_000
        datagram = self.writer.encode(chosen, heard)  # an empty frame still says it runs
        self.transport.send(datagram)
        self.stats.sent += 1
        self.stats.sent_bytes += len(datagram) + DATAGRAM_OVERHEAD
        self.stats.slots_ns.append(now)
