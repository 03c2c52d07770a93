"""Speed of the vision pipeline against the OpenCV way, on the same frames in the same run.

Our pipeline: LUT index image (thesis Algorithm 1), scan lines, clusters, ball / goal / line
validation (numba kernels). The baseline is what a competent user writes with OpenCV instead,
at the same working resolution and with the same rules: subsample the 640x480 YUYV frame to
320x240 the same way (every other row, one macropixel per pixel), YCrCb -> BGR -> HSV, ``inRange``
per colour class (two for a hue range that wraps), ``connectedComponentsWithStats`` for the
ball and goal colours, the same field-boundary, size and nearest-ball rules.

Frames: simulated NAO frames in a ring of four buffers, as a V4L2 mmap driver hands them out;
the "cold" figure reads each frame from main memory for the first time. Also printed: the LUT
build, one class's rebuild (live colour calibration), and what numba's first call costs (a
one-off per machine: compiled code is cached on disk).

Targets (issue 6): index image <= 0.1 ms, whole pipeline <= 0.3 ms median, >= 4x the OpenCV way.

Run: python benchmarks/vision_pipeline.py [--frames N] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import cv2
import numpy as np

import hal
from vision.config import default_config
from vision.index import index_image
from vision.lut import LutEditor, build_lut
from vision.pipeline import Pipeline
from vision.profile import load_profile

SCENARIOS = ("static-ball", "goal-view", "walk-to-ball", "no-ball")


class OpenCvPipeline:
    """The same job done the usual OpenCV way (see the module docstring)."""

    def __init__(self, config, profile) -> None:
        self.profile = profile
        self.ranges = {}
        for c in config.colours:
            lo_h, hi_h = c.hue[0] // 2, c.hue[1] // 2  # OpenCV's 8-bit hue is degrees / 2
            lo = (c.saturation[0], c.value[0])
            hi = (c.saturation[1], c.value[1])
            spans = [(lo_h, hi_h)] if c.hue[0] <= c.hue[1] else [(lo_h, 179), (0, hi_h)]
            self.ranges[c.name] = [
                (np.array([a, lo[0], lo[1]], np.uint8), np.array([b, hi[0], hi[1]], np.uint8))
                for a, b in spans
            ]

    def mask(self, hsv, name):
        spans = self.ranges[name]
        m = cv2.inRange(hsv, *spans[0])
        for span in spans[1:]:
            m |= cv2.inRange(hsv, *span)
        return m

    def process(self, yuyv):
        p = self.profile
        macro = yuyv[::2].reshape(yuyv.shape[0] // 2, -1, 4)
        # V4L2's YUV is OpenCV's YCrCb (see vision.colorspace): channels Y, Cr = V, Cb = U.
        ycrcb = np.ascontiguousarray(macro[..., [0, 3, 1]])
        hsv = cv2.cvtColor(cv2.cvtColor(ycrcb, cv2.COLOR_YCrCb2BGR), cv2.COLOR_BGR2HSV)
        green = self.mask(hsv, p.field_colour)
        h, w = green.shape
        has = green.any(axis=0)
        boundary = np.where(has, green.argmax(axis=0), h)
        ball = None
        best = np.inf
        n, _, stats, cents = cv2.connectedComponentsWithStats(self.mask(hsv, p.ball.colour))
        for i in range(1, n):
            bw, bh, area = stats[i][2:]
            if area < p.ball.min_area or max(bw / bh, bh / bw) > p.ball.max_aspect:
                continue
            cx, cy = cents[i]
            if cy < boundary[int(cx)] - p.ball.boundary_margin:
                continue
            d = np.hypot(cx - w / 2, cy - h)
            if d < best:
                best, ball = d, (cx, cy, max(bw, bh) / 2)
        goals = []
        for colour in p.goal.colours:
            n, _, stats, cents = cv2.connectedComponentsWithStats(self.mask(hsv, colour))
            posts = [
                (cents[i][0], stats[i][1] + stats[i][3] - 1)
                for i in range(1, n)
                if stats[i][4] >= p.goal.min_area
                and stats[i][1] + stats[i][3] - 1
                >= boundary[int(cents[i][0])] - p.goal.boundary_margin
            ]
            if posts:
                goals.append(posts[:2])
        white = self.mask(hsv, p.lines.colour)
        rows = np.arange(h)[:, None]
        points = np.argwhere((white[::2, ::2] > 0) & (rows[::2] >= boundary[None, ::2]))
        return ball, goals, points


def median_ms(fn, frames) -> float:
    times = []
    for f in frames:
        start = time.perf_counter()
        fn(f)
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def run(repeats: int) -> dict[str, float]:
    config = default_config()
    profile = load_profile("nao-soccer")
    r: dict[str, float] = {}

    start = time.perf_counter()
    lut = build_lut(config)
    r["lut_build_first_call_s"] = time.perf_counter() - start  # includes loading numba code
    start = time.perf_counter()
    lut = build_lut(config)
    r["lut_build_s"] = time.perf_counter() - start
    editor = LutEditor(config)
    start = time.perf_counter()
    editor.set_class(config.colour("orange"))
    r["lut_class_rebuild_ms"] = 1e3 * (time.perf_counter() - start)

    frames = []
    for name in SCENARIOS:
        with hal.open_camera(f"sim://spl?scenario={name}&seed=3") as camera:
            camera.apply(config.camera)
            frames += [camera.capture().yuyv for _ in range(4)]
    ring = [np.empty_like(frames[0]) for _ in range(4)]

    def through_ring(fn):
        # Each frame is copied into the next ring buffer (as the driver's DMA would write it),
        # then processed.
        times = []
        for _ in range(repeats):
            for i, f in enumerate(frames):
                buf = ring[i % 4]
                np.copyto(buf, f)
                start = time.perf_counter()
                fn(buf)
                times.append(time.perf_counter() - start)
        return 1e3 * statistics.median(times)

    start = time.perf_counter()
    ours = Pipeline(config, profile, track=False, lut=lut)
    ours.process(frames[0])
    r["pipeline_first_call_s"] = time.perf_counter() - start
    baseline = OpenCvPipeline(config, profile)
    baseline.process(frames[0])
    out = np.empty((240, 320), np.uint8)

    r["index_ms_median"] = through_ring(lambda f: index_image(f, lut, out))
    r["pipeline_ms_median"] = through_ring(lambda f: ours.process(f))
    r["baseline_ms_median"] = through_ring(baseline.process)
    tracked = Pipeline(config, profile, track=True, lut=lut)
    r["pipeline_with_tracking_ms_median"] = through_ring(lambda f: tracked.process(f))

    cold = [f.copy() for f in frames for _ in range(8)]  # 64 distinct buffers, 20 MB
    r["index_cold_ms_median"] = median_ms(lambda f: index_image(f, lut, out), cold)
    cold = [f.copy() for f in frames for _ in range(8)]
    r["pipeline_cold_ms_median"] = median_ms(ours.process, cold)
    cold = [f.copy() for f in frames for _ in range(8)]
    r["baseline_cold_ms_median"] = median_ms(baseline.process, cold)

    r["speedup"] = r["baseline_ms_median"] / r["pipeline_ms_median"]
    r["speedup_cold"] = r["baseline_cold_ms_median"] / r["pipeline_cold_ms_median"]
    agree = sum((ours.process(f).ball is None) == (baseline.process(f)[0] is None) for f in frames)
    r["ball_agreement_fraction"] = agree / len(frames)
    return r


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20, help="passes over the 16 frames")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    cv2.setNumThreads(1)  # one core, like ours
    r = run(args.repeats)
    if args.json:
        print(json.dumps({k: round(v, 4) for k, v in r.items()}))
        return 0
    print(
        f"LUT build {r['lut_build_s']:.3f} s (first call {r['lut_build_first_call_s']:.2f} s),"
        f" one class rebuilt {r['lut_class_rebuild_ms']:.1f} ms; pipeline's first call "
        f"{r['pipeline_first_call_s']:.2f} s (numba, cached on disk)"
    )
    print(f"{'per frame, median':34} {'ring':>9} {'cold':>9}   target")
    print(
        f"{'index image':34} {r['index_ms_median']:7.3f}ms {r['index_cold_ms_median']:7.3f}ms"
        f"   <= 0.1 ms"
    )
    print(
        f"{'pipeline (ours)':34} {r['pipeline_ms_median']:7.3f}ms "
        f"{r['pipeline_cold_ms_median']:7.3f}ms   <= 0.3 ms"
    )
    print(
        f"{'pipeline + ball tracking (filterpy)':34} {r['pipeline_with_tracking_ms_median']:7.3f}ms"
    )
    print(
        f"{'OpenCV baseline':34} {r['baseline_ms_median']:7.3f}ms "
        f"{r['baseline_cold_ms_median']:7.3f}ms"
    )
    print(f"{'speedup':34} {r['speedup']:8.1f}x {r['speedup_cold']:8.1f}x   >= 4x")
    print(f"ball found / not found alike in {100 * r['ball_agreement_fraction']:.0f} % of frames")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
