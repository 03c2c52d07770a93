"""Detection profiles: the thresholds of a pipeline, from a data file (``vision/data/profiles``).

A profile is TOML with one table per detector; unknown keys and wrong types are refused with
the file, the field and the accepted keys, like the configuration file.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TypeVar

from common.datafile import from_table, parse_toml
from vision.errors import ConfigError
from vision.lut import LUT_BITS

T = TypeVar("T")


@dataclass(frozen=True, slots=True)
class BallRules:
    """Thresholds of ``vision.ball`` (index-image pixels; shares are 0..1)."""

    colour: str = "orange"
    background: tuple[str, ...] = ("green", "white")
    reject: tuple[str, ...] = ("red",)
    seed_step: int = 2
    reach: int = 2
    min_area: int = 5
    max_aspect: float = 3.0
    max_overhang: float = 0.2
    touched_max_visible: float = 1.25
    side_notch_min_rise: float = 16.0
    min_visible: float = 0.45
    min_fill: float = 0.8
    min_roundness: float = 0.7
    min_background: float = 0.3
    bare_min_radius: float = 4.0
    bare_min_shape: float = 0.95
    bare_min_radii_below_edge: float = 1.0
    max_reject: float = 0.2
    max_own_colour: float = 0.3
    boundary_margin: float = 4.0
    max_radii_below_edge: float = 36.0
    core_hue_span: float = 38.0
    min_core: float = 0.25
    size_tolerance: float = 1.25
    min_size_share: float = 0.5
    pose_pitch_error_deg: float = 1.0
    rival_share: float = 0.5


@dataclass(frozen=True, slots=True)
class GoalRules:
    """Thresholds of ``vision.goals`` (index-image pixels; shares are 0..1)."""

    colours: tuple[str, ...] = ("yellow", "sky_blue")
    base_colours: tuple[str, ...] = ("green", "white")
    max_gap: int = 2
    min_run: int = 4
    edge_margin: int = 4
    min_rise: float = 2.0
    min_cut_height: int = 20
    min_width: int = 3
    min_height: int = 20
    min_elongation: float = 2.0
    base_rows: int = 4
    min_carpet: float = 0.5
    min_sink: float = 1.0
    base_blur: float = 2.0
    crossbar_blur: float = 2.0
    crossbar_min_elongation: float = 6.0
    fragments_min_elongation: float = 6.0
    fragments_max_side_colour: float = 0.1
    hidden_foot_margin: float = 4.0
    behind_min_elongation: float = 3.5
    behind_cut_min_elongation: float = 6.0
    behind_reach: float = 1.5
    behind_min_sink: float = 4.0
    behind_edge_reach: float = 1.0
    faded_reach: float = 2.0
    faded_min_colour: float = 0.25
    faded_max_speckle: int = 1
    max_surround: float = 0.06
    behind_max_mesh: float = 0.08
    max_lone_surround: float = 0.15
    lone_min_elongation: float = 3.5
    min_colour: float = 0.45
    max_side_colour: float = 0.5
    width_tolerance: float = 1.6
    spacing_tolerance: float = 0.3
    min_width_ratio: float = 0.4
    max_width_ratio: float = 2.0
    min_crossbar: float = 0.6


@dataclass(frozen=True, slots=True)
class LineRules:
    colour: str = "white"
    background: tuple[str, ...] = ("green",)
    before: int = 10
    after: int = 10
    window: int = 20
    colour_min: int = 1
    colour_max: int = 24


@dataclass(frozen=True, slots=True)
class TrackingRules:
    coast_frames: int = 15
    gate: float = 9.21
    position_noise: float = 1.0
    acceleration_noise: float = 3000.0


@dataclass(frozen=True, slots=True)
class Profile:
    name: str = "nao-soccer"
    field_colour: str = "green"
    scan_step: int = 2
    lut_bits: int = 8
    index_width: int = 320
    ball: BallRules = field(default_factory=BallRules)
    goal: GoalRules = field(default_factory=GoalRules)
    lines: LineRules = field(default_factory=LineRules)
    tracking: TrackingRules = field(default_factory=TrackingRules)


_SECTIONS = {"ball": BallRules, "goal": GoalRules, "lines": LineRules, "tracking": TrackingRules}


def parse_rules(cls: type[T], text: str, source: str, sections: Mapping[str, type]) -> T:
    """A profile of detection thresholds (any pipeline's): TOML text into ``cls``, whose
    ``sections`` are tables of their own, every number >= 0; errors are ``ConfigError``."""
    data = parse_toml(text, source, ConfigError)
    rules: T = from_table(
        cls, data, "top level", source, non_negative=True, sections=sections, error=ConfigError
    )
    return rules


def parse_profile(text: str, source: str = "<string>") -> Profile:
    profile = parse_rules(Profile, text, source, _SECTIONS)
    if profile.lut_bits not in LUT_BITS:
        raise ConfigError(f"{source}: lut_bits must be 5, 6, 7 or 8, not {profile.lut_bits}")
    if profile.lines.colour_min < 1:
        raise ConfigError(
            f"{source}: lines.colour_min must be at least 1 pixel, not {profile.lines.colour_min}"
        )
    if profile.index_width < 2 or profile.index_width % 2:
        raise ConfigError(
            f"{source}: index_width must be an even number of pixels, not {profile.index_width}"
        )
    return profile


def builtin_profiles() -> tuple[str, ...]:
    folder = resources.files("vision").joinpath("data/profiles")
    return tuple(sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml")))


def load_profile(name_or_path: str | Path) -> Profile:
    """A packaged profile by name (``nao-soccer``) or a profile file by path."""
    text = str(name_or_path)
    if text in builtin_profiles():
        resource = resources.files("vision").joinpath(f"data/profiles/{text}.toml")
        return parse_profile(resource.read_text(), f"profile {text}")
    path = Path(name_or_path)
    if not path.exists():
        raise ConfigError(
            f"unknown profile {text!r}; packaged profiles: "
            f"{', '.join(builtin_profiles())}, or give a path to a .toml file"
        )
    return parse_profile(path.read_text(), str(path))
