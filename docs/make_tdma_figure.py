"""Make docs/images/tdma_round.png: a measured TDMA round of four agents, before and after one
leaves, from a real run of four comm processes on loopback.

Each agent is its own process with its own database, started at a random moment in the round;
agent 4 is killed (SIGKILL) after 2.5 s and started again at 5 s. The figure plots every slot
start of every agent at its phase in the round (its time modulo Ttup) against the run's time,
and prints the spacing of the slots in steady state.

Run: python docs/make_tdma_figure.py   (about 8 s)
"""

from __future__ import annotations

import multiprocessing
import os
import random
import signal
import tempfile
import time
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from rtdb import RtDB, parse_schema
from rtdb.comm import Comm, Loopback

PERIOD_MS = 100
KEY = b"the figure's team key, 16+ bytes"
SCHEMA = parse_schema(
    {
        "rtdb": {"name": "tdma-figure", "agents": 4},
        "record": [{"id": 1, "name": "ball", "format": "<?ffff", "period_ms": PERIOD_MS}],
    }
)
FORK = multiprocessing.get_context("fork")
OUT = Path(__file__).parent / "images" / "tdma_round.png"


def agent(number: int, base: int, directory: str, seconds: float, slots) -> None:
    time.sleep(random.Random(number).uniform(0, PERIOD_MS / 1000))  # any phase to start
    with RtDB.open(SCHEMA, number, directory=directory) as db:
        db.put("ball", (True, 1.0, 0.0, 0.0, 0.0))
        comm = Comm(db, Loopback(number, 4, base), team=1, key=KEY, period_ms=PERIOD_MS)
        end = time.monotonic() + seconds
        sent = 0
        while time.monotonic() < end:
            comm.run(0.2)
            for t in comm.stats.slots_ns[sent:]:
                slots.put((number, t))
            sent = len(comm.stats.slots_ns)
        comm.transport.close()


def main() -> None:
    base = random.randint(20000, 50000)
    slots = FORK.Queue()
    t0 = time.monotonic_ns()
    with tempfile.TemporaryDirectory() as root:

        def start(number: int, seconds: float) -> multiprocessing.Process:
            directory = Path(root) / f"robot{number}-{time.monotonic_ns()}"
            directory.mkdir()
            process = FORK.Process(
                target=agent, args=(number, base, str(directory), seconds, slots)
            )
            process.start()
            return process

        processes = [start(n, 8.0) for n in (1, 2, 3)]
        fourth = start(4, 8.0)
        time.sleep(2.5)
        os.kill(fourth.pid, signal.SIGKILL)
        fourth.join()
        time.sleep(2.5)
        processes.append(start(4, 3.0))
        for p in processes:
            p.join()
    records = []
    while not slots.empty():
        records.append(slots.get())
    period = PERIOD_MS * 1_000_000
    figure = Figure(figsize=(9, 4.2))
    ax = figure.subplots()
    for number, marker in zip((1, 2, 3, 4), "osD^", strict=True):
        times = np.array([t for n, t in records if n == number])
        ax.plot((times - t0) / 1e9, (times % period) / 1e6, marker, ms=2.5, label=f"agent {number}")
    for x, text in ((2.5, "agent 4 killed"), (5.0, "agent 4 back")):
        ax.axvline(x, color="0.5", ls=":", lw=1)
        ax.text(x, PERIOD_MS * 0.98, f" {text}", fontsize=8, va="top")
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"slot start, phase in the {PERIOD_MS} ms round (ms)")
    ax.set_ylim(0, PERIOD_MS)
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3)
    figure.tight_layout()
    OUT.parent.mkdir(exist_ok=True)
    figure.savefig(OUT, dpi=110)
    for label, lo, hi, n in (
        ("four", 1.5, 2.4, 4),
        ("three", 4.0, 4.9, 3),
        ("four again", 7.0, 8.0, 4),
    ):
        times = sorted(t for _, t in records if lo * 1e9 <= t - t0 < hi * 1e9)
        gaps = np.diff(times) / 1e6
        spread = np.abs(gaps - PERIOD_MS / n)
        print(
            f"{label} agents ({lo}-{hi} s): {len(gaps)} gaps, median {np.median(gaps):.1f} ms "
            f"(Ttup/{n} = {PERIOD_MS / n:.1f}), spread median {np.median(spread):.2f} ms, "
            f"95th percentile {np.percentile(spread, 95):.2f} ms"
        )
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
