"""Four agent processes on loopback: their slots, one killed and the slots re-formed, records
arriving with honest ages through lost frames. Bounded in time; loopback only."""

from __future__ import annotations

import multiprocessing
import os
import random
import signal
import threading
import time

import numpy as np

from rtdb import RtDB, parse_schema
from rtdb.comm import Comm, Loopback

FORK = multiprocessing.get_context("fork")
KEY = b"a team key of at least 16 bytes"
PERIOD_MS = 50
SCHEMA = parse_schema(
    {
        "rtdb": {"name": "comm-test", "agents": 4},
        "record": [
            {"id": 1, "name": "ball", "format": "<BIq", "period_ms": PERIOD_MS},  # who, n, ns
            {"id": 2, "name": "state", "format": "<BB", "period_ms": 500},
        ],
    }
)


def agent_process(agent, base_port, directory, seconds, lose_share, results):
    with RtDB.open(SCHEMA, agent, directory=directory) as db:
        stop = threading.Event()

        def produce():
            n = 0
            while not stop.is_set():
                n += 1
                db.put("ball", (agent, n, time.monotonic_ns()))
                db.put("state", (0, agent))
                time.sleep(0.01 if lose_share == 0 else 0.04)  # ages of 0 to 40 ms to carry

        producer = threading.Thread(target=produce, daemon=True)
        producer.start()
        rng = random.Random(agent)
        comm = Comm(
            db,
            Loopback(agent, 4, base_port),
            team=3,
            key=KEY,
            period_ms=PERIOD_MS,
            lose=(lambda: rng.random() < lose_share) if lose_share else None,
        )
        stats = comm.run(seconds)
        stop.set()
        # What arrived from each team-mate: the age the database reports against the true
        # age (the producer's clock is this machine's monotonic clock too).
        ages = []
        for other in range(1, 5):
            if other == agent:
                continue
            before = time.monotonic_ns()
            got = db.get(other, "ball")
            after = time.monotonic_ns()
            if got is not None:
                # The true age when it was read, to within the read's own time (a busy
                # machine may stop this process for milliseconds between two lines).
                true_lo, true_hi = (before - got.value[2]) / 1e6, (after - got.value[2]) / 1e6
                ages.append((other, got.age_ms, (true_lo, true_hi)))
        results.put(
            (agent, stats.slots_ns, stats.heard, dict(stats.dropped), ages, stats.late_ms_max)
        )
        comm.transport.close()


def start_team(tmp_path, seconds, lose_share=0.0):
    base = random.randint(20000, 50000)
    results = FORK.Queue()
    processes = {}
    for agent in range(1, 5):
        directory = tmp_path / f"robot{agent}"
        directory.mkdir()
        processes[agent] = FORK.Process(
            target=agent_process,
            args=(agent, base, directory, seconds, lose_share, results),
        )
        processes[agent].start()
    return processes, results


def gaps(slot_lists, lo_ns, hi_ns):
    times = sorted(t for ts in slot_lists for t in ts if lo_ns <= t < hi_ns)
    return np.diff(times) / 1e6


def test_four_agents_share_the_round_and_re_form_it_when_one_is_killed(tmp_path):
    t0 = time.monotonic_ns()
    processes, results = start_team(tmp_path, seconds=3.0)
    time.sleep(1.5)
    os.kill(processes[4].pid, signal.SIGKILL)
    outcome = {}
    for _ in range(3):
        agent, slots, heard, dropped, ages, _ = results.get(timeout=30)
        outcome[agent] = (slots, heard, dropped, ages)
    for p in processes.values():
        p.join(10)
    slots = [outcome[a][0] for a in (1, 2, 3)]
    # Four agents in steady state (0.8 to 1.4 s): a slot every 12.5 ms, none overlapping.
    four = gaps([*slots], t0 + int(0.8e9), t0 + int(1.4e9))
    # The killed agent's slots are not in the list: its neighbours' gaps are doubled there.
    # Within 3 ms of a slot's 12.5 in the median (2.4 ms was seen with the suite's workers
    # and two CPU hogs on two cores); agents that did not share the round would be a slot
    # or more off.
    assert len(four) > 20
    assert np.median(np.abs(four - PERIOD_MS / 4)) < 3.0, four
    # After it fell silent (10 rounds, 0.5 s) the three re-form: 16.7 ms apart.
    three = gaps(slots, t0 + int(2.3e9), t0 + int(3.0e9))
    assert len(three) > 20
    assert np.median(np.abs(three - PERIOD_MS / 3)) < 3.0, three
    assert three.min() > 5.0  # no two slots at once
    for agent in (1, 2, 3):
        assert outcome[agent][1] > 50  # frames heard


def test_records_arrive_with_honest_ages_when_a_fifth_of_the_frames_are_lost(tmp_path):
    processes, results = start_team(tmp_path, seconds=2.0, lose_share=0.2)
    outcome = [results.get(timeout=30) for _ in range(4)]
    for p in processes.values():
        p.join(10)
    late = {agent: late_ms for agent, *_, late_ms in outcome}
    errors = []
    for _, _, heard, dropped, ages, _ in outcome:
        assert dropped.get("lost (test)", 0) > 10 and heard > 30
        assert len(ages) == 3  # every team-mate's ball arrived
        for sender, reported, (true_lo, true_hi) in ages:
            # The age carried over (0 to 40 ms here), plus the flight the round's phase
            # gives, against the true one; a sender late for its slot makes it look older by
            # that much, which its stats report.
            error = 0.0 if true_lo <= reported <= true_hi else reported - true_hi
            if reported < true_lo:
                error = reported - true_lo
            errors.append(error - (late[sender] if error > 0 else 0.0))
    # Within a few milliseconds (a slot is 12.5 ms; the ages are whole ms). The median, since
    # the round's phase, which places the flight, wanders on a busy machine; and every one
    # within a slot, which an age not carried over (up to 40 ms) would not be.
    errors.sort()
    assert abs(errors[len(errors) // 2]) < 4.0, errors
    assert max(abs(e) for e in errors) < 12.5, errors


def test_rtdb_comm_runs_two_agents_and_refuses_a_short_key(tmp_path):
    import subprocess
    import sys

    key = tmp_path / "team.key"
    key.write_bytes(KEY)
    config = tmp_path / "team.toml"
    config.write_text(
        '[rtdb]\nname = "cli-comm"\nagents = 2\n'
        '[[record]]\nid = 1\nname = "ball"\nformat = "<ff"\nperiod_ms = 100\n'
    )
    base = random.randint(20000, 50000)

    def agent(n: int) -> subprocess.Popen:
        home = tmp_path / f"robot{n}"  # each agent its own robot: its own database
        home.mkdir()
        command = [sys.executable, "-m", "rtdb.cli", "comm", "--agent", str(n)]
        command += ["--config", str(config), "--key-file", str(key), "--directory", str(home)]
        command += ["--loopback", str(base), "--period-ms", "50", "--duration", "1.5"]
        return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    runs = [agent(1), agent(2)]
    outputs = [p.communicate(timeout=30) for p in runs]
    for p, (out, err) in zip(runs, outputs, strict=True):
        assert p.returncode == 0, err
        heard = int(out.split("heard ")[1].split(",")[0])
        assert heard > 15, out
    short = tmp_path / "short.key"
    short.write_bytes(b"too short")
    from rtdb.cli import main as rtdb

    assert (
        rtdb(
            [
                "comm",
                "--agent",
                "1",
                "--config",
                str(config),
                "--key-file",
                str(short),
                "--loopback",
                str(base),
                "--duration",
                "0.1",
            ]
        )
        == 1
    )


class Captured:
    """A transport that keeps what it is given to send."""

    def __init__(self) -> None:
        import socket as sockets

        self.sock = sockets.socket(sockets.AF_INET, sockets.SOCK_DGRAM)
        self.sent: list[bytes] = []

    def send(self, datagram: bytes) -> None:
        self.sent.append(datagram)

    def close(self) -> None:
        self.sock.close()


def test_the_schedule_sends_the_shortest_periods_first_and_keeps_to_the_budget(tmp_path):
    schema = parse_schema(
        {
            "rtdb": {"name": "budget", "agents": 2},
            "record": [
                {"id": 1, "name": "fast", "format": "<8Q", "period_ms": 100},
                {"id": 2, "name": "slow", "format": "<8Q", "period_ms": 1000},
            ],
        }
    )
    from rtdb.wire import FrameReader, FrameWriter

    mate = FrameWriter(1, 2, KEY)  # agent 2, heard once so that agent 1's frames echo it
    mate_reader = FrameReader(schema, 1, mate)
    with RtDB.open(schema, 1, directory=tmp_path) as db:
        db.put("fast", (1,) * 8)
        db.put("slow", (2,) * 8)
        transport = Captured()
        # 28 kbit/s and 100 ms rounds, two agents running: 175 bytes a round each, 147 after
        # IP and UDP; the frame's header, one echo and the tag take 49 and each record 69: one
        # fits, not two.
        comm = Comm(db, transport, team=1, key=KEY, budget_kbit=28.0)
        now = time.monotonic_ns()
        comm.take(mate.encode([]), now)  # the two meet: each hears the other ...
        mate_reader.read(comm.writer.encode([], comm.reader.echoes()))
        assert comm.take(mate.encode([], mate_reader.echoes()), now)  # ... and 1 takes 2's
        comm._send(now)
        first = mate_reader.read(transport.sent[0])
        comm._send(now + 100_000_000)
        transport.close()
    second = mate_reader.read(transport.sent[1])
    assert [name for name, _, _ in first.records] == ["fast"]  # the shortest period first
    assert [name for name, _, _ in second.records] == ["fast"]  # due again; slow still waits
    assert comm.stats.deferred == 2
    assert all(len(d) + 28 <= 175 for d in transport.sent)


def test_a_dead_team_mate_cannot_be_faked_by_frames_captured_before_a_restart(tmp_path):
    # Issue 29, item 2: agent 2's frames, captured, then played to agent 1 after agent 1's
    # comm restarted and agent 2 is gone, were taken: agent 2's old ball shown as current and
    # agent 2 counted back into the slots.
    schema = parse_schema(
        {
            "rtdb": {"name": "replay", "agents": 2},
            "record": [{"id": 1, "name": "ball", "format": "<ff", "period_ms": 100}],
        }
    )
    (tmp_path / "one").mkdir()
    (tmp_path / "two").mkdir()
    period = 100_000_000
    with (
        RtDB.open(schema, 1, directory=tmp_path / "one") as one_db,
        RtDB.open(schema, 2, directory=tmp_path / "two") as two_db,
    ):
        two_db.put("ball", (4.0, 2.0))
        one_t, two_t = Captured(), Captured()
        one, two = (Comm(db, t, team=1, key=KEY) for db, t in ((one_db, one_t), (two_db, two_t)))
        now = time.monotonic_ns()
        for n in range(6):  # six rounds of the two talking; someone records agent 2's frames
            two._send(now + n * period)
            one.take(two_t.sent[-1], now + n * period)
            one._send(now + n * period + period // 2)
            two.take(one_t.sent[-1], now + n * period + period // 2)
        assert one_db.get(2, "ball").value == (4.0, 2.0)
        captured = list(two_t.sent)
        one_t.close()
        one_db.close()

    # Agent 1's comm starts again; agent 2 is gone. The recorded frames are played to it.
    with RtDB.open(schema, 1, directory=tmp_path / "one") as one_db:
        again_t = Captured()
        again = Comm(one_db, again_t, team=1, key=KEY)
        later = time.monotonic_ns()
        for n, datagram in enumerate(captured):
            again._send(later + n * period)
            assert not again.take(datagram, later + n * period + 1)
        assert again.stats.dropped == {"stale": len(captured)}
        assert again.round.active(later + len(captured) * period) == [1]  # not counted back
        assert one_db.get(2, "ball") is None or one_db.get(2, "ball").age_ms > 500
        again_t.close()
    two_t.close()
