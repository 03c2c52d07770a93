"""The viewer and calibration pages in a real browser: Debian's chromium, headless, driven by
Playwright (``.ci/run`` installs both; elsewhere these tests are skipped unless
``HUMANOID_VISION_BROWSER_TESTS=required``, as CI sets it, so a missing browser fails there).

Screenshots are kept in ``build/test-artifacts/`` (or ``$HUMANOID_VISION_ARTIFACTS``).
"""

from __future__ import annotations

import io
import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from tests.vision.serving import background_server, record_frames
from vision.colorspace import yuv_to_hsv, yuyv_to_yuv444
from vision.config import default_config, load_config, save_config

REQUIRED = os.environ.get("HUMANOID_VISION_BROWSER_TESTS") == "required"
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
#: As root in a sandbox with a closed network (the machine's notes): no sandbox, no GPU, and
#: none of the background connections chromium would try.
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
ARTIFACTS = Path(
    os.environ.get("HUMANOID_VISION_ARTIFACTS")
    or Path(__file__).parents[2] / "build" / "test-artifacts"
)


def _missing() -> str | None:
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "playwright is not installed (pip install playwright)"
    if not Path(CHROMIUM).exists():
        return f"no chromium at {CHROMIUM} (apt-get install chromium)"
    return None


@pytest.fixture(scope="module")
def browser():
    missing = _missing()
    if missing is not None:
        if REQUIRED:
            pytest.fail(f"browser tests are required here, but {missing}")
        pytest.skip(missing)
    from playwright.sync_api import sync_playwright

    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True
        )
        yield browser
        browser.close()


@pytest.fixture
def page(browser):
    context = browser.new_context(viewport={"width": 1500, "height": 1050})
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    yield page
    context.close()
    assert not errors, f"the page raised: {errors}"


def _canvas_pixels(page, selector: str) -> np.ndarray:
    from PIL import Image

    shot = page.locator(selector).screenshot()
    return np.asarray(Image.open(io.BytesIO(shot)).convert("RGB")).astype(np.int16)


def _wait_frames(page, count: int = 3) -> None:
    page.wait_for_function(
        f"() => parseInt(document.getElementById('sequence').textContent) >= {count}",
        timeout=20000,
    )


def test_the_viewer_shows_frames_that_change_with_their_detections(page):
    with background_server("sim://spl?scenario=walk-to-ball&seed=3") as running:
        page.goto(running.url + "/")
        page.wait_for_selector("#connection:has-text('connected')")
        _wait_frames(page)
        first = _canvas_pixels(page, "#raw")
        page.wait_for_timeout(600)
        second = _canvas_pixels(page, "#raw")
        assert np.abs(first - second).max() > 0, "the raw frame did not change"
        assert page.locator("#index").bounding_box()["width"] > 100
        assert "line points" in page.locator("#detections").inner_text()
        assert "exposure" in page.locator("#settings").inner_text()
        assert float(page.locator("#fps").inner_text()) > 0
        page.screenshot(path=ARTIFACTS / "viewer.png", full_page=True)
        # Hiding a panel unsubscribes from its stream.
        page.uncheck("[data-panel=painted]")
        assert not page.locator("#panel-painted").is_visible()


def test_the_record_button_records_on_the_robot(page, tmp_path):
    with background_server(record_dir=tmp_path) as running:
        page.goto(running.url + "/")
        _wait_frames(page)
        page.click("#record")
        page.wait_for_function(
            "() => /MB, [1-9][0-9]* frames/.test(document.getElementById('recording').textContent)",
            timeout=20000,
        )
        assert "serve-" in page.locator("#recording").inner_text()
        page.click("#record")
        page.wait_for_selector("#recording:has-text('replay it with')")
        # A detection record sent before the stop and delivered after its reply (a busy
        # machine's order) still carries the recording's progress: it must not hide the line.
        wrote = page.locator("#recording").inner_text()
        path = wrote.split("file://", 1)[1]
        page.evaluate(
            "path => showRecording({file: path.split('/').pop(), path, bytes: 1e6, frames: 3,"
            " dropped: 0, error: null})",
            path,
        )
        assert page.locator("#recording").inner_text() == wrote
        assert page.locator("#record").inner_text() == "record"
    recordings = list(tmp_path.glob("serve-*.mcap"))
    assert len(recordings) == 1 and recordings[0].stat().st_size > 0


@pytest.fixture
def one_frame(tmp_path):
    """A recording of one simulated frame, replayed again and again: the page always shows
    the frame the test knows."""
    frame = record_frames(tmp_path / "one.mcap", 1, "sim://spl?scenario=lighting-step&seed=3")[0]
    return f"file://{tmp_path / 'one.mcap'}", frame


def _raw_point(page, x: int, y: int) -> dict[str, float]:
    """Where on the shown raw canvas the camera pixel ``(x, y)`` is (its middle), from the
    canvas's padding box, as Playwright places the pointer."""
    width, height = page.locator("#raw").evaluate("el => [el.clientWidth, el.clientHeight]")
    return {"x": (x + 0.5) * width / 640, "y": (y + 0.5) * height / 480}


def _pixel_info(page, x: int, y: int) -> dict[str, str]:
    """Hover the camera pixel ``(x, y)``; what the page then shows (for the pixel it names,
    which the browser's rounding of the pointer may put one pixel off)."""
    info = page.locator("#pixel-info")
    answers = int(info.get_attribute("data-answers") or 0)
    page.hover("#raw", position=_raw_point(page, x, y))
    page.wait_for_function(
        f"() => parseInt(document.getElementById('pixel-info').dataset.answers || '0') > {answers}"
        f" && Math.abs(document.getElementById('pixel-info').dataset.x - {x}) <= 1"
        f" && Math.abs(document.getElementById('pixel-info').dataset.y - {y}) <= 1",
        timeout=10000,
    )
    return info.evaluate("el => ({...el.dataset})")


def _select(page, name: str) -> None:
    page.check(f"input[name=class][value={name}]")


def test_calibration_hover_slider_and_shift_click(page, one_frame, tmp_path):
    uri, frame = one_frame
    yuv = yuyv_to_yuv444(frame.yuyv)
    with background_server(uri) as running:
        page.goto(running.url + "/calib")
        _wait_frames(page, 2)
        # Hovering reports what vision.colorspace computes for that pixel.
        for want in [(320, 300), (100, 420), (600, 40)]:
            info = _pixel_info(page, *want)
            x, y = int(info["x"]), int(info["y"])
            assert info["yuv"] == ",".join(str(v) for v in yuv[y, x])
            hsv = yuv_to_hsv(yuv[y, x])
            assert info["hsv"] == ",".join(str(v) for v in hsv)
            config = running.server.calibration.config
            assert info["classes"] == ",".join(c.name for c in config.colours if c.contains(hsv))
        # Moving a slider changes the classified image.
        _select(page, "orange")
        before = _canvas_pixels(page, "#index")
        page.eval_on_selector(
            "#saturation-0", "el => { el.value = 0; el.dispatchEvent(new Event('input')); }"
        )
        page.eval_on_selector(
            "#value-0", "el => { el.value = 0; el.dispatchEvent(new Event('input')); }"
        )
        page.wait_for_selector("#latency[data-ms]", timeout=10000)
        page.wait_for_timeout(300)
        after = _canvas_pixels(page, "#index")
        assert np.abs(after - before).max() > 0, "the classification did not change"
        ms = float(page.locator("#latency").get_attribute("data-ms"))
        (ARTIFACTS / "slider_latency_ms.txt").write_text(f"{ms:.1f}\n")
        # Shift-click widens the current class to take the pixel.
        _select(page, "yellow")
        info = _pixel_info(page, 320, 460)
        assert "yellow" not in info["classes"].split(",")
        page.click("#raw", position=_raw_point(page, 320, 460), modifiers=["Shift"])
        page.wait_for_selector("#message:has-text('widened')")
        widened = page.locator("#message").inner_text()
        x, y = (int(v) for v in widened.split("(")[1].rstrip(")").split(","))
        hsv = yuv_to_hsv(yuv[y, x])
        assert running.server.calibration.config.colour("yellow").contains(hsv)
        page.hover("#raw", position=_raw_point(page, 100, 100))  # away, then back
        info = _pixel_info(page, 320, 460)  # the pointer where it clicked
        assert (int(info["x"]), int(info["y"])) == (x, y)
        assert "yellow" in info["classes"].split(",")
        page.screenshot(path=ARTIFACTS / "calib.png", full_page=True)


def test_dragging_a_region_and_clicking_the_ball_set_their_classes(page, one_frame):
    uri, frame = one_frame
    hsv = yuv_to_hsv(yuyv_to_yuv444(frame.yuyv))
    with background_server(uri) as running:
        page.goto(running.url + "/calib")
        _wait_frames(page, 2)
        _select(page, "sky_blue")
        box = page.locator("#raw").bounding_box()
        start, end = _raw_point(page, 200, 400), _raw_point(page, 440, 470)
        page.mouse.move(box["x"] + start["x"], box["y"] + start["y"])
        page.mouse.down()
        page.mouse.move(box["x"] + end["x"], box["y"] + end["y"], steps=5)
        page.mouse.up()
        page.wait_for_selector("#message:has-text('set from the region')")
        sky = running.server.calibration.config.colour("sky_blue")
        assert sky.contains(hsv[402:468, 202:438]).mean() > 0.9
        # auto: ball, then a click on it
        x, y = (round(c) for c in frame.truth.ball_center_px)
        page.click("#auto-ball")
        page.click("#raw", position=_raw_point(page, x, y))
        page.wait_for_selector("#message:has-text('from the clicked ball')")
        orange = running.server.calibration.config.colour("orange")
        assert orange.contains(hsv[y - 3 : y + 4, x - 3 : x + 4]).mean() > 0.9
        assert page.locator("input[name=class][value=orange]").is_checked()


def test_calibration_saves_a_config_that_vision_run_loads(page, one_frame, tmp_path, capsys):
    from vision.cli import main

    uri, _ = one_frame
    path = tmp_path / "field.toml"
    save_config(default_config(), path)
    with background_server(uri, config=load_config(path), config_path=path) as running:
        page.goto(running.url + "/calib")
        _wait_frames(page, 2)
        page.click("#auto-field")
        page.wait_for_selector("#message:has-text('proposed green')")
        page.keyboard.press("u")  # the thesis's key for save
        page.wait_for_selector("#message:has-text('saved')")
        proposed = running.server.calibration.config.colour("green")
    assert load_config(path).colour("green") == proposed
    assert Path(f"{path}.bak").exists()
    capsys.readouterr()
    assert main(["run", "--config", str(path), "--frames", "1", "--camera", uri]) == 0
    assert "1 frames from" in capsys.readouterr().out


def test_auto_all_proposes_every_class_and_says_what_it_did_not_find(page, one_frame):
    """One press on a frame with the ball and no sky-blue goal in view: the ball's class holds
    the ball, and the message names the posts it did not find. (The yellow goal's posts stand
    at the frame's top edge, cut by it: the wide yellow class held the hall's wall behind them
    too, a narrower window holds a post alone, and the message names it.)"""
    uri, frame = one_frame
    hsv = yuv_to_hsv(yuyv_to_yuv444(frame.yuyv))
    with background_server(uri) as running:
        page.goto(running.url + "/calib")
        _wait_frames(page, 2)
        page.click("#auto-all")
        page.wait_for_selector("#message:has-text('orange: the ball at')")
        message = page.locator("#message").inner_text()
        assert "no sky_blue post found" in message and "yellow: the post in columns" in message
        orange = running.server.calibration.config.colour("orange")
    x, y = (round(c) for c in frame.truth.ball_center_px)
    assert orange.contains(hsv[y - 3 : y + 4, x - 3 : x + 4]).mean() > 0.9


def test_a_wrong_token_is_refused_and_the_right_one_opens_both_pages(page):
    with background_server(require_token=True) as running:
        response = page.goto(running.url + "/?token=wrong")
        assert response.status == 403
        response = page.goto(running.url + "/calib")
        assert response.status == 403
        response = page.goto(f"{running.url}/?token={running.server.token}")
        assert response.status == 200
        page.wait_for_selector("#connection:has-text('connected')")
        _wait_frames(page, 2)
        # The cookie it set carries the token to the other page and its WebSocket.
        page.goto(running.url + "/calib")
        page.wait_for_selector("#connection:has-text('connected')")
        _wait_frames(page, 2)


def test_the_quit_key_closes_the_page_connection(page):
    with background_server() as running:
        page.goto(running.url + "/calib")
        _wait_frames(page, 2)
        page.keyboard.press("q")
        page.wait_for_selector("#connection:has-text('disconnected')")
        deadline = time.monotonic() + 10
        while running.server.clients and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not running.server.clients


def test_labelling_three_frames_gives_labels_vision_eval_scores(page, tmp_path, capsys):
    import json

    from vision.cli import main as vision

    record_frames(tmp_path / "run.mcap", 4, "sim://spl?scenario=static-ball&seed=2")
    with background_server(f"file://{tmp_path / 'run.mcap'}?rate=fast&loop=1") as server:
        page.goto(server.url + "/label")
        page.wait_for_function("() => position.textContent.startsWith('1 of 4')", timeout=30000)
        # Frame 1: the detector's proposal, accepted as it is.
        page.keyboard.press("Enter")
        page.wait_for_function("() => position.textContent.startsWith('2 of 4')")
        # Frame 2: a ball drawn by hand (drag from its centre), partly hidden, the yellow goal.
        box = page.locator("#frame").bounding_box()
        scale = box["width"] / 640  # frame pixels to screen pixels
        page.mouse.move(box["x"] + 100 * scale, box["y"] + 400 * scale)
        page.mouse.down()
        page.mouse.move(box["x"] + 112 * scale, box["y"] + 400 * scale, steps=4)
        page.mouse.up()
        page.keyboard.press("h")
        page.keyboard.press("1")
        page.screenshot(path=ARTIFACTS / "label.png")
        page.keyboard.press("Enter")
        page.wait_for_function("() => position.textContent.startsWith('3 of 4')")
        # Frame 3: no ball.
        page.keyboard.press("x")
        page.keyboard.press("Enter")
        page.wait_for_function("() => message.textContent.startsWith('saved frame 3')")
        # Back to the first: its saved label is shown, not the proposal.
        page.keyboard.press("ArrowLeft")
        page.keyboard.press("ArrowLeft")
        page.keyboard.press("ArrowLeft")
        page.wait_for_function("() => state.textContent.includes('#0: labelled')")
    labels = json.loads((tmp_path / "labels.json").read_text())
    frames = {f["index"]: f for f in labels["frames"]}
    assert sorted(frames) == [0, 1, 2] and {f["file"] for f in frames.values()} == {"run.mcap"}
    assert len(frames[0]["balls"]) == 1 and frames[0]["balls"][0]["full"] is True
    (drawn,) = frames[1]["balls"]
    assert (drawn["x"], drawn["y"], drawn["r"], drawn["full"]) == pytest.approx(
        (100, 400, 12, False), abs=1.5
    )
    assert frames[1]["goals"] == ["yellow"] and frames[2]["balls"] == []
    before = json.loads((tmp_path / "labels.json.bak").read_text())
    assert sorted(f["index"] for f in before["frames"]) == [0, 1]  # the file before the last save
    capsys.readouterr()
    assert vision(["eval", "--frames", str(tmp_path), "--json"]) == 0
    scored = json.loads(capsys.readouterr().out)
    # frame 0's ball is the detector's own; frame 1's is partial (neither needed nor false)
    assert (scored["frames"], scored["balls_fully_visible"]) == (3, 1)
    assert scored["ball_detection_rate"] == 1.0
