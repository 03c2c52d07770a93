"""Accuracy of the pipeline on simulated scenarios, against their ground truth.

All pixel figures are in index-image pixels (320x240; ground truth, given in the frame's own
pixels, is halved for a 640x480 frame and taken as it is for a 320x240 one, which is
classified at every pixel). Per frame:

* the ball **should be seen** when at least half of it is in view (``visible_fraction >= 0.5``);
* a reported ball (detected or tracked) is **right** when its centre lies inside the true ball's
  disc (radius at least 2 px): the detection rate counts right balls over frames where the
  ball should be seen;
* a reported ball is a **false positive** when no part of the ball is in view, or when it lies
  outside the true disc;
* the goal is **seen** in frames where both posts of one goal are visible, when a goal of that
  colour with two posts is reported and its centre lies within 3 px of the true midpoint of the
  two posts' bases;
* a **false goal** is a frame where a reported goal has a post that stands on no true post of
  its colour: its base's column lies more than ``GOAL_TOLERANCE_PX`` plus the post's apparent
  radius from every post of that goal whose axis is in front of the camera. A post hidden at
  its base but seen above is a true post.

Distances: the size-based range is compared with the true camera-to-ball distance; the
ground-plane position (the pipeline gets the true camera pose) with the true ball position; a
goal's ground position (from both posts, or one post and its crossbar), and its bearing from
the camera, with the true centre of that goal's posts, for goals that are not false.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import hal
from hal.sim.scene import SplField, goal_posts
from vision.evaluation.figures import median, rate
from vision.index_image import subsampling
from vision.pipeline import Pipeline

GOAL_TOLERANCE_PX = 3.0


@dataclass
class Evaluation:
    scenario: str
    frames: int = 0
    ball_should_be_seen: int = 0
    ball_right: int = 0
    ball_false_positives: int = 0
    ball_detected_untracked: int = 0
    centre_errors: list[float] = field(default_factory=list)
    range_errors: list[float] = field(default_factory=list)
    ground_errors: list[float] = field(default_factory=list)
    goal_frames: int = 0
    goal_seen: int = 0
    goal_errors: list[float] = field(default_factory=list)
    goal_false_frames: int = 0
    goal_position_errors: list[float] = field(default_factory=list)
    goal_bearing_errors: list[float] = field(default_factory=list)
    pipeline_ms: list[float] = field(default_factory=list)
    #: Per frame where the ball should be seen: (ground distance m, found, centre error px).
    by_distance: list[tuple[float, bool, float | None]] = field(default_factory=list)

    def figures(self) -> dict[str, float | int | str | None]:
        return {
            "scenario": self.scenario,
            "frames": self.frames,
            "ball_should_be_seen_frames": self.ball_should_be_seen,
            "ball_detection_rate": rate(self.ball_right, self.ball_should_be_seen),
            "ball_false_positives_per_frame": rate(self.ball_false_positives, self.frames),
            "ball_centre_error_px_median": median(self.centre_errors),
            "ball_range_error_fraction_median": median(self.range_errors),
            "ball_ground_error_m_median": median(self.ground_errors),
            "goal_both_posts_frames": self.goal_frames,
            "goal_detection_rate": rate(self.goal_seen, self.goal_frames),
            "goal_midpoint_error_px_median": median(self.goal_errors),
            "goal_false_frames": self.goal_false_frames,
            "goal_false_rate": rate(self.goal_false_frames, self.frames),
            "goal_located_frames": len(self.goal_position_errors),
            "goal_position_error_m_median": median(self.goal_position_errors),
            "goal_bearing_error_deg_median": median(self.goal_bearing_errors),
            "pipeline_ms_median": median(self.pipeline_ms),
        }

    def report(self) -> str:
        f = self.figures()

        def pct(x):
            return "n/a" if x is None else f"{100 * x:.1f} %"

        def num(x, unit=""):
            return "n/a" if x is None else f"{x:.3g}{unit}"

        return "\n".join(
            [
                f"scenario {self.scenario}: {self.frames} frames",
                f"ball: should be seen in {self.ball_should_be_seen} frames, right in "
                f"{self.ball_right} ({pct(f['ball_detection_rate'])}); false positives "
                f"{self.ball_false_positives} "
                f"({num(f['ball_false_positives_per_frame'])} per frame)",
                f"  centre error median {num(f['ball_centre_error_px_median'], ' px')}; range from "
                f"size median error {pct(f['ball_range_error_fraction_median'])}; ground position "
                f"median error {num(f['ball_ground_error_m_median'], ' m')}",
                f"goal: both posts visible in {self.goal_frames} frames, seen in {self.goal_seen} "
                f"({pct(f['goal_detection_rate'])}); midpoint error median "
                f"{num(f['goal_midpoint_error_px_median'], ' px')}; false goal in "
                f"{self.goal_false_frames} frames ({pct(f['goal_false_rate'])}); located in "
                f"{f['goal_located_frames']} frames, position median error "
                f"{num(f['goal_position_error_m_median'], ' m')}, bearing "
                f"{num(f['goal_bearing_error_deg_median'], ' deg')}",
                f"pipeline: {num(f['pipeline_ms_median'], ' ms')} median per frame",
            ]
        )


def score_frame(ev: Evaluation, frame, detections, index_width: int = 320) -> None:
    """Add one frame's detections to the evaluation (``index_width``: the profile's, which
    sets the index image's resolution for the frame's width: ``subsampling``)."""
    truth = frame.truth
    scale = 1.0 / subsampling(frame.width, index_width)  # index pixels per frame pixel
    ev.frames += 1
    ev.pipeline_ms.append(sum(detections.timings_ms.values()))
    ball = detections.ball
    centre = (
        None
        if truth.ball_center_px is None
        else (truth.ball_center_px[0] * scale, truth.ball_center_px[1] * scale)
    )
    radius = None if truth.ball_radius_px is None else max(truth.ball_radius_px * scale, 2.0)
    should = truth.ball_visible_fraction >= 0.5 and centre is not None
    ev.ball_should_be_seen += should
    found, error = False, None
    if ball is not None:
        right = (
            centre is not None and truth.ball_visible and math.dist(ball.centre, centre) <= radius
        )
        if right and should:
            ev.ball_right += 1
            found, error = True, math.dist(ball.centre, centre)
        if not right and (not truth.ball_visible or centre is not None):
            ev.ball_false_positives += 1
        if right and not ball.tracked:
            ev.ball_detected_untracked += 1
            ev.centre_errors.append(math.dist(ball.centre, centre))
            true_range = math.dist(truth.camera_pose.position, truth.ball_position_m)
            if ball.distance_m is not None:
                ev.range_errors.append(abs(ball.distance_m - true_range) / true_range)
            if ball.position_m is not None:
                ev.ground_errors.append(math.dist(ball.position_m, truth.ball_position_m[:2]))
    if should and truth.ball_distance_m is not None:
        ev.by_distance.append((truth.ball_distance_m, found, error))
    by_goal: dict[str, list] = {}
    for post in truth.posts:
        if post.visible:
            by_goal.setdefault(post.goal, []).append(post.base_px)
    for colour, bases in by_goal.items():
        if len(bases) != 2:
            continue
        ev.goal_frames += 1
        mid = (
            (bases[0][0] + bases[1][0]) * scale / 2,
            (bases[0][1] + bases[1][1]) * scale / 2,
        )
        name = colour.replace("-", "_")
        goal = next((g for g in detections.goals if g.colour == name and len(g.posts) == 2), None)
        if goal is not None:
            error = math.dist(goal.centre, mid)
            ev.goal_errors.append(error)
            ev.goal_seen += error <= GOAL_TOLERANCE_PX
    false = False
    for goal in detections.goals:
        if not all(_on_true_post(p.base[0], goal.colour, truth.posts, scale) for p in goal.posts):
            false = True
        elif goal.position_m is not None:
            _score_goal_position(ev, goal, truth.camera_pose)
    ev.goal_false_frames += false


def _goal_centres() -> dict[str, tuple[float, float]]:
    """Each goal's centre on the simulated field, by its colour class's name."""
    posts: dict[str, list[tuple[float, float]]] = {}
    for colour, _, x, y in goal_posts(SplField()):
        posts.setdefault(colour.replace("-", "_"), []).append((x, y))
    return {c: (sum(p[0] for p in ps) / 2, sum(p[1] for p in ps) / 2) for c, ps in posts.items()}


GOAL_CENTRES = _goal_centres()


def _score_goal_position(ev: Evaluation, goal, pose) -> None:
    cx, cy = GOAL_CENTRES[goal.colour]
    ev.goal_position_errors.append(math.dist(goal.position_m, (cx, cy)))
    yaw = pose.angles[0]
    bearing = math.atan2(cy - pose.position[1], cx - pose.position[0]) - yaw
    error = (goal.bearing_rad - bearing + math.pi) % (2 * math.pi) - math.pi
    ev.goal_bearing_errors.append(abs(math.degrees(error)))


def _on_true_post(x: float, colour: str, posts, scale: float) -> bool:
    """Whether index-image column ``x`` lies on a true post of goal ``colour`` (``scale``:
    index pixels per frame pixel)."""
    for post in posts:
        if post.goal.replace("-", "_") != colour or post.base_px is None:
            continue
        if abs(x - post.base_px[0] * scale) <= GOAL_TOLERANCE_PX + post.radius_px * scale:
            return True
    return False


def evaluate(pipeline: Pipeline, uri: str, frames: int, progress=None) -> Evaluation:
    """Run ``pipeline`` on ``frames`` frames of a simulated camera and score them."""
    ev = None
    with hal.open_camera(uri) as camera:
        camera.apply(pipeline.config.camera)
        for _ in range(frames):
            frame = camera.capture()
            if frame.truth is None:
                raise hal.HalError(f"{uri} gives no ground truth: evaluation needs sim://")
            ev = ev or Evaluation(frame.truth.scenario)
            detections = pipeline.process(frame.yuyv, frame.truth.camera_pose)
            score_frame(ev, frame, detections, pipeline.profile.index_width)
            if progress is not None:
                progress.update()
    return ev
