"""Derive the Micro-Rato configuration (bioloid/data/micro-rato.toml) from the simulated maze.

The same method as ``calibrate_sim_config.py`` (which see): camera settings until the MSV is
2.5 and the white walls are neutral, then each colour class from the HSV of the interior pixels
of its material in frames of several mazes, with a margin.

Run: python tools/calibrate_maze_config.py [--out bioloid/data/micro-rato.toml]
"""

from __future__ import annotations

import argparse

from calibrate_sim_config import colour_classes, emit, find_camera_settings, hsv_samples

import hal
from hal.sim.scene import Material
from vision.camera_fit import camera_record
from vision.config import Config

CLASSES = {  # name: (bit, materials)
    "orange": (0, (Material.BEACON_ORANGE,)),
    "green": (1, (Material.CARPET,)),
    "white": (2, (Material.MAZE_WALL,)),
    "yellow": (3, (Material.POST_YELLOW,)),
    "blue": (4, (Material.POST_BLUE,)),
    "pink": (5, (Material.PINK,)),
}
URIS = tuple(f"sim://maze?seed={seed}&view={v}" for seed in (3, 5) for v in ("tour", "look-around"))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="write the config here (default: print it)")
    args = parser.parse_args()
    settings = find_camera_settings("sim://maze?seed=3&view=start", Material.MAZE_WALL)
    classes = colour_classes(hsv_samples(settings, URIS, CLASSES), CLASSES)
    with hal.open_camera("sim://maze") as camera:
        record = camera_record(camera)  # the settings are this camera's
    emit(Config(settings, classes, None, (), record), args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
