"""The real-time database in shared memory: values whole across processes, ages, processes
that die, declarations that disagree."""

from __future__ import annotations

import multiprocessing
import os
import signal
import time

import numpy as np
import pytest

from rtdb import RtDB, RtdbError, parse_schema
from rtdb.cli import main as rtdb

FORK = multiprocessing.get_context("fork")


def declaration(**changes):
    data = {
        "rtdb": {"name": "test", "agents": 4},
        "record": [
            {"id": 1, "name": "ball", "format": "<?ff", "period_ms": 100, "shared": True},
            # 64 bytes: eight copies of one counter, so a torn value shows.
            {"id": 2, "name": "counter", "format": "<8Q", "period_ms": 10, "shared": True},
            {
                "id": 3,
                "name": "walls",
                "dtype": [["x", "f4", 4], ["n", "u1"]],
                "period_ms": 200,
                "shared": False,
            },
        ],
    }
    data["rtdb"].update(changes)
    return parse_schema(data)


@pytest.fixture
def where(tmp_path):
    return tmp_path


def test_a_value_put_is_read_by_another_process_with_its_age(where):
    schema = declaration()
    with RtDB.open(schema, 2, directory=where) as mine:
        assert mine.get(2, "ball") is None  # never written
        mine.put("ball", (True, 1.5, -0.25))
        queue = FORK.Queue()

        def read() -> None:
            with RtDB.open(schema, 3, directory=where) as theirs:
                queue.put(tuple(theirs.get(2, "ball")))

        process = FORK.Process(target=read)
        process.start()
        value, age_ms = queue.get(timeout=10)
        process.join(10)
        assert value == (True, 1.5, -0.25)
        assert 0 <= age_ms < 5000
        time.sleep(0.02)
        assert mine.get(2, "ball").age_ms >= 20


def test_local_records_stay_in_the_private_area_and_numpy_layouts_round_trip(where):
    schema = declaration()
    with RtDB.open(schema, 1, directory=where) as db:
        walls = np.zeros((), dtype=schema.record("walls").dtype)
        walls["x"] = [0.5, 1.0, 1.5, 2.0]
        walls["n"] = 4
        db.put("walls", walls)
        got = db.get(1, "walls").value
        assert got["n"] == 4 and list(got["x"]) == [0.5, 1.0, 1.5, 2.0]
        with pytest.raises(RtdbError, match="local to this robot"):
            db.get(2, "walls")
        with pytest.raises(RtdbError, match=r"agents 1\.\.4"):
            db.get(5, "ball")
        with pytest.raises(RtdbError, match="no record 'goal'; this database has ball"):
            db.put("goal", (1,))
        with pytest.raises(RtdbError, match="does not fit"):
            db.put("ball", ("far", 1.0))


def test_the_last_process_to_close_removes_the_block_and_counts_are_right(where):
    schema = declaration()
    first = RtDB.open(schema, 1, directory=where)
    second = RtDB.open(schema, 1, directory=where)
    assert sorted(first.processes) == [os.getpid(), os.getpid()]
    first.close()
    assert second.path.exists()
    second.close()
    assert not second.path.exists()
    with pytest.raises(RtdbError, match="closed"):
        second.get(1, "ball")


def test_a_process_with_another_declaration_is_refused_and_told_what_differs(where):
    with RtDB.open(declaration(), 1, directory=where):
        other = declaration()
        changed = parse_schema(
            {
                "rtdb": {"name": "test", "agents": 4},
                "record": [
                    {"id": 1, "name": "ball", "format": "<?fff", "period_ms": 100},
                    {"id": 2, "name": "counter", "format": "<8Q", "period_ms": 10},
                ],
            }
        )
        with pytest.raises(RtdbError, match=r"another declaration: records ball, walls differ"):
            RtDB.open(changed, 1, directory=where)
        with pytest.raises(RtdbError, match=r"4 agents there, 6 here"):
            RtDB.open(declaration(agents=6), 5, directory=where)
        with RtDB.open(other, 2, directory=where) as same:  # the same declaration attaches
            assert len(same.processes) == 2


def _writer(schema, where, go, enough, written) -> None:
    """Put a rising counter until the readers have read enough (at least 100,000 puts)."""
    with RtDB.open(schema, 1, directory=where) as db:
        go.wait(60)  # every reader is reading: on a busy machine one may start late
        i = 0
        deadline = time.monotonic() + 60
        while i < 100_000 or (not enough.is_set() and time.monotonic() < deadline):
            i += 1
            db.put("counter", (i,) * 8)
        written.value = i


def _reader(schema, where, ready, stop, results, satisfied) -> None:
    with RtDB.open(schema, 2, directory=where) as db:
        reads, torn, seen, last = 0, 0, set(), 0
        ready.release()
        told = False
        while not stop.is_set() or reads < 1000:
            if not told and reads >= 1000 and len(seen) > 100:
                satisfied.release()  # a busy machine gives a reader few turns: it says when
                told = True
            got = db.get(1, "counter")
            if got is None:
                continue
            values = got.value
            reads += 1
            if len(set(values)) != 1 or values[0] < last:
                torn += 1
            last = values[0]
            seen.add(values[0])
        results.put((reads, torn, len(seen)))


def test_readers_never_see_a_torn_value_while_a_writer_puts_at_full_speed(where):
    schema = declaration()
    keeper = RtDB.open(schema, 1, directory=where)  # keeps the block while the others come and go
    try:
        go, stop, enough, results = FORK.Event(), FORK.Event(), FORK.Event(), FORK.Queue()
        ready, satisfied = FORK.Semaphore(0), FORK.Semaphore(0)
        written = FORK.Value("q", 0)
        readers = [
            FORK.Process(target=_reader, args=(schema, where, ready, stop, results, satisfied))
            for _ in "ab"
        ]
        writer = FORK.Process(target=_writer, args=(schema, where, go, enough, written))
        for p in (*readers, writer):
            p.start()
        for _ in readers:
            assert ready.acquire(timeout=60)
        go.set()
        for _ in readers:
            satisfied.acquire(timeout=60)
        enough.set()
        writer.join(120)
        stop.set()
        outcomes = [results.get(timeout=60) for _ in readers]
        for p in readers:
            p.join(10)
        assert writer.exitcode == 0
        for reads, torn, distinct in outcomes:
            assert torn == 0
            assert reads >= 1000 and distinct > 100  # they read while it wrote
        assert keeper.get(1, "counter").value == (written.value,) * 8
    finally:
        keeper.close()


def test_a_get_never_returns_a_value_older_than_the_one_before(where, monkeypatch):
    """The race the full-speed test above meets about once in a few runs on a busy machine,
    made to happen: a get reads the generation; before it reads the buffer, the writer
    finishes one put and writes the next into that very buffer, all but advancing the
    generation. Taking that value, the next get, led by the generation to the other buffer,
    would return the value before it."""
    import rtdb.db

    with RtDB.open(declaration(), 1, directory=where) as db:
        db.put("counter", (1,) * 8)
        db.put("counter", (2,) * 8)
        slot = db._slots[(1, "counter")]
        real = rtdb.db._buffer_from
        raced = []

        def writer_overtakes(view, at):
            if not raced:
                raced.append(True)
                db.put("counter", (3,) * 8)  # the other buffer
                db.put("counter", (4,) * 8)  # this get's buffer ...
                rtdb.db._U64.pack_into(view, slot.offset, 3)  # ... generation not yet advanced
            return real(view, at)

        monkeypatch.setattr(rtdb.db, "_buffer_from", writer_overtakes)
        first = db.get(1, "counter").value[0]
        second = db.get(1, "counter").value[0]
        assert raced and first <= second == 3


def _forever(schema, where, started) -> None:
    with RtDB.open(schema, 1, directory=where) as db:
        i = 0
        while True:
            i += 1
            db.put("counter", (i,) * 8)
            if i == 1000:
                started.set()


def test_kill_9_of_a_writer_mid_stream_leaves_the_database_whole_and_the_count_right(where):
    schema = declaration()
    reader = RtDB.open(schema, 2, directory=where)
    started = FORK.Event()
    writer = FORK.Process(target=_forever, args=(schema, where, started))
    writer.start()
    assert started.wait(30)
    assert writer.pid in reader.processes
    os.kill(writer.pid, signal.SIGKILL)
    writer.join(10)
    value = reader.get(1, "counter").value
    assert len(set(value)) == 1 and value[0] >= 1000  # the last whole value
    assert reader.processes == [os.getpid()]  # the dead writer is no longer counted
    # A new writer carries on where it stopped, and the last close still removes the block.
    with RtDB.open(schema, 1, directory=where) as again:
        again.put("counter", (7,) * 8)
    assert reader.get(1, "counter").value == (7,) * 8
    reader.close()
    assert not reader.path.exists()


def test_bad_declarations_are_refused_clearly(tmp_path):
    with pytest.raises(RtdbError, match=r"agents must be 1..8"):
        parse_schema({"rtdb": {"name": "x", "agents": 9}, "record": []})
    with pytest.raises(RtdbError, match="give a struct 'format' or a numpy 'dtype'"):
        parse_schema({"rtdb": {"name": "x", "agents": 2}, "record": [{"id": 1, "name": "a"}]})
    with pytest.raises(RtdbError, match="bad layout"):
        parse_schema(
            {
                "rtdb": {"name": "x", "agents": 2},
                "record": [{"id": 1, "name": "a", "format": "<Z", "period_ms": 5}],
            }
        )
    bad = tmp_path / "bad.toml"
    bad.write_text("[rtdb\n")
    assert rtdb(["show", "--config", str(bad)]) == 1


def test_rtdb_show_prints_every_record_of_every_agent_with_its_age(capsys, tmp_path, monkeypatch):
    config = tmp_path / "team.toml"
    config.write_text(
        '[rtdb]\nname = "show-test"\nagents = 2\n'
        '[[record]]\nid = 1\nname = "ball"\nformat = "<ff"\nperiod_ms = 100\n'
    )
    assert rtdb(["show", "--config", str(config)]) == 1
    assert "no database 'show-test' is open" in capsys.readouterr().err
    from rtdb import load_schema

    with RtDB.open(load_schema(config), 1) as db:
        db.put("ball", (1.0, 2.0))
        assert rtdb(["show", "--config", str(config)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "database 'show-test': 2 agents, 1 processes attached"
    assert out[1].startswith("ball") and "agent 1" in out[1] and out[1].endswith("(1.0, 2.0)")
    assert out[2].startswith("ball") and out[2].endswith("never written")


def test_a_block_whose_creator_died_before_writing_its_header_is_taken_over(where):
    schema = declaration()
    with RtDB.open(schema, 1, directory=where) as first:
        path, size = first.path, first.path.stat().st_size
    path.write_bytes(bytes(size))  # sized, never headed
    with RtDB.open(schema, 1, directory=where) as db:
        db.put("ball", (True, 0.0, 0.0))
        assert db.get(1, "ball").value == (True, 0.0, 0.0)
    path.write_bytes(b"something else entirely" * 400)
    with pytest.raises(RtdbError, match="not a version-1 real-time database block"):
        RtDB.open(schema, 1, directory=where)


def _damaged_declarations(schema, good):
    """Blocks with the right magic and version and the declaration damaged in each way seen
    from outside: cut JSON, bytes that are not UTF-8, missing keys, wrong types, a length
    past the header."""
    import json
    import struct

    from rtdb.db import _SCHEMA_AT

    whole = json.loads(schema.canonical)
    texts = [
        schema.canonical.encode()[:40],  # JSONDecodeError
        b"\xff\xfe" + schema.canonical.encode(),  # UnicodeDecodeError
        json.dumps({"agents": 4}).encode(),  # KeyError
        json.dumps({**whole, "records": [[1]]}).encode(),  # IndexError
        json.dumps({**whole, "records": 7}).encode(),  # TypeError
        json.dumps([1, 2]).encode(),  # TypeError
    ]
    for text in texts:
        block = bytearray(good)
        block[16:48] = bytes(32)  # another digest: the declaration is read to compare
        struct.pack_into("<I", block, _SCHEMA_AT, len(text))
        block[_SCHEMA_AT + 4 : _SCHEMA_AT + 4 + len(text)] = text
        yield bytes(block)
    block = bytearray(good)
    block[16:48] = bytes(32)
    struct.pack_into("<I", block, _SCHEMA_AT, 0xFFFFFFFF)  # a length past the header
    yield bytes(block)


def test_opening_a_damaged_block_is_an_rtdb_error_saying_what_to_do(where):
    # Issue 29, item 7: the damaged declarations raised JSONDecodeError, UnicodeDecodeError,
    # KeyError, IndexError or TypeError; a garbage process table OverflowError; a FIFO or
    # /dev/null at the path OSError.
    schema = declaration()
    with RtDB.open(schema, 1, directory=where) as first:
        path = first.path
        good = path.read_bytes()
    for n, damaged in enumerate(_damaged_declarations(schema, good)):
        path.write_bytes(damaged)
        with pytest.raises(RtdbError, match="damaged: remove it"):
            RtDB.open(schema, 1, directory=where)
        assert n < 7
    # The same declaration but a block grown past its size: damaged too, not "declared
    # otherwise" with no record named (which the fuzzing found).
    path.write_bytes(good + bytes(8))
    with pytest.raises(RtdbError, match="damaged: remove it"):
        RtDB.open(schema, 1, directory=where)
    import struct

    from rtdb.db import _PROCS_AT

    garbage = bytearray(good)
    for i in range(4):  # pids and start times no process wrote
        struct.pack_into("<qqQ", garbage, _PROCS_AT + 24 * i, 2**62 + i, -5, 1)
    path.write_bytes(bytes(garbage))
    with RtDB.open(schema, 1, directory=where) as db:  # taken as dead entries, and dropped
        assert db.processes == [os.getpid()]
    path.unlink(missing_ok=True)
    os.mkfifo(path)
    with pytest.raises(RtdbError, match="not a regular file"):
        RtDB.open(schema, 1, directory=where)
    path.unlink()
    path.symlink_to("/dev/null")
    with pytest.raises(RtdbError, match="not a regular file"):
        RtDB.open(schema, 1, directory=where)


def test_a_stuck_lock_holder_makes_open_fail_after_a_while_not_hang(where, monkeypatch):
    import fcntl

    import rtdb.db

    schema = declaration()
    with RtDB.open(schema, 1, directory=where) as first:
        holder = os.open(first.path, os.O_RDWR)
        fcntl.flock(holder, fcntl.LOCK_EX)  # held, as a process stopped mid-open would
        monkeypatch.setattr(rtdb.db, "LOCK_TIMEOUT_S", 0.2)
        try:
            with pytest.raises(RtdbError, match="locked by another process for 0 s"):
                RtDB.open(schema, 2, directory=where)
        finally:
            os.close(holder)
        with RtDB.open(schema, 2, directory=where) as second:  # once let go, it opens
            assert len(second.processes) == 2


def test_a_value_that_does_not_fit_its_record_is_an_rtdb_error(where):
    # Issue 29, item 8: a float above float32's range and 300 in a u1 field raised
    # OverflowError, a wrong-shaped array ValueError.
    with RtDB.open(declaration(), 1, directory=where) as db:
        with pytest.raises(RtdbError, match=r"'ball'.*does not fit"):
            db.put("ball", (True, 1e39, 0.0))
        with pytest.raises(RtdbError, match=r"'walls'.*does not fit"):
            db.put("walls", ((0, 0, 0, 0), 300))
        with pytest.raises(RtdbError, match=r"'walls'.*does not fit"):  # numpy made it inf
            db.put("walls", ((3.4028235677973366e38, 0, 0, 0), 1))
        with pytest.raises(RtdbError, match=r"'walls'.*does not fit"):
            db.put("walls", [((0, 0, 0, 0), 1), ((0, 0, 0, 0), 2)])
        with pytest.raises(RtdbError, match=r"'counter'.*does not fit"):
            db.put("counter", (2**64,) * 8)
        assert db.get(1, "ball") is None  # nothing half-written
        db.put("walls", ((1, 2, 3, 4), 255))
        assert db.get(1, "walls").value["n"] == 255
