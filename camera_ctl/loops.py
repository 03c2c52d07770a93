"""Which calibration loops run on a camera, and the settings they start from: one choice for
the one-shot calibration (``camctl calibrate``), the daemon (``camctl daemon``) and what the
frame server's viewer shows of it.

A camera needs exposure and gain for any loop. White balance:

* ``gains``: red and blue balance (the NAO's, the simulator's): ``WhiteBalanceControl``;
* ``temperature``: a colour temperature alone (most webcams, the Bioloid's, a NAO V4):
  ``TemperatureWhiteBalance``;
* ``none``: neither, or no white reference to balance on: the camera keeps its own white
  balance (its auto mode switched on where it has one), as the thesis ran the Bioloid's
  webcam, and only the exposure loop runs.

The settings a loop starts from are the config's (or a start's) as this camera can take them
(``vision.camera_fit.fit_settings``), with every auto mode the loops replace switched off.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import hal
from camera_ctl.errors import CameraControlError
from camera_ctl.white_balance import TemperatureWhiteBalance, WhiteBalanceControl
from vision.camera_fit import fit_settings
from vision.config import CameraRecord

#: The auto modes the loops take over.
MANUAL = {"auto_exposure": False, "auto_gain": False, "auto_white_balance": False}
WHITE_LOOPS = ("gains", "temperature", "none")


@dataclass(frozen=True, slots=True)
class LoopChoice:
    """The loops for one camera: exposure always, and ``white`` (one of ``WHITE_LOOPS``)."""

    white: str

    @property
    def balances(self) -> bool:
        return self.white != "none"

    def white_loop(self) -> WhiteBalanceControl | TemperatureWhiteBalance | None:
        """A new white-balance algorithm of the kind chosen (None: the camera's own)."""
        if self.white == "gains":
            return WhiteBalanceControl()
        if self.white == "temperature":
            return TemperatureWhiteBalance()
        return None

    def describe(self) -> str:
        white = {
            "gains": "white balance by red/blue gains",
            "temperature": "white balance by colour temperature",
            "none": "the camera's own white balance",
        }[self.white]
        return f"exposure and gain; {white}"

    def manual(self, infos: dict[str, Any]) -> dict[str, bool]:
        """The auto modes to write: those the loops take over off; the white balance's on
        when no loop balances it and the camera has the mode."""
        modes = {k: v for k, v in MANUAL.items() if k in infos}
        if not self.balances and "auto_white_balance" in infos:
            modes["auto_white_balance"] = True
        return modes

    def start_settings(
        self,
        infos: dict[str, Any],
        wanted: hal.CameraSettings,
        record: CameraRecord | None = None,
        camera_info: hal.CameraInfo | None = None,
    ) -> hal.CameraSettings:
        """``wanted`` as this camera takes it (``fit_settings``), auto modes as ``manual``:
        ``fit_settings`` switches on the auto white balance of a camera that lacks the config's
        red/blue balance, which a colour-temperature loop must have off."""
        modes = self.manual(infos)
        fitted, _ = fit_settings(infos, wanted.replace(**modes), record, camera_info)
        return fitted.replace(**modes)


def choose_loops(infos: dict[str, Any], *, white_reference: bool = True) -> LoopChoice:
    """The loops for a camera with controls ``infos`` (``control_info()``); ``white_reference``
    false when there is nothing to balance on (the daemon's ``--white none``).

    Raises
    ------
    CameraControlError
        The camera has no exposure or no gain control: it must stay in its own auto mode.
    """
    missing = [n for n in ("exposure", "gain") if n not in infos]
    if missing:
        raise CameraControlError(
            f"the camera has no {' or '.join(missing)} control: leave it in auto mode"
        )
    if not white_reference:
        return LoopChoice("none")
    if "red_balance" in infos and "blue_balance" in infos:
        return LoopChoice("gains")
    if "white_balance_temperature" in infos:
        return LoopChoice("temperature")
    return LoopChoice("none")
