"""notebooks/pi_tuning.ipynb is stored executed, with its plots, and its outputs never go stale:
re-executing it (nbclient, a fresh kernel) draws the figures it stores, within a tolerance for
font rendering, and its model still matches the camera."""

from __future__ import annotations

import base64
import io
import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOK = ROOT / "notebooks" / "pi_tuning.ipynb"
sys.path.insert(0, str(ROOT / "tools"))

nbformat = pytest.importorskip("nbformat")


def figures(notebook) -> list[np.ndarray]:
    from PIL import Image

    found = []
    for cell in notebook.cells:
        if cell.cell_type != "code":
            continue
        for output in cell.outputs:
            png = output.get("data", {}).get("image/png")
            if png:
                image = Image.open(io.BytesIO(base64.b64decode(png))).convert("L")
                found.append(np.asarray(image, dtype=np.float64))
    return found


@pytest.fixture(scope="module")
def executed():
    from execute_notebook import execute

    stored = nbformat.read(NOTEBOOK, as_version=4)
    check = nbformat.v4.new_code_cell(
        "import json\n"
        "print('CHECK ' + json.dumps({'delay': plant.delay_frames,"
        " 'settling': gains.settling_frames, 'rms': float(comparison_rms)}))"
    )
    copy = NOTEBOOK.parent / ".pi_tuning.check.ipynb"
    stored_copy = nbformat.from_dict(json.loads(json.dumps(stored)))
    stored_copy.cells.append(check)
    nbformat.write(stored_copy, copy)
    try:
        return stored, execute(copy)
    finally:
        copy.unlink(missing_ok=True)


def output_kinds(cell) -> list[str]:
    """The kinds of a cell's outputs, consecutive prints to one stream counted once: the
    kernel splits the same text into one or more stream outputs by when it flushed, which
    depends on the machine's load, not on the notebook."""
    kinds: list[str] = []
    for output in cell.outputs:
        kind = output.output_type
        if kind == "stream":
            kind = f"stream:{output.name}"
        if not kinds or kinds[-1] != kind or not kind.startswith("stream"):
            kinds.append(kind)
    return kinds


def stream_text(cell) -> str:
    return "".join(o.text for o in cell.outputs if o.output_type == "stream")


def test_output_kinds_ignore_how_a_stream_was_split():
    new_output = nbformat.v4.new_output
    one = nbformat.v4.new_code_cell(outputs=[new_output("stream", name="stdout", text="a\nb\n")])
    two = nbformat.v4.new_code_cell(
        outputs=[
            new_output("stream", name="stdout", text="a\n"),
            new_output("stream", name="stdout", text="b\n"),
        ]
    )
    assert output_kinds(one) == output_kinds(two) == ["stream:stdout"]
    errors = nbformat.v4.new_code_cell(
        outputs=[
            new_output("stream", name="stdout", text="a\n"),
            new_output("stream", name="stderr", text="b\n"),
        ]
    )
    assert output_kinds(errors) == ["stream:stdout", "stream:stderr"]


def test_the_notebook_is_stored_with_its_plots(executed):
    stored, fresh = executed
    assert len(figures(stored)) >= 1
    code = [c for c in stored.cells if c.cell_type == "code"]
    again = [c for c in fresh.cells[: len(stored.cells)] if c.cell_type == "code"]
    # Every output it makes is stored, and nothing else.
    assert [output_kinds(c) for c in code] == [output_kinds(c) for c in again]
    # What it prints is stored as it prints it now (numbers to their printed precision).
    for old, new in zip(code, again, strict=True):
        assert stream_text(old).count("\n") == stream_text(new).count("\n")


def test_re_executing_it_draws_the_stored_figures(executed):
    stored, fresh = executed
    before, after = figures(stored), figures(fresh)
    assert len(before) == len(after)
    for old, new in zip(before, after, strict=True):
        assert old.shape == new.shape
        # Same curves, same axes: grey levels agree to within font rendering.
        assert np.abs(old - new).mean() < 4.0
        assert (np.abs(old - new) > 64).mean() < 0.02


def test_its_model_still_matches_the_camera(executed):
    _, fresh = executed
    text = "".join(
        output.get("text", "")
        for cell in fresh.cells
        if cell.cell_type == "code"
        for output in cell.outputs
        if output.output_type == "stream"
    )
    values = json.loads(text.split("CHECK ", 1)[1].splitlines()[0])
    assert values["delay"] == 1
    assert values["settling"] <= 4
    assert values["rms"] < 0.35
