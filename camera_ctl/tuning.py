"""Tuning of the camera control loops: data, not code (``camera_ctl/data/*.toml``).

``camctl tune`` writes these files from a camera model (``camctl identify``,
``camera_ctl.plant``); the packaged ``sim-nao.toml`` was made that way for the simulated NAO
camera. A tuning file carries the model it was designed for in its ``[plant]`` table, so the
loops that run it know the camera's delays, tone curve and control responses.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from camera_ctl.errors import ModelFileError
from camera_ctl.plant import (
    Plant,
    identity_from_table,
    identity_table,
    plant_from_table,
    plant_table,
)
from common.atomic import atomic_write
from common.datafile import from_table, parse_toml, toml_document

FORMAT_NAME = "humanoid-vision-tuning"


@dataclass(frozen=True, slots=True)
class ExposureTuning:
    target: float = 2.5
    band: float = 0.2
    # Before identification: integral action only, K ki = 0.25 at the nominal plant gain, which
    # is stable for one or two frames of control delay and plant gains up to 4x nominal.
    kp: float = 0.0
    ki: float = 0.25
    max_step: float = 1.386  # ln 4: at most four times (or a quarter) per frame
    min_sensitivity: float = 0.08
    priority: str = "gain"  # the thesis's order: gain first, exposure when gain saturates
    # Flicker: exposures of whole periods of the light where the camera model's flicker is at
    # least this deep (1: never), the gain making up the rest (``camera_ctl.exposure``)...
    flicker_min_depth: float = 0.02
    # ...or always, at twice these mains hertz (50 or 60; 0: the model's flicker), for a hall
    # known to flicker that the camera was not identified in. Both need the model's
    # ``exposure_unit_s``.
    mains_hz: float = 0.0
    # Hunting: each swing of the MSV across its target (from more than half the band on one
    # side to as far on the other) after the first scales the PI's gains by this, down to
    # ``hunt_floor`` of the design: a camera slower than the model's delay limit-cycles
    # otherwise (``camera_ctl.exposure``). 1: never.
    hunt_damping: float = 0.6
    hunt_floor: float = 0.25


@dataclass(frozen=True, slots=True)
class WhiteBalanceTuning:
    target: float = 127.0
    band: float = 2.0
    kp: float = 0.0
    ki: float = 0.25
    max_step: float = 1.386  # ln 4, as for the exposure: from a gain of 1 to 90 in 4 frames
    start_within: float = 1.5  # act once the soft MSV is this close to its target
    min_white_y: float = 40.0
    max_white_y: float = 245.0  # a clipped white carries no colour
    max_white_std: float = 25.0  # more spread than this: not one white object


@dataclass(frozen=True, slots=True)
class DaemonTuning:
    """Hysteresis of the continuous calibration (``camera_ctl.continuous``): once converged it
    starts searching again only when the soft MSV is farther than ``msv_leave`` from its target,
    the linear light level (``camera_ctl.stats.linear_level``: black level and tone curve undone)
    has moved by more than ``level_leave`` in ln from where it converged (a fifth: halving the
    light is 0.69 on any camera, where a black level can compress the MSV's answer to less than
    ``msv_leave``), or U or V is farther than ``uv_leave`` from theirs, for ``leave_frames``
    frames running, and
    it stops once both are within the narrow bands (``exposure.band``, ``white_balance.band``)
    for ``enter_frames`` frames running."""

    msv_leave: float = 0.35
    level_leave: float = 0.2
    uv_leave: float = 4.0
    leave_frames: int = 2
    enter_frames: int = 3


@dataclass(frozen=True, slots=True)
class Tuning:
    camera: str = "sim"
    plant: Plant = field(default_factory=Plant)
    #: The camera ``plant`` was identified on: ``(backend, card, kernel driver)`` as
    #: ``hal.CameraInfo`` names them (``[identified_on]``; None in files written before it).
    identified_on: tuple[str, str, str] | None = None
    exposure: ExposureTuning = field(default_factory=ExposureTuning)
    white_balance: WhiteBalanceTuning = field(default_factory=WhiteBalanceTuning)
    daemon: DaemonTuning = field(default_factory=DaemonTuning)


_SECTIONS = {
    "plant": Plant,  # read by camera_ctl.plant.plant_from_table
    "exposure": ExposureTuning,
    "white_balance": WhiteBalanceTuning,
    "daemon": DaemonTuning,
}


def parse_tuning(text: str, source: str = "<string>") -> Tuning:
    data = parse_toml(text, source, ModelFileError)
    if data.pop("format", None) != FORMAT_NAME:
        raise ModelFileError(f'{source}: not a tuning file (expected format = "{FORMAT_NAME}")')
    data.pop("version", None)
    camera = data.pop("camera", "sim")
    identified_on = identity_from_table(data.pop("identified_on", None), source)
    unknown = [k for k in data if k not in _SECTIONS]
    if unknown:
        raise ModelFileError(
            f"{source}: unknown section {unknown[0]!r}; sections: {', '.join(_SECTIONS)}"
        )
    _translate_legacy(data)
    parts = {
        k: from_table(cls, data.get(k, {}), k, source, error=ModelFileError)
        for k, cls in _SECTIONS.items()
        if k != "plant"
    }
    parts["plant"] = plant_from_table(data.get("plant", {}), "plant", source)
    tuning = Tuning(camera=camera, identified_on=identified_on, **parts)
    if tuning.exposure.priority not in ("gain", "exposure"):
        raise ModelFileError(
            f"{source}: exposure.priority: {tuning.exposure.priority!r}; use "
            '"gain" (the thesis\'s order) or "exposure"'
        )
    if not (0 < tuning.exposure.hunt_damping <= 1 and 0 < tuning.exposure.hunt_floor <= 1):
        raise ModelFileError(f"{source}: exposure.hunt_damping and hunt_floor are within 0..1")
    if tuning.exposure.mains_hz not in (0, 50, 60):
        raise ModelFileError(
            f"{source}: exposure.mains_hz: {tuning.exposure.mains_hz}; use 50, 60 or 0"
        )
    return tuning


def _translate_legacy(data: dict[str, Any]) -> None:
    """Tuning files written before the camera model (issue 12) still load: their one delay is
    every control's, their gain law ``(gain + offset) / offset`` becomes the gain response, and
    the chroma slopes (reported, never used) are dropped."""
    plant, exposure = data.get("plant"), data.get("exposure")
    if isinstance(plant, dict):
        plant = dict(plant)
        delay = plant.pop("delay_frames", None)
        if delay is not None:
            for key in ("exposure_delay", "gain_delay", "balance_delay"):
                plant.setdefault(key, delay)
        plant.pop("v_per_log_red", None)
        plant.pop("u_per_log_blue", None)
        data["plant"] = plant
    if isinstance(exposure, dict) and "gain_offset" in exposure:
        exposure = dict(exposure)
        offset = exposure.pop("gain_offset")
        data["exposure"] = exposure
        if isinstance(offset, int | float) and offset > 0:
            plant = dict(data.get("plant") or {})
            codes = Plant().gain_codes
            plant.setdefault("gain_codes", list(codes))
            plant.setdefault("gain_factors", [(c + offset) / offset for c in codes])
            data["plant"] = plant


def to_toml(tuning: Tuning, comment: str = "") -> str:
    """The tuning as a tuning file's text (``comment``: lines to put at its head)."""
    tables = [] if tuning.identified_on is None else [identity_table(tuning.identified_on)]
    return toml_document(
        {"format": FORMAT_NAME, "version": 1, "camera": tuning.camera},
        tables
        + [
            (name, plant_table(tuning.plant) if name == "plant" else dataclasses.asdict(part), "")
            for name in _SECTIONS
            if (part := getattr(tuning, name)) is not None
        ],
        comments=["Camera control tuning (written by camctl tune).", *comment.splitlines()],
    )


def save_tuning(tuning: Tuning, path: str | Path, comment: str = "") -> None:
    atomic_write(path, to_toml(tuning, comment).encode())


def load_tuning(path: str | Path | None = None) -> Tuning:
    """A tuning file, or the packaged one for the simulated NAO camera."""
    if path is None:
        text = resources.files("camera_ctl").joinpath("data/sim-nao.toml").read_text()
        return parse_tuning(text, "packaged sim-nao.toml")
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ModelFileError(f"{path}: cannot read ({exc.strerror})") from None
    return parse_tuning(text, str(path))
