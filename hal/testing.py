"""pytest fixtures for unit tests of code that uses cameras, without a camera ("mock-HAL" tests).

Installed with the package as a pytest plugin (entry point ``pytest11``), so any project that
depends on ``humanoid-vision`` can use these fixtures by name, with no import:

``emulated_kernel``
    A fresh ``hal.emulated.kernel.EmulatedKernel``, installed as the system-call layer for the test:
    ``hal.open_camera("nao:///dev/video0")`` and ``uvc://`` reach its devices.
``emulated_nao``
    That kernel with a NAO V3's ``/dev/video0`` and ``/dev/i2c-0``
    (``hal.emulated.devices.add_nao``);
    yields the ``EmulatedRobotCamera`` (its ``video`` node takes faults: ``vanish()``,
    ``stall()``, ``fail_control(cid)``).
``emulated_uvc``
    That kernel with a webcam at ``/dev/video0``.

For example::

    def test_my_detector_on_the_robot_path(emulated_nao):
        with hal.open_camera("nao:///dev/video0") as camera:
            assert my_detector(camera.capture()) ...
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
    with installed(kernel):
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
