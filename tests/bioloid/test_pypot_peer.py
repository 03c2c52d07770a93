"""pypot (the Poppy project's servo library) driving ``bioloid emulate``, as a user with pypot
would: scan, model, return delay, torque, LED, goal positions, and 500 writes with the factory
return delay, each read back. pypot installs from PyPI (``pip install --no-deps pypot==5.0.2``:
its dynamixel layer needs only pyserial and numpy); CI installs it.

pypot writes with SYNC_WRITE (no status packet) and flushes the port before every packet. On a
pseudo-terminal that flush discards bytes the emulator has not read yet (the kernel hands a
pty's input to its reader from a worker thread), where a real USB adapter has sent them long
since. ``bioloid emulate`` polls the wire while the bus is busy, which takes the loss from about
a third of such writes to none on a quiet machine; on a loaded one the odd write can still go,
so the bound below is 2 %, not 0, and the figure is printed. The loss follows the machine's
momentary load (1 to 3 of 500 here, once 22 on a busy CI machine), so a round over the bound
is run again: a regression loses in both.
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


def written(write, read, expected, waits_s=(0.0, 0.01, 0.05, 0.2, 0.5)) -> bool:
    """Write, read back; again if the write went missing (see the module docstring).

    Each try waits longer between the write and the read back, because the read's flush is what
    discards a write the emulator has not taken yet: on a loaded machine the emulator can be off
    the CPU for tens of milliseconds (CI once lost three LED writes in a row without a wait).
    """
    for wait_s in waits_s:
        write()
        time.sleep(wait_s)
        if read() == expected:
            return True
    return False


def test_pypot_scans_reads_and_writes_the_emulated_bus(emulated_port):
    ids = (1, 2, 3)
    with dxl.DxlIO(emulated_port, baudrate=1_000_000, timeout=0.05) as io:
        assert io.scan(range(1, 8)) == [1, 2, 3]
        assert io.get_model(ids) == ("AX-12", "AX-12", "AX-12")
        assert io.get_return_delay_time((1,)) == (500,)  # the factory's 500 us, unchanged
        assert written(
            lambda: io.enable_torque(ids), lambda: io.is_torque_enabled(ids), (True,) * 3
        )
        assert written(lambda: io.switch_led_on((2,)), lambda: io.is_led_on((2,)), (True,))
        assert written(
            lambda: io.set_goal_position({1: 30.0}),
            lambda: tuple(round(g) for g in io.get_goal_position((1,))),
            (30,),
        )
        losses = []
        for _ in range(2):  # a second round only when the first lost too many (see below)
            lost = 0
            for k in range(500):
                servo, goal = k % 3 + 1, float(k % 40 - 20)
                io.set_goal_position({servo: goal})
                (read,) = io.get_goal_position((servo,))
                lost += abs(read - goal) > 0.3  # one AX-12A step is 0.29 degrees
            losses.append(lost)
            print(f"pypot: {lost} of 500 writes lost on the pty")
            if lost <= 10:
                break
        # One busy moment of a shared CI machine has cost 22 of 500 (quiet: 1 to 3); an
        # emulator that drops writes loses them in both rounds.
        assert min(losses) <= 10, losses
