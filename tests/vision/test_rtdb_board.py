"""The vision process on the real-time database: it publishes what it sees and, while its
own ball is lost, reports a team-mate's with its age."""

from __future__ import annotations

import json
import math

import pytest

from rtdb import RtDB, load_schema, team_schema_path
from vision.cli import main as vision
from vision.rtdb_board import TeamBoard


@pytest.fixture
def robot(tmp_path, monkeypatch):
    """This robot's database directory, for the command and for the test alike."""
    monkeypatch.setenv("HUMANOID_RTDB_DIR", str(tmp_path))
    return tmp_path


def test_vision_run_publishes_the_ball_its_goals_and_line_points(robot, capsys):
    with RtDB.open(load_schema(team_schema_path()), 2) as mate:  # keeps the block to read
        assert (
            vision(
                [
                    "run",
                    "--camera",
                    "sim://spl?scenario=static-ball&seed=1",
                    "--frames",
                    "3",
                    "--rtdb",
                    "1",
                    "--json",
                ]
            )
            == 0
        )
        frames = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
        ball = mate.get(1, "ball")
        assert ball is not None and ball.age_ms < 10_000
        seen, x, y, _, _ = ball.value
        expected = frames[-1]["ball"]["position_m"]
        assert seen and (x, y) == pytest.approx(expected, abs=1e-3)
        assert (
            vision(
                [
                    "run",
                    "--camera",
                    "sim://spl?scenario=centre-circle&seed=1",
                    "--frames",
                    "1",
                    "--rtdb",
                    "1",
                ]
            )
            == 0
        )
        lines = mate.get(1, "line_points").value
        assert lines["n"] == 32  # of the 200-odd the frame has, as many as the record holds
        ahead = lines["x"][: lines["n"]]
        assert all(math.isfinite(v) and 0 < v < 10 for v in ahead)  # on the floor ahead


def test_a_lost_ball_is_completed_by_a_team_mates_with_its_age(robot, capsys):
    mate = TeamBoard(3)  # agent 3 sees the ball 1.2 m ahead of it
    try:
        mate.db.put("ball", (True, 1.2, -0.1, math.nan, math.nan))
        assert (
            vision(
                [
                    "run",
                    "--camera",
                    "sim://spl?scenario=no-ball&seed=1",
                    "--frames",
                    "2",
                    "--rtdb",
                    "1",
                    "--json",
                ]
            )
            == 0
        )
    finally:
        mate.close()
    frames = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert all(f["ball"] is None for f in frames)
    team = frames[-1]["team_ball"]
    assert team["agent"] == 3 and team["position_m"] == pytest.approx([1.2, -0.1], abs=1e-6)
    assert 0 <= team["age_ms"] < 10_000


def test_a_team_number_the_declaration_does_not_have_is_one_clear_error(robot, capsys):
    assert vision(["run", "--frames", "1", "--rtdb", "9"]) == 1
    assert capsys.readouterr().err.strip() == "vision: error: agent 9: this team has agents 1..4"
