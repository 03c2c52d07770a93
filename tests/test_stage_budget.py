"""The pipeline's per-stage budget: one table, in the benchmark's data file and in the
architecture page alike, and the benchmark that checks it runs on a folder of frames."""

from __future__ import annotations

import importlib.util
import json
import re
import tomllib
from pathlib import Path

import hal
from vision.config import default_config

ROOT = Path(__file__).resolve().parent.parent


def _benchmark():
    path = ROOT / "benchmarks" / "vision_pipeline.py"
    spec = importlib.util.spec_from_file_location("vision_pipeline_benchmark", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_architecture_page_shows_the_budget_the_benchmark_checks():
    data = tomllib.loads((ROOT / "benchmarks" / "stage_budget.toml").read_text())
    page = (ROOT / "docs" / "architecture.md").read_text()
    table = page[page.index("### What each stage may cost") :]
    shown = dict(re.findall(r"^\| (\w[\w ]*?) \| ([\d.]+) \|$", table, re.M))
    assert shown.pop("the whole") == str(data["total"])
    assert {k: float(v) for k, v in shown.items()} == data["stages"]
    assert sum(data["stages"].values()) <= data["total"] + 1e-9
    assert set(data["stages"]) == set(_benchmark().STAGES)


def test_the_benchmark_times_a_folder_of_labelled_frames_and_names_stages_over_budget(
    tmp_path, capsys, monkeypatch
):
    frames = []
    with hal.open_camera("sim://spl?scenario=goal-view&seed=1") as camera:
        camera.apply(default_config().camera)
        for k in range(2):
            frame = camera.capture()
            name = f"frame_{k}.yuv"
            (tmp_path / name).write_bytes(frame.yuyv.tobytes())
            frames.append({"file": name, "balls": []})
    (tmp_path / "labels.json").write_text(
        json.dumps({"format": "humanoid-vision-labels", "version": 1, "frames": frames})
    )
    module = _benchmark()
    # one buffer a frame: a test times nothing, so the copies beyond the cache are not needed
    monkeypatch.setattr(module, "largest_cache_bytes", lambda: 1)
    assert module.main(["--frames", str(tmp_path), "--no-sim", "--passes", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["real_distinct_frames"] == 2 and out["real_width"] == 640
    assert out["real_buffers_mib"] < 2
    for stage in module.STAGES:
        assert out[f"real_lut8_{stage}_ms"] >= 0.0
    assert out["real_opencv_ms"] > 0 and "cores" in out["machine"]
    assert isinstance(out["over_budget"]["real"], list)
    # a budget of nothing: every stage that took any time is named
    budget = {stage: 0.0 for stage in module.STAGES} | {"total": 0.0}
    named = module.over_budget(out, "real", budget)
    assert any(item.startswith("goals ") for item in named) and named[-1].startswith("the whole")
    assert module.main(["--no-sim"]) == 1
    assert "nothing to time" in capsys.readouterr().err
