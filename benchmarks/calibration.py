"""Self-calibration speed on the simulated camera, against a libcamera-style baseline.

Starts: the camera's own auto mode (after 20 frames of it), every loop control at 0, every one
at its maximum, and 20 random ones; lights: dim, normal, bright, each at 3000 K and 6500 K;
control delays of 1 and 2 frames. For each delay the tuning is what a user gets from
``camctl tune`` on a trace recorded at that delay (done here, in the same run).

Measured per run: frames until both loops are in band (interpolated MSV 2.5 +/- 0.2; the white
card's U and V in [125, 129]) and stay there for 10 frames; the overshoot of the MSV past its
band; the ball-detection rate on the 10 frames that follow.

Baseline: what libcamera's software-ISP AGC and AWB do, re-implemented from their description:
the same 5-region MSV and 2.5 +/- 0.2 dead band; when too dark, exposure (then gain) times 1.1
per frame, when too bright gain (down to unity, then exposure) times 0.9, at least one step;
grey-world white balance over the whole frame (gains G/R and G/B, capped at 4). Judged by the
same criterion.

Also printed: what the per-frame statistics cost (the daemon computes them on every frame).

Targets (issue 3): median <= 8 frames, worst <= 15 frames from every start.

Run: python benchmarks/calibration.py [--random-starts N] [--stats-only] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
from contextlib import suppress

import numpy as np

import hal
from camera_ctl.calibrate import MANUAL, CalibrationError, calibrate
from camera_ctl.design import tune
from camera_ctl.stats import luma_histogram, mean_sample_value, measure
from camera_ctl.tuning import Tuning, load_tuning
from vision.config import default_config
from vision.pipeline import Pipeline

LIGHTS = ("dim", "normal", "bright")
TEMPERATURES = (3000, 6500)
DELAYS = (1, 2)
HOLD = 10
MAX_FRAMES = 80


def uri(light, temperature, delay):
    return f"sim://spl?scenario=white-card&light={light}&temperature={temperature}&delay={delay}"


def starts(count: int) -> dict[str, hal.CameraSettings | str]:
    rng = np.random.default_rng(2024)
    names = ("exposure", "gain", "red_balance", "blue_balance")
    out: dict[str, hal.CameraSettings | str] = {
        "auto": "auto",
        "zeros": hal.CameraSettings(**dict.fromkeys(names, 0)),
        "max": hal.CameraSettings(**dict.fromkeys(names, 255)),
    }
    for i in range(count):
        out[f"random-{i}"] = hal.CameraSettings(**{n: int(rng.integers(0, 256)) for n in names})
    return out


def start_settings(camera, start, config):
    if start == "auto":  # let the camera's own auto mode settle first
        for _ in range(20):
            camera.capture()
        return camera.settings
    return start.merged_over(config.camera)


def tuning_for(delay: int, base: Tuning, config) -> Tuning:
    """What camctl tune gives for a camera with this delay (trace from an all-zero start)."""
    records = []
    # A trace that did not converge still identifies the plant.
    with hal.open_camera(uri("normal", 4500, delay)) as camera, suppress(CalibrationError):
        calibrate(
            camera,
            config,
            base,
            start=start_settings(camera, starts(0)["zeros"], config),
            hold=HOLD,
            max_frames=MAX_FRAMES,
            on_frame=records.append,
        )
    return tune(records, base)[0]


def ball_rate(camera, pipeline, frames=10) -> float:
    seen = 0
    for _ in range(frames):
        frame = camera.capture()
        seen += pipeline.process(frame.yuyv).ball is not None
    return seen / frames


def in_band(stats, tuning) -> bool:
    t, w = tuning.exposure, tuning.white_balance
    return (
        abs(stats.soft_msv - t.target) <= t.band
        and abs(stats.u - w.target) <= w.band
        and abs(stats.v - w.target) <= w.band
    )


def run_ours(camera, start, config, tuning):
    frames = []
    try:
        result = calibrate(
            camera,
            config,
            tuning,
            start=start,
            hold=HOLD,
            max_frames=MAX_FRAMES,
            on_frame=frames.append,
        )
        converged = result.converged_at
    except CalibrationError:
        converged = None
    return converged, msv_overshoot([r["soft_msv"] for r in frames], tuning)


def msv_overshoot(msvs, tuning) -> float:
    """How far the MSV went past its band on the far side of the target, after first
    reaching the target (0 when it never crossed)."""
    target, band = tuning.exposure.target, tuning.exposure.band
    side = np.sign(target - msvs[0])
    crossed = [i for i, m in enumerate(msvs) if np.sign(target - m) != side]
    if side == 0 or not crossed:
        return 0.0
    return max(0.0, max(-side * (target - m) for m in msvs[crossed[0] :]) - band)


def exposure_frames(msvs, tuning):
    """Frames until the MSV alone is in band and stays there for HOLD frames."""
    t = tuning.exposure
    run = 0
    for i, m in enumerate(msvs):
        run = run + 1 if abs(m - t.target) <= t.band else 0
        if run >= HOLD:
            return i - HOLD + 1
    return None


def run_baseline(camera, start, config, tuning):
    """libcamera-style AGC + grey-world AWB (see the module docstring)."""
    rect = config.white_reference
    white = (rect.x, rect.y, rect.width, rect.height)
    infos = camera.control_info()
    camera.apply(start.replace(**MANUAL))
    s = camera.settings
    exposure, gain = max(s.exposure, 1), s.gain
    g_min, g_max = infos["gain"].minimum, infos["gain"].maximum
    e_max = infos["exposure"].maximum
    unity = 0  # gain value of unity analogue gain on this camera
    run, msvs = 0, []
    for index in range(MAX_FRAMES + HOLD):
        frame = camera.capture()
        stats = measure(frame.yuyv, white, gamma=tuning.plant.gamma)
        msvs.append(stats.soft_msv)
        if in_band(stats, tuning):
            run += 1
            if run >= HOLD:
                return index - run + 1, exposure_frames(msvs, tuning)
        else:
            run = 0
        msv = mean_sample_value(luma_histogram(frame.yuyv, 2))
        if msv < 2.3:
            if exposure < e_max:
                exposure = min(max(round(exposure * 1.1), exposure + 1), e_max)
            else:
                gain = min(max(round((gain + 16) * 1.1 - 16), gain + 1), g_max)
        elif msv > 2.7:
            if gain > unity:
                gain = max(min(round((gain + 16) * 0.9 - 16), gain - 1), max(unity, g_min))
            else:
                exposure = max(min(round(exposure * 0.9), exposure - 1), 1)
        rgb = frame.yuyv.reshape(frame.height, -1, 4)[::4, ::2].astype(float)
        y, u, v = rgb[..., 0], rgb[..., 1] - 128.0, rgb[..., 3] - 128.0
        means = np.array(
            [(y + 1.403 * v).mean(), (y - 0.344 * u - 0.714 * v).mean(), (y + 1.773 * u).mean()]
        )
        red = min(means[1] / max(means[0], 1e-3), 4.0) * frame.settings.red_balance
        blue = min(means[1] / max(means[2], 1e-3), 4.0) * frame.settings.blue_balance
        camera.apply(
            {
                "exposure": int(exposure),
                "gain": int(gain),
                "red_balance": int(min(max(round(red), 1), 255)),
                "blue_balance": int(min(max(round(blue), 1), 255)),
            }
        )
    return None, exposure_frames(msvs, tuning)


def summarise(results):
    frames = [r for r in results if r is not None]
    failed = len(results) - len(frames)
    return {
        "runs": len(results),
        "converged": len(frames),
        "frames_median": statistics.median(frames) if frames else None,
        "frames_worst": max(frames) if frames else None,
        "not_converged": failed,
    }


def statistics_cost(config) -> dict[str, float]:
    """Milliseconds per frame of the statistics the loops read (median of 200 frames)."""
    import time

    from camera_ctl.daemon import ContinuousCalibration

    with hal.open_camera(uri("normal", 4500, 1)) as camera:
        camera.apply(config.camera)
        frames = [camera.capture() for _ in range(4)]
        infos = camera.control_info()
    rect = config.white_reference
    white = (rect.x, rect.y, rect.width, rect.height)
    lut_daemon = ContinuousCalibration(infos, config, load_tuning(), white="lut")
    costs = {}
    for name, fn in (
        ("stats_ms_median", lambda f: measure(f.yuyv, white)),
        ("stats_lut_white_ms_median", lut_daemon.statistics),
    ):
        fn(frames[0])
        times = []
        for i in range(200):
            start = time.perf_counter()
            fn(frames[i % 4])
            times.append(time.perf_counter() - start)
        costs[name] = 1e3 * statistics.median(times)
    return costs


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--random-starts", type=int, default=20)
    parser.add_argument(
        "--stats-only", action="store_true", help="only the per-frame cost of the statistics"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    config = default_config()
    costs = statistics_cost(config)
    if args.stats_only:
        print(
            json.dumps(costs)
            if args.json
            else f"statistics per frame: {costs['stats_ms_median']:.3f} ms with the white "
            f"rectangle, {costs['stats_lut_white_ms_median']:.3f} ms with LUT white pixels"
        )
        return 0
    base = Tuning()  # the untuned starting values: tune_for() identifies from them
    packaged = load_tuning()
    pipeline = Pipeline(config, track=False)
    ours, baseline, baseline_exposure, overshoot, rates = [], [], [], [], []
    per_delay = {}
    for delay in DELAYS:
        tuning = (
            packaged if delay == packaged.plant.delay_frames else tuning_for(delay, base, config)
        )
        mine = []
        for light in LIGHTS:
            for temperature in TEMPERATURES:
                for start in starts(args.random_starts).values():
                    with hal.open_camera(uri(light, temperature, delay)) as camera:
                        first = start_settings(camera, start, config)
                        frames, over = run_ours(camera, first, config, tuning)
                        mine.append(frames)
                        overshoot.append(over)
                        if frames is not None:
                            rates.append(ball_rate(camera, pipeline))
                    with hal.open_camera(uri(light, temperature, delay)) as camera:
                        first = start_settings(camera, start, config)
                        both, exposure_only = run_baseline(camera, first, config, tuning)
                        baseline.append(both)
                        baseline_exposure.append(exposure_only)
        ours += mine
        per_delay[f"delay_{delay}"] = summarise(mine)
    result = {
        **costs,
        "ours": summarise(ours),
        "baseline": summarise(baseline),
        "baseline_exposure_only": summarise(baseline_exposure),
        **per_delay,
        "msv_overshoot_median": statistics.median(overshoot),
        "ball_detection_rate_after": statistics.mean(rates) if rates else None,
    }
    o = result["ours"]
    b = result["baseline_exposure_only"]
    if o["frames_median"] and b["frames_median"]:
        result["exposure_speedup_median"] = b["frames_median"] / o["frames_median"]
    if args.json:
        print(json.dumps(result))
        return 0
    print(
        f"statistics per frame: {costs['stats_ms_median']:.3f} ms with the white rectangle, "
        f"{costs['stats_lut_white_ms_median']:.3f} ms with LUT white pixels"
    )
    print(f"{'':22} {'runs':>5} {'converged':>10} {'median':>7} {'worst':>6}")
    for name in ("ours", "delay_1", "delay_2", "baseline", "baseline_exposure_only"):
        r = result[name]
        print(
            f"{name:22} {r['runs']:5d} {r['converged']:10d} {r['frames_median']!s:>7} "
            f"{r['frames_worst']!s:>6}"
        )
    print(
        f"targets: median <= 8, worst <= 15 frames; MSV overshoot past the band (median) "
        f"{result['msv_overshoot_median']:.3f}; ball detected in "
        f"{100 * (result['ball_detection_rate_after'] or 0):.0f} % of frames after"
    )
    if "exposure_speedup_median" in result:
        print(
            f"baseline's exposure loop alone / ours (both loops), median frames: "
            f"{result['exposure_speedup_median']:.1f}x"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
