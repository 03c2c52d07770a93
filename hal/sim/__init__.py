"""The simulator: the worlds a camera can look at and the sensor that turns light into bytes.

``sim://spl`` is the NAO camera on an SPL field, ``sim://maze`` the Bioloid's webcam in a
Micro-Rato maze (``hal.sim.worlds``). Each is a sensor model, not a picture generator: a
ray-cast render in real units gives the light reaching each pixel, and a model of the CMOS
sensor and its ISP turns it into the YUYV bytes a camera delivers under the controls written to
it. Every frame carries ground truth. The Bioloid's simulated body (``hal.sim.bioloid_body``)
moves the robot through the maze from the goal positions its servos receive.

The simulator implements ``hal.Camera`` and imports only ``hal``'s public pieces; robot-side
code never imports it (``tests/test_layering.py``). It registers its scheme itself, through
the entry point ``humanoid_vision.cameras: sim = hal.sim:CAMERA_SCHEME``; this module stays
light so that reading that registration costs nothing.
"""

CAMERA_SCHEME = (
    "sim",
    "hal.sim.worlds:open_sim_camera",
    "simulated camera: a NAO on an SPL field (sim://spl?scenario=static-ball&seed=1) or a "
    "webcam in a Micro-Rato maze (sim://maze?seed=1)",
)
