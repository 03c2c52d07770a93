"""Self-calibration speed on three camera plants, against a libcamera-style baseline.

Plants (``sim://spl``, each reporting only the settings last written, as every V4L2 camera
does): the simulated NAO camera (``sensor=default``: one frame of delay, no black level, gain
``1 + code/16``, red/blue ``code/64``), an imx219-class module unlike it
(``sensor=imx219``: the pedestal left before the tone curve, reciprocal gain quantised to
1/16, red/blue ``0.25 + 1.75 code/255``, exposure a frame after gain) and a late one unlike
either (``sensor=late``: exposure shown three frames after its write and gain two, a pedestal,
gain x1..x8 in steps of 1/16 linear in its code). Tunings: the packaged
one alone, and what ``camctl identify`` + ``camctl tune`` make for that camera (done here, in
the same run, from the frames alone).

Starts: the camera's own auto mode (after 20 frames of it), every loop control at 0, every one
at its maximum, and 20 random ones; lights: dim, normal, bright, each at 3500 K and 6500 K.
(At 3000 K the imx219's blue gain, 2x at most, cannot make the card neutral: no loop can.)

Measured per run: frames until both loops are in band (interpolated MSV 2.5 +/- 0.2; the white
card's U and V in [125, 129]) and stay there for 10 frames; how far the MSV and U/V went past
their bands after swinging across them (from the third frame, when the start settings have
reached the sensor); the ball-detection rate on the 10 frames that
follow. And the daemon on ``lighting-step`` (the light halves at frame 60 and doubles back at
120): frames until the MSV is back in band after each step, and band crossings after that.

Baseline: what libcamera's software-ISP AGC and AWB do, re-implemented from their description:
the same 5-region MSV and 2.5 +/- 0.2 dead band; when too dark, exposure (then gain) times 1.1
per frame, when too bright gain (down to unity, then exposure) times 0.9, at least one step;
grey-world white balance over the whole frame (gains G/R and G/B, capped at 4). Judged by the
same criterion.

Flicker (the simulator's lamps at 100 Hz, 10 % deep): the daemon on the white card from the
config's exposure and from one of 0.63 of the light's period, each light, with the exposure kept
to whole periods of the light (the camera model's flicker: ``camera_ctl.exposure``) and with
that ignored: the 5-region MSV's mean change from frame to frame once settled.

Also printed: what the per-frame statistics cost (the daemon computes them on every frame).

Targets (issue 12): median <= 8, worst <= 15 frames after identify + tune on that camera;
<= 12 / <= 20 with the packaged tuning alone; the daemon back in band within 6 frames with at
most one crossing.

Run: python benchmarks/calibration.py [--random-starts N] [--stats-only] [--flicker-only]
[--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics

import numpy as np

import hal
from camera_ctl.calibrate import MANUAL, CalibrationError, calibrate
from camera_ctl.continuous import ContinuousCalibration
from camera_ctl.design import tune
from camera_ctl.identify import excite, identify
from camera_ctl.plant import camera_identity
from camera_ctl.stats import luma_histogram, mean_sample_value, measure, tone_of
from camera_ctl.tuning import Tuning, load_tuning
from vision.colorspace import rgb_of_yuv
from vision.config import default_config
from vision.pipeline import Pipeline

LIGHTS = ("dim", "normal", "bright")
TEMPERATURES = (3500, 6500)
PLANTS = ("default", "imx219", "late")
HOLD = 10
MAX_FRAMES = 80
START_SHOWN = 2  # frames until a write has reached the sensor on both plants


def uri(light, temperature, sensor, scenario="white-card"):
    return (
        f"sim://spl?scenario={scenario}&light={light}&temperature={temperature}"
        f"&sensor={sensor}&report=written"
    )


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


def identified_tuning(sensor: str, base: Tuning, config) -> Tuning:
    """What camctl identify + camctl tune make for this camera, from its frames alone."""
    with hal.open_camera(uri("normal", 4500, sensor)) as camera:
        observations, delays = excite(camera, config)
        found = identify(observations, delays, camera.control_info(), camera.info.fps)
        identity = camera_identity(camera.info)
    # (camctl tune carries the camera from the model file into the tuning: the same here)
    return dataclasses.replace(tune(found.plant, base)[0], identified_on=identity)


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
    """Frames to converge (None: it did not), MSV overshoot, U/V overshoot."""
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
    w = tuning.white_balance
    # Counted from the frame the start settings have reached the sensor on both plants (the
    # first frames still show the camera's power-up or its last settings: not the loop's
    # doing); U and V only from frames the white is judged on (a dark frame reads neutral).
    frames = frames[START_SHOWN:]
    near = [
        r
        for r in frames
        if abs(r["soft_msv"] - tuning.exposure.target) <= w.start_within and r["u"] is not None
    ]
    uv = max(overshoot([r[c] for r in near], w.target, w.band) for c in "uv")
    msv = overshoot([r["soft_msv"] for r in frames], tuning.exposure.target, tuning.exposure.band)
    return converged, msv, uv


def overshoot(values, target, band) -> float:
    """How far a signal went past its band after swinging across it: the largest excursion
    beyond the band of any frame from the first one outside it on the far side of where it was
    outside before (0 when it never swung across). A slow approach from one side is none."""
    worst, first_side, swung = 0.0, 0, False
    for value in values:
        if abs(value - target) <= band:
            continue
        side = 1 if value > target else -1
        first_side = first_side or side
        swung = swung or side != first_side
        if swung:
            worst = max(worst, abs(value - target) - band)
    return worst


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
        stats = measure(frame.yuyv, white, **tone_of(tuning.plant))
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
        means = np.array([c.mean() for c in rgb_of_yuv(rgb[..., 0], rgb[..., 1], rgb[..., 3])])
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

    from camera_ctl.continuous import ContinuousCalibration

    with hal.open_camera(uri("normal", 4500, "default")) as camera:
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


def run_daemon(camera, config, tuning: Tuning, white: str, frames: int) -> list:
    """The daemon as ``camctl daemon`` runs it (the camera's identity included, which decides
    whether the model's flicker is kept to): ``frames`` frames from the config's settings, and
    the statistics of each."""
    camera.apply(config.camera)
    daemon = ContinuousCalibration(
        camera.control_info(), config, tuning, white=white, camera=camera_identity(camera.info)
    )
    stats = []
    for _ in range(frames):
        writes = daemon.step(camera.capture())
        if writes:
            camera.apply(writes)
        stats.append(daemon.last_stats)
    return stats


def daemon_steps(sensor: str, tuning: Tuning, config, white: str) -> dict[str, int | None]:
    """The daemon on lighting-step: frames back in band after the light halves (frame 60)
    and doubles (120), and band crossings after each."""
    with hal.open_camera(uri("normal", 4500, sensor, "lighting-step")) as camera:
        msvs = [s.soft_msv for s in run_daemon(camera, config, tuning, white, 180)]
    t = tuning.exposure
    result: dict[str, int | None] = {}
    for name, start in (("halved", 61), ("doubled", 121)):
        inside = [abs(m - t.target) <= t.band for m in msvs[start : start + 59]]
        back = inside.index(True) if True in inside else None
        result[f"{name}_back_frames"] = back
        result[f"{name}_crossings"] = (
            None
            if back is None
            else sum(a != b for a, b in zip(inside[back:], inside[back + 1 :], strict=False))
        )
    return result


FLICKER_STARTS = (82, 50)  # the packaged config's exposure (1.03 periods), and 0.63 periods


def flicker_ripple(sensor: str, tuning: Tuning, config, frames: int = 90) -> dict[str, float]:
    """Per light and start exposure, the daemon's frame-to-frame MSV change once settled
    (the second half of ``frames``), keeping to whole periods and ignoring them."""
    ignored = dataclasses.replace(
        tuning, exposure=dataclasses.replace(tuning.exposure, flicker_min_depth=1.0)
    )
    out: dict[str, float] = {}
    for light in LIGHTS:
        for exposure in FLICKER_STARTS:
            # (the config's exposure is also the one gain-first keeps while the gain suffices)
            started = dataclasses.replace(
                config, camera=dataclasses.replace(config.camera, exposure=exposure)
            )
            for name, t in (("ignored", ignored), ("whole_periods", tuning)):
                with hal.open_camera(uri(light, 4500, sensor) + "&flicker=0.1") as camera:
                    msv = [s.msv for s in run_daemon(camera, started, t, "rect", frames)]
                ripple = float(np.abs(np.diff(msv[frames // 2 :])).mean())
                out[f"{light}_{exposure}_{name}"] = round(ripple, 5)
    return out


def print_flicker(sensor: str, ripple: dict[str, float]) -> None:
    print(f"flicker 10 % at 100 Hz, {sensor}: MSV change frame to frame, ignored -> whole periods")
    for light in LIGHTS:
        cells = [
            f"start {e}: {ripple[f'{light}_{e}_ignored']:.4f} -> "
            f"{ripple[f'{light}_{e}_whole_periods']:.4f}"
            for e in FLICKER_STARTS
        ]
        print(f"  {light:7} " + "; ".join(cells))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--random-starts", type=int, default=20)
    parser.add_argument(
        "--stats-only", action="store_true", help="only the per-frame cost of the statistics"
    )
    parser.add_argument(
        "--flicker-only", action="store_true", help="only the flicker ripple, both plants"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    config = default_config()
    if args.flicker_only:
        packaged = load_tuning()
        ripples = {
            sensor: flicker_ripple(sensor, identified_tuning(sensor, packaged, config), config)
            for sensor in PLANTS
        }
        if args.json:
            print(json.dumps({f"flicker_{k}": v for k, v in ripples.items()}))
        else:
            for sensor, ripple in ripples.items():
                print_flicker(sensor, ripple)
        return 0
    costs = statistics_cost(config)
    if args.stats_only:
        print(
            json.dumps(costs)
            if args.json
            else f"statistics per frame: {costs['stats_ms_median']:.3f} ms with the white "
            f"rectangle, {costs['stats_lut_white_ms_median']:.3f} ms with LUT white pixels"
        )
        return 0
    packaged = load_tuning()
    pipeline = Pipeline(config, track=False)
    result: dict = dict(costs)
    rates = []
    for sensor in PLANTS:
        tunings = {"packaged": packaged, "identified": identified_tuning(sensor, packaged, config)}
        for name, tuning in tunings.items():
            frames, msv_over, uv_over = [], [], []
            for light in LIGHTS:
                for temperature in TEMPERATURES:
                    for start in starts(args.random_starts).values():
                        with hal.open_camera(uri(light, temperature, sensor)) as camera:
                            first = start_settings(camera, start, config)
                            converged, msv, uv = run_ours(camera, first, config, tuning)
                            if converged is not None:
                                rates.append(ball_rate(camera, pipeline))
                        frames.append(converged)
                        msv_over.append(msv)
                        uv_over.append(uv)
            result[f"{sensor}_{name}"] = {
                **summarise(frames),
                "msv_overshoot_median": statistics.median(msv_over),
                "msv_overshoot_worst": max(msv_over),
                "uv_overshoot_median": statistics.median(uv_over),
                "uv_overshoot_worst": max(uv_over),
                **{
                    f"daemon_{white}": daemon_steps(sensor, tuning, config, white)
                    for white in ("none", "lut")
                },
            }
            if name == "identified":
                result[f"flicker_{sensor}"] = flicker_ripple(sensor, tuning, config)
        baseline, baseline_exposure = [], []
        for light in LIGHTS:
            for temperature in TEMPERATURES:
                for start in starts(args.random_starts).values():
                    with hal.open_camera(uri(light, temperature, sensor)) as camera:
                        first = start_settings(camera, start, config)
                        both, exposure_only = run_baseline(camera, first, config, packaged)
                    baseline.append(both)
                    baseline_exposure.append(exposure_only)
        result[f"{sensor}_baseline"] = summarise(baseline)
        result[f"{sensor}_baseline_exposure_only"] = summarise(baseline_exposure)
    result["ball_detection_rate_after"] = statistics.mean(rates) if rates else None
    if args.json:
        print(json.dumps(result))
        return 0
    print(
        f"statistics per frame: {costs['stats_ms_median']:.3f} ms with the white rectangle, "
        f"{costs['stats_lut_white_ms_median']:.3f} ms with LUT white pixels"
    )
    print(
        f"{'':34} {'runs':>5} {'converged':>10} {'median':>7} {'worst':>6} "
        f"{'MSV over':>9} {'U/V over':>9}"
    )
    for sensor in PLANTS:
        for name in ("packaged", "identified", "baseline", "baseline_exposure_only"):
            r = result[f"{sensor}_{name}"]
            over = (
                f"{r['msv_overshoot_worst']:9.3f} {r['uv_overshoot_worst']:9.2f}"
                if "msv_overshoot_worst" in r
                else ""
            )
            print(
                f"{sensor + ' ' + name:34} {r['runs']:5d} {r['converged']:10d} "
                f"{r['frames_median']!s:>7} {r['frames_worst']!s:>6} {over}"
            )
    print("daemon on lighting-step: frames back in band after the light halves / doubles")
    for sensor in PLANTS:
        for name in ("packaged", "identified"):
            for white in ("none", "lut"):
                d = result[f"{sensor}_{name}"][f"daemon_{white}"]
                print(
                    f"  {sensor} {name:10} --white {white:4}: {d['halved_back_frames']} "
                    f"({d['halved_crossings']} crossings) / {d['doubled_back_frames']} "
                    f"({d['doubled_crossings']} crossings)"
                )
    for sensor in PLANTS:
        print_flicker(sensor, result[f"flicker_{sensor}"])
    print(
        "targets: identified median <= 8, worst <= 15; packaged <= 12 / <= 20 frames; daemon "
        f"<= 6 frames, <= 1 crossing. Ball detected in "
        f"{100 * (result['ball_detection_rate_after'] or 0):.0f} % of frames after"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
