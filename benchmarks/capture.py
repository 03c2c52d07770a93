"""Speed of the real capture path on the emulated driver, of recording, and of replay.

The emulated V4L2 driver is fed a still frame (a ``StillSource``: the simulated camera's
rendering costs ~8 ms a frame and would hide what is measured here), so the figures are the
V4L2 layer's own cost per frame: select + DQBUF + QBUF through the syscall layer, plus the
driver emulator writing 614 kB into the buffer, which a real driver does by DMA.

* V4L2 mmap, zero-copy (frames are views of the driver's buffers) and with a copy per frame;
* the peer baseline from the same run: the same device read through OpenCV's ``VideoCapture``
  interface, as the thesis's Bioloid code did (YUYV -> BGR by OpenCV, back to YUYV for the
  pipeline);
* NAO camera switch (stream off, I2C select, settings, stream on) on the emulated path;
* recording to MCAP, and replay as fast as possible (``file://...?rate=fast``).

Run: python benchmarks/capture.py [--frames N] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import hal
from hal.emulated.devices import UVC_WEBCAM, add_nao
from hal.emulated.kernel import EmulatedKernel
from hal.emulated.v4l2_driver import EmulatedVideoDevice
from hal.recording import Recorder
from hal.syscalls import installed
from hal.uvc import OpenCvCamera, UvcCamera


class StillSource:
    """One simulated frame, given again and again (what the emulated driver writes)."""

    def __init__(self) -> None:
        with hal.open_camera("sim://spl?scenario=static-ball&seed=1") as camera:
            self.frame = camera.capture()

    def capture(self):
        return self.frame

    def apply(self, settings) -> None:
        pass

    def select(self, name: str) -> None:
        pass


def per_frame_ms(camera, frames: int) -> float:
    for _ in range(5):
        camera.capture()
    times = []
    for _ in range(frames):
        start = time.perf_counter()
        camera.capture()
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def webcam(kernel: EmulatedKernel) -> None:
    kernel.add("/dev/video0", EmulatedVideoDevice(UVC_WEBCAM, StillSource()))


def measure(frames: int) -> dict[str, float]:
    r: dict[str, float] = {}
    stream = {"width": 640, "height": 480, "fps": 30.0, "buffers": 4}
    for zero_copy, key in ((True, "v4l2_zero_copy_ms_median"), (False, "v4l2_copy_ms_median")):
        kernel = EmulatedKernel()
        webcam(kernel)
        with UvcCamera(
            "uvc://", "/dev/video0", syscalls=kernel, zero_copy=zero_copy, **stream
        ) as c:
            r[key] = per_frame_ms(c, frames)
    kernel = EmulatedKernel()
    webcam(kernel)
    with OpenCvCamera("uvc://?opencv=1", "/dev/video0", syscalls=kernel, **stream) as c:
        r["baseline_opencv_ms_median"] = per_frame_ms(c, frames)
    r["speedup_zero_copy"] = r["baseline_opencv_ms_median"] / r["v4l2_zero_copy_ms_median"]
    r["zero_copy_frames_per_s"] = 1e3 / r["v4l2_zero_copy_ms_median"]

    kernel = EmulatedKernel()
    add_nao(kernel)
    switches = []
    with installed(kernel), hal.open_camera("nao:///dev/video0") as camera:
        for i in range(20):
            camera.select("upper" if i % 2 == 0 else "lower")
            switches.append(camera.last_switch_s)
    r["nao_switch_ms_median"] = 1e3 * statistics.median(switches)

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.mcap"
        source = StillSource().frame
        start = time.perf_counter()
        with hal.open_camera("sim://spl") as camera, Recorder(path, camera.info) as rec:
            for _ in range(frames):
                rec.write(source)
        r["record_ms_per_frame"] = 1e3 * (time.perf_counter() - start) / frames
        r["record_kb_per_frame"] = path.stat().st_size / 1e3 / frames
        with hal.open_camera(f"file://{path}?rate=fast") as replay:
            start = time.perf_counter()
            for _ in range(frames):
                replay.capture()
            r["replay_frames_per_s"] = frames / (time.perf_counter() - start)
    return r


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=200, help="frames per figure")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    r = measure(args.frames)
    if args.json:
        print(json.dumps({k: round(v, 3) for k, v in r.items()}))
        return 0
    print(f"capture, 640x480 YUYV on the emulated driver ({args.frames} frames, median):")
    print(
        f"  V4L2 mmap, zero-copy   {r['v4l2_zero_copy_ms_median']:.3f} ms "
        f"({r['zero_copy_frames_per_s']:.0f} frames/s)"
    )
    print(f"  V4L2 mmap, copied      {r['v4l2_copy_ms_median']:.3f} ms")
    print(
        f"  OpenCV VideoCapture    {r['baseline_opencv_ms_median']:.3f} ms (baseline; "
        f"zero-copy is {r['speedup_zero_copy']:.1f}x faster)"
    )
    print(f"NAO camera switch (emulated)  {r['nao_switch_ms_median']:.3f} ms (thesis: 29 ms)")
    print(
        f"record to MCAP         {r['record_ms_per_frame']:.2f} ms per frame, "
        f"{r['record_kb_per_frame']:.0f} kB per frame (zstd)"
    )
    print(f"replay (rate=fast)     {r['replay_frames_per_s']:.0f} frames/s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
