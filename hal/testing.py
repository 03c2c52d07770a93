"""pytest fixtures for unit tests of code that uses cameras, without a camera ("mock-HAL" tests).

Installed with the package as a pytest plugin (entry point ``pytest11``), so any project that
depends on ``humanoid-vision`` can use these fixtures by name, with no import:

``emulated_kernel``
    A fresh ``hal.emulated.kernel.EmulatedKernel``, installed as the system-call layer of every
    thread for the test: ``hal.open_camera("nao:///dev/video0")`` and ``uvc://`` reach its
    devices, also from threads the code under test starts.
``emulated_nao``
    That kernel with a NAO V3's ``/dev/video0`` and ``/dev/i2c-0``
    (``hal.emulated.devices.add_nao``); yields the ``EmulatedRobotCamera``. Its ``video`` node
    takes faults: ``vanish()``, ``stall()``, ``damage_frames(["short", "error"])`` and
    ``fail_control(cid)`` with a V4L2 control id from v4l2-python3, for example
    ``fail_control(v4l2.V4L2_CID_GAIN)``.
``emulated_uvc``
    That kernel with a webcam at ``/dev/video0``.

For example::

    def test_my_detector_on_the_robot_path(emulated_nao):
        with hal.open_camera("nao:///dev/video0") as camera:
            assert my_detector(camera.capture()) ...

With plugin autoloading off (``PYTEST_DISABLE_PLUGIN_AUTOLOAD=1``), load it by name:
``pytest -p hal.testing``.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from hal.syscalls import installed


@pytest.fixture
def emulated_kernel() -> Iterator:
    """An emulated kernel installed as the system-call layer for this test."""
    from hal.emulated.kernel import EmulatedKernel

    kernel = EmulatedKernel()
    # For every thread: a camera the code under test opens in a worker thread must reach the
    # emulated devices too, never the machine's own /dev/video0.
    with installed(kernel, every_thread=True):
        yield kernel


@pytest.fixture
def emulated_nao(emulated_kernel) -> Iterator:
    """A NAO V3's /dev/video0 and /dev/i2c-0 in the emulated kernel."""
    from hal.emulated.devices import add_nao

    yield add_nao(emulated_kernel)


@pytest.fixture
def emulated_uvc(emulated_kernel) -> Iterator:
    """A webcam at /dev/video0 in the emulated kernel."""
    from hal.emulated.devices import add_uvc

    yield add_uvc(emulated_kernel)
