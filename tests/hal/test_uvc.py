"""The UVC backend on the emulated webcam: control mapping, what it lacks, OpenCV fallback."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np

import hal
from hal.emulated.devices import UVC_WEBCAM, add_uvc
from hal.uvc import bgr_to_yuyv


def test_missing_controls_are_reported_for_calibration_to_leave_to_auto(emulated_uvc):
    with hal.open_camera("uvc:///dev/video0") as camera:
        assert camera.missing_controls() == (
            "red_balance",
            "blue_balance",
            "hue",
            "auto_gain",
            "hflip",
            "vflip",
        )
        info = camera.control_info()["exposure"]
        assert (info.minimum, info.maximum, info.unit) == (3, 2047, "100 us")


def test_exposure_written_through_v4l2_changes_the_picture(emulated_uvc):
    with hal.open_camera("uvc:///dev/video0") as camera:
        means = []
        for exposure in (40, 160):
            camera.apply({"auto_exposure": False, "exposure": exposure})
            for _ in range(2):  # the sensor's one-frame control delay
                frame = camera.capture()
            means.append(frame.luma.mean())
    assert means[1] > means[0] + 20


def test_a_webcam_without_mmap_streaming_is_read_through_opencv(emulated_kernel):
    add_uvc(emulated_kernel, profile=dataclasses.replace(UVC_WEBCAM, streaming=False))
    add_uvc(emulated_kernel, "/dev/video1", source="sim://spl?scenario=static-ball")
    with hal.open_camera("uvc:///dev/video0") as fallback:
        assert fallback.info.driver == "uvc-opencv"
        assert fallback.missing_controls() == hal.CONTROL_NAMES
        a = fallback.capture()
    with hal.open_camera("uvc:///dev/video1") as streaming:
        b = streaming.capture()
    # Same scene and sensor seed: YUYV -> BGR (OpenCV) -> YUYV (ours) loses little.
    diff = np.abs(a.yuyv.astype(int) - b.yuyv.astype(int))
    assert np.median(diff) <= 2
    assert emulated_kernel.open_fds == 0


def test_bgr_to_yuyv_inverts_opencvs_yuyv_to_bgr():
    rng = np.random.default_rng(0)
    # Colours inside the RGB gamut (OpenCV clips the others, and nothing inverts a clip).
    y = rng.integers(70, 190, (8, 16))
    uv = rng.integers(115, 141, (8, 8, 2))
    yuyv = np.empty((8, 8, 4), np.uint8)
    yuyv[..., 0], yuyv[..., 2] = y[:, 0::2], y[:, 1::2]
    yuyv[..., 1], yuyv[..., 3] = uv[..., 0], uv[..., 1]
    packed = yuyv.reshape(8, 32)
    bgr = cv2.cvtColor(packed.reshape(8, 16, 2), cv2.COLOR_YUV2BGR_YUYV)
    back = bgr_to_yuyv(bgr)
    assert np.abs(back.astype(int) - packed.astype(int)).max() <= 3
