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
        "benchmarks/capture.py",
        "hal/v4l2.py",
        "hal/syscalls.py",
        "hal/emulated/v4l2_driver.py",
        "hal/emulated/i2c.py",
        "hal/recording.py",
        "hal/testing.py",
        "hal/servo.py",
        "hal/robot_description.py",
        "hal/emulated/dynamixel.py",
        "bioloid/detect.py",
        "bioloid/data/micro-rato-profile.toml",
        "bioloid/data/bioloid-humanoid.toml",
        "benchmarks/servo_bus.py",
        "tests/hal/test_contract.py",
    ]:
        assert (ROOT / path).exists(), path


def test_every_scenario_is_documented():
    from hal.sim.scenarios import SCENARIO_NAMES

    for name in SCENARIO_NAMES:
        assert f"`{name}`" in README


def run_block(after: str, command: str, main) -> None:
    """Run each line of the ``sh`` block that follows the text ``after`` in the README, as
    ``command`` (in-process through its ``main``), and check each exits 0."""
    import shlex

    block = re.search(after + r".*?```sh\n(.*?)```", README, re.S).group(1)
    for line in block.splitlines():
        words = shlex.split(line)
        assert words[0] == command
        assert main(words[1:]) == 0, line


def test_the_real_camera_commands_run_as_written(tmp_path, monkeypatch, capsys):
    from vision.cli import main as vision

    monkeypatch.chdir(tmp_path)
    run_block(r"No robot here\?", "vision", vision)
    out = capsys.readouterr().out
    assert "wrote 30 frames" in out and "30 frames from file://run.mcap" in out


def test_the_first_run_recipe_on_the_emulated_nao_finds_the_ball(tmp_path, monkeypatch, capsys):
    import shlex

    from camera_ctl.cli import main as camctl
    from vision.cli import main as vision

    monkeypatch.chdir(tmp_path)
    block = re.search(r"so calibrate first.*?```sh\n(.*?)```", README, re.S).group(1)
    mains = {"camctl": camctl, "vision": vision}
    for line in block.splitlines():
        words = shlex.split(line)
        assert mains[words[0]](words[1:]) == 0, line
    out = capsys.readouterr()
    seen = int(re.search(r"ball in (\d+)", out.out).group(1))
    assert seen >= 27  # of the 30 frames vision run takes by default: 90 %
    assert "calibrated on" not in out.err


def test_the_camera_control_commands_run_as_written(tmp_path, monkeypatch, capsys):
    import shlex

    from camera_ctl.cli import main as camctl

    monkeypatch.chdir(tmp_path)
    block = re.search(r"## Camera self-calibration.*?```sh\n(.*?)```", README, re.S).group(1)
    for line in block.splitlines():
        words = shlex.split(line.split("#")[0])
        assert words[0] == "camctl"
        assert camctl(words[1:]) == 0, line
    assert (tmp_path / "plant.toml").exists() and (tmp_path / "step.png").exists()
    assert "calibrated in" in capsys.readouterr().out


def test_the_mock_hal_example_runs(emulated_nao, capsys):
    code = re.search(r"### Mock-HAL unit tests.*?```python\n(.*?)```", README, re.S).group(1)
    namespace: dict = {}
    exec(code, namespace)
    namespace["test_my_code_on_the_robot_camera"](emulated_nao)
    assert "/dev/video0 is gone: VIDIOC_DQBUF failed with ENODEV" in capsys.readouterr().out


def test_the_bioloid_commands_run_as_written(capsys):
    from bioloid.cli import main as bioloid

    run_block("## The Bioloid port", "bioloid", bioloid)
    out = capsys.readouterr().out
    assert "maze 1: beacon reached" in out and "posts found and identified in" in out


def test_nothing_points_outside_the_repository():
    # Users see only the repository: no file may send them to notes kept elsewhere.
    import subprocess

    files = subprocess.run(
        ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split()
    outside = ("../" + "shared", "DESIGN" + ".md", "FACTS" + ".md")
    for name in files:
        path = ROOT / name
        if (
            path.suffix not in (".py", ".md", ".toml", ".ipynb", ".service", "")
            or not path.is_file()
        ):
            continue
        text = path.read_text(errors="replace")
        for mark in outside:
            assert mark not in text, f"{name} points outside the repository ({mark})"


def test_the_architecture_page_names_what_exists():
    page = (ROOT / "docs" / "architecture.md").read_text()
    packages = "common|hal|vision|camera_ctl|bioloid|rtdb|tests|benchmarks"
    named = set(re.findall(rf"`((?:{packages})/[\w/]+\.(?:py|toml|md))`", page))
    assert len(named) > 30
    for path in sorted(named):
        assert (ROOT / path).exists(), path


def test_the_frame_server_commands_run_as_written(tmp_path):
    """``vision serve`` as the README starts it, and the README's Python client against it."""
    import shlex
    import signal
    import subprocess
    import sys

    serve = re.search(r"## Live tools in the browser.*?```sh\n(.*?)```", README, re.S).group(1)
    client = re.search(r"speaks it from Python:\n\n```python\n(.*?)```", README, re.S).group(1)
    words = shlex.split(serve.strip())
    assert words[:2] == ["vision", "serve"]
    server = subprocess.Popen(
        [sys.executable, "-m", "vision.cli", *words[1:]],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert server.stdout is not None
        first = server.stdout.readline()
        assert "viewer on http://127.0.0.1:5000/" in first, server.stderr.read()
        script = tmp_path / "client.py"
        script.write_text(client)
        done = subprocess.run(
            [sys.executable, str(script)], capture_output=True, text=True, timeout=60
        )
        assert done.returncode == 0, done.stderr
        assert "(240, 320)" in done.stdout
    finally:
        server.send_signal(signal.SIGTERM)
        server.communicate(timeout=20)
    assert server.returncode == 0
