"""The maze behaviour (Micro-Rato rounds one and two), driven by where the robot believes it is.

Round one: find the beacon and walk into its area; round two: walk back to the start area. The
behaviour keeps three beliefs, all in the arena's frame (``hal.micro_rato``):

- **its pose** (``bioloid.localise.Localiser``), from the gait's odometry and the corner posts it
  sees (bearing from the image column and the head's pan, range from the band height). It is
  unknown at first: the first look-around finds the start's corner post (the one seen nearer
  than ``HOME_POST_NEAR_M``: the start area's centre is 0.78 m from it, every other post is
  2.5 m or more away), which gives the place and, with that post's bearing, the heading; or,
  when that post is behind the robot, the far posts whose bearings and ranges fit one start
  corner far better than the others;
- **the walls** (``bioloid.wall_map.WallMap``): the wall feet each frame shows, taken only from a
  pose known to ``MAP_SIGMA_M``; a bump (a hip servo's load: a wall holds the body, see
  ``bioloid.run``) marks the wall ahead, and the robot steps back;
- **the beacon's place**, from its sightings, nearer ones weighing more.

Each step it plans a path (``bioloid.plan``) on the wall map to its goal (the beacon; while the
beacon is unseen, the arena's centre, which the beacon always stands near; in round two the
start area's centre), steers at a point ``LOOKAHEAD_M`` along that path and walks when it
faces it. The head looks at the floor ahead every other step (for walls) and, in between, at a
landmark: the goal, or the post that has been looked at least lately (for the pose).

Phases: ``look`` (standing, the head panning over -90..90 degrees; turning round when the
start's post is not in sight), ``go`` (following the plan), ``back-off`` (after a bump), then
``at-beacon`` and ``home``. Every decision is a ``WalkCommand`` for the next step and head
angles; nothing here knows the maze's map or the robot's true pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from bioloid.detect import MazeDetections, Post, bearing_of
from bioloid.gait import MAX_TURN_DEG, WalkCommand
from bioloid.localise import Localiser, wrap
from bioloid.plan import NoPath, plan
from bioloid.wall_map import WallMap, arena_points
from hal.geometry import Intrinsics, ground_intersections
from hal.micro_rato import (
    BEACON_HEIGHT,
    BEACON_SPREAD,
    HALF_X,
    HALF_Y,
    POST_BANDS,
    WALL_THICKNESS,
    post_place,
    post_places,
    start_place,
)
from hal.robots import RobotState
from hal.robots.bioloid import CAMERA_HEIGHT, FOOTPRINT_RADIUS, camera_pose

LOOK_PANS_DEG = (-90.0, -45.0, 0.0, 45.0, 90.0)
LOOK_TILT = math.radians(-5.0)  # slightly up: a post's bands from 0.7 m on
SEARCH_TILT = math.radians(25.0)  # down: the beacon from 0.3 m on
MAX_PAN = math.radians(100.0)  # the head servo's limit
BEACON_CENTRE_M = BEACON_HEIGHT / 2
BEACON_TOP_BAND_M = BEACON_HEIGHT * 3 / 4  # the middle of its top (orange) band
POST_CENTRE_M = (POST_BANDS[0][0] + POST_BANDS[1][1]) / 2
HOME_POST_NEAR_M = 1.2
#: The pose believed when the start's post is first seen: the start area's centre, and the
#: heading that post's bearing gives from there. A robot put down 0.25 m off the centre is
#: up to 20 degrees off that heading; the post's range and the other posts' bearings pull it in.
START_SIGMA = (0.2, 0.2, math.radians(20.0))
#: A start corner found from far posts must fit them within this (chi-square per sighting)
#: and this many times better than the next corner.
FAR_FIT_MAX = 4.0
FAR_FIT_MARGIN = 5.0
#: The beacon seen this near the robot's centre: the feet are well inside its area (radius 0.40).
AT_BEACON_SIGHTED_M = 0.25
AT_BEACON_BELIEVED_M = 0.2  # the robot's believed centre from the beacon's believed place
BEACON_CLEAR_M = 0.3  # no wall stands this near the beacon (its area's radius is 0.40)
AT_HOME_M = 0.12  # the believed centre from the start area's centre (radius 0.35)
ARRIVE_SIGMA_M = 0.12  # an arrival by belief needs a pose known this well
MAP_SIGMA_M = 0.15  # walls are mapped only from a pose known this well
WALL_RANGE_M = 1.3  # wall feet farther than this are too uncertain to map
#: Clearances the planner tries, widest first: a passage narrower than the first is still
#: taken, nearer its walls. The body touches a wall nearer than 0.10 m.
CLEARANCES_M = (FOOTPRINT_RADIUS + 0.1, FOOTPRINT_RADIUS + 0.05, FOOTPRINT_RADIUS + 0.01)
#: Wall cells with less evidence than this (about three sightings) are forgotten when they
#: leave no way to the goal.
CONFIRMED_LOG_ODDS = 2.5
LOOKAHEAD_M = 0.25
WALK_BEARING = math.radians(20.0)  # walk at full stride when the aim is this near ahead
SLOW_BEARING = math.radians(60.0)  # at half stride up to this
BUMP_REACH_M = 0.12  # a bumped wall: its face is 0.10 m ahead of the robot's centre
BACK_OFF_STEPS = 2
#: Head tilt that shows the floor from 0.25 m ahead: the webcam sees 18 degrees either side of
#: its axis, so at the tilt a far target needs, a wall at the feet is below the image.
FLOOR_TILT = math.radians(38.0)
TURN_ROUND_STEPS = 9  # of 20 degrees


@dataclass(frozen=True)
class Belief:
    """What the robot believes of its pose: x, y (metres), heading (radians) in the arena's
    frame, and their 3x3 covariance (m^2, m rad, rad^2)."""

    x: float
    y: float
    heading: float
    covariance: np.ndarray

    @property
    def pose(self) -> tuple[float, float, float]:
        return self.x, self.y, self.heading

    @property
    def sigma_m(self) -> float:
        """The position's standard deviation along its worst direction, metres."""
        return math.sqrt(float(np.linalg.eigvalsh(self.covariance[:2, :2]).max()))


@dataclass
class MazeBehaviour:
    """Decides each step (see the module docstring). ``intrinsics``: the webcam's."""

    intrinsics: Intrinsics
    phase: str = "look"
    round: int = 1
    log: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.localiser: Localiser | None = None
        self.home_post: str | None = None
        self.walls = WallMap(HALF_X, HALF_Y, edge_inset_m=WALL_THICKNESS / 2)
        self.beacon_at: tuple[float, float] | None = None
        self._beacon_sum = np.zeros(3)  # weighted x, weighted y, weights
        self._command = WalkCommand()
        self._look_index = 0
        self._turn_steps = 0
        self._turned = 0.0  # radians turned before the pose was known
        self._survey: list[tuple[str, float, float | None]] = []  # name, bearing + turned, range
        self._views = 0
        self._last_looked: dict[str, int] = {}
        self._back_off = 0
        self._planning_failed = False
        self._beacon_near: float | None = None  # metres, this frame's sighting
        self.bumps_felt = 0

    # --- beliefs -----------------------------------------------------------------------

    @property
    def belief(self) -> Belief | None:
        """The pose believed now, None before the start's post has been seen."""
        if self.localiser is None:
            return None
        x, y, heading = self.localiser.pose
        return Belief(x, y, heading, self.localiser.covariance)

    def _bearing_of(self, post: Post, pan: float) -> float:
        return bearing_of(post, pan, self.intrinsics)

    def _walked(self, command: WalkCommand) -> None:
        """Odometry of the step just taken."""
        forward, turn = command.metres_per_step(), command.radians_per_step()
        if self.localiser is not None:
            self.localiser.predict(forward, turn)
        else:
            self._turned += turn

    def _perceive(self, found: MazeDetections, pan: float, tilt: float, bumped: bool) -> None:
        for post in found.posts:
            bearing = self._bearing_of(post, pan)
            if self.localiser is None:
                self._survey.append((post.name, bearing + self._turned, post.distance_m))
            else:
                self.localiser.observe(post.name, bearing, post.distance_m)
        belief = self.belief
        if belief is None:
            return
        self._beacon_near = None
        if found.beacon is not None and self.round == 1:
            seen = self._beacon_seen_at(found.beacon, pan, tilt)
            if seen is not None:
                self._beacon_near = float(np.hypot(*seen))
                self._place_beacon(belief, seen)
        if belief.sigma_m < MAP_SIGMA_M and found.walls.ground_m is not None:
            self._map_walls(belief, found.walls.ground_m)
        if bumped:
            self.bumps_felt += 1
            self.walls.add_bump(belief.pose, BUMP_REACH_M)
            self._back_off = BACK_OFF_STEPS
            self.log.append(
                f"bumped into a wall near ({belief.x:.2f}, {belief.y:.2f}): backing off"
            )

    def _map_walls(self, belief: Belief, feet: np.ndarray) -> None:
        """This frame's wall feet (robot frame) into the map, but for those at the beacon: its
        pink takes the white of a wall's face in some light, and no wall stands that near it."""
        keep = np.hypot(feet[:, 0], feet[:, 1]) < WALL_RANGE_M
        if self.beacon_at is not None:
            arena = arena_points(belief.pose, feet)
            keep &= np.hypot(*(arena - self.beacon_at).T) > BEACON_CLEAR_M
        self.walls.add_view(belief.pose, feet[keep])

    def _beacon_seen_at(self, beacon: Post, pan: float, tilt: float) -> np.ndarray | None:
        """The beacon's place relative to the robot (x ahead, y left, metres), from where the
        middle of its top band is in the image: the ray through it meets that band's height
        at the beacon (band heights misjudge near ranges by a third, the head's tilt does
        not). None when the top band may be cut by the image's edge."""
        half = beacon.band_px / 2  # index-image rows
        v = beacon.top[1]
        if v - half < 2 or v + half > self.intrinsics.height / 2 - 2:
            return None
        pose = camera_pose(RobotState(head_yaw=pan, head_pitch=tilt))
        pixel = np.array([[beacon.top[0] * 2 + 0.5, v * 2 + 0.5]])
        point, hit = ground_intersections(pose, pixel, self.intrinsics, BEACON_TOP_BAND_M)
        return point[0] if hit[0] else None

    def _place_beacon(self, belief: Belief, seen: np.ndarray) -> None:
        x, y = arena_points(belief.pose, seen)[0]
        if max(abs(x), abs(y)) > BEACON_SPREAD + 0.3:
            return  # not where the beacon can stand
        weight = 1.0 / max(float(np.hypot(*seen)), 0.3) ** 2
        self._beacon_sum += (weight * x, weight * y, weight)
        wx, wy, w = self._beacon_sum
        first = self.beacon_at is None
        self.beacon_at = (float(wx / w), float(wy / w))
        if first:
            self.log.append(f"beacon seen near ({x:.2f}, {y:.2f})")

    def _start_localising(self, swept: bool = False) -> bool:
        """From the look-around's sightings: which start area the robot is in, hence the pose.
        The start's own post seen near says it at once; after a whole sweep (``swept``), two
        or more far posts can say it too, when one corner fits their bearings and ranges far
        better than the others (a robot facing into the arena has its own post behind it,
        and turning round to see it costs a quarter of round one). False when neither does."""
        near = [s for s in self._survey if s[2] is not None and s[2] < HOME_POST_NEAR_M]
        if near:
            name, bearing_then, _ = min(near, key=lambda s: s[2] or math.inf)
            px, py = post_place(name)
            sx, sy = start_place(name)
            heading = wrap(math.atan2(py - sy, px - sx) - (bearing_then - self._turned))
            how = "seen near"
        else:
            corner = self._corner_from_far_posts() if swept else None
            if corner is None:
                return False
            name, heading = corner
            sx, sy = start_place(name)
            how = "from the far posts"
        self.home_post = name
        self.localiser = Localiser(post_places(), (sx, sy, heading), START_SIGMA)
        for other, then, distance in self._survey:
            self.localiser.observe(other, then - self._turned, distance)
        x, y, h = self.localiser.pose
        self.log.append(
            f"start area's corner post: {name} ({how}); at ({x:.2f}, {y:.2f}) facing "
            f"{math.degrees(h):.0f} degrees"
        )
        return True

    def _corner_from_far_posts(self) -> tuple[str, float] | None:
        """The start corner whose place fits the sweep's sightings of two or more posts best,
        and the heading they give from there; None unless it fits well and far better than
        any other corner."""
        sightings = [(n, b - self._turned, r) for n, b, r in self._survey if r is not None]
        if len({n for n, _, _ in sightings}) < 2:
            return None
        bearing_sigma, range_share = math.radians(4.0), 0.2
        fits = []
        for corner in post_places():
            sx, sy = start_place(corner)
            headings = []
            for name, bearing, _ in sightings:
                px, py = post_place(name)
                headings.append(math.atan2(py - sy, px - sx) - bearing)
            heading = math.atan2(
                sum(math.sin(h) for h in headings), sum(math.cos(h) for h in headings)
            )
            score = 0.0
            for (name, _, distance), h in zip(sightings, headings, strict=True):
                expected = math.dist((sx, sy), post_place(name))
                score += (wrap(h - heading) / bearing_sigma) ** 2
                score += ((distance - expected) / (range_share * expected)) ** 2
            fits.append((score, corner, heading))
        fits.sort()
        (best, corner, heading), (second, _, _) = fits[0], fits[1]
        if best > FAR_FIT_MAX * len(sightings) or second < FAR_FIT_MARGIN * max(best, 1.0):
            return None
        return corner, heading

    # --- deciding ------------------------------------------------------------------------

    def decide(
        self, found: MazeDetections, pan: float, tilt: float, bumped: bool = False
    ) -> tuple[WalkCommand, float, float]:
        """The next step's command and head pan and tilt (radians; tilt down positive), from
        this step's detections, the head's angles it was taken at and whether a wall held the
        body in the step just walked."""
        felt = bumped and self._command.forward > 0
        # A wall held the body: the step's turn happened, its walk did not.
        self._walked(WalkCommand(0.0, self._command.turn) if felt else self._command)
        self._perceive(found, pan, tilt, felt)
        command, pan, tilt = self._decide(found)
        self._command = command
        return command, pan, tilt

    def _decide(self, found: MazeDetections) -> tuple[WalkCommand, float, float]:
        if self.phase in ("at-beacon", "home"):
            return WalkCommand(), 0.0, 0.0
        if self._back_off > 0:
            self._back_off -= 1
            self.phase = "back-off"
            return WalkCommand(forward=-1.0), 0.0, FLOOR_TILT
        if self.phase == "back-off":
            self.phase = "go"
        if self._arrived(found):
            return self._arrive()
        if self.phase == "look":
            return self._look()
        return self._go()

    def _arrived(self, found: MazeDetections) -> bool:
        belief = self.belief
        if belief is None:
            return False
        if self.round == 1:
            sighted = self._beacon_near is not None and self._beacon_near < AT_BEACON_SIGHTED_M
            believed = (
                self.beacon_at is not None
                and belief.sigma_m < ARRIVE_SIGMA_M
                and math.dist((belief.x, belief.y), self.beacon_at) < AT_BEACON_BELIEVED_M
            )
            return sighted or believed
        home = start_place(self.home_post or "")
        near = math.dist((belief.x, belief.y), home) < AT_HOME_M
        return near and belief.sigma_m < ARRIVE_SIGMA_M

    def _look(self) -> tuple[WalkCommand, float, float]:
        """Stand and pan the head; then start going, or turn round and look again."""
        tilt = LOOK_TILT if self.localiser is None else SEARCH_TILT
        if self._turn_steps > 0:
            self._turn_steps -= 1
            return WalkCommand(turn=1.0), 0.0, tilt
        # The start's post fixes the pose: no need to pan on for the others, which the
        # walk's head views take in as they come.
        starting = self.localiser is None and self._look_index > 0
        if starting and self._start_localising():
            self.phase, self._look_index = "go", 0
            return self._go()
        if self._look_index < len(LOOK_PANS_DEG):
            pan = math.radians(LOOK_PANS_DEG[self._look_index])
            self._look_index += 1
            return WalkCommand(), pan, tilt
        self._look_index = 0
        if self.localiser is None and not self._start_localising(swept=True):
            self._turn_steps = TURN_ROUND_STEPS - 1
            self.log.append("turning round to look for the start's post")
            return WalkCommand(turn=1.0), 0.0, tilt
        if self.round == 1 and self.beacon_at is None and self._searched_centre():
            self._turn_steps = TURN_ROUND_STEPS - 1
            self.log.append("at the arena's centre, no beacon yet: turning round to look")
            return WalkCommand(turn=1.0), 0.0, tilt
        self.phase = "go"
        return self._go()

    def _searched_centre(self) -> bool:
        belief = self.belief
        return belief is not None and math.hypot(belief.x, belief.y) < 0.3

    def _goal(self) -> tuple[float, float]:
        if self.round == 2:
            return start_place(self.home_post or "")
        return self.beacon_at or (0.0, 0.0)

    def _go(self) -> tuple[WalkCommand, float, float]:
        belief = self.belief
        assert belief is not None  # going starts once the pose is known
        goal = self._goal()
        if self.round == 1 and self.beacon_at is None and self._searched_centre():
            self.phase, self._look_index = "look", 0  # at the centre and no beacon: look
            return self._look()
        aim = self._aim(belief, goal)
        error = wrap(math.atan2(aim[1] - belief.y, aim[0] - belief.x) - belief.heading)
        turn = max(-1.0, min(1.0, math.degrees(error) / (2 * MAX_TURN_DEG)))
        if abs(error) < WALK_BEARING:
            forward = 1.0
        elif abs(error) < SLOW_BEARING:
            forward = 0.5
        else:
            forward = 0.0
        pan, tilt = self._head(belief, goal)
        return WalkCommand(forward, turn), pan, tilt

    def _aim(self, belief: Belief, goal: tuple[float, float]) -> tuple[float, float]:
        """The point ``LOOKAHEAD_M`` along the planned path (the goal itself if no plan)."""
        here = (belief.x, belief.y)
        path = self._path(here, goal)
        if path is None:
            return goal
        left = LOOKAHEAD_M
        for point in path:
            length = math.dist(here, point)
            if length >= left:
                t = left / length
                return here[0] + t * (point[0] - here[0]), here[1] + t * (point[1] - here[1])
            left -= length
            here = point
        return goal

    def _path(
        self, here: tuple[float, float], goal: tuple[float, float]
    ) -> list[tuple[float, float]] | None:
        """A plan at the widest clearance that has one; None (and a note) if none has."""
        reason = ""
        for clearance in CLEARANCES_M:
            try:
                path = plan(self.walls, here, goal, clearance)
                self._planning_failed = False
                return path
            except NoPath as exc:
                reason = exc.reason
        # The arena always leaves a way through; wall feet seen once or twice from a pose
        # known to a decimetre can close a passage the true walls leave open. Forget those.
        forgotten = self.walls.forget(below=CONFIRMED_LOG_ODDS)
        if forgotten:
            self.log.append(f"no plan ({reason}): forgetting {forgotten} unconfirmed wall cells")
            try:
                return plan(self.walls, here, goal, CLEARANCES_M[-1])
            except NoPath as exc:
                reason = exc.reason
        if not self._planning_failed:
            self.log.append(f"no plan ({reason}): heading straight for the goal")
        self._planning_failed = True
        return None

    def _head(self, belief: Belief, goal: tuple[float, float]) -> tuple[float, float]:
        """Every other step the floor ahead; in between a landmark (see the module
        docstring)."""
        self._views += 1
        if self._views % 2 == 0:
            return 0.0, FLOOR_TILT
        if self._views % 4 == 1 and belief.sigma_m < MAP_SIGMA_M:
            height = BEACON_CENTRE_M if self.round == 1 else POST_CENTRE_M
            target = goal if self.round == 1 else post_place(self.home_post or "")
            return self._look_at(belief, target, height)
        name = self._post_to_look_at(belief)
        if name is None:
            return 0.0, LOOK_TILT
        self._last_looked[name] = self._views
        return self._look_at(belief, post_place(name), POST_CENTRE_M)

    def _post_to_look_at(self, belief: Belief) -> str | None:
        """The post in the head's reach looked at least lately (the nearest of equals)."""
        assert self.localiser is not None
        reachable = []
        for name in post_places():
            bearing, distance = self.localiser.expected(name)
            if abs(bearing) <= MAX_PAN + math.radians(15.0):
                reachable.append((self._last_looked.get(name, -1), distance, name))
        return min(reachable)[2] if reachable else None

    def _look_at(
        self, belief: Belief, target: tuple[float, float], height: float
    ) -> tuple[float, float]:
        dx, dy = target[0] - belief.x, target[1] - belief.y
        bearing = wrap(math.atan2(dy, dx) - belief.heading)
        pan = max(-MAX_PAN, min(MAX_PAN, bearing))
        tilt = math.atan2(CAMERA_HEIGHT - height, max(math.hypot(dx, dy), 0.2))
        return pan, tilt

    def _arrive(self) -> tuple[WalkCommand, float, float]:
        if self.round == 1:
            self.phase = "at-beacon"
            self.log.append("at the beacon")
        else:
            self.phase = "home"
            self.log.append("back in the start area")
        return WalkCommand(), 0.0, 0.0

    def start_round_two(self) -> None:
        """Round two: back to the start area (its corner learned at the start)."""
        self.round, self.phase, self._look_index = 2, "go", 0
        if self.localiser is None:
            self.phase = "look"
