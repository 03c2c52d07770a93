"""Speed of the simulated camera: sensor model, renderer (still and moving camera), capture.

Prints frames per second with, from the same run on the same inputs, the figure of the
straightforward way of doing the same work (the peer baseline) and the ratio:

* sensor model vs a direct numpy transcription of the same physics (fresh float64 Gaussian
  noise per frame, ``pow`` tone curve, interleaved RGB pixels);
* still-camera render (cached static layer, only the ball's patch redrawn) vs rendering the
  whole scene every frame.

Targets (issue 2): sensor model >= 100 frames/s, moving-camera render >= 15 frames/s.

Run: python benchmarks/sim_camera.py [--frames N] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

from hal.geometry import CameraPose, Intrinsics, rot_z
from hal.robots.nao import camera_pose
from hal.sim.camera import SimCamera
from hal.sim.illumination import Flicker, illuminant_rgb
from hal.sim.render import Renderer
from hal.sim.scenarios import make_scenario
from hal.sim.sensor import SensorModel, SensorParameters, default_settings
from vision.config import default_config


def median_ms(fn, frames: int) -> float:
    fn(0)  # warm up (allocations, caches)
    times = []
    for i in range(1, frames + 1):
        start = time.perf_counter()
        fn(i)
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def naive_sensor(radiance_hwc, settings, illuminant, rng):
    """The same sensor physics written the obvious way, as the baseline."""
    p = SensorParameters()
    t = settings.exposure / 255 * p.max_exposure_fraction * p.frame_period_s
    a = 1 + settings.gain / 16
    gains = np.array([a * settings.red_balance / 64, a, a * settings.blue_balance / 64])
    signal = radiance_hwc * illuminant * gains * p.sensitivity * t
    var = signal * gains / p.electrons_per_dn + (gains * p.read_noise_e / p.electrons_per_dn) ** 2
    noisy = signal + np.sqrt(var + p.adc_noise_dn**2) * rng.standard_normal(signal.shape)
    codes = np.floor(np.clip(noisy + p.black_level_dn, 0, p.adc_max))
    rgb = 255 * np.clip((codes - p.black_level_dn) / (p.adc_max - p.black_level_dn), 0, 1) ** (
        1 / p.gamma
    )
    y = rgb @ np.array([0.299, 0.587, 0.114])
    u = 0.564 * (rgb[..., 2] - y) + 128
    v = 0.713 * (rgb[..., 0] - y) + 128
    out = np.empty((rgb.shape[0], 2 * rgb.shape[1]), dtype=np.uint8)
    out[:, 0::2] = np.clip(y, 0, 255)
    out[:, 1::4] = np.clip(0.5 * (u[:, 0::2] + u[:, 1::2]), 0, 255)
    out[:, 3::4] = np.clip(0.5 * (v[:, 0::2] + v[:, 1::2]), 0, 255)
    return out


def run(frames: int) -> dict[str, float]:
    settings = default_config().camera.merged_over(default_settings())
    intrinsics = Intrinsics.nao()
    still = make_scenario("lighting-step", seed=0)
    walk = make_scenario("walk-to-ball", seed=0)
    renderer = Renderer(still.scene, intrinsics)
    state = still.state(0)
    pose = camera_pose(state.robot, "lower")
    radiance = renderer.render(pose, state.ball).radiance
    radiance_hwc = np.ascontiguousarray(radiance.transpose(1, 2, 0))
    illuminant = illuminant_rgb(4500.0)
    flicker = Flicker(0.1)
    sensor = SensorModel(intrinsics.width, intrinsics.height, seed=0)
    rng = np.random.default_rng(0)

    r: dict[str, float] = {}
    r["sensor_ms_median"] = median_ms(
        lambda i: sensor.expose(radiance, settings, illuminant, frame_index=i, flicker=flicker),
        frames,
    )
    r["baseline_sensor_ms_median"] = median_ms(
        lambda i: naive_sensor(radiance_hwc, settings, illuminant, rng), frames
    )

    ball = state.ball
    r["render_still_ms_median"] = median_ms(
        lambda i: renderer.render(pose, (ball[0] + 0.001 * i, ball[1])), frames
    )
    # Baseline: the whole scene drawn every frame (a pose that differs by a nanoradian each
    # frame defeats the cache without changing the picture).
    r["baseline_render_still_ms_median"] = median_ms(
        lambda i: renderer.render(CameraPose(pose.position, pose.rotation @ rot_z(1e-9 * i)), ball),
        max(frames // 4, 5),
    )

    walk_renderer = Renderer(walk.scene, intrinsics)
    r["render_moving_ms_median"] = median_ms(
        lambda i: walk_renderer.render(
            camera_pose(walk.state(i).robot, "lower"), walk.state(i).ball
        ),
        max(frames // 4, 5),
    )

    for name, uri_scenario in (("still", "lighting-step"), ("moving", "walk-to-ball")):
        camera = SimCamera(make_scenario(uri_scenario, 0))
        camera.apply(default_config().camera)
        r[f"capture_{name}_ms_median"] = median_ms(
            lambda i, c=camera: c.capture(), max(frames // 4, 5)
        )

    for key in [k for k in r if k.endswith("_ms_median")]:
        r[key.replace("_ms_median", "_fps")] = 1e3 / r[key]
    r["sensor_speedup"] = r["baseline_sensor_ms_median"] / r["sensor_ms_median"]
    r["render_still_speedup"] = r["baseline_render_still_ms_median"] / r["render_still_ms_median"]
    return r


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60, help="timed frames per figure")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    r = run(args.frames)
    if args.json:
        print(json.dumps({k: round(v, 3) for k, v in r.items()}))
        return 0
    rows = [
        ("sensor model", "sensor", "naive numpy sensor", 100),
        ("render, still camera", "render_still", "full re-render", None),
        ("render, moving camera", "render_moving", None, 15),
        ("capture, still camera", "capture_still", None, None),
        ("capture, moving camera", "capture_moving", None, None),
    ]
    print(f"{'stage':24} {'ms':>7} {'fps':>7}   {'baseline':22} {'ms':>7} {'ratio':>6}  target")
    for label, key, baseline, target in rows:
        line = f"{label:24} {r[key + '_ms_median']:7.2f} {r[key + '_fps']:7.1f}   "
        if baseline:
            line += (
                f"{baseline:22} {r['baseline_' + key + '_ms_median']:7.2f} "
                f"{r[key + '_speedup']:5.1f}x"
            )
        else:
            line += " " * 37
        if target:
            line += f"  >= {target} fps: {'met' if r[key + '_fps'] >= target else 'MISSED'}"
        print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
