"""The V4L2 layer against the emulated driver: its state machine, faults, and leaks.

Every fault test counts the emulated kernel's open descriptors and buffer mappings, and the
process's real descriptors (the emulated buffers are real memfd mappings), after the error.
"""

from __future__ import annotations

import ctypes
import dataclasses
import errno
import os
import time

import numpy as np
import pytest
import v4l2

import hal
from hal.emulated.devices import UVC_WEBCAM, add_uvc
from hal.v4l2 import V4l2Device


def real_fds() -> int:
    return len(os.listdir("/proc/self/fd"))


def assert_released(kernel) -> None:
    assert kernel.open_fds == 0
    assert kernel.live_mappings == 0


def test_a_stream_delivers_frames_with_the_drivers_sequence_and_time(emulated_nao):
    with V4l2Device("/dev/video0") as device:
        fmt = device.set_format(640, 480)
        assert (fmt.fourcc, fmt.bytes_per_line, fmt.size_image) == ("YUYV", 1280, 614400)
        assert device.set_frame_rate(30) == 30
        assert device.start(buffers=4) == 4
        got = [device.dequeue(1.0) for _ in range(3)]
        for buf in got:
            device.requeue(buf.index)
        assert [b.sequence for b in got] == [0, 1, 2]
        assert got[0].timestamp_ns < got[1].timestamp_ns < got[2].timestamp_ns
        assert got[0].yuyv.shape == (480, 1280)
        source = emulated_nao.video.recent[2]
        assert np.array_equal(got[2].yuyv, source.yuyv)  # the driver's bytes, unchanged
        assert emulated_nao.kernel.live_mappings == 4
        del got, buf  # views of the mapped buffers: unmapping waits for them
    assert_released(emulated_nao.kernel)


def test_controls_are_enumerated_with_the_drivers_ranges(emulated_nao):
    with V4l2Device("/dev/video0") as device:
        controls = device.query_controls()
    exposure = controls[v4l2.V4L2_CID_EXPOSURE]
    assert (exposure.name, exposure.minimum, exposure.maximum) == ("Exposure", 0, 1023)
    assert controls[v4l2.V4L2_CID_GAIN].maximum == 127
    assert len(controls) == 15  # the fourteen the backend binds, and CAM_INIT


def test_a_size_the_driver_lacks_is_refused_naming_the_one_it_offered(emulated_nao):
    before = real_fds()
    with pytest.raises(
        hal.DeviceError, match="refused YUYV 1280x720: the driver offered YUYV 640x480"
    ):
        hal.open_camera("nao:///dev/video0?width=1280&height=720")
    assert_released(emulated_nao.kernel)  # the video device and the I2C adapter
    assert real_fds() == before
    with hal.open_camera("nao:///dev/video0?width=320&height=240") as camera:
        assert camera.capture().yuyv.shape == (240, 640)


def test_a_320x240_stream_is_the_modules_qvga_mode(emulated_nao):
    # S_FMT switches the module to its QVGA mode (its scaler averages 2x2 blocks of the
    # 640x480 array), so the frames and their ground truth are the simulated camera's own at
    # that size, not every other macropixel of a 640x480 frame.
    with hal.open_camera("nao:///dev/video0?width=320&height=240") as camera:
        frame = camera.capture()
        source = emulated_nao.video.recent[frame.sequence]
    assert (source.width, source.height) == (320, 240) and source.truth.material.shape == (240, 320)
    assert np.array_equal(frame.yuyv, source.yuyv)
    with hal.open_camera("nao:///dev/video0") as camera:  # and back to the full array
        frame = camera.capture()
    assert emulated_nao.video.recent[frame.sequence].yuyv.shape == frame.yuyv.shape == (480, 1280)


def test_a_device_without_streaming_is_refused_by_the_v4l2_layer(emulated_kernel):
    add_uvc(emulated_kernel, profile=dataclasses.replace(UVC_WEBCAM, streaming=False))
    with V4l2Device("/dev/video0") as device:
        device.set_format(640, 480)
        with pytest.raises(hal.DeviceError, match="has no streaming I/O"):
            device.start()
    assert_released(emulated_kernel)


def test_a_missing_device_says_so(emulated_kernel):
    with pytest.raises(hal.DeviceError, match=r"cannot open camera device /dev/video7.*connected"):
        hal.open_camera("uvc:///dev/video7")


def test_device_vanishing_mid_stream_gives_a_clear_error_and_leaks_nothing(emulated_nao):
    before = real_fds()
    camera = hal.open_camera("nao:///dev/video0?zero_copy=1")
    camera.capture()
    emulated_nao.video.vanish()
    with pytest.raises(
        hal.DeviceGoneError, match=r"/dev/video0 is gone: .* failed with ENODEV.*open it again"
    ):
        camera.capture()
    camera.close()
    assert_released(emulated_nao.kernel)
    assert real_fds() == before
    emulated_nao.video.vanished = False  # plugged back in
    with hal.open_camera("nao:///dev/video0") as again:
        assert again.capture().yuyv.shape == (480, 1280)
    assert_released(emulated_nao.kernel)


def test_a_capture_timeout_is_clear_and_the_camera_reopens(emulated_nao):
    camera = hal.open_camera("nao:///dev/video0")
    camera.capture()
    emulated_nao.video.stall()
    with pytest.raises(hal.CaptureTimeoutError, match=r"no frame within 0\.050 s"):
        camera.capture(timeout=0.05)
    camera.close()
    assert_released(emulated_nao.kernel)
    emulated_nao.video.stall(False)
    with hal.open_camera("nao:///dev/video0") as again:
        again.capture()


def test_a_failed_control_write_names_the_control_and_errno(emulated_nao):
    emulated_nao.video.fail_control(v4l2.V4L2_CID_GAIN, errno.EIO)
    with hal.open_camera("nao:///dev/video0") as camera:
        with pytest.raises(hal.ControlError, match=r"writing gain=20 failed: .*EIO"):
            camera.apply({"exposure": 300, "gain": 20})
        # What was written before the failure is written, and settings say so.
        assert camera.settings.exposure == 300
        assert camera.settings.gain == 8
        camera.capture()  # the stream is unharmed
    assert_released(emulated_nao.kernel)


def test_driver_clamps_and_the_camera_reports_the_kept_value(emulated_uvc):
    with hal.open_camera("uvc:///dev/video0") as camera:
        camera.apply({"auto_exposure": False})
        assert emulated_uvc.video.values[v4l2.V4L2_CID_EXPOSURE_AUTO] == 1  # menu: manual
        camera.apply({"auto_exposure": True})
        assert emulated_uvc.video.values[v4l2.V4L2_CID_EXPOSURE_AUTO] == 3  # aperture priority


def test_late_reader_sees_dropped_frames_counted(emulated_kernel):
    add_uvc(emulated_kernel, paced=True)
    with hal.open_camera("uvc:///dev/video0") as camera:
        first = camera.capture()
        time.sleep(0.25)  # about 7 frame periods
        later = camera.capture()
    assert later.sequence - first.sequence > 1
    assert camera.dropped_frames == later.sequence - first.sequence - 1


def test_zero_copy_frames_are_views_valid_until_the_ring_comes_round(emulated_nao):
    with hal.open_camera("nao:///dev/video0?zero_copy=1&buffers=2") as camera:
        a = camera.capture()
        a_bytes = a.yuyv.copy()
        b = camera.capture()  # gives a's buffer back to the driver
        assert np.array_equal(a.yuyv, a_bytes)
        camera.capture()  # fills a's buffer again
        assert not np.shares_memory(a.yuyv, b.yuyv)
        assert not np.array_equal(a.yuyv, a_bytes)
    del a, b  # the views kept their buffers mapped after close
    with hal.open_camera("nao:///dev/video0") as camera:
        a = camera.capture()
        a_bytes = a.yuyv.copy()
        for _ in range(5):
            camera.capture()
        assert np.array_equal(a.yuyv, a_bytes)  # copies stay intact
    assert_released(emulated_nao.kernel)


def test_closing_with_a_zero_copy_frame_still_held_releases_it_when_dropped(emulated_nao):
    camera = hal.open_camera("nao:///dev/video0?zero_copy=1")
    frame = camera.capture()
    camera.close()
    assert emulated_nao.kernel.open_fds == 0
    assert frame.yuyv.sum() > 0  # still readable: the pages stay mapped while viewed
    del frame
    assert emulated_nao.kernel.live_mappings == 0


def queued(index: int) -> v4l2.v4l2_buffer:
    buf = v4l2.v4l2_buffer()
    buf.index, buf.type, buf.memory = index, v4l2.V4L2_BUF_TYPE_VIDEO_CAPTURE, v4l2.V4L2_MEMORY_MMAP
    return buf


def request(count: int) -> v4l2.v4l2_requestbuffers:
    req = v4l2.v4l2_requestbuffers()
    req.count, req.type, req.memory = (
        count,
        v4l2.V4L2_BUF_TYPE_VIDEO_CAPTURE,
        v4l2.V4L2_MEMORY_MMAP,
    )
    return req


def errno_of(call) -> int:
    with pytest.raises(OSError) as err:
        call()
    return err.value.errno


def test_driver_state_machine_answers_as_videobuf2_does(emulated_uvc):
    k = emulated_uvc.kernel
    fd = k.open("/dev/video0", os.O_RDWR | os.O_NONBLOCK)
    other = k.open("/dev/video0", os.O_RDWR | os.O_NONBLOCK)
    kind = ctypes.c_int(v4l2.V4L2_BUF_TYPE_VIDEO_CAPTURE)
    assert errno_of(lambda: k.ioctl(fd, v4l2.VIDIOC_DQBUF, queued(0))) == errno.EINVAL
    k.ioctl(fd, v4l2.VIDIOC_REQBUFS, request(3))
    assert errno_of(lambda: k.ioctl(other, v4l2.VIDIOC_REQBUFS, request(2))) == errno.EBUSY
    fmt = v4l2.v4l2_format()
    fmt.type = v4l2.V4L2_BUF_TYPE_VIDEO_CAPTURE
    assert errno_of(lambda: k.ioctl(fd, v4l2.VIDIOC_S_FMT, fmt)) == errno.EBUSY
    k.ioctl(fd, v4l2.VIDIOC_QBUF, queued(0))
    assert errno_of(lambda: k.ioctl(fd, v4l2.VIDIOC_QBUF, queued(0))) == errno.EINVAL
    assert errno_of(lambda: k.ioctl(fd, v4l2.VIDIOC_QBUF, queued(3))) == errno.EINVAL
    assert errno_of(lambda: k.ioctl(fd, v4l2.VIDIOC_DQBUF, queued(0))) == errno.EINVAL  # off
    k.ioctl(fd, v4l2.VIDIOC_STREAMON, kind)
    k.ioctl(fd, v4l2.VIDIOC_DQBUF, queued(0))
    assert errno_of(lambda: k.ioctl(fd, v4l2.VIDIOC_DQBUF, queued(0))) == errno.EAGAIN
    k.ioctl(fd, v4l2.VIDIOC_STREAMOFF, kind)
    buf = queued(1)
    k.ioctl(fd, v4l2.VIDIOC_QUERYBUF, buf)
    mapping = k.mmap(fd, buf.length, buf.m.offset)
    assert errno_of(lambda: k.ioctl(fd, v4l2.VIDIOC_REQBUFS, request(0))) == errno.EBUSY
    k.munmap(mapping)
    k.ioctl(fd, v4l2.VIDIOC_REQBUFS, request(0))
    assert errno_of(lambda: k.ioctl(fd, 0x1234, kind)) == errno.ENOTTY
    k.close(fd)
    k.close(other)
    assert_released(k)
