"""Derive the packaged default configuration (vision/data/default.toml) from the simulator.

This is how the default was made, so it can be made again when the simulator changes:

1. Camera settings: auto modes off, gain fixed, exposure stepped until the thesis's MSV is
   2.5 +/- 0.2, then the red and blue balance until white line paint has mean U and V within
   128 +/- 1 (the sensor's own white balance is what the thesis replaces).
2. Colour classes: at those settings, frames of several scenarios; for each class, the HSV
   values of pixels whose ground-truth material is that class and whose neighbours are too
   (no edge pixels, which are mixtures), from the 0.5th to the 99.5th percentile, widened by a
   margin so the ranges tolerate the noise and lighting of other scenes.

The packaged default's colour classes were then widened by hand so that they hold the
``nao-v3`` sensor's colours too (``sim://spl?sensor=nao-v3``): sampled on both sensors, this
tool's margins make the classes overlap (orange with red and yellow, green with white).

Run: python tools/calibrate_sim_config.py [--out vision/data/default.toml]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

import hal
from camera_ctl.stats import measure
from hal.sim.scene import Material
from vision.camera_fit import camera_record
from vision.colorspace import rgb_to_hsv, yuyv_to_rgb, yuyv_to_yuv444
from vision.config import ColourClass, Config, Rect, save_config, to_toml

CLASSES = {  # name: (bit, materials)
    "orange": (0, (Material.BALL,)),
    "green": (1, (Material.CARPET,)),
    "white": (2, (Material.LINE,)),
    "yellow": (3, (Material.YELLOW_GOAL,)),
    "sky_blue": (4, (Material.SKY_BLUE_GOAL,)),
    "red": (5, (Material.RED_MARKER,)),
    "blue": (6, (Material.BLUE_MARKER,)),
}
SCENARIOS = ("static-ball", "goal-view", "no-ball", "walk-to-ball", "dribble")
MARGIN = {"hue": 8, "saturation": 25, "value": 30}
THESIS_WHITE_REFERENCE = Rect(280, 20, 80, 40)  # top middle of the image (thesis Fig. 4.15)


def manual(camera, **values) -> None:
    camera.apply(
        {"auto_exposure": False, "auto_gain": False, "auto_white_balance": False, **values}
    )


def find_camera_settings(uri: str, white_material: Material = Material.LINE) -> hal.CameraSettings:
    with hal.open_camera(uri) as camera:
        manual(camera, exposure=100, gain=16, red_balance=100, blue_balance=90)
        for _ in range(40):
            frame = camera.capture()
            msv = measure(frame.yuyv).msv
            white = frame.truth.material == white_material
            yuv = yuyv_to_yuv444(frame.yuyv)[white].astype(float)
            u, v = yuv[:, 1].mean(), yuv[:, 2].mean()
            s = frame.settings
            done = abs(msv - 2.5) < 0.1 and abs(u - 128) < 1 and abs(v - 128) < 1
            if done:
                return s
            exposure = int(np.clip(round(s.exposure * (2.5 / msv) ** 2), 1, 255))
            red = int(np.clip(round(s.red_balance * (1 - (v - 128) / 150)), 0, 255))
            blue = int(np.clip(round(s.blue_balance * (1 - (u - 128) / 150)), 0, 255))
            camera.apply({"exposure": exposure, "red_balance": red, "blue_balance": blue})
            camera.capture()  # let the one-frame control delay pass
        raise SystemExit(f"no convergence: msv={msv:.2f} u={u:.1f} v={v:.1f}")


def interior(mask: np.ndarray) -> np.ndarray:
    inner = mask.copy()
    inner[1:, :] &= mask[:-1, :]
    inner[:-1, :] &= mask[1:, :]
    inner[:, 1:] &= mask[:, :-1]
    inner[:, :-1] &= mask[:, 1:]
    return inner


def hsv_samples(
    settings: hal.CameraSettings,
    uris: tuple[str, ...] = tuple(f"sim://spl?scenario={s}&seed=7" for s in SCENARIOS),
    classes: dict = CLASSES,
) -> dict[str, np.ndarray]:
    """HSV of the interior pixels of each class's materials, in every 6th of 60 frames."""
    samples: dict[str, list[np.ndarray]] = {name: [] for name in classes}
    for uri in uris:
        with hal.open_camera(uri) as camera:
            camera.apply(settings)
            camera.capture()
            for i in range(60):
                frame = camera.capture()
                if i % 6:
                    continue
                hsv = rgb_to_hsv(yuyv_to_rgb(frame.yuyv))
                for name, (_, materials) in classes.items():
                    mask = interior(np.isin(frame.truth.material, materials))
                    samples[name].append(hsv[mask])
    return {name: np.concatenate(parts) for name, parts in samples.items()}


def hue_range(hue: np.ndarray) -> tuple[int, int]:
    """Percentile range of hues, found on the side of the circle where they do not wrap."""
    shifted = (hue + 180) % 360
    spread, spread_shifted = (
        np.ptp(np.percentile(hue, [1, 99])),
        np.ptp(np.percentile(shifted, [1, 99])),
    )
    m = MARGIN["hue"]
    if min(spread, spread_shifted) > 180:  # hue means nothing here (white, grey): all of it
        return 0, 359
    if spread_shifted < spread:  # the class straddles 0 degrees
        lo, hi = np.percentile(shifted, [0.5, 99.5])
        return int((lo - m - 180) % 360), int((hi + m - 180) % 360)
    lo, hi = np.percentile(hue, [0.5, 99.5])
    return int(max(lo - m, 0)), int(min(hi + m, 359))


def colour_classes(
    samples: dict[str, np.ndarray], classes: dict = CLASSES
) -> tuple[ColourClass, ...]:
    found = []
    for name, (bit, _) in classes.items():
        hsv = samples[name]
        if len(hsv) < 100:
            raise SystemExit(f"too few {name} pixels ({len(hsv)}) to calibrate")
        ranges = {}
        for i, key in ((1, "saturation"), (2, "value")):
            lo, hi = np.percentile(hsv[:, i], [0.5, 99.5])
            ranges[key] = (int(max(lo - MARGIN[key], 0)), int(min(hi + MARGIN[key], 255)))
        found.append(
            ColourClass(name, bit, hue_range(hsv[:, 0]), ranges["saturation"], ranges["value"])
        )
    return tuple(found)


def emit(config: Config, out: str | None) -> None:
    """Save ``config`` atomically to ``out``, or print it when no file is given."""
    if out:
        save_config(config, out)
    else:
        sys.stdout.write(to_toml(config))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="write the config here (default: print it)")
    args = parser.parse_args()
    settings = find_camera_settings("sim://spl?scenario=goal-view&seed=7")
    classes = colour_classes(hsv_samples(settings))
    with hal.open_camera("sim://spl") as camera:
        record = camera_record(camera)  # the settings are this camera's
    emit(Config(settings, classes, THESIS_WHITE_REFERENCE, (), record), args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
