"""What the ``vision`` subcommands share: the camera and config they start from, and the
options and argument types several of them take."""

from __future__ import annotations

import argparse
import math

import hal
from vision.camera_fit import apply_config_settings
from vision.config import (
    Config,
    default_config,
    load_config,
)

DEFAULT_CAMERA = "sim://spl"
DEFAULT_CAPTURES = "captures"


def load_config_or_default(path: str | None) -> Config:
    return default_config() if path is None else load_config(path)


def apply_config(camera: hal.Camera, config: Config, args: argparse.Namespace) -> None:
    """Write the config's camera settings the camera has (``apply_config_settings``)."""
    apply_config_settings(camera, config, force=getattr(args, "force", False))


def head_angles(text: str) -> tuple[float, float]:
    """An ``argparse`` type: ``YAW,PITCH`` in degrees (yaw left, pitch down positive) within
    the NAO's head joint limits; returned in radians."""
    from hal.robots.nao import HEAD_PITCH_LIMITS, HEAD_YAW_LIMIT

    try:
        yaw, pitch = (math.radians(float(v)) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected YAW,PITCH in degrees, for example 0,20; got {text!r}"
        ) from None
    if not (abs(yaw) <= HEAD_YAW_LIMIT and HEAD_PITCH_LIMITS[0] <= pitch <= HEAD_PITCH_LIMITS[1]):
        raise argparse.ArgumentTypeError(
            f"{text!r} is outside the NAO's head joints: yaw within "
            f"±{math.degrees(HEAD_YAW_LIMIT):.1f}, pitch "
            f"{math.degrees(HEAD_PITCH_LIMITS[0]):.1f}..{math.degrees(HEAD_PITCH_LIMITS[1]):.1f}"
        )
    return yaw, pitch


def camera_pose(frame: hal.Frame, head: tuple[float, float] | None) -> hal.CameraPose | None:
    """The camera's pose in the robot's frame from the head joints, as a NAO computes it: the
    angles given with ``--head``, or else the joints a simulated robot reports with its frame
    (never the simulator's knowledge of where the robot stands). None when neither is known:
    the ball then gets a distance from its size but no ground position."""
    from hal.robots.nao import CAMERAS, head_camera_pose

    if head is None and frame.head is not None:
        head = (frame.head.yaw, frame.head.pitch)
    if head is None:
        return None
    return head_camera_pose(*head, frame.camera if frame.camera in CAMERAS else "lower")


def port_number(text: str) -> int:
    """An ``argparse`` type: a TCP port, 0 (any free one) to 65535."""
    if not (text.isascii() and text.isdigit()) or int(text) > 65535:
        raise argparse.ArgumentTypeError(f"expected a port 0..65535, got {text!r}")
    return int(text)


def image_size(text: str) -> tuple[int, int]:
    """An ``argparse`` type: an image size ``WxH`` (``hal.raw_frames.parse_size``)."""
    from hal.raw_frames import parse_size

    try:
        return parse_size(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def frame_rate(text: str) -> float:
    """An ``argparse`` type: frames a second, 0 (no limit) or more."""
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not (value >= 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"expected frames a second >= 0, got {text!r}")
    return value


def add_profile_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--profile",
        default="nao-soccer",
        help="detection profile name or file (default nao-soccer)",
    )


def add_head_option(parser: argparse.ArgumentParser, what: str) -> None:
    parser.add_argument("--head", type=head_angles, metavar="YAW,PITCH", help=what)


def add_foxglove_options(parser: argparse.ArgumentParser) -> None:
    from vision.serve.foxglove_live import DEFAULT_PORT

    parser.add_argument(
        "--foxglove",
        nargs="?",
        const=DEFAULT_PORT,
        type=port_number,
        metavar="PORT",
        help=f"also serve the camera image, index image and detections to Foxglove on PORT "
        f"(default {DEFAULT_PORT}; needs foxglove-sdk)",
    )
    parser.add_argument(
        "--foxglove-host",
        default="127.0.0.1",
        help="address the Foxglove server listens on (default 127.0.0.1, this machine only: "
        "the Foxglove protocol has no token, so any other address shows the robot's view to "
        "everyone on that network)",
    )
