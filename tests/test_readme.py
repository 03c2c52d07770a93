"""The README's commands are the ones CI runs, and they name things that exist."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()


def test_quick_start_is_what_ci_runs():
    block = re.search(r"## Quick start.*?```sh\n(.*?)```", README, re.S).group(1).splitlines()
    assert block == ['pip install -e ".[test]" && vision run', "python -m pytest"]
    ci = (ROOT / ".ci" / "run").read_text()
    assert "grep -m1 '^pip install -e \".\\[test\\]\"' README.md" in ci
    assert "grep -m1 '^python -m pytest' README.md" in ci


def test_files_the_readme_names_exist():
    for path in [
        *re.findall(r"\((docs/images/[^)]+)\)", README),
        "vision/data/default.toml",
        "tools/calibrate_sim_config.py",
        "docs/make_images.py",
        "benchmarks/sim_camera.py",
        "tests/hal/test_contract.py",
    ]:
        assert (ROOT / path).exists(), path


def test_every_scenario_is_documented():
    from hal.sim.scenarios import SCENARIO_NAMES

    for name in SCENARIO_NAMES:
        assert f"`{name}`" in README
