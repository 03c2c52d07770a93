"""Simulated devices: the NAO camera on an SPL field (``sim://spl``).

The camera is a sensor model, not a picture generator: a ray-cast render of the field in real
units gives the light reaching each pixel, and a model of the CMOS sensor and its ISP turns it
into the YUYV bytes a NAO delivers, under the controls written to it. Every frame carries
``GroundTruth``.
"""

from hal.sim.camera import SimCamera, open_sim_camera
from hal.sim.scenarios import SCENARIO_NAMES, make_scenario
from hal.sim.truth import GroundTruth, PostTruth

__all__ = [
    "SCENARIO_NAMES",
    "GroundTruth",
    "PostTruth",
    "SimCamera",
    "make_scenario",
    "open_sim_camera",
]
