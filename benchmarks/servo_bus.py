"""Round trips on the servo bus: dynamixel-sdk against the emulated AX-12A bus (a pty).

Prints, from the same run:

* one READ of ``present_position`` (2 bytes) through ``hal.servo.DynamixelBus``, against the
  same instruction and status packet exchanged with pyserial alone (the peer baseline: no SDK,
  no lock), and the bytes' time on a real 1 Mbps wire (10 bits a byte);
* a whole 20-servo pose: one SYNC_WRITE (what ``Robot.set_pose`` sends), against 20 WRITEs
  with a status packet each (what a library without sync write does);
* reading the whole pose back servo by servo (AX servos have no sync read).

A pty has no baud rate: the emulator answers as fast as the machine lets it, so the figures
are the software's cost; on a real bus add the wire times printed beside them.

Run: python benchmarks/servo_bus.py [--repeats N] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import serial

from hal.emulated.dynamixel import EmulatedServoBus, packet
from hal.servo import DynamixelBus

IDS = list(range(1, 21))
WIRE_US_PER_BYTE = 10.0  # 1 Mbps, 8N1


def median_ms(fn, repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def measure(repeats: int) -> dict[str, float]:
    r: dict[str, float] = {}
    with EmulatedServoBus(IDS) as emulated:
        with DynamixelBus(emulated.port) as bus:
            for i in IDS:
                bus.write(i, "return_delay", 0)
            bus.sync_write("torque_enable", dict.fromkeys(IDS, 1))
            r["read_ms_median"] = median_ms(lambda: bus.read(1, "present_position"), repeats)
            pose = {i: 10.0 * (i % 3 - 1) for i in IDS}
            r["sync_write_pose_ms_median"] = median_ms(
                lambda: bus.sync_write("goal_position", pose), repeats
            )

            def one_by_one() -> None:
                for i, angle in pose.items():
                    bus.write(i, "goal_position", angle)

            r["baseline_writes_pose_ms_median"] = median_ms(one_by_one, max(repeats // 10, 5))
            r["read_pose_ms_median"] = median_ms(
                lambda: bus.read_many(IDS, "present_position"), max(repeats // 10, 5)
            )
        request = packet(1, 2, [36, 2])
        with serial.Serial(emulated.port, 1_000_000, timeout=0.1) as raw:

            def raw_read() -> None:
                raw.write(request)
                got = raw.read(8)
                assert len(got) == 8

            r["baseline_pyserial_read_ms_median"] = median_ms(raw_read, repeats)
    r["sdk_overhead_ms"] = r["read_ms_median"] - r["baseline_pyserial_read_ms_median"]
    r["sync_write_speedup"] = r["baseline_writes_pose_ms_median"] / r["sync_write_pose_ms_median"]
    sync_bytes = 8 + len(IDS) * 3
    r["wire_read_ms"] = (8 + 8) * WIRE_US_PER_BYTE / 1e3
    r["wire_sync_write_ms"] = sync_bytes * WIRE_US_PER_BYTE / 1e3
    r["wire_writes_pose_ms"] = len(IDS) * (9 + 6) * WIRE_US_PER_BYTE / 1e3
    return r


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=500, help="round trips per figure")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    r = measure(args.repeats)
    if args.json:
        print(json.dumps({k: round(v, 4) for k, v in r.items()}))
        return 0
    print("servo bus, dynamixel-sdk 1 Mbps on the emulated AX-12A bus (median):")
    print(
        f"  READ present_position      {r['read_ms_median']:.3f} ms   pyserial alone "
        f"{r['baseline_pyserial_read_ms_median']:.3f} ms (SDK + lock: "
        f"{r['sdk_overhead_ms']:+.3f} ms); on the wire {r['wire_read_ms']:.2f} ms"
    )
    print(
        f"  pose of {len(IDS)}, one SYNC_WRITE  {r['sync_write_pose_ms_median']:.3f} ms   "
        f"{len(IDS)} WRITEs {r['baseline_writes_pose_ms_median']:.3f} ms "
        f"({r['sync_write_speedup']:.0f}x); on the wire {r['wire_sync_write_ms']:.2f} vs "
        f"{r['wire_writes_pose_ms']:.2f} ms"
    )
    print(f"  pose read back, 20 READs   {r['read_pose_ms_median']:.3f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
