"""Stage declarations are true: a stage sees only what it requires, each datum has one
provider, and a stage returns exactly what it provides.

For every stage of both pipelines (NAO soccer and Micro-Rato), and every datum it requires: the
same stage declared without that datum fails on the first frame, naming the stage and the
datum. So no declared read is decorative, and no undeclared read goes unnoticed.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest

import hal
from bioloid.detect import MicroRatoPipeline, default_micro_rato_config
from hal.robots import RobotState
from hal.robots.bioloid import WEBCAM
from hal.robots.bioloid import camera_pose as webcam_pose
from hal.robots.nao import head_camera_pose
from vision.config import default_config
from vision.errors import VisionError
from vision.pipeline import Pipeline
from vision.stages import Stage, StageInputs, check_data_flow, run_stages


@pytest.fixture(scope="module")
def soccer_frame():
    with hal.open_camera("sim://spl?scenario=static-ball&seed=1") as camera:
        camera.apply(default_config().camera)
        frame = camera.capture()
    robot = frame.truth.robot
    return frame.yuyv, head_camera_pose(robot.head_yaw, robot.head_pitch)


@pytest.fixture(scope="module")
def maze_frame():
    with hal.open_camera("sim://maze?seed=3&view=start") as camera:
        camera.apply(default_micro_rato_config().camera)
        frame = camera.capture()
    return frame.yuyv, webcam_pose(RobotState(head_pitch=frame.truth.robot.head_pitch))


def _undeclared_cases():
    soccer = Pipeline(default_config())
    maze = MicroRatoPipeline(default_micro_rato_config(), intrinsics=WEBCAM)
    for label, pipeline in (("soccer", soccer), ("maze", maze)):
        for stage in pipeline.stages:
            for datum in stage.requires:
                yield pytest.param(label, stage.name, datum, id=f"{label}-{stage.name}-{datum}")


@pytest.mark.parametrize(("which", "stage_name", "datum"), list(_undeclared_cases()))
def test_an_undeclared_read_fails_on_the_first_frame(
    which, stage_name, datum, soccer_frame, maze_frame
):
    if which == "soccer":
        pipeline, (yuyv, pose) = Pipeline(default_config()), soccer_frame
    else:
        pipeline = MicroRatoPipeline(default_micro_rato_config(), intrinsics=WEBCAM)
        yuyv, pose = maze_frame
    pipeline.process(yuyv, pose)  # as declared, the frame runs
    pipeline.stages = tuple(
        dataclasses.replace(s, requires=tuple(r for r in s.requires if r != datum))
        if s.name == stage_name
        else s
        for s in pipeline.stages
    )
    with pytest.raises(VisionError, match=f"stage '{stage_name}' read '{datum}'"):
        pipeline.process(yuyv, pose)


def test_the_ball_has_one_name_per_refinement(soccer_frame):
    pipeline = Pipeline(default_config())
    provided = [d for s in pipeline.stages for d in s.provides]
    assert len(provided) == len(set(provided))
    assert {"ball_detected", "ball_located", "ball_tracked"} <= set(provided)
    detections = pipeline.process(*soccer_frame)
    assert detections.ball is not None and detections.ball.position_m is not None
    untracked = Pipeline(default_config(), track=False).process(*soccer_frame)
    assert untracked.ball.centre == detections.ball.centre


def test_two_providers_of_one_datum_are_refused():
    stages = [
        Stage("a", ("yuyv",), ("ball",), lambda d: {"ball": 1}),
        Stage("b", ("ball",), ("ball",), lambda d: {"ball": 2}),
    ]
    with pytest.raises(VisionError, match="'a' and 'b' both provide 'ball'"):
        check_data_flow(stages, given=("yuyv",))


def test_a_stage_must_return_what_it_provides():
    stage = Stage("a", ("yuyv",), ("index",), lambda d: {"indexx": 1})
    with pytest.raises(VisionError, match="returned indexx but provides index"):
        run_stages([stage], {"yuyv": 0})


def test_stage_inputs_are_only_the_requirements():
    stage = Stage("a", ("yuyv", "pose"), (), lambda d: {})
    view = StageInputs(stage, {"yuyv": 1, "pose": 2, "index": 3})
    assert dict(view) == {"yuyv": 1, "pose": 2}
    with pytest.raises(VisionError, match="requires yuyv, pose"):
        view["index"]


def test_scan_specs_are_found_by_name(soccer_frame):
    pipeline = Pipeline(default_config())
    data = {"yuyv": soccer_frame[0], "pose": None}
    run_stages(pipeline.stages[:4], data)
    horizontal = data["horizontal"]
    assert horizontal.names == ("lines",)
    assert horizontal.of("lines").shape[1] == 4  # line, start, end, count
    with pytest.raises(KeyError, match="no scan spec 'net'"):
        horizontal.of("net")


def _declared():
    from vision.config import default_config
    from vision.pipeline import Pipeline

    stages = Pipeline(default_config(), track=True).stages
    return [(s.name, s.requires, s.provides) for s in stages]


def test_the_architecture_page_shows_the_stages_as_the_modules_declare_them():
    page = (Path(__file__).parents[2] / "docs" / "architecture.md").read_text()
    rows = re.findall(r"^  (\w+)\s+([\w, ]+?)\s*→ ([\w, ]+)$", page, re.M)
    shown = [(n, tuple(r.split(", ")), tuple(p.split(", "))) for n, r, p in rows]
    assert shown == _declared()


def test_the_pipeline_module_s_table_is_the_declared_one():
    import vision.pipeline

    text = vision.pipeline.__doc__
    assert text is not None
    header = re.search(r"^stage +requires +provides\n", text, re.M)
    assert header is not None
    body = text[header.end() :].split("\n")[1:]  # past the header's rule
    rows: list[list[str]] = []
    for line in body:
        if line.startswith("="):
            break
        name, requires, provides = line[:19].strip(), line[19:48].strip(), line[48:].strip()
        if name:
            rows.append([name, requires, provides])
        else:  # a cell continued on the next line
            rows[-1][1] = f"{rows[-1][1]} {requires}".strip()
            rows[-1][2] = f"{rows[-1][2]} {provides}".strip()
    shown = [
        (n, tuple(x.strip() for x in r.split(",") if x.strip()), tuple(p.split(", ")))
        for n, r, p in rows
    ]
    assert shown == _declared()
