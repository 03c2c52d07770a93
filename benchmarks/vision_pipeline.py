"""Speed of the vision pipeline against the OpenCV way, on the same frames in the same run.

Our pipeline: LUT index image (thesis Algorithm 1), scan lines, clusters, ball / goal / line
validation (numba kernels). The baseline is what a competent user writes with OpenCV instead,
at the same working resolution and with the same rules: subsample the 640x480 YUYV frame to
320x240 the same way (every other row, one macropixel per pixel), YCrCb -> BGR -> HSV, ``inRange``
per colour class (two for a hue range that wraps), ``connectedComponentsWithStats`` for the
ball and goal colours, the same field-boundary, size and nearest-ball rules, and the post rules
of ``vision.goals`` on the components' boxes (rise above the carpet's edge, elongation, carpet
below, fill; pairs by separation against width: the benchmark has no camera pose).

Three sets of frames, each run through ours and the baseline frame by frame alternately:

``smooth``
    The clean sensor (``sensor=default``) in a ring of four buffers, as a V4L2 mmap driver
    hands them out.
``nao-v3``
    The ``nao-v3`` sensor (a real NAO V3 module's colours and noise) on every scenario, in so
    many distinct buffers that together they exceed the largest CPU cache, each read once per
    pass: what a robot's driver delivers. Real, noisy colours spread over many table entries
    and break rows into many short runs.
``nao+pose``
    The same frames and buffers with the camera's pose, as a robot runs the pipeline: the
    goals' and the ball's places on the ground and the width and size rules that need it (the
    baseline has no use for a pose and is timed as for ``nao-v3``).

``real`` (with ``--frames DIR``)
    A folder of labelled real frames (``DIR/labels.json``, the formats ``vision eval --frames``
    reads: PNG, MCAP recordings, NBFRM and raw dumps), each in buffers of its own as the
    ``nao-v3`` set is, classified at its own resolution (a 320x240 frame at every pixel, as the
    pipeline does; the OpenCV way then converts the YUYV frame whole, ``COLOR_YUV2BGR_YUYV``).
    With ``--config`` the colour classes of that field's calibration (the packaged ones see
    almost nothing on a real field, which would time an empty picture).

Per set: our pipeline with the full 2^24 table and with each coarse table (``vision.lut``),
each alternating with the baseline in a run of its own; its stages, the baseline, the speed-up
(over the baseline of the same run), and how many index pixels each coarse table classifies
differently from the full one. Also: the LUT build, one class's rebuild (live colour
calibration), and what numba's first call costs (a one-off per machine: code is cached on disk).

Targets (issues 13 and 28): whole pipeline <= 0.3 ms median and >= 4x the OpenCV way, on
every set; each stage within its share (``benchmarks/stage_budget.toml``, the table in
``docs/architecture.md``): the stages over it are named for each set.

Printed first: the machine (cores, CPU, each cache level), since a shared machine's figures
drift: compare the figures of one run.

Run: python benchmarks/vision_pipeline.py [--passes N] [--frames DIR [--config FILE]]
[--no-sim] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
import tomllib
from pathlib import Path

import cv2
import numpy as np

import hal
from hal.geometry import CameraPose
from hal.host import describe, largest_cache_bytes
from vision.ball import core_hue_window
from vision.config import default_config, load_config
from vision.errors import VisionError
from vision.evaluation.labelled import iter_frames, load_labels
from vision.index_image import index_image, subsampling
from vision.lut import LutEditor, build_lut
from vision.pipeline import Pipeline
from vision.profile import load_profile

STAGES = (
    "index_image",
    "column_bits",
    "field_boundary",
    "scan_horizontal",
    "scan_vertical",
    "ball",
    "goals",
    "line_points",
    "ball_position",
)
SMOOTH_SCENARIOS = ("static-ball", "goal-view", "walk-to-ball", "no-ball")
NOISY_SCENARIOS = (
    "static-ball",
    "goal-view",
    "walk-to-ball",
    "no-ball",
    "far-ball",
    "ball-in-goal",
    "ball-at-feet",
    "dribble",
)


class OpenCvPipeline:
    """The same job done the usual OpenCV way (see the module docstring)."""

    def __init__(self, config, profile) -> None:
        self.profile = profile
        # the ball's own hue, as vision.ball's min_core reads it
        self.core = core_hue_window(
            config.colour(profile.ball.colour).hue, profile.ball.core_hue_span
        )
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
        if subsampling(yuyv.shape[1] // 2, p.index_width) == 2:
            macro = yuyv[::2].reshape(yuyv.shape[0] // 2, -1, 4)
            # V4L2's YUV is OpenCV's YCrCb (see vision.colorspace): channels Y, Cr = V, Cb = U.
            ycrcb = np.ascontiguousarray(macro[..., [0, 3, 1]])
            bgr = cv2.cvtColor(ycrcb, cv2.COLOR_YCrCb2BGR)
        else:  # a frame the pipeline classifies at every pixel (320x240): converted whole
            bgr = cv2.cvtColor(yuyv.reshape(yuyv.shape[0], -1, 2), cv2.COLOR_YUV2BGR_YUYV)
        hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
        green = self.mask(hsv, p.field_colour)
        h, w = green.shape
        has = green.any(axis=0)
        boundary = np.where(has, green.argmax(axis=0), h)
        ball = None
        best = np.inf
        n, labels, stats, cents = cv2.connectedComponentsWithStats(self.mask(hsv, p.ball.colour))
        for i in range(1, n):
            bw, bh, area = stats[i][2:]
            if area < p.ball.min_area or max(bw / bh, bh / bw) > p.ball.max_aspect:
                continue
            cx, cy = cents[i]
            edge, radius = boundary[int(cx)], max(bw, bh) / 2
            if cy < edge - p.ball.boundary_margin:
                continue
            if cy - edge > p.ball.max_radii_below_edge * radius:
                continue
            if self.core is not None:
                x, y = stats[i][:2]
                box = (slice(y, y + bh), slice(x, x + bw))
                hues = 2 * hsv[box][..., 0][labels[box] == i].astype(np.int32)
                if np.mean((hues - self.core[0]) % 360 <= self.core[1]) < p.ball.min_core:
                    continue
            d = np.hypot(cx - w / 2, cy - h)
            if d < best:
                best, ball = d, (cx, cy, radius)
        goals = []
        g = p.goal
        base_mask = np.zeros_like(green)
        for name in g.base_colours:
            base_mask |= self.mask(hsv, name)
        for colour in g.colours:
            n, _, stats, _ = cv2.connectedComponentsWithStats(self.mask(hsv, colour))
            posts = []
            for i in range(1, n):
                x, top, bw, bh, area = stats[i]
                if bh < g.min_run:
                    continue
                base = top + bh - 1
                pad = bw + g.edge_margin
                edge = boundary[max(x - pad, 0) : min(x + bw + pad, w)].min()
                edge_seen = edge >= g.min_rise
                if not (edge - top >= g.min_rise if edge_seen else bh >= g.min_cut_height):
                    continue
                if not (top <= 0 and edge_seen) and bh < g.min_elongation * bw:
                    continue
                below = base_mask[base + 1 : base + 1 + g.base_rows, x : x + bw]
                carpet = below.any(axis=0).mean() if below.size else 0.0
                if carpet < g.min_carpet or base >= h - 1 or base - edge < g.min_sink:
                    continue
                if area < g.min_colour * bw * bh:
                    continue
                posts.append((x + bw / 2, base, bw))
            # Pairs by the separation against the widths (the benchmark has no pose).
            spacing = 15.0
            pairs = [
                (a, b)
                for a in posts
                for b in posts
                if a[0] < b[0]
                and g.min_width_ratio * spacing
                <= (b[0] - a[0]) / (0.5 * (a[2] + b[2]))
                <= g.max_width_ratio * spacing
            ]
            if pairs or posts:
                goals.append(pairs[0] if pairs else posts[:1])
        white = self.mask(hsv, p.lines.colour)
        rows = np.arange(h)[:, None]
        points = np.argwhere((white[::2, ::2] > 0) & (rows[::2] >= boundary[None, ::2]))
        return ball, goals, points


def frames_of(
    sensor: str, scenarios, per_scenario: int, config
) -> tuple[list[np.ndarray], list[CameraPose]]:
    """Frames of each scenario, some apart from each other, and the camera's pose at each."""
    frames, poses = [], []
    for name in scenarios:
        with hal.open_camera(f"sim://spl?scenario={name}&seed=3&sensor={sensor}") as camera:
            camera.apply(config.camera)
            for i in range(per_scenario * 5):
                frame = camera.capture()
                if i % 5 == 0:  # frames apart from each other, not neighbours
                    frames.append(frame.yuyv.copy())
                    poses.append(frame.truth.camera_pose)
    return frames, poses


def alternate(runners: dict, buffers, passes: int) -> dict[str, list[float]]:
    """Each runner on each buffer in turn, frame by frame; seconds per call."""
    times: dict[str, list[float]] = {name: [] for name in runners}
    for _ in range(passes):
        for buf in buffers():
            for name, fn in runners.items():
                start = time.perf_counter()
                fn(buf)
                times[name].append(time.perf_counter() - start)
    return times


#: What each stage may cost (docs/architecture.md shows it; a test keeps the two alike).
BUDGET_FILE = Path(__file__).with_name("stage_budget.toml")


def stage_budget() -> dict[str, float]:
    """Milliseconds per frame each stage may take, and ``total`` for the whole pipeline."""
    data = tomllib.loads(BUDGET_FILE.read_text())
    return {**{k: float(v) for k, v in data["stages"].items()}, "total": float(data["total"])}


def over_budget(r: dict[str, float], label: str, budget: dict[str, float]) -> list[str]:
    """The stages (and the whole) of set ``label``, full table, over their share."""
    over = [
        # (to the tenth of a microsecond: a stage just over its share reads as over it)
        f"{stage} {r[f'{label}_lut8_{stage}_ms']:.4f} ms (budget {limit:.3f})"
        for stage, limit in budget.items()
        if stage != "total" and r.get(f"{label}_lut8_{stage}_ms", 0.0) > limit
    ]
    if r[f"{label}_lut8_ms"] > budget["total"]:
        over.append(f"the whole {r[f'{label}_lut8_ms']:.4f} ms (budget {budget['total']:.3f})")
    return over


def distinct_buffers(frames: list[np.ndarray]) -> list[np.ndarray]:
    """Copies of ``frames`` in buffers of their own, together beyond the largest cache (at most
    about 1 GiB): each read once per pass, as a robot's driver delivers them."""
    size = len(frames) * frames[0].nbytes
    copies = max(1, -(-2 * largest_cache_bytes() // size))
    copies = min(copies, (1 << 30) // size + 1)
    return [f.copy() for _ in range(copies) for f in frames]


def _tables(config, r: dict[str, float] | None = None) -> dict[int, np.ndarray]:
    """The full table and each coarse one of ``config``, timing their builds into ``r``."""
    r = {} if r is None else r
    start = time.perf_counter()
    build_lut(config)
    r["lut_build_first_call_s"] = time.perf_counter() - start  # includes loading numba code
    start = time.perf_counter()
    tables = {8: build_lut(config)}
    r["lut_build_s"] = time.perf_counter() - start
    for bits in (7, 6, 5):
        start = time.perf_counter()
        tables[bits] = build_lut(config, bits)
        r[f"lut{bits}_build_s"] = time.perf_counter() - start
    return tables


def run(
    passes: int,
    config=None,
    real: list[np.ndarray] | None = None,
    sim: bool = True,
) -> dict[str, float]:
    """Time the sets; ``config`` is the real frames' field calibration (default: the packaged
    classes). The simulated sets always run the packaged classes, which are made for them: a
    real field's through the simulator's colours would time another picture (on field A's,
    its sky-blue held half the pixels of the ``nao-v3`` frames)."""
    packaged = default_config()
    configs = {"sim": packaged, "real": config or packaged}
    profile = load_profile("nao-soccer")
    r: dict[str, float] = {}

    kinds = (["sim"] if sim else []) + (["real"] if real else [])
    tables: dict[str, dict[int, np.ndarray]] = {}
    for kind in kinds:  # (the build times in r: the first's)
        same = next((k for k in tables if configs[k] is configs[kind]), None)
        tables[kind] = tables[same] if same else _tables(configs[kind], r if not tables else None)
    first = configs[kinds[0]] if kinds else packaged
    editor = LutEditor(first)
    start = time.perf_counter()
    editor.set_class(first.colour(profile.ball.colour))
    r["lut_class_rebuild_ms"] = 1e3 * (time.perf_counter() - start)

    sets: dict[str, tuple] = {}
    poses: dict[int, CameraPose] = {}  # the nao+pose set's, by buffer
    sample: list[np.ndarray] = []
    if sim:
        smooth, _ = frames_of("default", SMOOTH_SCENARIOS, 4, packaged)
        noisy, noisy_poses = frames_of("nao-v3", NOISY_SCENARIOS, 6, packaged)
        ring = [np.empty_like(smooth[0]) for _ in range(4)]

        def smooth_buffers():
            # Each frame is copied into the next ring buffer (as the driver's DMA would).
            for i, f in enumerate(smooth):
                buf = ring[i % 4]
                np.copyto(buf, f)
                yield buf

        pool = distinct_buffers(noisy)
        r["noisy_distinct_frames"] = len(noisy)
        r["noisy_buffers_mib"] = len(pool) * noisy[0].nbytes / (1 << 20)
        # the pool holds the frames over and over, in order: each buffer's pose by its place
        poses = {id(buf): noisy_poses[i % len(noisy)] for i, buf in enumerate(pool)}
        sets["smooth"] = (smooth_buffers, passes)
        sets["noisy"] = (lambda: pool, 1)
        sets["posed"] = (lambda: pool, 1)
        sample = noisy
    if real:
        real_pool = distinct_buffers(real)
        r["real_distinct_frames"] = len(real)
        r["real_buffers_mib"] = len(real_pool) * real[0].nbytes / (1 << 20)
        r["real_width"] = real[0].shape[1] // 2
        sets["real"] = (lambda: real_pool, max(1, passes // 10))
        sample = sample or real
    if not sets:
        raise ValueError("nothing to time: give --frames DIR, or leave out --no-sim")
    r["largest_cache_mib"] = largest_cache_bytes() / (1 << 20)

    start = time.perf_counter()
    pipelines = {
        kind: {
            bits: Pipeline(configs[kind], profile, track=False, lut=table)
            for bits, table in tables[kind].items()
        }
        for kind in kinds
    }
    pipelines[kinds[0]][8].process(sample[0])
    r["pipeline_first_call_s"] = time.perf_counter() - start
    baselines_of = {kind: OpenCvPipeline(configs[kind], profile) for kind in kinds}
    baselines_of[kinds[0]].process(sample[0])
    stage_times: dict[int, dict[str, list[float]]] = {bits: {} for bits in tables[kinds[0]]}

    def ours(pipeline, bits, label):
        def process(buf):
            d = pipeline.process(buf, poses[id(buf)] if label == "posed" else None)
            for name, ms in d.timings_ms.items():
                stage_times[bits].setdefault(name, []).append(ms)

        return process

    for label, (buffers, n) in sets.items():
        kind = "real" if label == "real" else "sim"
        baseline = baselines_of[kind]
        baselines = []
        for bits, pipeline in pipelines[kind].items():
            # One table at a time beside the baseline: tables of other sizes in between would
            # evict this one from the cache, which no robot does.
            stage_times[bits] = {}
            times = alternate(
                {"ours": ours(pipeline, bits, label), "opencv": baseline.process}, buffers, n
            )
            ms = 1e3 * statistics.median(times["ours"])
            opencv = 1e3 * statistics.median(times["opencv"])
            baselines.append(opencv)
            r[f"{label}_lut{bits}_ms"] = ms
            r[f"{label}_lut{bits}_speedup"] = opencv / ms
            for stage, values in stage_times[bits].items():
                r[f"{label}_lut{bits}_{stage}_ms"] = statistics.median(values)
        r[f"{label}_opencv_ms"] = statistics.median(baselines)
    # How differently each coarse table classifies the (noisiest) frames' pixels.
    kind = kinds[0]
    reference = [index_image(f, tables[kind][8]) for f in sample]
    for bits in (7, 6, 5):
        differ = sum(
            int((index_image(f, tables[kind][bits]) != ref).sum())
            for f, ref in zip(sample, reference, strict=True)
        )
        r[f"lut{bits}_pixels_differing_fraction"] = differ / sum(ref.size for ref in reference)
    ours6, ours8 = pipelines[kind][6], pipelines[kind][8]
    agree = sum((ours6.process(f).ball is None) == (ours8.process(f).ball is None) for f in sample)
    r["lut6_ball_agreement_fraction"] = agree / len(sample)
    return r


SET_NAMES = {"smooth": "smooth", "noisy": "nao-v3", "posed": "nao+pose", "real": "real"}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--passes", type=int, default=20, help="passes over the smooth frames")
    parser.add_argument(
        "--frames",
        type=Path,
        metavar="DIR",
        help="also time a folder of labelled real frames (DIR/labels.json)",
    )
    parser.add_argument(
        "--config",
        help="the real frames' colour classes (default: the packaged ones, which the "
        "simulated sets always run)",
    )
    parser.add_argument(
        "--no-sim", action="store_true", help="leave out the simulated sets (with --frames)"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)  # one core, like ours
    try:
        config = load_config(args.config) if args.config else None  # (run: the packaged)
        real = None
        if args.frames is not None:
            real = [yuyv.copy() for _, yuyv in iter_frames(args.frames, load_labels(args.frames))]
            if len({f.shape for f in real}) > 1:
                raise VisionError(f"{args.frames}: frames of more than one size; time one size")
        r = run(args.passes, config, real, sim=not args.no_sim)
    except (VisionError, ValueError, OSError) as exc:
        print(f"vision_pipeline: {exc}", file=sys.stderr)
        return 1
    budget = stage_budget()
    labels = [k for k in SET_NAMES if f"{k}_lut8_ms" in r]
    if args.json:
        out: dict[str, object] = {k: round(v, 4) for k, v in r.items()}
        out["machine"] = describe()
        out["over_budget"] = {SET_NAMES[k]: over_budget(r, k, budget) for k in labels}
        print(json.dumps(out))
        return 0
    print(f"machine: {describe()}")
    print(
        f"LUT build {r['lut_build_s']:.3f} s (first call {r['lut_build_first_call_s']:.2f} s; "
        f"6 bits {r['lut6_build_s']:.2f} s), one class rebuilt {r['lut_class_rebuild_ms']:.1f} ms;"
        f" pipeline's first call {r['pipeline_first_call_s']:.2f} s (numba, cached on disk)"
    )
    for k in ("noisy", "real"):
        if f"{k}_distinct_frames" in r:
            print(
                f"{SET_NAMES[k]} frames: {r[f'{k}_distinct_frames']:.0f} distinct, in "
                f"{r[f'{k}_buffers_mib']:.0f} MiB of buffers (largest cache "
                f"{r['largest_cache_mib']:.0f} MiB)"
            )
    head = "".join(f" {SET_NAMES[k]:>9}" for k in labels)
    print(f"{'per frame, median':30}{head}   target / budget")
    for bits in (8, 7, 6, 5):
        name = "full table (2^24)" if bits == 8 else f"{bits}-bit table (2^{3 * bits})"
        cells = "".join(f" {r[f'{k}_lut{bits}_ms']:7.3f}ms" for k in labels)
        print(f"{'pipeline, ' + name:30}{cells}   <= {budget['total']} ms")
        if bits in (8, 6):
            for stage in STAGES:
                cells = "".join(
                    f" {r.get(f'{k}_lut{bits}_{stage}_ms', 0.0):7.3f}ms" for k in labels
                )
                print(f"{'   ' + stage:30}{cells}   {budget[stage]:.3f} ms")
    cells = "".join(f" {r[f'{k}_opencv_ms']:7.3f}ms" for k in labels)
    print(f"{'OpenCV baseline':30}{cells}")
    for bits in (8, 6):
        cells = "".join(f" {r[f'{k}_lut{bits}_speedup']:8.1f}x" for k in labels)
        print(f"{f'speed-up, {bits}-bit table':30}{cells}   >= 4x")
    for bits in (7, 6, 5):
        print(
            f"{bits}-bit table: {100 * r[f'lut{bits}_pixels_differing_fraction']:.2f} % of "
            f"{SET_NAMES[labels[-1] if 'noisy' not in labels else 'noisy']} index pixels "
            "classified unlike the full table"
        )
    print(
        f"ball found / not found alike with the 6-bit and the full table in "
        f"{100 * r['lut6_ball_agreement_fraction']:.0f} % of those frames"
    )
    for k in labels:
        over = over_budget(r, k, budget)
        print(f"over budget, {SET_NAMES[k]}: {'; '.join(over) if over else 'none'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
