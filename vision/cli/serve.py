"""``vision serve``: the vision loop with its viewer, colour-calibration and labelling pages in a
browser (``vision.serve``)."""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from common.commandline import positive_int
from vision.camera_fit import add_force_option
from vision.cli.options import (
    DEFAULT_CAMERA,
    add_foxglove_options,
    add_head_option,
    add_profile_option,
    apply_config,
    camera_pose,
    frame_rate,
    port_number,
)
from vision.config import (
    Config,
    default_config,
    encoding_for,
    load_config,
)
from vision.errors import VisionError

if TYPE_CHECKING:  # the server is imported when the command runs, not to build the parser
    import hal
    from vision.pipeline import Detections
    from vision.serve.vision_loop import Snapshot


def _config_to_edit(path: Path | None) -> Config:
    """The configuration ``vision serve`` starts from: ``path``'s, or the packaged one when
    ``path`` does not exist yet (saving creates it). A path that could never be saved is
    refused now, not after a calibration."""
    if path is None:
        return default_config()
    encoding_for(path)
    if path.exists():
        return load_config(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise VisionError(
            f"{path}: {parent} is not a directory, so a calibration could not be saved"
        )
    print(
        f"vision: {path} does not exist yet: starting from the packaged configuration; "
        "saving on the calibration page creates it",
        file=sys.stderr,
    )
    return default_config()


def _serve(args: argparse.Namespace) -> int:
    import asyncio
    import logging
    import socket

    from common.control_socket import camctl_socket_path
    from vision.pipeline import Pipeline
    from vision.serve.frame_server import FrameServer, make_server, serve_until_stopped
    from vision.serve.live_calibration import LiveCalibration

    logging.basicConfig(level=logging.WARNING, format="vision serve: %(message)s")
    path = Path(args.config) if args.config else None
    config = _config_to_edit(path)
    pipeline = Pipeline(config, args.profile)
    with contextlib.ExitStack() as stack:
        before_frame = None
        if args.rtdb is not None:
            from vision.rtdb_board import TeamBoard

            board = TeamBoard(args.rtdb)
            stack.callback(board.close)

            def before_frame(
                frame: hal.Frame, found: Detections, pose: hal.CameraPose | None
            ) -> None:
                board.publish(found, pose, pipeline.intrinsics)

        also_publish = None
        if args.foxglove is not None:
            from vision.serve.foxglove_live import FoxgloveLive

            live = stack.enter_context(
                FoxgloveLive(
                    config, pipeline.profile.index_width, args.foxglove_host, args.foxglove
                )
            )

            def also_publish(snap: Snapshot) -> None:
                state = {"lut_version": snap.lut_version, "camctl": server.camctl}
                live.offer(snap.frame, snap.detections, snap.index, state)

        server = make_server(
            args.camera,
            pipeline,
            LiveCalibration(config, path),
            max_fps=args.max_fps,
            pose_of=lambda frame: camera_pose(frame, args.head),
            before_frame=before_frame,
            also_publish=also_publish,
            host=args.host,
            port=args.port,
            record_dir=Path(args.record_dir),
            camctl_socket=None
            if args.no_camctl
            else Path(args.camctl_socket or camctl_socket_path()),
        )
        stack.callback(server.vision.stop)
        assert server.vision.camera is not None
        apply_config(server.vision.camera, config, args)

        def announce(server: FrameServer) -> None:
            def shown(page: str) -> str:
                url = server.url(page)
                if args.host in ("0.0.0.0", "::"):  # every address: name this machine
                    url = url.replace("127.0.0.1", socket.gethostname(), 1)
                return url

            print(f"vision serve: {args.camera}: viewer on {shown('/')}", flush=True)
            print(f"vision serve: colour calibration on {shown('/calib')}", flush=True)
            if server.labels.source is not None:
                print(f"vision serve: labelling on {shown('/label')}", flush=True)
            if args.foxglove is not None:
                print(f"vision serve: Foxglove on {live.url}", flush=True)
            if server.require_token:
                print(
                    f"vision serve: every page and stream needs the token {server.token}",
                    flush=True,
                )
            print("vision serve: Ctrl-C stops", flush=True)

        asyncio.run(serve_until_stopped(server, announce))
    return 0


def add_command(commands: Any) -> None:
    """``vision serve``: the vision loop served to a browser (and to Foxglove)."""
    serve = commands.add_parser(
        "serve",
        help="serve the vision loop to a browser: viewer (/) and colour calibration (/calib)",
    )
    serve.add_argument(
        "--camera", default=DEFAULT_CAMERA, help=f"camera URI (default {DEFAULT_CAMERA})"
    )
    serve.add_argument(
        "--config",
        help="config file to use and to save the calibration to (created on the first save if "
        "it does not exist; default: the packaged one, which is never written)",
    )
    add_profile_option(serve)
    serve.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to listen on (default 127.0.0.1, this machine only; any other needs the "
        "token printed at start)",
    )
    serve.add_argument(
        "--port", type=port_number, default=5000, help="port (default 5000; 0: any free one)"
    )
    serve.add_argument(
        "--max-fps",
        type=frame_rate,
        default=30.0,
        help="most frames a second (default 30; 0: no limit)",
    )
    add_head_option(serve, "the NAO's head joints (as vision run)")
    serve.add_argument(
        "--record-dir",
        default="recordings",
        help="where the viewer's record button writes (default ./recordings)",
    )
    serve.add_argument(
        "--camctl-socket",
        metavar="PATH",
        help="the calibration daemon whose state the viewer shows (default: camctl's own)",
    )
    serve.add_argument("--no-camctl", action="store_true", help="do not look for the daemon")
    serve.add_argument(
        "--rtdb",
        type=positive_int,
        metavar="AGENT",
        help="publish to the real-time database (as vision run)",
    )
    add_foxglove_options(serve)
    add_force_option(serve)
    serve.set_defaults(run=_serve)
