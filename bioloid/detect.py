"""Micro-Rato detection (thesis section 5.2.2): corner posts, the beacon, and the walls.

The pipeline's stages, each stating what it requires and provides:

=================  =====================  ===========================  ==========================
stage              requires               provides                     does
=================  =====================  ===========================  ==========================
``index_image``    yuyv                   index                        the shared colour table
                                                                       (thesis Algorithm 1)
``pairs``          index                  pairs                        vertical scans for colour
                                                                       A directly above colour B,
                                                                       for every pair of the
                                                                       profile
``clusters``       pairs                  clusters                     scan lines of one pair,
                                                                       side by side, into
                                                                       clusters
``posts``          clusters               posts, beacon                the area rule, the centre
                                                                       as the midpoint of the two
                                                                       colour blobs, the corner
                                                                       from the colour order
``walls``          index                  walls                        the lowest white-to-green
                                                                       transition per column
=================  =====================  ===========================  ==========================

Coordinates are index-image pixels (320x240 for a 640x480 frame). Thresholds come from the
``micro-rato`` profile (``bioloid/data/micro-rato-profile.toml``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from hal.geometry import CameraPose, Intrinsics, ground_intersections
from hal.micro_rato import BEACON
from vision.clusters import chain_lines
from vision.config import Config, load_config
from vision.errors import ConfigError
from vision.index_image import index_image
from vision.lut import cached_lut
from vision.pipeline import colour_mask
from vision.profile import parse_rules
from vision.scanlines import VERTICAL, scan_pairs
from vision.stages import Stage, check_data_flow, run_stages

#: Which corner each post marks (its name is its colour order, top first).
CORNERS = {
    "pink-blue": "north-east",
    "blue-pink": "north-west",
    "pink-yellow": "south-west",
    "yellow-pink": "south-east",
}


@dataclass(frozen=True, slots=True)
class PairRules:
    """The colour-pair scans and how their lines become posts."""

    pairs: tuple[str, ...] = (*CORNERS, BEACON)
    min_a: int = 2
    min_b: int = 2
    max_gap: int = 2
    column_gap: int = 4
    cluster_distance: float = 50.0
    min_lines: int = 2
    min_area: int = 500
    max_area: int = 2000
    max_band_ratio: float = 0.0  # 0: off; else the two colours' heights differ by at most this
    band_height_m: float = 0.2
    beacon_band_height_m: float = 0.14


@dataclass(frozen=True, slots=True)
class WallRules:
    min_white: int = 2
    min_green: int = 3
    max_gap: int = 2


@dataclass(frozen=True, slots=True)
class MicroRatoProfile:
    name: str = "micro-rato"
    scan_step: int = 2
    posts: PairRules = field(default_factory=PairRules)
    walls: WallRules = field(default_factory=WallRules)


def load_micro_rato_profile(path: str | Path | None = None) -> MicroRatoProfile:
    """The packaged ``micro-rato`` profile, or a profile file."""
    if path is None:
        source = "profile micro-rato"
        text = resources.files("bioloid").joinpath("data/micro-rato-profile.toml").read_text()
    else:
        source, text = str(path), Path(path).read_text()
    profile = parse_rules(MicroRatoProfile, text, source, {"posts": PairRules, "walls": WallRules})
    for pair in profile.posts.pairs:
        if pair.count("-") != 1:
            raise ConfigError(f"{source}: posts.pairs: {pair!r} is not COLOUR-COLOUR")
    return profile


def default_micro_rato_config() -> Config:
    """The packaged colour configuration for the simulated maze (``micro-rato.toml``)."""
    with resources.as_file(resources.files("bioloid").joinpath("data/micro-rato.toml")) as p:
        return load_config(p)


@dataclass(frozen=True, slots=True)
class Post:
    """A two-coloured post (or the beacon) in index-image pixels.

    ``centre`` is the midpoint of its two colour blobs' centres; ``distance_m`` comes from the
    height of the blobs (each band has a known height), when the camera's focal length is
    known.
    """

    name: str
    corner: str | None
    centre: tuple[float, float]
    top: tuple[float, float]
    bottom: tuple[float, float]
    area: int
    lines: int
    band_px: float
    distance_m: float | None = None

    @property
    def is_beacon(self) -> bool:
        return self.name == BEACON


@dataclass(frozen=True, slots=True)
class WallPoints:
    """Where walls meet the carpet: ``points`` is ``(n, 2)`` of ``(u, v)``, one per column,
    the lowest white-above-green transition; ``ground_m`` the same points on the floor in the
    robot's frame (x ahead, y left), when the camera pose is known."""

    points: np.ndarray
    ground_m: np.ndarray | None = None

    def nearest_ahead(self, half_width_m: float = 0.12, min_points: int = 3) -> float | None:
        """Distance to the wall ahead, within ``half_width_m`` of the walking line: the
        ``min_points``-th nearest point there (a wall spans several scan columns; a stray
        white pixel does not)."""
        if self.ground_m is None or len(self.ground_m) == 0:
            return None
        g = self.ground_m
        ahead = np.sort(g[(np.abs(g[:, 1]) <= half_width_m) & (g[:, 0] > 0), 0])
        return float(ahead[min_points - 1]) if len(ahead) >= min_points else None


@dataclass(frozen=True)
class MazeDetections:
    posts: tuple[Post, ...]
    beacon: Post | None
    walls: WallPoints
    timings_ms: dict[str, float]

    def post(self, name: str) -> Post | None:
        return next((p for p in self.posts if p.name == name), None)


class MicroRatoPipeline:
    """Posts, beacon and walls in one frame (see the module docstring).

    Parameters
    ----------
    config : Config
        Colour classes: the profile's pair colours, white and green.
    profile : MicroRatoProfile, optional
        Thresholds (default: the packaged ``micro-rato``).
    intrinsics : Intrinsics, optional
        The full-resolution camera model, for distances.
    """

    def __init__(
        self,
        config: Config,
        profile: MicroRatoProfile | None = None,
        *,
        intrinsics: Intrinsics | None = None,
    ) -> None:
        self.config = config
        self.profile = profile or load_micro_rato_profile()
        self.intrinsics = intrinsics
        self.lut = cached_lut(config)
        self._pairs: list[tuple[str, int, int]] = []
        for name in self.profile.posts.pairs:
            upper, lower = name.split("-")
            self._pairs.append((name, self._mask(upper), self._mask(lower)))
        self._white, self._green = self._mask("white"), self._mask("green")
        # Any colour of a pair: a post's two bands have none of them directly around them.
        self._paint = 0
        for _, a, b in self._pairs:
            self._paint |= a | b
        self.stages = (
            Stage("index_image", ("yuyv",), ("index", "height"), self._index_image),
            Stage("pairs", ("index",), ("pairs",), self._scan_pairs),
            Stage("clusters", ("pairs",), ("clusters",), self._clusters),
            Stage("posts", ("clusters", "height"), ("posts", "beacon"), self._posts),
            Stage("walls", ("index", "pose"), ("walls",), self._walls),
        )
        check_data_flow(self.stages, given=("yuyv", "pose"))

    def _mask(self, name: str) -> int:
        return colour_mask(self.config, name, f"profile {self.profile.name!r}")

    def process(self, yuyv: np.ndarray, pose: CameraPose | None = None) -> MazeDetections:
        """Run every stage on one frame (``pose``: the camera's in the robot's frame, for the
        walls' distances)."""
        data: dict[str, Any] = {"yuyv": yuyv, "pose": pose}
        timings = run_stages(self.stages, data)
        return MazeDetections(tuple(data["posts"]), data["beacon"], data["walls"], timings)

    # --- stages ---------------------------------------------------------------------------

    def _index_image(self, d: Mapping[str, Any]) -> dict[str, Any]:
        index = index_image(d["yuyv"], self.lut)
        return {"index": index, "height": index.shape[0]}

    def _scan_pairs(self, d: Mapping[str, Any]) -> dict[str, Any]:
        r, step = self.profile.posts, self.profile.scan_step
        found = {}
        for name, a, b in self._pairs:
            found[name] = scan_pairs(
                d["index"],
                VERTICAL,
                a,
                b,
                min_a=r.min_a,
                min_b=r.min_b,
                max_gap=r.max_gap,
                step=step,
            )
            found[name] = self._isolated(d["index"], found[name])
        return {"pairs": found}

    def _isolated(self, index: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """Keep the lines whose lower colour has no pair colour just below it: a post's bands
        sit on its white base, the beacon's on the carpet. (A poster's orange above a post's
        pink band above its blue one is a post, not the beacon.) Above the upper colour
        anything may be, a poster of any colour included."""
        if len(rows) == 0:
            return rows
        h = index.shape[0]
        gap = self.profile.posts.max_gap + 1
        keep = np.ones(len(rows), dtype=bool)
        for k in range(1, gap + 1):
            below = np.minimum(rows[:, 4] + k, h - 1)
            keep &= ((index[below, rows[:, 0]] & self._paint) == 0) | (rows[:, 4] + k >= h)
        return rows[keep]

    def _clusters(self, d: Mapping[str, Any]) -> dict[str, Any]:
        """Lines of one pair in neighbouring columns whose A/B boundary lies within
        ``cluster_distance`` of the cluster's: one cluster per post."""
        r = self.profile.posts
        clusters = {
            name: chain_lines(
                rows,
                position=rows[:, 0],
                value=(rows[:, 2] + rows[:, 3]) / 2,
                max_gap=r.column_gap,
                max_offset=r.cluster_distance,
                min_lines=r.min_lines,
            )
            for name, rows in d["pairs"].items()
        }
        return {"clusters": clusters}

    def _posts(self, d: Mapping[str, Any]) -> dict[str, Any]:
        r, step = self.profile.posts, self.profile.scan_step
        posts, beacon = [], None
        for name, groups in d["clusters"].items():
            best = None
            for g in groups:
                len_a = g[:, 2] - g[:, 1] + 1
                len_b = g[:, 4] - g[:, 3] + 1
                area = int((len_a.sum() + len_b.sum()) * step)
                if not r.min_area <= area <= r.max_area:
                    continue
                if r.max_band_ratio and not self._bands_match(g, len_a, len_b, d["height"]):
                    continue
                top = (
                    float(np.average(g[:, 0], weights=len_a)),
                    float(np.average((g[:, 1] + g[:, 2]) / 2, weights=len_a)),
                )
                bottom = (
                    float(np.average(g[:, 0], weights=len_b)),
                    float(np.average((g[:, 3] + g[:, 4]) / 2, weights=len_b)),
                )
                # The longer band: one cut off by the image's edge reads short.
                band_px = float(max(np.median(len_a), np.median(len_b)))
                if best is None or area > best.area:
                    band_m = r.beacon_band_height_m if name == BEACON else r.band_height_m
                    distance = None
                    if self.intrinsics is not None and band_px > 0:
                        distance = self.intrinsics.focal_px / 2 * band_m / band_px
                    best = Post(
                        name,
                        CORNERS.get(name),
                        ((top[0] + bottom[0]) / 2, (top[1] + bottom[1]) / 2),
                        top,
                        bottom,
                        area,
                        len(g),
                        band_px,
                        distance,
                    )
            if best is None:
                continue
            if name == BEACON:
                beacon = best
            else:
                posts.append(best)
        return {"posts": posts, "beacon": beacon}

    def _bands_match(
        self, g: np.ndarray, len_a: np.ndarray, len_b: np.ndarray, height: int
    ) -> bool:
        """A post's (and the beacon's) two colours are equally high; a colour cut off by the
        image's top or bottom edge is not held to it."""
        if g[:, 1].min() <= 0 or g[:, 4].max() >= height - 1:
            return True
        ratio = float(np.median(len_a)) / max(float(np.median(len_b)), 1.0)
        return 1.0 / self.profile.posts.max_band_ratio <= ratio <= self.profile.posts.max_band_ratio

    def _walls(self, d: Mapping[str, Any]) -> dict[str, Any]:
        w = self.profile.walls
        rows = scan_pairs(
            d["index"],
            VERTICAL,
            self._white,
            self._green,
            min_a=w.min_white,
            min_b=w.min_green,
            max_gap=w.max_gap,
            step=self.profile.scan_step,
        )
        if len(rows) == 0:
            return {
                "walls": WallPoints(
                    np.empty((0, 2)), None if d["pose"] is None else np.empty((0, 2))
                )
            }
        lowest: dict[int, int] = {}
        for column, _, end_white, _, _ in rows:
            lowest[column] = max(lowest.get(column, -1), int(end_white))
        points = np.array(sorted(lowest.items()), dtype=float)
        ground = None
        if d["pose"] is not None and self.intrinsics is not None:
            ground = ground_points(points, d["pose"], self.intrinsics)
        return {"walls": WallPoints(points, ground)}


def bearing_of(post: Post, pan: float, intrinsics: Intrinsics) -> float:
    """A post's (or the beacon's) bearing from the body, radians, left positive: the head's
    pan and where the post's centre is in the image (index-image pixels, half the frame's
    width)."""
    u_full = post.centre[0] * 2 + 0.5
    return pan + math.atan2(intrinsics.cx - u_full, intrinsics.focal_px)


def ground_points(points: np.ndarray, pose: CameraPose, intrinsics: Intrinsics) -> np.ndarray:
    """Index-image pixels ``(u, v)`` onto the floor: ``(n, 2)`` offsets from the camera's foot
    point in the frame ``pose`` is given in (give the pose in the robot's frame, x ahead and y
    left, and the points are robot-relative). Rows above the horizon are dropped."""
    full = points[:, :2] * 2 + 0.5  # index-image pixel centres at full resolution
    ground, hit = ground_intersections(pose, full, intrinsics)
    selected: np.ndarray = ground[hit]
    return selected
