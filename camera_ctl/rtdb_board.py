"""The calibration daemon's state on the robot's real-time database.

``DaemonBoard.publish`` puts the daemon's state (searching, converged, failed or locked), its
MSV and white U and V, and the settings in effect into the SPL team's ``camera_ctl`` record
(local: the robot's own processes read it, for example to trust colours only while the camera
is converged).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from rtdb import RtDB, load_schema, team_schema_path

STATES = ("searching", "converged", "failed", "locked")
CONTROLS = ("exposure", "gain", "red_balance", "blue_balance")


class DaemonBoard:
    """This robot's ``camera_ctl`` record (see the module docstring)."""

    def __init__(self, agent: int, directory: str | Path | None = None) -> None:
        self.db = RtDB.open(load_schema(team_schema_path()), agent, directory=directory)

    def publish(self, status: dict[str, Any]) -> None:
        """One snapshot of ``ContinuousCalibration.status()``."""
        state = STATES.index(status["state"]) if status["state"] in STATES else 0
        settings = status.get("settings") or {}

        def number(name: str) -> float:
            value = status.get(name)
            return math.nan if value is None else float(value)

        values = [int(settings.get(c, -1)) for c in CONTROLS]
        self.db.put("camera_ctl", (state, number("msv"), number("u"), number("v"), *values))

    def close(self) -> None:
        self.db.close()
