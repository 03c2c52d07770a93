"""A configuration's camera settings on a particular camera.

A config is calibrated on one camera (``Config.calibrated_on``) and may be applied to another:
a webcam without red/blue balance, a NAO whose exposure runs 0..1023 where the simulator's runs
0..255. Three questions, one function each:

``fit_settings``
    Which of the settings this camera can take: the controls it has. Where it lacks the manual
    controls of an auto mode (a webcam without red/blue balance), the mode is left to the
    camera (switched on), as the thesis ran the Bioloid's webcam; the rest is named, never
    silently dropped.
``camera_record``
    What to write into a config calibrated on this camera.
``mismatch``
    Whether the settings were made for another camera, and how it differs (one line).

A value out of the camera's range is not fitted into it: ``camera.apply`` refuses it, naming
the range, as before.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

import hal
from vision.config import CameraRecord, Config

#: Controls whose neutral point is the device's own: not carried over from another camera.
PICTURE_CONTROLS = ("brightness", "contrast", "saturation", "hue", "sharpness")

#: Each auto mode, and the ways of setting by hand what it does (a camera has one or another:
#: red and blue gains, or a colour temperature).
AUTO_MODES = {
    "auto_exposure": (("exposure",),),
    "auto_gain": (("gain",),),
    "auto_white_balance": (("red_balance", "blue_balance"), ("white_balance_temperature",)),
}


def fit_settings(
    infos: dict[str, hal.ControlInfo],
    settings: hal.CameraSettings,
    record: CameraRecord | None = None,
    camera_info: hal.CameraInfo | None = None,
) -> tuple[hal.CameraSettings, list[str]]:
    """The part of ``settings`` a camera with controls ``infos`` has, and what is left out.

    Parameters
    ----------
    infos : dict
        The camera's ``control_info()``.
    settings : hal.CameraSettings
        What the config asks for.
    record : CameraRecord, optional
        The camera the settings were calibrated on. When it is another camera than this one,
        the picture controls (``PICTURE_CONTROLS``: brightness, contrast, saturation, hue,
        sharpness) are left to this camera too: their neutral points are the device's own (a
        webcam's saturation 32 is a NAO's 128), and a range alike says nothing of the units.
        Exposure and gain are still written: the calibration loops start from them.
    camera_info : hal.CameraInfo, optional
        The camera's ``info`` (to tell whether ``record`` is this camera; without it, only the
        control ranges are compared).

    Returns
    -------
    settings : hal.CameraSettings
        The controls to write: those the camera has; an auto mode whose manual controls the
        camera lacks is switched on instead (when the camera has the mode).
    left_to_camera : list of str
        The set controls not written, in ``CONTROL_NAMES`` order.
    """
    wanted = settings.as_dict()
    other_camera = record is not None and _differs(record, infos, camera_info)
    left = [
        name for name in wanted if name not in infos or (other_camera and name in PICTURE_CONTROLS)
    ]
    fitted = {name: value for name, value in wanted.items() if name not in left}
    for mode, ways in AUTO_MODES.items():
        asked = [way for way in ways if any(m in wanted for m in way)]
        usable = [way for way in asked if all(m in wanted and m in fitted for m in way)]
        if mode in infos and asked and not usable:
            fitted[mode] = True  # the camera's own loop does what the config cannot
    return hal.CameraSettings.from_mapping(fitted), left


def _record_of(info: hal.CameraInfo | None, infos: dict[str, hal.ControlInfo]) -> CameraRecord:
    ranges = tuple(
        (name, int(control.minimum), int(control.maximum))
        for name, control in infos.items()
        if name not in hal.BOOLEAN_CONTROLS
    )
    order = {name: i for i, name in enumerate(hal.CONTROL_NAMES)}
    return CameraRecord(
        "" if info is None else info.driver,
        "" if info is None else info.card,
        "" if info is None else info.kernel_driver,
        tuple(sorted(ranges, key=lambda r: order[r[0]])),
    )


def camera_record(camera: hal.Camera) -> CameraRecord:
    """The record of ``camera`` for a config calibrated on it."""
    return _record_of(camera.info, camera.control_info())


def _differs(
    record: CameraRecord, infos: dict[str, hal.ControlInfo], info: hal.CameraInfo | None
) -> bool:
    """Whether ``record`` is another camera than this one (without ``info``, by the ranges)."""
    here = _record_of(info, infos)
    if info is not None and _identity(record) != _identity(here):
        return True
    return record.ranges != here.ranges


def _identity(record: CameraRecord) -> tuple[str, str, str]:
    return record.backend, record.card, record.driver


def describe(record: CameraRecord) -> str:
    """``"NAO V3 camera (OV7670) (nao, nao-v3)"``: card, backend, kernel driver."""
    driver = f", {record.driver}" if record.driver else ""
    return f"{record.card or 'a camera'} ({record.backend}{driver})"


def mismatch(record: CameraRecord | None, camera: hal.Camera) -> str | None:
    """How ``camera`` differs from the one a config was calibrated on (None: the same, or the
    config does not say)."""
    if record is None:
        return None
    here = camera_record(camera)
    if _identity(record) != _identity(here):
        return f"calibrated on {describe(record)}, this is {describe(here)}"
    then = {name: (lo, hi) for name, lo, hi in record.ranges}
    now = {name: (lo, hi) for name, lo, hi in here.ranges}
    changed = [
        f"{name} {then[name][0]}..{then[name][1]} there, {now[name][0]}..{now[name][1]} here"
        for name in then
        if name in now and then[name] != now[name]
    ]
    if changed:
        return f"calibrated on a camera with other control ranges ({'; '.join(changed)})"
    return None


def left_note(left: list[str]) -> str:
    """The one line that names what a camera was left to do itself."""
    return f"not on this camera, left to the camera: {', '.join(left)}"


def apply_config(
    camera: hal.Camera,
    config: Config,
    *,
    notes: Callable[[str], None],
    force: bool = False,
    settings: hal.CameraSettings | None = None,
) -> None:
    """Write a config's camera settings (or ``settings``) as every command does: the controls
    the camera has (``fit_settings``), ``notes`` hearing once what is left to the camera, and,
    unless ``force``, that the settings were calibrated on another camera (``mismatch``). A
    camera without controls (a recording, a webcam read through OpenCV) is left alone."""
    if not camera.control_info():
        return
    fitted, said = config_notes(camera, config, force=force, settings=settings)
    for text in said:
        notes(text)
    camera.apply(fitted)


def config_notes(
    camera: hal.Camera,
    config: Config,
    *,
    force: bool = False,
    settings: hal.CameraSettings | None = None,
) -> tuple[hal.CameraSettings, list[str]]:
    """What ``apply_config`` would write, and the lines it would say (see there)."""
    wanted = settings if settings is not None else config.camera
    fitted, left = fit_settings(camera.control_info(), wanted, config.calibrated_on, camera.info)
    said = [left_note(left)] if left else []
    why = None if force else mismatch(config.calibrated_on, camera)
    if why:
        said.append(
            f"these camera settings were {why}; calibrate them on this camera with "
            f'camctl calibrate --camera "{camera.info.uri}" (--force silences this)'
        )
    return fitted, said


def apply_config_settings(
    camera: hal.Camera,
    config: Config,
    *,
    force: bool = False,
    prog: str = "vision",
    settings: hal.CameraSettings | None = None,
) -> None:
    """``apply_config`` for a command: its notes one line each on stderr after ``prog``."""
    apply_config(
        camera,
        config,
        force=force,
        settings=settings,
        notes=lambda text: print(f"{prog}: {text}", file=sys.stderr),
    )


def add_force_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--force",
        action="store_true",
        help="use the config's camera settings on a camera they were not calibrated on, "
        "without saying so",
    )
