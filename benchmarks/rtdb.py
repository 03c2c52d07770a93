"""Speed of the real-time database beside the two ways Python processes usually share data.

For a 64-byte record (eight unsigned 64-bit integers):

* ``RtDB.put`` and ``RtDB.get`` per second in one process, and the time of each (median of
  five runs of N calls);
* writer-to-reader latency across processes: a writer puts its clock's time, a reader polls
  until it sees a new value and takes the difference (median and 99th percentile);
* the peer baselines from the same run: a ``multiprocessing.Queue`` and a Unix datagram socket
  pair carrying the same 64 bytes, their throughput (put + get across processes) and latency.

Targets (issue 15): a get under 2 us and a put under 5 us, at least 10x the queue's throughput.

Run: python benchmarks/rtdb.py [--calls N] [--json]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import socket
import statistics
import struct
import sys
import tempfile
import time
from pathlib import Path

# Run as a script, this file's directory comes first on the path and its name would hide the
# package it measures.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent]

from rtdb import RtDB, parse_schema  # noqa: E402

RECORD = struct.Struct("<8Q")
FORK = multiprocessing.get_context("fork")
SCHEMA = parse_schema(
    {
        "rtdb": {"name": "bench", "agents": 2},
        "record": [{"id": 1, "name": "r64", "format": "<8Q", "period_ms": 10}],
    }
)


def per_call_us(call, calls: int) -> float:
    runs = []
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(calls):
            call()
        runs.append((time.perf_counter() - start) / calls * 1e6)
    return statistics.median(runs)


def rtdb_calls(directory: str, calls: int) -> dict[str, float]:
    with RtDB.open(SCHEMA, 1, directory=directory) as db:
        value = tuple(range(8))
        put_us = per_call_us(lambda: db.put("r64", value), calls)
        get_us = per_call_us(lambda: db.get(1, "r64"), calls)
    return {
        "put_us": put_us,
        "get_us": get_us,
        "put_per_s": 1e6 / put_us,
        "get_per_s": 1e6 / get_us,
    }


def _rtdb_writer(directory: str, samples: int, ready, go) -> None:
    with RtDB.open(SCHEMA, 1, directory=directory) as db:
        ready.set()
        go.wait()
        for i in range(samples):
            db.put("r64", (i, time.perf_counter_ns(), 0, 0, 0, 0, 0, 0))
            time.sleep(0.0005)


def rtdb_latency(directory: str, samples: int) -> list[float]:
    ready, go = FORK.Event(), FORK.Event()
    with RtDB.open(SCHEMA, 2, directory=directory) as db:
        writer = FORK.Process(target=_rtdb_writer, args=(directory, samples, ready, go))
        writer.start()
        ready.wait()
        go.set()
        latencies, last = [], -1
        deadline = time.monotonic() + 60
        while len(latencies) < samples - 1 and time.monotonic() < deadline:
            got = db.get(1, "r64")
            if got is None or got.value[0] == last:
                continue
            now = time.perf_counter_ns()
            last = got.value[0]
            latencies.append((now - got.value[1]) / 1e3)
        writer.join(10)
    return latencies


def _queue_echo(inbox, outbox, calls: int) -> None:
    for _ in range(calls):
        outbox.put(inbox.get())


def queue_figures(calls: int, samples: int) -> dict[str, float]:
    inbox, outbox = FORK.Queue(), FORK.Queue()
    echo = FORK.Process(target=_queue_echo, args=(inbox, outbox, calls + samples))
    echo.start()
    data = RECORD.pack(*range(8))
    start = time.perf_counter()
    for _ in range(calls):
        inbox.put(data)
    for _ in range(calls):
        outbox.get()
    throughput = calls / (time.perf_counter() - start)
    latencies = []
    for _ in range(samples):
        sent = time.perf_counter_ns()
        inbox.put(data)
        outbox.get()
        latencies.append((time.perf_counter_ns() - sent) / 2e3)  # one way: half the round trip
    echo.join(10)
    return {"per_s": throughput, **percentiles(latencies)}


def _socket_echo(sock: socket.socket, calls: int) -> None:
    for _ in range(calls):
        sock.send(sock.recv(64))


def socket_figures(calls: int, samples: int) -> dict[str, float]:
    mine, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_DGRAM)
    echo = FORK.Process(target=_socket_echo, args=(theirs, calls + samples))
    echo.start()
    data = RECORD.pack(*range(8))
    start = time.perf_counter()
    for _ in range(calls):
        mine.send(data)
        mine.recv(64)
    throughput = calls / (time.perf_counter() - start)
    latencies = []
    for _ in range(samples):
        sent = time.perf_counter_ns()
        mine.send(data)
        mine.recv(64)
        latencies.append((time.perf_counter_ns() - sent) / 2e3)
    echo.join(10)
    return {"per_s": throughput, **percentiles(latencies)}


def percentiles(latencies_us: list[float]) -> dict[str, float]:
    ordered = sorted(latencies_us)
    return {
        "latency_median_us": statistics.median(ordered),
        "latency_p99_us": ordered[min(len(ordered) - 1, int(0.99 * len(ordered)))],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=200_000)
    parser.add_argument("--samples", type=int, default=2000)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as directory:
        calls = rtdb_calls(directory, args.calls)
        latency = percentiles(rtdb_latency(directory, args.samples))
    queue = queue_figures(args.calls // 10, args.samples)
    sock = socket_figures(args.calls // 10, args.samples)
    figures = {"rtdb": {**calls, **latency}, "queue": queue, "unix_socket": sock}
    if args.json:
        print(json.dumps(figures))
        return
    r = figures["rtdb"]
    print(
        f"RtDB, 64-byte record: put {r['put_us']:.2f} us ({r['put_per_s']:,.0f}/s), "
        f"get {r['get_us']:.2f} us ({r['get_per_s']:,.0f}/s)"
    )
    print(
        f"  writer to reader across processes: median {r['latency_median_us']:.1f} us, "
        f"99th percentile {r['latency_p99_us']:.1f} us"
    )
    for name, f in (("multiprocessing.Queue", queue), ("Unix datagram socket", sock)):
        print(
            f"{name}: {f['per_s']:,.0f} records/s across processes, one-way latency median "
            f"{f['latency_median_us']:.1f} us, 99th percentile {f['latency_p99_us']:.1f} us"
        )
    print(
        f"RtDB put throughput / queue: {r['put_per_s'] / queue['per_s']:.0f}x; "
        f"get / queue: {r['get_per_s'] / queue['per_s']:.0f}x"
    )


if __name__ == "__main__":
    main()
