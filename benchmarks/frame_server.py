"""What serving the vision loop to browsers costs the loop, and what the clients get.

A ``vision serve`` process serves a camera, and this process is its clients, in one run:

* the loop's frame rate (from ``/status``) with no client (before the clients and after them,
  so the machine's own drift shows), with 1 and with 4 clients, one of the 4 stalled (it
  subscribes to every stream, then never reads a byte);
* frames per second and latency per stream to each reading client (latency: from the server's
  ``CLOCK_MONOTONIC`` when the frame's detections were ready, in its message header, to the
  message's arrival here, on the same clock);
* the loop's rate while 20 clients send ``auto`` requests (expensive: a proposal over the
  whole frame and a new table) as fast as they are answered, and how many were done or
  answered busy (``vision.serve.server_limits``; the design before it went from 17 to 5 frames/s);
* slider-to-new-classification latency: a ``set_class`` sent, until the first index image
  classified by the new table arrives (it includes waiting for the next frame);
* the loop's rate with one Foxglove client subscribed to every channel of ``--foxglove``
  (``vision.serve.foxglove_live``: camera image, index image, annotations, state), and what it
  receives per channel (target, issue 32: the loop loses at most 5 %);
* the baseline from the same run: the naive design, which encodes the same streams on the
  vision thread for every frame, its loop rate against the served loop's.

The camera is a recording of the simulator replayed at ``--max-fps`` (default 30, as a NAO
camera delivers), so the measure is the serving, not the simulator's rendering; with
``--max-fps 0`` the loop runs as fast as it can, which shows the cost on the CPU most
directly. Target (issue 14): the loop loses at most 5 % with 4 clients attached.

Run: python benchmarks/frame_server.py [--seconds S] [--max-fps F] [--json]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import re
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

# Run as a script, this file's directory comes first on the path and its name would hide the
# package it measures.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent]
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the Foxglove client of the tests

import hal  # noqa: E402
from hal.recording import Recorder  # noqa: E402
from tests.foxglove_client import FoxgloveClient  # noqa: E402
from vision.serve.frame_client import STREAM_OF, FrameClient, raw_connection  # noqa: E402

STREAMS = ["raw", "index", "painted"]


def make_recording(path: Path, frames: int) -> None:
    with hal.open_camera("sim://spl?scenario=walk-to-ball&seed=3") as camera:
        with Recorder(path, camera.info) as recorder:
            for _ in range(frames):
                recorder.write(camera.capture())


def start_server(camera: str, max_fps: float) -> tuple[subprocess.Popen[str], str, str]:
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "vision.cli",
            "serve",
            "--camera",
            camera,
            "--port",
            "0",
            "--no-camctl",
            "--max-fps",
            str(max_fps),
            "--foxglove",
            "0",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert process.stdout is not None
    viewer = None
    for line in process.stdout:
        found = re.search(r"viewer on (http://\S+?)/(\s|$)", line)
        if found:
            viewer = found.group(1)
        found = re.search(r"Foxglove on (ws://\S+)", line)
        if found and viewer is not None:
            return process, viewer, found.group(1)
    raise RuntimeError(
        f"vision serve did not start: {process.stderr.read() if process.stderr else ''}"
    )


def status(url: str) -> dict:
    with urllib.request.urlopen(f"{url}/status", timeout=10) as answer:
        return json.load(answer)


async def loop_rate(url: str, seconds: float) -> float:
    first = await asyncio.to_thread(status, url)
    await asyncio.sleep(seconds)
    last = await asyncio.to_thread(status, url)
    return (last["frames"] - first["frames"]) / (last["monotonic_s"] - first["monotonic_s"])


async def reading_client(url: str, stop: asyncio.Event) -> dict[str, dict[str, float]]:
    """Read every stream until ``stop``: per stream, frames a second and latency."""
    async with await FrameClient.connect(url) as client:
        await client.request("subscribe", streams=STREAMS, quality=75)
        arrivals: dict[str, list[int]] = {s: [] for s in STREAMS}
        latency: dict[str, list[float]] = {s: [] for s in STREAMS}
        start = time.monotonic()
        while not stop.is_set():
            try:
                arrived, message = await asyncio.wait_for(client.messages.get(), 0.5)
            except TimeoutError:
                continue
            stream = STREAM_OF.get(message.type)
            if stream is None:
                continue
            arrivals[stream].append(arrived)
            latency[stream].append((arrived - message.timestamp_ns) / 1e6)
        elapsed = time.monotonic() - start
    return {
        s: {
            "fps": round(len(arrivals[s]) / elapsed, 1),
            "latency_ms_median": round(statistics.median(latency[s]), 1) if latency[s] else None,
            "latency_ms_p95": round(sorted(latency[s])[int(0.95 * (len(latency[s]) - 1))], 1)
            if latency[s]
            else None,
        }
        for s in STREAMS
    }


async def with_clients(url: str, readers: int, stalled: int, seconds: float) -> dict:
    stalls = [raw_connection(url, STREAMS) for _ in range(stalled)]
    stop = asyncio.Event()
    tasks = [asyncio.create_task(reading_client(url, stop)) for _ in range(readers)]
    await asyncio.sleep(1.0)  # connected and streaming before the window opens
    rate = await loop_rate(url, seconds)
    stop.set()
    per_client = await asyncio.gather(*tasks)
    for s in stalls:
        s.close()
    return {"loop_fps": round(rate, 2), "clients": per_client}


async def hammering(url: str, clients: int, seconds: float) -> dict:
    """``clients`` clients each sending ``auto`` (field) as fast as they are answered, three
    at a time: the loop's rate meanwhile, and what the clients got."""
    stop = asyncio.Event()
    done, busy = [0], [0]

    async def client_loop() -> None:
        async with await FrameClient.connect(url) as client:
            await client.next_frame()

            async def one() -> None:
                while not stop.is_set():
                    reply = await client.request("auto", what="field", timeout=120)
                    if reply.get("busy"):
                        busy[0] += 1
                    elif reply["ok"]:
                        done[0] += 1

            await asyncio.gather(*(one() for _ in range(3)))

    tasks = [asyncio.create_task(client_loop()) for _ in range(clients)]
    await asyncio.sleep(1.0)
    rate = await loop_rate(url, seconds)
    stop.set()
    await asyncio.gather(*tasks, return_exceptions=True)
    return {"loop_fps": round(rate, 2), "auto_done": done[0], "auto_busy": busy[0]}


async def slider_latency(url: str, moves: int) -> list[float]:
    async with await FrameClient.connect(url) as client:
        await client.request("subscribe", streams=["index"])
        await client.next_frame({"index"})
        times = []
        for k in range(moves + 1):
            start = time.monotonic()
            reply = await client.request("set_class", name="orange", saturation=[120 + k % 2, 245])
            while True:
                frame = await client.next_frame({"index"})
                if frame.record["lut_version"] >= reply["lut_version"]:
                    break
            if k:  # the first change also builds the editor's tables
                times.append((time.monotonic() - start) * 1e3)
        return times


def inline_baseline(camera: str, seconds: float, max_fps: float) -> float:
    """The naive design's loop rate: the same streams encoded on the vision thread."""
    import io

    from PIL import Image

    from vision.colorspace import yuyv_to_rgb
    from vision.config import default_config
    from vision.painting import paint_detections
    from vision.pipeline import Pipeline
    from vision.serve.stream_protocol import pack_index

    config = default_config()
    pipeline = Pipeline(config)
    period = 1.0 / max_fps if max_fps > 0 else 0.0
    frames = 0
    with hal.open_camera(camera) as cam:
        start = time.monotonic()
        while time.monotonic() - start < seconds:
            began = time.monotonic()
            try:
                frame = cam.capture()
            except hal.EndOfRecording:
                cam.close()
                cam = hal.open_camera(camera)
                frame = cam.capture()
            found = pipeline.process(frame.yuyv, keep_index=True)
            Image.fromarray(yuyv_to_rgb(frame.yuyv)).save(io.BytesIO(), "JPEG", quality=75)
            Image.fromarray(paint_detections(found.index, found, config)).save(
                io.BytesIO(), "PNG", compress_level=1
            )
            pack_index(found.index)
            frames += 1
            rest = period - (time.monotonic() - began)
            if rest > 0:
                time.sleep(rest)
        return frames / (time.monotonic() - start)


async def with_foxglove(url: str, foxglove: str, seconds: float) -> dict:
    """The loop's rate while one Foxglove client takes every channel, and what it got."""
    stop = asyncio.Event()
    counts: dict[str, int] = {}

    async def client() -> None:
        async with FoxgloveClient(foxglove) as fox:
            await fox.subscribe(*fox.channels)
            while not stop.is_set():
                try:
                    topic, _, _ = await fox.next_message(timeout=1.0)
                except TimeoutError:
                    continue
                counts[topic] = counts.get(topic, 0) + 1

    task = asyncio.create_task(client())
    await asyncio.sleep(1.0)  # subscribed and streaming
    counts.clear()
    rate = await loop_rate(url, seconds)
    stop.set()
    await task
    return {
        "loop_fps": rate,
        "messages_per_s": {t: round(n / seconds, 1) for t, n in counts.items()},
    }


async def measure(camera: str, seconds: float, max_fps: float) -> dict:
    process, url, foxglove = start_server(camera, max_fps)
    try:
        await asyncio.sleep(2.0)  # the first frames build the pipeline's caches
        idle_before = await loop_rate(url, seconds)
        one = await with_clients(url, 1, 0, seconds)
        four = await with_clients(url, 3, 1, seconds)
        await asyncio.sleep(1.0)  # the clients are gone
        fox = await with_foxglove(url, foxglove, seconds)
        await asyncio.sleep(1.0)
        hammered = await hammering(url, 20, seconds)
        await asyncio.sleep(2.0)
        idle_after = await loop_rate(url, seconds)
        slider = await slider_latency(url, 20)
    finally:
        process.terminate()
        process.wait(10)
    # No client before and after the clients: the machine's own drift shows as their spread.
    idle = (idle_before + idle_after) / 2
    return {
        "camera": camera,
        "max_fps": max_fps,
        "loop_fps_no_client": round(idle, 2),
        "loop_fps_no_client_before_after": [round(idle_before, 2), round(idle_after, 2)],
        "one_client": one,
        "four_clients_one_stalled": four,
        "loss_with_four_percent": round(100 * (1 - four["loop_fps"] / idle), 1),
        "one_foxglove_client": fox,
        "loss_with_foxglove_percent": round(100 * (1 - fox["loop_fps"] / idle), 1),
        "twenty_clients_sending_auto": hammered,
        "loss_with_auto_percent": round(100 * (1 - hammered["loop_fps"] / idle), 1),
        "slider_ms_median": round(statistics.median(slider), 1),
        "slider_ms_max": round(max(slider), 1),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=8.0, help="each window (default 8)")
    parser.add_argument("--max-fps", type=float, default=30.0, help="the loop's limit (0: none)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        recording = Path(tmp) / "walk-to-ball.mcap"
        make_recording(recording, 60)
        camera = f"file://{recording}?rate=fast&loop=1"
        result = asyncio.run(measure(camera, args.seconds, args.max_fps))
        result["baseline_inline_encoding_fps"] = round(
            inline_baseline(camera, args.seconds, args.max_fps), 2
        )
    if args.json:
        print(json.dumps(result))
        return 0
    idle = result["loop_fps_no_client"]
    print(f"camera: a recording of the simulator, replayed; loop limit {args.max_fps:g} frames/s")
    before, after = result["loop_fps_no_client_before_after"]
    print(
        f"vision loop, no client:              {idle:6.2f} frames/s "
        f"(mean of {before:.2f} before the clients and {after:.2f} after)"
    )
    print(f"vision loop, 1 client:               {result['one_client']['loop_fps']:6.2f} frames/s")
    four = result["four_clients_one_stalled"]
    print(
        f"vision loop, 4 clients (1 stalled):  {four['loop_fps']:6.2f} frames/s "
        f"(loses {result['loss_with_four_percent']:.1f} %; target at most 5 %)"
    )
    for k, client in enumerate(four["clients"], 1):
        parts = ", ".join(
            f"{s} {v['fps']:.1f}/s {v['latency_ms_median']} ms (p95 {v['latency_ms_p95']})"
            for s, v in client.items()
        )
        print(f"  reading client {k}: {parts}")
    fox = result["one_foxglove_client"]
    print(
        f"vision loop, 1 Foxglove client:      {fox['loop_fps']:6.2f} frames/s "
        f"(loses {result['loss_with_foxglove_percent']:.1f} %; target at most 5 %)"
    )
    got = ", ".join(f"{t} {n:.1f}/s" for t, n in sorted(fox["messages_per_s"].items()))
    print(f"  Foxglove client got: {got}")
    hammered = result["twenty_clients_sending_auto"]
    print(
        f"vision loop, 20 clients sending auto: {hammered['loop_fps']:5.2f} frames/s "
        f"(loses {result['loss_with_auto_percent']:.1f} %; {hammered['auto_done']} done, "
        f"{hammered['auto_busy']} answered busy)"
    )
    print(
        f"slider to new classification: median {result['slider_ms_median']:.0f} ms, "
        f"max {result['slider_ms_max']:.0f} ms (target 150 ms)"
    )
    print(
        f"baseline, the same streams encoded on the vision thread: "
        f"{result['baseline_inline_encoding_fps']:.2f} frames/s (served loop: {idle:.2f} "
        f"with none, {four['loop_fps']:.2f} with 4 clients)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
