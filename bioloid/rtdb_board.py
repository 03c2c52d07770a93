"""The maze run's detections and belief on the Bioloid's real-time database.

``MazeBoard.publish`` puts each step's posts (seen, bearing from the body, distance, image
centre), beacon, wall feet on the floor and believed pose into ``bioloid/data/rtdb.toml``'s
records, so other processes on the robot read them as the thesis's section 5.2 has it.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np

from bioloid.behaviour import Belief
from bioloid.detect import CORNERS, MazeDetections, bearing_of
from hal.geometry import Intrinsics
from rtdb import RtDB, load_schema

WALL_FEET = 64  # as many as the record holds
NAN = float("nan")


def schema_path() -> Path:
    return Path(str(resources.files("bioloid").joinpath("data/rtdb.toml")))


class MazeBoard:
    """This robot's maze records (see the module docstring)."""

    def __init__(self, intrinsics: Intrinsics, directory: str | Path | None = None) -> None:
        self.db = RtDB.open(load_schema(schema_path()), 1, directory=directory)
        self.intrinsics = intrinsics
        self._posts = np.zeros((), dtype=self.db.schema.record("posts").dtype)
        self._walls = np.zeros((), dtype=self.db.schema.record("walls").dtype)

    def publish(self, found: MazeDetections, pan: float, belief: Belief | None) -> None:
        posts = self._posts
        posts["seen"] = 0
        for i, name in enumerate(CORNERS):
            post = found.post(name)
            if post is not None:
                posts["seen"][i] = 1
                posts["bearing"][i] = bearing_of(post, pan, self.intrinsics)
                posts["distance"][i] = NAN if post.distance_m is None else post.distance_m
                posts["u"][i], posts["v"][i] = post.centre
        self.db.put("posts", posts)
        b = found.beacon
        if b is None:
            self.db.put("beacon", (False, NAN, NAN, NAN, NAN))
        else:
            distance = NAN if b.distance_m is None else b.distance_m
            bearing = bearing_of(b, pan, self.intrinsics)
            self.db.put("beacon", (True, bearing, distance, *b.centre))
        feet = found.walls.ground_m
        n = 0 if feet is None else min(len(feet), WALL_FEET)
        if feet is not None and n:
            self._walls["x"][:n], self._walls["y"][:n] = feet[:n, 0], feet[:n, 1]
        self._walls["n"] = n
        self.db.put("walls", self._walls)
        if belief is None:
            self.db.put("pose", (False, NAN, NAN, NAN, NAN))
        else:
            self.db.put("pose", (True, belief.x, belief.y, belief.heading, belief.sigma_m))

    def close(self) -> None:
        self.db.close()
