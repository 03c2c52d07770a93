"""The cases real NAO frames defeated the thesis's ball rule with, held to the issue's targets.

Each scenario is seen through its own sensor (``nao-v3``: a real NAO V3 module's colours and
noise) with the packaged config and profile, as ``vision eval`` runs it.
"""

from __future__ import annotations

import numpy as np

import hal
from hal.sim.scenarios import make_scenario
from hal.sim.scene import Material
from vision.config import default_config
from vision.evaluation.evaluate import Evaluation, evaluate, score_frame
from vision.pipeline import Pipeline


def _evaluate(scenario: str, sensor: str = ""):
    pipeline = Pipeline(default_config())
    uri = f"sim://spl?scenario={scenario}&seed=1" + (f"&sensor={sensor}" if sensor else "")
    return evaluate(pipeline, uri, make_scenario(scenario, 1).length)


def test_far_balls_are_found_out_to_5_m():
    ev = _evaluate("far-ball")
    near = [found for distance, found, _ in ev.by_distance if distance <= 5.05]
    assert len(near) > 100
    assert sum(near) / len(near) >= 0.9
    assert ev.ball_false_positives <= 0.01 * ev.frames


def test_a_qvga_camera_classified_at_every_pixel_finds_the_ball_out_to_4_5_m():
    # A NAO V3 run at 320x240, as the real frames of RoboCup 2009 are: its scaler averages
    # each 2x2 block and its chroma spans two frame pixels, so the ball's colour blends into
    # the carpet sooner than in a 640x480 frame's every other pixel. Its first 60 frames are
    # the ball at 2.5-4.5 m; beyond 5.5 m (radius 2 px) the scaler leaves a handful of its
    # pixels in the ball's class, as it does on real 320x240 frames, and it is lost (README).
    pipeline = Pipeline(default_config())
    uri = "sim://spl?scenario=far-ball&seed=1&sensor=nao-v3&width=320&height=240"
    ev = evaluate(pipeline, uri, 60)
    assert ev.ball_right == ev.ball_should_be_seen == 60, ev.figures()
    # in the frame's own pixels: classified at its resolution, scored without halving it
    assert ev.figures()["ball_centre_error_px_median"] < 0.5
    assert ev.ball_false_positives == 0


def test_a_ball_in_front_of_on_and_behind_the_goal_line_is_found():
    ev = _evaluate("ball-in-goal")
    assert ev.ball_right / ev.ball_should_be_seen >= 0.9
    assert ev.ball_false_positives <= 0.01 * ev.frames


def test_a_ball_at_the_robots_feet_is_always_found():
    ev = _evaluate("ball-at-feet")
    assert ev.ball_right == ev.ball_should_be_seen == ev.frames
    assert ev.ball_false_positives == 0


def test_a_red_hoop_and_red_feet_are_not_balls():
    # Through nao-v3, whose noise makes red shade into orange: the harder of the two sensors.
    # The clean sensor's run (42 s of CI for the same frames) is in the README's simulator
    # table, which benchmarks and closing notes re-run. The walk must show both, or the test
    # would pass on a scenario that lost them (the hoop comes into view by frame 138 of 180).
    pipeline = Pipeline(default_config())
    ev, seen, frames = Evaluation("no-ball"), set(), make_scenario("no-ball", 1).length
    with hal.open_camera("sim://spl?scenario=no-ball&seed=1&sensor=nao-v3") as camera:
        camera.apply(pipeline.config.camera)
        for _ in range(frames):
            frame = camera.capture()
            seen |= set(np.unique(frame.truth.material[::4, ::4]).tolist())
            score_frame(ev, frame, pipeline.process(frame.yuyv, frame.truth.camera_pose))
    assert {Material.RED_HOOP, Material.ROBOT_RED} <= seen
    assert ev.frames == frames
    assert ev.ball_false_positives <= 0.01 * ev.frames
