"""Make the README's screenshots of ``vision serve``: the viewer, the calibration page and the
labelling page, in Debian's chromium (headless, through Playwright), on the simulated field
with the packaged configuration's camera settings (the labelling page over a recording of it).

Run: python docs/make_screenshots.py   (writes docs/images/serve_viewer.png, serve_calib.png
and serve_label.png; needs chromium and playwright, as the browser tests do)
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from playwright.sync_api import sync_playwright

# The browser's flags are the browser tests' own (run from anywhere: the tests are beside us).
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import hal
from hal.recording import Recorder
from tests.vision.test_browser import CHROMIUM, CHROMIUM_ARGS
from vision.camera_fit import apply_config_settings
from vision.config import default_config
from vision.pipeline import Pipeline
from vision.serve.frame_server import BackgroundServer, make_server
from vision.serve.live_calibration import LiveCalibration

OUT = Path(__file__).parent / "images"
CAMERA = "sim://spl?scenario=walk-to-ball&seed=3"


def chromium(playwright):
    """Debian's chromium, headless, with the browser tests' flags."""
    return playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)


def main() -> None:
    config = default_config()
    with tempfile.TemporaryDirectory() as tmp:
        server = make_server(
            CAMERA,
            Pipeline(config),
            LiveCalibration(config, Path(tmp) / "field.toml"),
            port=0,
            camctl_socket=None,
        )
        assert server.vision.camera is not None
        apply_config_settings(server.vision.camera, config)
        with BackgroundServer(server) as running, sync_playwright() as playwright:
            browser = chromium(playwright)
            page = browser.new_page(viewport={"width": 1480, "height": 780})
            page.goto(running.url + "/")
            page.wait_for_function("() => parseInt(sequence.textContent) > 40", timeout=60000)
            page.screenshot(path=OUT / "serve_viewer.png")
            page.set_viewport_size({"width": 1480, "height": 900})
            page.goto(running.url + "/calib")
            page.wait_for_function("() => parseInt(sequence.textContent) > 3", timeout=60000)
            page.check("#freeze")
            page.check("input[name=class][value=orange]")
            page.hover("#raw", position={"x": 250, "y": 250})
            page.check("#only")
            page.wait_for_timeout(1500)
            page.screenshot(path=OUT / "serve_calib.png")
            browser.close()
        label_page(config, Path(tmp))
    print(
        f"wrote {OUT / 'serve_viewer.png'}, {OUT / 'serve_calib.png'} and {OUT / 'serve_label.png'}"
    )


def label_page(config, tmp: Path) -> None:
    """The labelling page over a recording of a far ball: one frame accepted, the next shown
    with the detector's proposal and a ball being drawn by hand."""
    recording = tmp / "walk.mcap"
    with hal.open_camera(CAMERA) as camera, Recorder(recording, camera.info) as recorder:
        apply_config_settings(camera, config)
        for _ in range(6):
            recorder.write(camera.capture())
    server = make_server(
        f"file://{recording}?rate=fast&loop=1",
        Pipeline(config),
        LiveCalibration(config, None),
        port=0,
        camctl_socket=None,
    )
    with BackgroundServer(server) as running, sync_playwright() as playwright:
        browser = chromium(playwright)
        page = browser.new_page(viewport={"width": 1100, "height": 820})
        page.goto(running.url + "/label")
        page.wait_for_function("() => position.textContent.startsWith('1 of')", timeout=60000)
        page.keyboard.press("1")
        page.keyboard.press("Enter")
        page.wait_for_function("() => position.textContent.startsWith('2 of')")
        page.screenshot(path=OUT / "serve_label.png")
        browser.close()


if __name__ == "__main__":
    main()
