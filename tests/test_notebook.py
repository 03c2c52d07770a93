"""notebooks/pi_tuning.ipynb runs from top to bottom, and its simulation matches the camera."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

NOTEBOOK = Path(__file__).resolve().parent.parent / "notebooks" / "pi_tuning.ipynb"


def test_the_tuning_notebook_runs_and_its_model_matches_the_camera():
    matplotlib.use("Agg")
    cells = json.loads(NOTEBOOK.read_text())["cells"]
    namespace: dict = {}
    for cell in cells:
        if cell["cell_type"] == "code":
            exec(compile("".join(cell["source"]), f"{NOTEBOOK.name}", "exec"), namespace)
    assert namespace["plant"].delay_frames == 1
    assert namespace["gains"].settling_frames <= 4
    assert namespace["comparison_rms"] < 0.35
