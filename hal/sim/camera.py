"""The simulated NAO camera behind ``sim://spl`` URIs.

``sim://spl?scenario=static-ball&seed=1&light=dim&temperature=3000&delay=2`` opens the lower
camera of a NAO standing on an SPL field. Parameters (all optional):

============  =======================================================  ================
parameter     meaning                                                  default
============  =======================================================  ================
scenario      one of ``hal.sim.scenarios.SCENARIO_NAMES``              ``static-ball``
seed          integer seed of the scenario's choices and of the noise  ``0``
light         intensity relative to a normal hall, or dim (0.3),       ``normal``
              normal (1) or bright (3)
temperature   colour temperature of the light, kelvin (1500..15000)    ``4500``
flicker       mains flicker depth, 0 (none) .. 1                       ``0.1``
mains         mains frequency, 50 or 60 Hz                             ``50``
delay         frames from a control write to the first frame showing   the sensor's
              it (1 = the next frame), for every control               (1; ``imx219``:
                                                                       exposure 2, the
                                                                       rest 1)
report        which settings a frame carries: ``exposed`` (those it    ``exposed``
              was exposed with, which only a simulator knows) or
              ``written`` (the last written, as a V4L2 camera reports)
camera        ``lower`` or ``upper``                                   ``lower``
hold          frames per ball distance in ``static-ball``              ``10``
sensor        the sensor model: ``default`` (clean), ``nao-v3`` (the     the scenario's
              real NAO V3 module's colours and noise), ``nao-v3-chroma`` (``nao-v3`` for
              (``nao-v3`` with, at 320x240, real frames' chroma       far-ball,
              noise) or ``imx219`` (another module: pedestal left     ball-in-goal,
              in, reciprocal gain, offset chroma gains, exposure a    ball-at-feet,
              frame late); see ``hal.sim.sensor.SENSORS``              centre-circle,
                                                                       ball-at-edge,
                                                                       ball-at-post,
                                                                       at-post,
                                                                       ball-beyond-
                                                                       laptop)
hall          the hall around the field: ``plain`` or ``curtains``      ``plain``
              (``hal.sim.scene.HALLS``: dark curtains and stands,
              as real frames of a competition hall showed them)
crowd         1 for a competition's clutter (``hal.sim.scene.crowd_objects``): ``0``
              people, red cables, two red NAOs' pads, the neighbouring
              field's goal behind the yellow one; 2 for those and a
              handler crouching in front of the yellow goal's left post
              (``hal.sim.scene.handler_objects``)
boards        1 for white advertising boards behind each goal, beyond   ``0``
              the carpet (``hal.sim.scene.board_objects``): a post's
              lower part is seen against them
tint          a module whose own white balance is off: ``teal`` (the     ``none``
              cast of real NAO V3 frames of a hall), ``none``, or
              ``R,G,B`` gains (``hal.sim.sensor.TINTS``)
shading       the lens's loss of light toward the corners, 0..0.9: a     the sensor's
              pixel ``r`` of a corner's distance from the middle gets    own (0)
              ``1 - shading * r**2`` of it (0.4: real NAO V3 frames',
              ``hal.sim.sensor.REAL_LENS_SHADING``)
realtime      1 to pace frames at 30 fps on the wall clock (a late       ``0``
              reader gets the newest frame; the sequence skips the
              dropped ones), 0 to deliver them as fast as they are
              computed
width,        the frame size: 640x480, or 320x240, the module's QVGA     ``640``, ``480``
height        mode (as many teams ran it at RoboCup 2009: its scaler
              averages 2x2 blocks of the 640x480 array, and a frame's
              chroma is shared by two of its pixels), or 160x120
              (QQVGA, 4x4 blocks)
============  =======================================================  ================

Like the real camera, it powers up in auto mode (see ``hal.sim.sensor``); commands that use a
configuration file apply its settings after opening. ``select("upper")`` switches cameras the
way the NAO backend does: the upper camera is mounted upside down, so the switch sets ``hflip``
and ``vflip`` (and ``select("lower")`` clears them).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from hal.camera import CameraInfo
from hal.errors import (
    CameraClosedError,
    CameraSelectError,
    CameraUriError,
    CaptureTimeoutError,
    ControlError,
)
from hal.frame import Frame, HeadJoints
from hal.geometry import NAO_HEIGHT, NAO_WIDTH, Intrinsics
from hal.robots.nao import camera_pose
from hal.settings import CameraSettings, ControlInfo, check_settings, coerce_settings
from hal.sim.illumination import Flicker, illuminant_rgb
from hal.sim.render import Renderer
from hal.sim.scenarios import SCENARIO_NAMES, Scenario, make_scenario
from hal.sim.scene import (
    HALLS,
    SceneObject,
    board_objects,
    crowd_objects,
    hall_albedo,
    handler_objects,
)
from hal.sim.sensor import (
    SENSORS,
    SIM_CONTROLS,
    TINTS,
    SensorModel,
    SensorParameters,
    auto_update,
    default_settings,
)
from hal.sim.truth import make_truth
from hal.uri import CameraUri, check_params
from hal.uri_params import UriParams

LIGHT_LEVELS = {"dim": 0.3, "normal": 1.0, "bright": 3.0}
REPORTS = ("exposed", "written")
CAMERAS = ("lower", "upper")

#: Controls each auto mode takes over.
AUTO_GOVERNS = {
    "auto_exposure": ("exposure",),
    "auto_gain": ("gain",),
    "auto_white_balance": ("red_balance", "blue_balance"),
}

#: The auto modes that govern each control.
_MODES_OF = {
    control: tuple(m for m, governed in AUTO_GOVERNS.items() if control in governed)
    for controls in AUTO_GOVERNS.values()
    for control in controls
}


def frame_sizes(width: int, height: int) -> dict[int, int]:
    """The frame sizes, width to height, of a module whose pixel array is ``width`` x
    ``height``: the array's and its scaled modes' (``SensorModel.SCALES``)."""
    return {width // k: height // k for k in SensorModel.SCALES}


#: The frame sizes of the NAO V3 module, width to height: VGA, its pixel array; QVGA, which
#: many teams ran at RoboCup 2009, and QQVGA.
FRAME_SIZES = frame_sizes(NAO_WIDTH, NAO_HEIGHT)


def _either(values) -> str:
    """``a, b or c``."""
    *rest, last = map(str, values)
    return f"{', '.join(rest)} or {last}" if rest else last


URI_PARAMETERS = {
    "scenario": "one of " + ", ".join(SCENARIO_NAMES),
    "seed": "a whole number >= 0",
    "light": "dim, normal, bright or a positive number",
    "temperature": "kelvin, 1500..15000",
    "flicker": "0..1",
    "mains": "50 or 60",
    "delay": "frames >= 1",
    "report": "exposed or written",
    "camera": "lower or upper",
    "hold": "frames >= 1",
    "sensor": "one of " + ", ".join(SENSORS),
    "hall": "one of " + ", ".join(HALLS),
    "crowd": "0, 1 or 2",
    "boards": "0 or 1",
    "tint": "one of " + ", ".join(TINTS) + ", or R,G,B gains (each 0.1..10)",
    "shading": "0..0.9",
    "realtime": "0 or 1",
    "width": f"{_either(FRAME_SIZES)} (with height={_either(FRAME_SIZES.values())})",
    "height": f"{_either(FRAME_SIZES.values())} (with width={_either(FRAME_SIZES)})",
}


@dataclass(frozen=True, slots=True)
class View:
    """What the camera sees in one frame: its pose, the render, the light, the motion blur."""

    pose: Any
    render: Any
    light: float
    blur_px: tuple[float, float]
    state: Any


class SimCamera:
    """A simulated NAO V3 head camera. See the module docstring for what it models.

    Subclasses show other worlds by overriding ``_view`` (pose and render of a frame) and
    ``_truth`` (its ground truth); ``hal.sim.maze.MazeCamera`` is one.

    Parameters
    ----------
    scenario : Scenario
        What happens in front of the camera.
    seed : int
        Seed of the sensor noise.
    light : float
        Light intensity relative to a normal hall.
    temperature_k : float
        Colour temperature of the light.
    flicker : Flicker
        Mains flicker.
    delay : int, optional
        Frames from a control write to the first frame exposed with it (>= 1), for every
        control (default: the sensor's ``control_delays``, else 1).
    report : str
        ``"exposed"``: each frame carries the settings it was exposed with; ``"written"``: the
        settings last written, all a V4L2 driver can say.
    camera : str
        ``"lower"`` or ``"upper"``.
    realtime : bool
        Pace ``capture`` to the frame rate on the wall clock.
    uri : str
        The URI it was opened with (for ``info``).
    intrinsics : Intrinsics, optional
        The pinhole model of the camera's pixel array (default: the NAO's, 640x480).
    size : tuple of int, optional
        ``(width, height)`` of the frames: the pixel array's (the default) or a fraction of it,
        the module's scaled modes (``resize``: a NAO V3's QVGA and QQVGA). Frames, their
        ground truth and ``frame_intrinsics`` are in the frames' own pixels.
    sensor : SensorParameters, optional
        The sensor model's constants (default: the clean ``default`` sensor).
    hall : str
        The hall around the field (``hal.sim.scene.HALLS``).
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        seed: int = 0,
        light: float = 1.0,
        temperature_k: float = 4500.0,
        flicker: Flicker | None = None,
        delay: int | None = None,
        report: str = "exposed",
        camera: str = "lower",
        realtime: bool = False,
        uri: str = "sim://spl",
        hall: str = "plain",
        intrinsics: Intrinsics | None = None,
        size: tuple[int, int] | None = None,
        sensor: SensorParameters | None = None,
    ) -> None:
        if delay is not None and delay < 1:
            raise ValueError(f"control delay must be at least 1 frame, not {delay}")
        if report not in REPORTS:
            raise ValueError(f"report {report!r}; use one of {', '.join(REPORTS)}")
        if camera not in self.CAMERAS:
            raise CameraSelectError(f"unknown camera {camera!r}; this device has {self.CAMERAS}")
        self.scenario = scenario
        self.intrinsics = intrinsics or Intrinsics.nao()
        self.light = light
        self.temperature_k = temperature_k
        self.flicker = flicker or Flicker()
        self.report = report
        self.realtime = realtime
        self._illuminant = illuminant_rgb(temperature_k) * np.float32(light)
        self._renderer = Renderer(scenario.scene, self.intrinsics, hall_albedo(hall))
        self._seed = seed
        scale = 1 if size is None else self._scale_of(size)
        self._sensor = SensorModel(*self._array, seed, sensor, scale)
        #: The camera as its frames see it: the pixel array's, or that of its scaled mode.
        self.frame_intrinsics = self.intrinsics.binned(scale)
        own = self._sensor.params.control_delays
        self.delay = 1 if delay is None else delay
        #: Controls whose delay is not ``delay`` (the sensor's own, unless a delay was given).
        self.delays: dict[str, int] = dict(own) if delay is None and own else {}
        self._period_s = self._sensor.params.frame_period_s
        self.info = CameraInfo(
            uri,
            "sim",
            self.frame_intrinsics.width,
            self.frame_intrinsics.height,
            1.0 / self._period_s,
            self.CAMERAS,
            card=self._sensor.params.card or self.CARD,
        )
        self._camera = camera
        self._sequence = 0
        self._closed = False
        self._start_ns = time.monotonic_ns()
        # What was last written (or chosen by the auto modes), and what the sensor is using.
        self._requested = default_settings()
        self._active = self._requested
        self._pending: list[tuple[int, dict[str, Any]]] = []
        self._set_flips_for(camera)

    def resize(self, size: tuple[int, int]) -> None:
        """Deliver frames of ``size`` ``(width, height)`` from the next one on: the pixel
        array's, or a fraction of it the module's scaler gives (``SensorModel.SCALES``: a NAO
        V3's QVGA and QQVGA), as a V4L2 driver's S_FMT switches the sensor's mode. Ground
        truth and ``frame_intrinsics`` follow. ValueError for a size the module lacks."""
        scale = self._scale_of(size)
        if scale != self._sensor.scale:
            self._sensor = SensorModel(*self._array, self._seed, self._sensor.params, scale)
        self.frame_intrinsics = self.intrinsics.binned(scale)
        self.info = replace(
            self.info, width=self.frame_intrinsics.width, height=self.frame_intrinsics.height
        )

    @property
    def _array(self) -> tuple[int, int]:
        """The pixel array's size."""
        return self.intrinsics.width, self.intrinsics.height

    def _scale_of(self, size: tuple[int, int]) -> int:
        """The module's scale (``SensorModel.SCALES``) whose frames are ``size``; ValueError
        naming the sizes it gives where none is."""
        sizes = frame_sizes(*self._array)
        if tuple(size) not in sizes.items():
            given = "x".join(map(str, size))
            known = ", ".join(f"{w}x{h}" for w, h in sizes.items())
            raise ValueError(f"frame size {given}: this camera gives {known}")
        return self._array[0] // size[0]

    # --- Camera protocol ------------------------------------------------------------------

    def __enter__(self) -> SimCamera:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._closed = True

    @property
    def settings(self) -> CameraSettings:
        """The controls as last written or as the auto modes last chose them."""
        return self._requested

    def control_info(self) -> dict[str, ControlInfo]:
        return dict(SIM_CONTROLS)

    @property
    def selected(self) -> str:
        return self._camera

    def apply(self, settings: CameraSettings | Mapping[str, Any]) -> None:
        """Write controls; they reach the sensor ``delay`` frames later.

        Raises
        ------
        ControlError
            A control is unknown, out of range, or governed by an auto mode that stays on.
            Nothing is written then.
        """
        self._check_open()
        update = check_settings(coerce_settings(settings), SIM_CONTROLS, "simulated camera")
        merged = update.merged_over(self._requested)
        for mode, controls in AUTO_GOVERNS.items():
            if getattr(merged, mode):
                held = [c for c in controls if getattr(update, c) is not None]
                if held:
                    raise ControlError(
                        f"{', '.join(held)} cannot be set while {mode} is on; "
                        f"switch {mode} off in the same call or before"
                    )
        self._requested = merged
        self._schedule(update.as_dict())

    def select(self, name: str) -> None:
        """Switch to the ``"lower"`` or ``"upper"`` camera, as the NAO backend does."""
        self._check_open()
        if name not in self.CAMERAS:
            raise CameraSelectError(
                f"unknown camera {name!r}; this device has {', '.join(self.CAMERAS)}"
            )
        self._camera = name
        self._set_flips_for(name)

    def capture(self, timeout: float = 1.0) -> Frame:
        """Expose and return the next frame (see the module docstring)."""
        self._check_open()
        if self.realtime:
            # Frame k is exposed from start + k periods and ready one period later. A reader
            # that falls behind gets the newest ready frame, as from a real camera: the ones
            # in between are dropped, and the sequence number shows the gap.
            period_ns = round(self._period_s * 1e9)
            newest_ready = (time.monotonic_ns() - self._start_ns) // period_ns - 1
            self._sequence = max(self._sequence, newest_ready)
            ready_ns = self._start_ns + (self._sequence + 1) * period_ns
            wait_s = (ready_ns - time.monotonic_ns()) / 1e9
            if wait_s > timeout:
                raise CaptureTimeoutError(f"next simulated frame is {wait_s:.3f} s away")
            if wait_s > 0:
                time.sleep(wait_s)
        index = self._sequence
        timestamp_ns = self._start_ns + round(index * self._period_s * 1e9)
        settings = self._settle(index)
        view = self._view(index)
        yuyv, stats = self._sensor.expose(
            view.render.radiance,
            settings,
            self._illuminant * np.float32(view.light),
            frame_index=index,
            frame_start_s=index * self._period_s,
            flicker=self.flicker,
            blur_px=view.blur_px,
        )
        # The firmware's loops run on what the sensor does now, but one switched off meanwhile
        # writes nothing more: its last values must not land on top of the manual ones.
        changes = {
            control: value
            for control, value in auto_update(self._sensor, settings, stats).items()
            if all(getattr(self._requested, mode) for mode in _MODES_OF[control])
        }
        if changes:
            self._requested = self._requested.replace(**changes)
            self._schedule(changes)
        truth = self._truth(view, settings)
        self._sequence += 1
        reported = settings if self.report == "exposed" else self._requested
        robot = getattr(truth, "robot", None)  # the simulated robot reports its head joints
        return Frame(
            yuyv,
            self.frame_intrinsics.width,
            self.frame_intrinsics.height,
            timestamp_ns,
            index,
            self._camera,
            reported,
            truth,
            None if robot is None else HeadJoints(robot.head_yaw, robot.head_pitch),
        )

    # --- the world: overridden by cameras on other worlds ----------------------------------

    CAMERAS: tuple[str, ...] = CAMERAS
    CARD = "simulated NAO V3 camera"
    #: Cameras mounted upside down: selecting one sets both flips.
    UPSIDE_DOWN: tuple[str, ...] = ("upper",)

    def _view(self, index: int) -> View:
        state = self.scenario.state(index)
        pose = camera_pose(state.robot, self._camera)
        render = self._renderer.render(pose, state.ball)
        blur = self._image_motion(index, pose) if self.scenario.moving else (0.0, 0.0)
        return View(pose, render, state.light, blur, state)

    def _truth(self, view: View, settings: CameraSettings) -> Any:
        state = view.state
        k = self._sensor.scale  # (a scaled frame's pixel shows its block's top-left material)
        return make_truth(
            pose=view.pose,
            intrinsics=self.frame_intrinsics,
            material=view.render.material[::k, ::k],
            spl=self.scenario.scene.spl,
            robot=state.robot,
            ball=state.ball,
            hflip=bool(settings.hflip),
            vflip=bool(settings.vflip),
            camera=self._camera,
            scenario=self.scenario.name,
            light=self.light * state.light,
        )

    # --- internals ------------------------------------------------------------------------

    def _check_open(self) -> None:
        if self._closed:
            raise CameraClosedError(f"camera {self.info.uri} is closed")

    def _schedule(self, values: dict[str, Any]) -> None:
        # A write between frames k-1 and k with delay d first shows in frame k + d - 1.
        by_delay: dict[int, dict[str, Any]] = {}
        for control, value in values.items():
            by_delay.setdefault(self.delays.get(control, self.delay), {})[control] = value
        for delay, part in sorted(by_delay.items()):
            self._pending.append((self._sequence + delay - 1, part))

    def _settle(self, index: int) -> CameraSettings:
        due = [values for at, values in self._pending if at <= index]
        self._pending = [(at, values) for at, values in self._pending if at > index]
        for values in due:
            self._active = self._active.replace(**values)
        return self._active

    def _set_flips_for(self, camera: str) -> None:
        upside_down = camera in self.UPSIDE_DOWN
        # Flip writes still in the sensor's pipeline were made before the switch: it wins.
        self._pending = [
            (at, rest)
            for at, values in self._pending
            if (rest := {k: v for k, v in values.items() if k not in ("hflip", "vflip")})
        ]
        self._requested = self._requested.replace(hflip=upside_down, vflip=upside_down)
        # The switch re-applies settings with the stream stopped: flips hold from the next frame.
        self._active = self._active.replace(hflip=upside_down, vflip=upside_down)

    def _image_motion(self, index: int, pose) -> tuple[float, float]:
        """Pixels the image centre moves in one frame period (drives the motion blur)."""
        nxt = camera_pose(self.scenario.state(index + 1).robot, self._camera)
        centre_ray = pose.rotation[:, 0]
        point = np.asarray(pose.position) + 2.0 * centre_ray
        px, depth = nxt.project(point, self.intrinsics)
        if depth <= 0:
            return (0.0, 0.0)
        du = float(px[0] - self.intrinsics.cx)
        dv = float(px[1] - self.intrinsics.cy)
        # Beyond a quarter of the image per frame the scenario wrapped around: no blur.
        return (du, dv) if math.hypot(du, dv) < self.intrinsics.width / 4 else (0.0, 0.0)


# --- URI ---------------------------------------------------------------------------------------


def parse_light(text: str) -> float:
    """A ``light=`` value: a named level or a number."""
    return LIGHT_LEVELS[text] if text in LIGHT_LEVELS else float(text)


def open_spl_camera(uri: CameraUri) -> SimCamera:
    """Open a ``sim://spl`` URI (see the module docstring for its parameters)."""
    if uri.path not in ("", "/"):
        raise CameraUriError(f"camera URI {uri.text!r}: sim:// URIs take no path")
    check_params(uri, URI_PARAMETERS)
    p = UriParams(uri, URI_PARAMETERS)
    _parse = p.parsed
    scenario_name = _parse("scenario", str, "static-ball", lambda s: s in SCENARIO_NAMES)
    seed = _parse("seed", int, 0, lambda v: 0 <= v < 2**63)
    hold = _parse("hold", int, 10, lambda v: v >= 1)
    scenario = make_scenario(scenario_name, seed, hold=hold)
    crowded = _parse("crowd", int, 0, lambda v: v in (0, 1, 2))
    added: tuple[SceneObject, ...] = ()  # what the URI puts into the scenario's scene
    if crowded:
        added += tuple(crowd_objects(scenario.scene.spl))
        if crowded == 2:
            added += tuple(handler_objects(scenario.scene.spl))
    if _parse("boards", int, 0, lambda v: v in (0, 1)):
        added += tuple(board_objects(scenario.scene.spl))
    if added:
        scenario = replace(
            scenario, scene=replace(scenario.scene, extra=scenario.scene.extra + added)
        )
    sensor = _parse("sensor", str, scenario.sensor, lambda v: v in SENSORS)
    width = _parse("width", int, 640, lambda v: v in FRAME_SIZES)
    height = _parse("height", int, FRAME_SIZES[width], lambda v: v in FRAME_SIZES.values())
    if FRAME_SIZES[width] != height:
        raise p.error("height", f"{FRAME_SIZES[width]} with width={width}")
    flicker = Flicker(
        depth=_parse("flicker", float, 0.1, lambda v: 0.0 <= v <= 1.0),
        mains_hz=_parse("mains", float, 50.0, lambda v: v in (50.0, 60.0)),
    )
    return SimCamera(
        scenario,
        seed=seed,
        light=_parse("light", parse_light, 1.0, lambda v: math.isfinite(v) and v > 0),
        temperature_k=_parse("temperature", float, 4500.0, lambda v: 1500 <= v <= 15000),
        flicker=flicker,
        delay=_parse("delay", int, None, lambda v: v >= 1),
        report=_parse("report", str, "exposed", lambda v: v in REPORTS),
        camera=_parse("camera", str, "lower", lambda v: v in CAMERAS),
        realtime=_parse("realtime", int, 0, lambda v: v in (0, 1)) == 1,
        uri=uri.text,
        sensor=replace(
            SENSORS[sensor],
            tint=_parse("tint", parse_tint, (1.0, 1.0, 1.0)),
            lens_shading=_parse(
                "shading", float, SENSORS[sensor].lens_shading, lambda v: 0.0 <= v <= 0.9
            ),
        ),
        hall=_parse("hall", str, "plain", lambda v: v in HALLS),
        size=(width, height),
    )


def parse_tint(text: str) -> tuple[float, float, float]:
    """A ``tint`` parameter: a name of ``TINTS`` or three gains ``R,G,B`` (0.1 to 10 each)."""
    if text in TINTS:
        return TINTS[text]
    gains = tuple(float(part) for part in text.split(","))
    if len(gains) != 3 or not all(math.isfinite(g) and 0.1 <= g <= 10.0 for g in gains):
        raise ValueError(text)
    return (gains[0], gains[1], gains[2])
