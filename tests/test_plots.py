"""The pictures people look at: ``vision eval --plot`` and ``camctl calibrate --plot`` write a
figure, and a bad path is one clear error that loses no calibration."""

from __future__ import annotations

import pytest
from PIL import Image

from camera_ctl.cli import main as camctl
from vision.cli import main as vision
from vision.errors import VisionError
from vision.plots import plot_evaluation


def test_vision_eval_plots_detection_against_distance(tmp_path, capsys):
    out = tmp_path / "eval.png"
    assert vision(["eval", "--scenario", "static-ball", "--frames", "30", "--plot", str(out)]) == 0
    assert "plotted detection against distance" in capsys.readouterr().err
    with Image.open(out) as image:
        assert image.size[0] > 400 and image.size[1] > 200


def test_camctl_calibrate_plots_its_run_after_saving(tmp_path, capsys):
    config, out = tmp_path / "cal.toml", tmp_path / "cal.png"
    assert camctl(["calibrate", "--config", str(config), "--plot", str(out)]) == 0
    with Image.open(out) as image:
        assert image.size[1] > image.size[0] > 400  # three panels, one above the other
    bad = tmp_path / "missing" / "cal.png"
    assert camctl(["calibrate", "--config", str(config), "--plot", str(bad)]) == 1
    err = capsys.readouterr().err
    assert "cannot write the plot" in err and config.exists()


def test_nothing_to_plot_is_said():
    with pytest.raises(VisionError, match="no frame should show the ball"):
        plot_evaluation("no-ball", [], "x.png")
