"""Detection profiles: the thresholds of a pipeline, from a data file (``vision/data/profiles``).

A profile is TOML with one table per detector; unknown keys and wrong types are refused with
the file, the field and the accepted keys, like the configuration file.
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from vision.errors import ConfigError


@dataclass(frozen=True, slots=True)
class BallRules:
    colour: str = "orange"
    background: tuple[str, ...] = ("green", "white")
    before: int = 5
    after: int = 5
    window: int = 20
    colour_min: int = 2
    min_area: int = 45
    cluster_distance: float = 15.0
    max_aspect: float = 3.0
    boundary_margin: float = 4.0


@dataclass(frozen=True, slots=True)
class GoalRules:
    colours: tuple[str, ...] = ("yellow", "sky_blue")
    background: tuple[str, ...] = ("green",)
    before: int = 10
    after: int = 10
    window: int = 20
    colour_min: int = 3
    min_area: int = 12
    cluster_distance: float = 15.0
    boundary_margin: float = 8.0
    min_post_separation: float = 8.0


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
    ball: BallRules = field(default_factory=BallRules)
    goal: GoalRules = field(default_factory=GoalRules)
    lines: LineRules = field(default_factory=LineRules)
    tracking: TrackingRules = field(default_factory=TrackingRules)


_SECTIONS = {"ball": BallRules, "goal": GoalRules, "lines": LineRules, "tracking": TrackingRules}


def _coerce(value: Any, template: Any, where: str, source: str) -> Any:
    if isinstance(template, tuple):
        if not (isinstance(value, list) and all(isinstance(v, str) for v in value)):
            raise ConfigError(f"{source}: {where}: expected a list of class names, got {value!r}")
        return tuple(value)
    if isinstance(template, bool) or isinstance(value, bool):
        raise ConfigError(f"{source}: {where}: expected a number, got {value!r}")
    if isinstance(template, int) and not isinstance(value, int):
        raise ConfigError(f"{source}: {where}: expected a whole number, got {value!r}")
    if isinstance(template, float) and not isinstance(value, int | float):
        raise ConfigError(f"{source}: {where}: expected a number, got {value!r}")
    if isinstance(template, str) and not isinstance(value, str):
        raise ConfigError(f"{source}: {where}: expected text, got {value!r}")
    if isinstance(template, int | float) and value < 0:
        raise ConfigError(f"{source}: {where}: {value} is negative; thresholds are >= 0")
    return type(template)(value)


def _build(cls, data: dict[str, Any], where: str, source: str):
    defaults = cls()
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = [k for k in data if k not in names]
    if unknown:
        raise ConfigError(
            f"{source}: {where}: unknown key {unknown[0]!r}; the keys allowed "
            f"here are {', '.join(names)}"
        )
    values = {}
    for key, value in data.items():
        if key in _SECTIONS and where == "top level":
            if not isinstance(value, dict):
                raise ConfigError(f"{source}: {key}: expected a table [{key}]")
            values[key] = _build(_SECTIONS[key], value, key, source)
        else:
            label = key if where == "top level" else f"{where}.{key}"
            values[key] = _coerce(value, getattr(defaults, key), label, source)
    return cls(**values)


def parse_profile(text: str, source: str = "<string>") -> Profile:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: not valid TOML ({exc})") from None
    return _build(Profile, data, "top level", source)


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
