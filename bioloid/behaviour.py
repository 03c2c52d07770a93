"""The maze behaviour (Micro-Rato rounds one and two): find the beacon, walk to it keeping off
the walls, then walk back to the start area.

What it knows is what it sees: the detections of ``bioloid.detect`` in each frame and its own
head angles. It learns one thing on the way: the corner post nearest the start (seen in the
first look-around), which it walks back to in round two, stopping where the start area is
(the start area is about 0.8 m from its corner post). Every decision is a ``WalkCommand`` for
the next step and head angles; nothing here knows the maze's map or the robot's true pose.

Phases: ``look`` (stand and pan the head over -90..90 degrees; turn half round if the target
is not in sight), ``go`` (walk at the target, steering to its bearing, head tilted to keep it
in view), ``avoid`` (a wall ahead: turn to the freer side and walk on along it, longer each
time it happens in a row), then ``at-beacon`` and ``home``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from bioloid.detect import MazeDetections, Post
from bioloid.gait import MAX_TURN_DEG, WalkCommand
from hal.geometry import Intrinsics
from hal.robots.bioloid import CAMERA_HEIGHT

LOOK_PANS_DEG = (-90.0, -45.0, 0.0, 45.0, 90.0)
BEACON_CENTRE_M = 0.14  # height of the middle of the beacon
POST_CENTRE_M = 0.45
AT_BEACON_M = 0.33  # from the camera to the beacon: the feet are in its area (radius 0.40)
CLOSE_M = 0.55  # a target lost from view nearer than this went below the image: arrived
HOME_POST_M = 0.85  # the start area's centre is 0.78 m from its corner post
HOME_POST_NEAR_M = 1.2  # the start's own post is the one seen nearer than this at the start
WALL_AHEAD_M = 0.35
#: Head tilt that shows the floor from 0.25 m ahead: the webcam sees 18 degrees either side of
#: its axis, so at the tilt a far target needs, a wall at the feet is below the image.
FLOOR_TILT = math.radians(38.0)
LOST_AFTER_STEPS = 3


@dataclass
class MazeBehaviour:
    """Decides each step (see the module docstring). ``intrinsics``: the webcam's."""

    intrinsics: Intrinsics
    phase: str = "look"
    round: int = 1
    log: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._look_index = 0
        self._looks_without_target = 0
        self._seen_in_sweep = False
        self._floor_view = False
        self._turn_steps = 0
        self._avoid_steps = 0
        self._avoid_turn = 0.0
        self._avoid_walk = 0
        self._avoids_in_row = 0
        self._lost = 0
        self._bearing: float | None = None
        self._distance: float | None = None
        self.home_post: str | None = None
        self._home_candidates: dict[str, float] = {}

    # --- perception -----------------------------------------------------------------------

    def _target(self, found: MazeDetections) -> Post | None:
        if self.round == 1:
            return found.beacon
        return found.post(self.home_post) if self.home_post else None

    def _bearing_of(self, post: Post, pan: float) -> float:
        u_full = post.centre[0] * 2 + 0.5
        return pan + math.atan2(self.intrinsics.cx - u_full, self.intrinsics.focal_px)

    # --- deciding -------------------------------------------------------------------------

    def decide(
        self, found: MazeDetections, pan: float, tilt: float
    ) -> tuple[WalkCommand, float, float]:
        """The next step's command and head pan and tilt (radians; tilt down positive)."""
        if self.round == 1 and self.phase == "look":
            for post in found.posts:  # learn the start's corner post
                if post.distance_m is not None:
                    best = self._home_candidates.get(post.name, math.inf)
                    self._home_candidates[post.name] = min(best, post.distance_m)
        target = self._target(found)
        if target is not None:
            self._bearing = self._bearing_of(target, pan)
            self._distance = target.distance_m
            self._lost = 0
        else:
            self._lost += 1
        if self.phase in ("at-beacon", "home"):
            return WalkCommand(), 0.0, 0.0
        near = AT_BEACON_M if self.round == 1 else HOME_POST_M
        if self.phase == "go" and target is not None and (self._distance or 1.0) < near:
            return self._arrive()
        # Lost from view while close: it went below the image (before a wall check takes the
        # target's own foot, or what lies behind it, for a wall).
        close = self._distance is not None and self._distance < CLOSE_M
        if self.phase == "go" and target is None and self._lost >= LOST_AFTER_STEPS and close:
            return self._arrive()
        wall = found.walls.nearest_ahead() if tilt >= FLOOR_TILT - math.radians(3) else None
        walking = self.phase == "go" or (self.phase == "avoid" and not self._avoid_turning())
        if walking and wall is not None and wall < WALL_AHEAD_M:
            self._start_avoid(found)
        if self.phase == "avoid":
            return self._avoid()
        if self.phase == "go":
            return self._go(target)
        return self._look(target)

    def _look(self, target: Post | None) -> tuple[WalkCommand, float, float]:
        if self._turn_steps > 0:  # turning round to look elsewhere
            self._turn_steps -= 1
            return WalkCommand(turn=1.0), 0.0, math.radians(-5.0)
        if target is not None and self._look_index > 0:
            self._seen_in_sweep = True
        if self._look_index < len(LOOK_PANS_DEG):
            pan = math.radians(LOOK_PANS_DEG[self._look_index])
            self._look_index += 1
            return WalkCommand(), pan, math.radians(-5.0)
        self._look_index = 0
        # At the start, the start's own corner post may be behind: look there too first.
        surveying = (
            self.round == 1
            and self._looks_without_target < 1
            and min(self._home_candidates.values(), default=math.inf) > HOME_POST_NEAR_M
        )
        if not surveying:
            self._choose_home_post()
        if self._seen_in_sweep and not surveying:
            self._seen_in_sweep = False
            self.phase, self._lost = "go", 0
            return self._go(None)
        self._seen_in_sweep = False
        self._looks_without_target += 1
        self._turn_steps = 8  # 9 steps of 20 degrees, this one included
        self.log.append(f"turning round to look ({self._looks_without_target})")
        return WalkCommand(turn=1.0), 0.0, math.radians(-5.0)

    def _choose_home_post(self) -> None:
        if self.round == 1 and self.home_post is None and self._home_candidates:
            self.home_post = min(self._home_candidates, key=self._home_candidates.get)
            self.log.append(f"start area's corner post: {self.home_post}")

    def _go(self, target: Post | None) -> tuple[WalkCommand, float, float]:
        if target is None and self._lost >= LOST_AFTER_STEPS:
            if self._distance is not None and self._distance < CLOSE_M:
                return self._arrive()
            self.phase, self._look_index = "look", 0
            return self._look(None)
        bearing = self._bearing or 0.0
        distance = self._distance or 1.0
        if target is not None and distance < (AT_BEACON_M if self.round == 1 else HOME_POST_M):
            return self._arrive()
        height = BEACON_CENTRE_M if self.round == 1 else POST_CENTRE_M
        tilt = math.atan2(CAMERA_HEIGHT - height, max(distance, 0.2))
        # Every other step the head looks at the floor ahead, for walls.
        self._floor_view = not self._floor_view
        if self._floor_view:
            tilt = max(tilt, FLOOR_TILT)
        turn = max(-1.0, min(1.0, math.degrees(bearing) / (2 * MAX_TURN_DEG)))
        forward = 1.0 if abs(bearing) < math.radians(20) else 0.0
        # The body turns by the command: the target's bearing moves the other way.
        self._bearing = bearing - math.radians(2 * MAX_TURN_DEG * turn)
        if forward:
            self._avoids_in_row = max(0, self._avoids_in_row - 1)
        return WalkCommand(forward, turn), 0.0, tilt

    def _arrive(self) -> tuple[WalkCommand, float, float]:
        if self.round == 1:
            self.phase = "at-beacon"
            self.log.append("at the beacon")
        else:
            self.phase = "home"
            self.log.append("back in the start area")
        return WalkCommand(), 0.0, 0.0

    def start_round_two(self) -> None:
        """Round two: back to the start area (the corner post learned in round one)."""
        self.round, self.phase, self._look_index = 2, "look", 0
        self._bearing = self._distance = None
        self._avoids_in_row = 0

    def _start_avoid(self, found: MazeDetections) -> None:
        g = found.walls.ground_m  # a wall was seen ahead: its points are on the floor
        near = g[(g[:, 0] > 0) & (g[:, 0] < 0.6)]
        more_left = (near[:, 1] > 0).sum() > (near[:, 1] < 0).sum()
        self._avoid_turn = -1.0 if more_left else 1.0
        if self._avoids_in_row % 2 == 1:
            self._avoid_turn = -self._avoid_turn  # stuck in a corner: try the other way
        self._avoids_in_row += 1
        self._avoid_walk = 3 * min(self._avoids_in_row, 4)  # longer each time in a row
        self._avoid_steps = 3 + self._avoid_walk
        self.phase = "avoid"
        self.log.append(
            f"wall ahead: avoiding to the {'left' if self._avoid_turn > 0 else 'right'}"
        )

    def _avoid_turning(self) -> bool:
        return self._avoid_steps > self._avoid_walk  # the first 3 steps

    def _avoid(self) -> tuple[WalkCommand, float, float]:
        turning = self._avoid_turning()
        self._avoid_steps -= 1
        if self._avoid_steps <= 0:
            self.phase, self._look_index = "look", 0
        return (
            WalkCommand(0.0, self._avoid_turn) if turning else WalkCommand(1.0, 0.0),
            0.0,
            FLOOR_TILT,
        )
