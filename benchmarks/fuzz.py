"""Fuzz every input from outside for longer than the suite does, and count what breaks.

The same properties the suite checks in a bounded way (``tests/fuzz_properties.py``), each for
its share of ``--minutes``: config text and binary, camera URIs, control values, the servo
emulator's input (a PING must still be answered), replay of corrupted recordings (every intact
frame back, no wrong one), the calibration daemon's socket protocol (against a running
daemon), team-comm datagrams (noise, and authentic frames built wrong), RtDB block files
damaged and values put, and the frame server's WebSocket requests (against a running server).
Prints, per area, the cases tried and the failures, with the first failure's message.

Run: python benchmarks/fuzz.py --minutes 5 [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # the properties live with the tests

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from tests import fuzz_properties as fp  # noqa: E402


def run_area(prop, strategy, seconds: float) -> dict:
    """Run ``prop`` on fresh examples of ``strategy`` until ``seconds`` have passed."""
    tried = failures = 0
    first = ""
    deadline = time.monotonic() + seconds

    @settings(
        max_examples=25,
        deadline=None,
        database=None,
        suppress_health_check=list(HealthCheck),
    )
    @given(strategy)
    def batch(value):
        nonlocal tried
        tried += 1
        prop(value)

    while time.monotonic() < deadline:
        try:
            batch()
        except Exception as exc:  # a failing property (hypothesis shrinks it first)
            failures += 1
            first = first or f"{type(exc).__name__}: {str(exc).splitlines()[0][:200]}"
    return {"cases": tried, "failures": failures, "first_failure": first}


def daemon_area(seconds: float) -> dict:
    import hal
    from camera_ctl.continuous import ContinuousCalibration
    from camera_ctl.errors import ServiceError
    from camera_ctl.service import send, serve
    from camera_ctl.tuning import load_tuning
    from vision.config import default_config

    directory = Path(tempfile.mkdtemp(prefix="fuzz-daemon-"))
    path = directory / "camctl.sock"
    camera = hal.open_camera("sim://spl?scenario=white-card")
    calibration = ContinuousCalibration(camera.control_info(), default_config(), load_tuning())
    stop = threading.Event()
    thread = threading.Thread(
        target=serve, args=(camera, calibration, path), kwargs={"stop": stop}, daemon=True
    )
    thread.start()
    while True:  # the socket file appears at bind, a moment before it listens
        try:
            if path.exists() and send(path, {"command": "status"})["ok"]:
                break
        except ServiceError:
            pass
        time.sleep(0.01)

    def prop(request):
        try:
            reply = send(path, request)
            assert isinstance(reply, dict) and "ok" in reply, reply
        except ServiceError:
            pass
        assert thread.is_alive(), "the daemon stopped"

    try:
        return run_area(prop, fp.daemon_requests, seconds)
    finally:
        stop.set()
        thread.join(timeout=10)
        camera.close()


def server_area(seconds: float) -> dict:
    import logging

    from tests.vision.serving import background_server

    logging.getLogger("vision").setLevel(logging.ERROR)  # each closed connection is logged
    with background_server(record_dir=Path(tempfile.mkdtemp(prefix="fuzz-rec-"))) as running:
        return run_area(
            lambda text: fp.check_server_message(running, text), fp.server_messages(), seconds
        )


def rtdb_areas(seconds: float) -> dict:
    from rtdb import RtDB

    directory = tempfile.mkdtemp(prefix="fuzz-rtdb-")
    results = {
        "rtdb_blocks": run_area(
            lambda damage: fp.check_damaged_block(directory, damage),
            fp.rtdb_damage(),
            seconds,
        )
    }
    with RtDB.open(fp.team_schema(), 1, directory=tempfile.mkdtemp(prefix="fuzz-put-")) as db:
        results["rtdb_put"] = run_area(
            lambda case: fp.check_rtdb_put(db, *case),
            st.tuples(st.sampled_from(["ball", "state", "walls"]), fp.rtdb_values),
            seconds,
        )
    return results


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=1.0, help="total time (default 1)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    if not args.minutes > 0:
        parser.error("--minutes must be above 0")
    share = 60.0 * args.minutes / 11

    from hal.emulated.dynamixel import EmulatedServoBus

    directory = tempfile.mkdtemp(prefix="fuzz-")
    data, originals = fp.make_recording(directory)
    results = {}
    results["config_text"] = run_area(fp.check_config_text, fp.config_texts(), share)
    results["config_binary"] = run_area(fp.check_binary_config, fp.binary_config_bytes(), share)
    results["uris"] = run_area(fp.check_uri, fp.uris() | st.text(max_size=40), share)
    results["control_values"] = run_area(fp.check_control_values, fp.control_updates(), share)
    with EmulatedServoBus([1]) as bus:
        results["servo_input"] = run_area(
            lambda garbage: fp.check_servo_input(bus, garbage), st.binary(max_size=300), share
        )
    results["recordings"] = run_area(
        lambda flips: fp.check_damaged_recording(directory, data, originals, flips),
        fp.recording_flips(),
        share,
    )
    results["daemon_protocol"] = daemon_area(share)
    results["team_datagrams"] = run_area(fp.check_team_datagram, fp.team_datagrams(), share)
    results.update(rtdb_areas(share))
    results["server_requests"] = server_area(share)
    if args.json:
        print(json.dumps(results))
    else:
        print(f"{'area':<16} {'cases':>8} {'failures':>9}  first failure")
        for name, r in results.items():
            print(f"{name:<16} {r['cases']:>8} {r['failures']:>9}  {r['first_failure']}")
    return 1 if any(r["failures"] for r in results.values()) else 0


if __name__ == "__main__":
    raise SystemExit(main())
