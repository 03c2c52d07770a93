"""The vision process on the robot's real-time database (thesis section 3.4).

``TeamBoard`` publishes each frame's detections to this robot's area of the SPL team's RtDB
(``rtdb/data/team.toml``): the ball with its ground position, the goals, and up to 32 line
points on the ground, all in metres ahead of and to the left of the robot. When this robot's
ball is lost, ``team_ball`` gives the freshest ball a team-mate sees, with its age: the
thesis's example of a robot completing what it sees with what the others do. The team-mates'
positions are theirs (robot-relative): without field localisation this robot cannot place them
on its own frame, so it reports who saw the ball, how long ago and where from their feet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hal.geometry import CameraPose, Intrinsics, ground_intersections
from rtdb import RtDB, load_schema, team_schema_path
from vision.pipeline import Detections

#: A team-mate's ball older than this is not worth reporting (the ball moves).
TEAM_BALL_MAX_AGE_MS = 2000.0
LINE_POINTS = 32  # as many as the record holds
INDEX_SUBSAMPLE = 2  # vision.index_image makes the index image at half the frame's width and height
NAN = float("nan")


@dataclass(frozen=True)
class TeamBall:
    """A team-mate's ball: who saw it, how long ago (ms), where from their feet (m)."""

    agent: int
    age_ms: float
    position_m: tuple[float, float]


class TeamBoard:
    """This robot's vision records on its RtDB (see the module docstring)."""

    def __init__(self, agent: int, directory: str | Path | None = None) -> None:
        self.db = RtDB.open(load_schema(team_schema_path()), agent, directory=directory)
        self.agent = agent
        self._lines = np.zeros((), dtype=self.db.schema.record("line_points").dtype)

    def publish(self, found: Detections, pose: CameraPose | None, intrinsics: Intrinsics) -> None:
        """One frame's ball, goals and line points (positions need the camera's ``pose``)."""
        ball = found.ball
        position = None if ball is None else ball.position_m
        x, y = position if position is not None else (NAN, NAN)
        self.db.put("ball", (ball is not None, x, y, NAN, NAN))
        goals = [g.position_m for g in found.goals if g.position_m is not None][:2]
        flat = [c for p in goals for c in p] + [NAN] * (4 - 2 * len(goals))
        self.db.put("goals", (len(goals), *flat))
        self._lines["n"] = 0
        if pose is not None and len(found.line_points):
            # Index-image pixels to the full image the intrinsics describe, as the pipeline
            # places the ball.
            points = np.asarray(found.line_points.points, dtype=float) * INDEX_SUBSAMPLE
            ground, hit = ground_intersections(pose, points, intrinsics)
            ground = ground[hit][:LINE_POINTS]
            self._lines["x"][: len(ground)] = ground[:, 0]
            self._lines["y"][: len(ground)] = ground[:, 1]
            self._lines["n"] = len(ground)
        self.db.put("line_points", self._lines)

    def team_ball(self) -> TeamBall | None:
        """The freshest ball a team-mate sees, if one is younger than
        ``TEAM_BALL_MAX_AGE_MS``."""
        best = None
        for agent in range(1, self.db.schema.agents + 1):
            if agent == self.agent:
                continue
            got = self.db.get(agent, "ball")
            if got is None or not got.value[0] or got.age_ms > TEAM_BALL_MAX_AGE_MS:
                continue
            x, y = got.value[1], got.value[2]
            if math.isnan(x) or math.isnan(y):
                continue
            if best is None or got.age_ms < best.age_ms:
                best = TeamBall(agent, got.age_ms, (float(x), float(y)))
        return best

    def close(self) -> None:
        self.db.close()
