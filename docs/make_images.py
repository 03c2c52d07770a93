"""Make the README's pictures of the simulator: the same view in the camera's own auto mode
and with the packaged configuration's settings, and a frame of the walking robot.

Run: python docs/make_images.py   (writes docs/images/*.jpg)
"""

from __future__ import annotations

from pathlib import Path

from PIL import Image

import hal
from vision.colorspace import yuyv_to_rgb
from vision.config import default_config

OUT = Path(__file__).parent / "images"


def frame(uri: str, frames: int, configured: bool) -> Image.Image:
    with hal.open_camera(uri) as camera:
        if configured:
            camera.apply(default_config().camera)
        for _ in range(frames):
            last = camera.capture()
    return Image.fromarray(yuyv_to_rgb(last.yuyv))


def side_by_side(left: Image.Image, right: Image.Image) -> Image.Image:
    w, h = left.size
    both = Image.new("RGB", (2 * w, h))
    both.paste(left, (0, 0))
    both.paste(right, (w, 0))
    return both


def main() -> None:
    OUT.mkdir(exist_ok=True)
    view = "sim://spl?scenario=goal-view&seed=1"
    auto = frame(view, 60, configured=False)  # the auto modes settle within a few dozen frames
    good = frame(view, 60, configured=True)
    side_by_side(auto, good).save(OUT / "auto_vs_configured.jpg", quality=90)
    walk = frame("sim://spl?scenario=walk-to-ball&seed=1", 40, configured=True)
    ball = frame("sim://spl?scenario=static-ball&seed=1&hold=1", 5, configured=True)
    side_by_side(walk, ball).save(OUT / "walking_and_static_ball.jpg", quality=90)


if __name__ == "__main__":
    main()
