"""pypot (the Poppy project's servo library) driving ``bioloid emulate``, as a user with pypot
would: scan, model, return delay, torque, LED, goal positions, and 300 writes with the factory
return delay, each read back. pypot installs from PyPI (``pip install --no-deps pypot==5.0.2``:
its dynamixel layer needs only pyserial and numpy); CI installs it.

pypot writes with SYNC_WRITE (no status packet) and flushes the port before every packet. On a
pseudo-terminal that flush discards bytes the kernel has not yet handed to the emulator (it does
so from a worker thread, within microseconds when a core is free), where a real USB adapter has
sent them long since. ``bioloid emulate`` polls the wire while the bus is busy, which takes the
loss from about a third of such writes to none on a quiet machine; but when every core is busy
the loss is back: a CI run with both cores taken lost 325 of 500. So the loss is printed, not
bounded, and what is asserted is what a pypot user can rely on: a write that is read back, and
written again when it went missing, lands, with the value written, on every servo.
"""

from __future__ import annotations

import re
import subprocess
import sys
import time

import pytest

dxl = pytest.importorskip("pypot.dynamixel", reason="pip install --no-deps pypot==5.0.2")


@pytest.fixture
def emulated_port():
    process = subprocess.Popen(
        [sys.executable, "-m", "bioloid.cli", "emulate", "--ids", "1,2,3"],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        line = process.stdout.readline()
        match = re.search(r"on (/dev/\S+)", line)
        assert match, line
        yield match.group(1)
    finally:
        process.terminate()
        process.wait(timeout=10)


def tries_to_write(write, read, expected, waits_s=(0.0, 0.01, 0.05, 0.2, 0.5)) -> int | None:
    """Write, read back, and again while the write went missing (see the module docstring).

    Each try waits longer between the write and the read back, because the read's flush is what
    discards a write the emulator has not taken yet: on a loaded machine the emulator can be off
    the CPU for tens of milliseconds. Returns how many tries it took, None if none landed.
    """
    for tries, wait_s in enumerate(waits_s, start=1):
        write()
        time.sleep(wait_s)
        if read() == expected:
            return tries
    return None


def test_pypot_scans_reads_and_writes_the_emulated_bus(emulated_port):
    ids = (1, 2, 3)
    with dxl.DxlIO(emulated_port, baudrate=1_000_000, timeout=0.05) as io:
        assert io.scan(range(1, 8)) == [1, 2, 3]
        assert io.get_model(ids) == ("AX-12", "AX-12", "AX-12")
        assert io.get_return_delay_time((1,)) == (500,)  # the factory's 500 us, unchanged
        assert tries_to_write(
            lambda: io.enable_torque(ids), lambda: io.is_torque_enabled(ids), (True,) * 3
        )
        assert tries_to_write(lambda: io.switch_led_on((2,)), lambda: io.is_led_on((2,)), (True,))
        tries = []
        for k in range(300):
            servo, goal = k % 3 + 1, k % 40 - 20
            tries.append(
                tries_to_write(
                    lambda servo=servo, goal=goal: io.set_goal_position({servo: float(goal)}),
                    lambda servo=servo: tuple(round(g) for g in io.get_goal_position((servo,))),
                    (goal,),
                )
            )
        retried = sum(t is not None and t > 1 for t in tries)
        print(f"pypot: {retried} of 300 writes lost on the pty and written again")
        assert None not in tries, [k for k, t in enumerate(tries) if t is None]
