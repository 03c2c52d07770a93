"""Scoring the Micro-Rato detection against the simulated maze's ground truth.

For every frame of ``sim://maze?view=tour`` (a random pose in the arena each frame):

- a post counts as *visible* when at least half of its two colour bands are in view and
  unoccluded (``MazeTruth``); it is *found* when a post of that name (its colour order, so its
  corner) is detected within ``match_px`` of the truth's column and within the post's two
  bands vertically (a post cut by the image's edge is found by the part in view);
- a *false post* is a detected post whose name's true position (projected, even when its
  centre lies just outside the image) is not within ``match_px`` horizontally and the bands
  vertically, or is behind the camera;
- the beacon likewise.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import hal
from bioloid.detect import MicroRatoPipeline, default_micro_rato_config
from hal.robots.bioloid import WEBCAM


@dataclass
class DetectionScore:
    frames: int = 0
    post_visible: int = 0
    post_found: int = 0
    beacon_visible: int = 0
    beacon_found: int = 0
    false_post_frames: int = 0
    false_beacon_frames: int = 0
    farthest_found_m: float = 0.0
    misses: list = field(default_factory=list)
    false_posts: list = field(default_factory=list)

    def as_dict(self) -> dict[str, float]:
        return {
            "frames": self.frames,
            "posts_visible": self.post_visible,
            "post_found_percent": 100 * self.post_found / max(self.post_visible, 1),
            "beacon_visible": self.beacon_visible,
            "beacon_found_percent": 100 * self.beacon_found / max(self.beacon_visible, 1),
            "false_post_frames_percent": 100 * self.false_post_frames / max(self.frames, 1),
            "false_beacon_frames_percent": 100 * self.false_beacon_frames / max(self.frames, 1),
            "farthest_post_found_m": self.farthest_found_m,
        }


def _near(detected, truth, match_px: float) -> bool:
    if truth.centre_px is None:
        return False
    u, v = truth.centre_px[0] / 2, truth.centre_px[1] / 2  # index-image pixels
    # Index resolution: half the bands' height, and the post's half width (a post is a quarter
    # as wide as its two bands are high), which the centre of a post cut by the image's edge
    # may be off by.
    half_height = max(match_px, truth.height_px / 4)
    half_width = truth.height_px / 16
    return (
        abs(detected.centre[0] - u) <= match_px + half_width
        and abs(detected.centre[1] - v) <= half_height
    )


def score_detection(
    seeds, frames: int, *, match_px: float = 8.0, pipeline: MicroRatoPipeline | None = None
) -> DetectionScore:
    config = default_micro_rato_config()
    pipeline = pipeline or MicroRatoPipeline(config, intrinsics=WEBCAM)
    score = DetectionScore()
    for seed in seeds:
        with hal.open_camera(f"sim://maze?seed={seed}&view=tour") as camera:
            camera.apply(config.camera)
            camera.capture()
            for _ in range(frames):
                frame = camera.capture()
                truth = frame.truth
                found = pipeline.process(frame.yuyv, truth.camera_pose)
                score.frames += 1
                wrong = [p for p in found.posts if not _near(p, truth.post(p.name), match_px)]
                score.false_post_frames += bool(wrong)
                score.false_posts.extend((seed, frame.sequence, p.name, p.centre) for p in wrong)
                for t in truth.posts:
                    if t.visible_fraction < 0.5 or t.centre_px is None:
                        continue
                    score.post_visible += 1
                    detected = found.post(t.name)
                    if detected is not None and _near(detected, t, match_px):
                        score.post_found += 1
                        score.farthest_found_m = max(score.farthest_found_m, t.distance_m)
                    else:
                        score.misses.append((seed, frame.sequence, t.name, round(t.distance_m, 2)))
                b = truth.beacon
                if found.beacon is not None and not _near(found.beacon, b, match_px):
                    score.false_beacon_frames += 1
                if b.visible_fraction >= 0.5 and b.centre_px is not None:
                    score.beacon_visible += 1
                    score.beacon_found += found.beacon is not None and _near(
                        found.beacon, b, match_px
                    )
    return score
