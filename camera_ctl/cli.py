"""The ``camctl`` command: camera self-calibration and the tuning of its loops.

``camctl calibrate``   one-shot calibration; writes the settings into the config atomically
``camctl identify``    drive the camera through a short excitation and write its model
``camctl tune``        design the PI gains for a camera model with python-control
``camctl daemon``      continuous calibration with a local control socket
``camctl status`` / ``lock`` / ``unlock`` / ``set CONTROL=VALUE``   talk to the daemon

Errors are one line on stderr and a non-zero exit status; a failed calibration leaves the
configuration file exactly as it was.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import hal
from camera_ctl.calibrate import calibrate
from camera_ctl.errors import ServiceError, UsageError
from camera_ctl.identify import MAX_FRAMES as IDENTIFY_FRAMES
from camera_ctl.plant import camera_identity
from camera_ctl.tuning import Tuning, load_tuning, save_tuning
from common.commandline import positive_int, run
from common.control_socket import camctl_socket_path
from vision.camera_fit import add_force_option, camera_record, config_notes, fit_settings, left_note
from vision.config import default_config, load_config, save_config

DEFAULT_CAMERA = "sim://spl?scenario=white-card"
DEFAULT_CONFIG = "nao.toml"
DAEMON_CAMERA = "sim://spl?scenario=lighting-step&realtime=1"


def _calibrate(args: argparse.Namespace) -> int:
    path = Path(args.config)
    config = load_config(path) if path.exists() else default_config()
    tuning = load_tuning(args.tuning)
    verbose = args.verbose or sys.stdout.isatty()
    trace_file = open(args.trace, "w") if args.trace else None

    def on_frame(record):
        if trace_file is not None:
            trace_file.write(json.dumps(record) + "\n")
        if verbose:
            s = record["settings"]
            uv = "" if record["u"] is None else f" U {record['u']:6.1f} V {record['v']:6.1f}"
            print(
                f"frame {record['sequence']:3d}: MSV {record['soft_msv']:.2f} "
                f"(5-region {record['msv']:.2f}){uv} | exposure {s.get('exposure')} gain "
                f"{s.get('gain')} {_white_balance_text(s)}"
            )

    try:
        with hal.open_camera(args.camera) as camera:
            start = _start_settings(args.start, camera, config)
            fitted, left = fit_settings(
                camera.control_info(), start or config.camera, config.calibrated_on, camera.info
            )
            if left:
                print(f"camctl: {left_note(left)}", file=sys.stderr)
            hint = model_hint(tuning, camera, args)
            if hint:
                print(f"camctl: {hint}", file=sys.stderr)
            record = camera_record(camera)
            result = calibrate(
                camera,
                config,
                tuning,
                hold=args.hold,
                start=fitted,
                max_frames=args.max_frames,
                on_frame=on_frame,
            )
    finally:
        if trace_file is not None:
            trace_file.close()
    # The settings are this camera's from now on: controls it lacks are not kept (a webcam's
    # red/blue balance stays the camera's own), and the record says which camera it was.
    settings = result.settings.merged_over(fitted)
    calibrated = dataclasses.replace(config, camera=settings, calibrated_on=record)
    save_config(calibrated, path)
    s = result.settings
    print(
        f"calibrated in {result.converged_at} frame{'s' if result.converged_at != 1 else ''} "
        f"(held {args.hold}): exposure {s.exposure}, gain {s.gain}, "
        f"{_white_balance_text(s.as_dict())}; written to {path}"
    )
    if not hint and result.model_disagreement is not None:  # one line, not two
        print(
            f"camctl: {disagreement_hint(result.model_disagreement, tuning, args)}", file=sys.stderr
        )
    if args.plot:  # after the save: a picture that fails loses no calibration
        from vision.plots import plot_calibration

        t = tuning
        plot_calibration(
            result.trace,
            args.plot,
            msv_target=t.exposure.target,
            msv_band=t.exposure.band,
            uv_target=t.white_balance.target,
            uv_band=t.white_balance.band,
        )
    return 0


def disagreement_hint(answer: float, tuning: Tuning, args: argparse.Namespace) -> str:
    """One line when the picture answered an exposure step unlike the tuning's model."""
    low, high = tuning.plant.mismatch
    which = f"the tuning {args.tuning}" if args.tuning else "the packaged tuning"
    return (
        f"the picture answered an exposure step with {answer:.2f}x the change {which}'s camera "
        f"model predicts (it allows {low:.2f}..{high:.2f}x): calibrating may take longer; "
        f'model this camera once with: camctl identify --camera "{args.camera}" --then-tune '
        "tuning.toml, then calibrate with --tuning tuning.toml"
    )


def model_hint(tuning: Tuning, camera: hal.Camera, args: argparse.Namespace) -> str:
    """One line when the tuning's camera model was identified on another camera than this
    one: what to run once for this camera (empty when it is this camera's, or a tuning file
    does not say which camera it models)."""
    if tuning.identified_on is None or tuning.identified_on == camera_identity(camera.info):
        return ""
    backend, card, _ = tuning.identified_on
    which = f"the tuning {args.tuning}" if args.tuning else "the packaged tuning"
    return (
        f"{which} models {card or 'another camera'} ({backend}), not this camera "
        f"({camera.info.card or camera.info.driver}): calibrating may take longer; model this "
        f'one once with: camctl identify --camera "{args.camera}" --then-tune tuning.toml, '
        "then calibrate with --tuning tuning.toml"
    )


def _white_balance_text(settings: dict) -> str:
    """How the white is balanced: red/blue gains, a colour temperature, or the camera's own."""
    if settings.get("red_balance") is not None:
        return f"red {settings['red_balance']} blue {settings.get('blue_balance')}"
    if settings.get("white_balance_temperature") is not None and not settings.get(
        "auto_white_balance"
    ):
        return f"white balance {settings['white_balance_temperature']} K"
    return "white balance left to the camera"


STARTS = ("config", "current", "zeros", "max")


def _start_settings(start: str, camera, config) -> hal.CameraSettings | None:
    """Where calibration starts: the config's settings (the thesis's way), the camera's current
    ones (after its auto mode, say), or every loop control at its minimum or maximum."""
    if start == "config":
        return None
    if start == "current":
        return camera.settings
    infos = camera.control_info()
    names = ("exposure", "gain", "red_balance", "blue_balance")
    pick = (lambda i: i.minimum) if start == "zeros" else (lambda i: i.maximum)
    return config.camera.replace(**{n: pick(infos[n]) for n in names if n in infos})


def _identify(args: argparse.Namespace) -> int:
    from camera_ctl.identify import excite, identify
    from camera_ctl.plant import save_plant

    path = Path(args.config) if args.config else None
    config = load_config(path) if path is not None else default_config()

    def on_phase(phase: str, frames: int) -> None:
        print(f"camctl identify: {phase} (frame {frames})", file=sys.stderr, flush=True)

    with hal.open_camera(args.camera) as camera:
        observations, delays = excite(camera, config, max_frames=args.max_frames, on_phase=on_phase)
        found = identify(observations, delays, camera.control_info(), camera.info.fps)
        identity = camera_identity(camera.info)
    p = found.plant
    save_plant(
        p,
        args.out,
        comment=f"Identified on {args.camera} in {found.frames} frames.",
        identified_on=identity,
    )
    report = {
        "frames": found.frames,
        "tone_residual_luma": round(found.tone_residual, 3),
        "notes": found.notes,
        "plant": dataclasses.asdict(p),
    }
    if args.json:
        print(json.dumps(report))
        return 0
    print(
        f"identified in {found.frames} frames: delays exposure {p.exposure_delay}, gain "
        f"{p.gain_delay}, red/blue {p.balance_delay} frame(s); tone curve gamma {p.gamma:.2f} "
        f"with black level {p.black_level:.4f} (fit to {found.tone_residual:.2f} grey "
        f"levels); gain {p.gain_factors[-1]:.2f}x at code {p.gain_codes[-1]:.0f}"
        + (f" in steps of {p.gain_quantum:g}" if p.gain_quantum else "")
        + f"; red/blue gain proportional to code + {p.red_offset:.1f} / + {p.blue_offset:.1f}"
        + (
            f"; flicker {p.flicker_hz:.0f} Hz, depth {100 * p.flicker_depth:.1f} %"
            if p.flicker_depth
            else "; no flicker seen"
        )
        + (
            f" (an exposure code is {1e6 * p.exposure_unit_s:.1f} us: whole periods of the "
            f"light are multiples of {p.flicker_period_codes:.1f})"
            if p.flicker_period_codes
            else ""
        )
        + f"; MSV model mismatch {p.mismatch[0]:.2f}..{p.mismatch[1]:.2f}"
    )
    for note in found.notes:
        print(f"camctl identify: {note}", file=sys.stderr)
    if args.then_tune is None:
        print(f"wrote {args.out}; next: camctl tune --plant {args.out} --out tuning.toml")
        return 0
    print(f"wrote {args.out}")
    return _design(args.out, args.then_tune, None, args)


def _design(plant_path: str, out: str | None, plot: str | None, args: argparse.Namespace) -> int:
    """``camctl tune``'s work (and ``camctl identify --then-tune``'s): the PI gains for the
    model in ``plant_path``, from the tuning ``args.tuning`` (or the packaged one)."""
    from camera_ctl.design import plot_steps, tune
    from camera_ctl.plant import read_plant_file

    base = load_tuning(args.tuning)
    plant, identified_on = read_plant_file(plant_path)
    tuning, exposure, white, notes = tune(
        plant,
        base,
        max_pole=args.max_pole,
        max_overshoot=args.max_overshoot,
        accept_best=args.accept_best,
        delays=args.delays,
    )
    # The camera modelled is the plant file's, never the base tuning's.
    tuning = dataclasses.replace(tuning, identified_on=identified_on)
    for note in notes:
        print(f"camctl tune: accepted a design that misses a bound: {note}", file=sys.stderr)
    plant = tuning.plant
    print(
        f"plant: delays exposure {plant.exposure_delay}, gain {plant.gain_delay}, red/blue "
        f"{plant.balance_delay}; gamma {plant.gamma:.2f}, black level {plant.black_level:.4f}; "
        f"MSV-change mismatch {plant.mismatch[0]:.2f}..{plant.mismatch[1]:.2f}"
    )
    for name, d in (("exposure", exposure), ("white balance", white)):
        print(
            f"{name}: kp {d.kp:.3f} ki {d.ki:.3f}; predicted settling {d.settling_frames} "
            f"frames, overshoot {100 * d.overshoot:.1f} %, largest pole {d.max_pole:.2f}"
        )
    if out:
        save_tuning(tuning, out, comment=f"Designed for {plant_path}.")
        print(f"wrote {out}")
    if plot:
        plot_steps(plot, tuning)
        print(f"saved the step responses to {plot}")
    return 0


def _tune(args: argparse.Namespace) -> int:
    return _design(args.plant, args.out, args.plot, args)


def _delay_range(text: str) -> tuple[int, int]:
    """An ``argparse`` type: ``LOW-HIGH`` frames of delay, 1 <= LOW <= HIGH <= 4."""
    low, _, high = text.partition("-")
    try:
        pair = (int(low), int(high or low))
    except ValueError:
        pair = (0, 0)
    if not 1 <= pair[0] <= pair[1] <= 4:
        raise argparse.ArgumentTypeError(
            f"expected a delay range LOW-HIGH in frames, 1 <= LOW <= HIGH <= 4, got {text!r}"
        )
    return pair


def _number_type(accepts: Callable[[float], bool], expected: str) -> Callable[[str], float]:
    """An ``argparse`` type: a number that ``accepts`` takes (NaN never is), else the error
    ``expected ..., got ...``."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not accepts(value):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
        return value

    return parse


_fraction = _number_type(lambda v: 0 < v < 1, "a number between 0 and 1")
_frame_rate = _number_type(lambda v: 0 < v <= 1000, "frames a second in (0, 1000]")


def _daemon(args: argparse.Namespace) -> int:
    from camera_ctl.continuous import ContinuousCalibration
    from camera_ctl.service import serve

    path = Path(args.config) if args.config else None

    def load():
        return load_config(path) if path is not None else default_config()

    config = load()
    tuning = load_tuning(args.tuning)
    socket_path = Path(args.socket) if args.socket else camctl_socket_path()
    with contextlib.ExitStack() as stack:
        camera = stack.enter_context(hal.open_camera(args.camera))
        # The service writes its own start (auto modes off); here only what to tell the user.
        for text in config_notes(camera, config, force=args.force)[1]:
            print(f"camctl: {text}", file=sys.stderr)
        calibration = ContinuousCalibration(
            camera.control_info(),
            config,
            tuning,
            white=args.white,
            camera=camera_identity(camera.info),
        )
        publish = None
        if args.rtdb is not None:
            from camera_ctl.rtdb_board import DaemonBoard

            board = DaemonBoard(args.rtdb)
            stack.callback(board.close)
            publish = board.publish
        print(f"camctl daemon on {args.camera}, control socket {socket_path}", flush=True)
        count = serve(
            camera,
            calibration,
            socket_path,
            frames=args.frames,
            reload=load,
            max_fps=args.fps,
            on_status=publish,
        )
    print(f"stopped after {count} frames ({calibration.status()['state']})")
    return 0


def _client(args: argparse.Namespace) -> int:
    from camera_ctl.service import send

    socket_path = Path(args.socket) if args.socket else camctl_socket_path()
    request = {"command": args.command}
    if args.command == "set":
        control, sep, value = args.assignment.partition("=")
        if not sep or not control or not value:
            raise UsageError(
                f"expected CONTROL=VALUE (for example gain=40 or gain=auto), "
                f"got {args.assignment!r}"
            )
        request.update(control=control, value=value)
    reply = send(socket_path, request)
    if not reply.get("ok"):
        raise ServiceError(reply.get("error", "the daemon refused the command"))
    reply.pop("ok")
    print(json.dumps(reply, indent=1) if args.json else _describe_status(reply))
    return 0


def _describe_status(status: dict) -> str:
    s = status.get("settings") or {}
    text = f"{status['state']}"
    if status.get("reason"):
        text += f" ({status['reason']})"
    if status.get("msv") is not None:
        text += f": MSV {status['msv']:.2f}"
    if status.get("u") is not None:
        text += f", U {status['u']:.1f}, V {status['v']:.1f}"
    if s:
        text += (
            f"; exposure {s.get('exposure')}, gain {s.get('gain')}, red "
            f"{s.get('red_balance')}, blue {s.get('blue_balance')}"
        )
    if status.get("overrides"):
        text += "; held: " + ", ".join(f"{k}={v}" for k, v in status["overrides"].items())
    return text


def _add_design_options(parser: argparse.ArgumentParser) -> None:
    """What the loop design takes (``camctl tune``, ``camctl identify --then-tune``)."""
    parser.add_argument("--tuning", help="tuning to start from (default: the packaged one)")
    parser.add_argument(
        "--max-pole",
        type=_fraction,
        default=0.95,
        help="largest closed-loop pole magnitude allowed over the model's uncertainty "
        "(default 0.95)",
    )
    parser.add_argument(
        "--max-overshoot",
        type=_fraction,
        default=0.10,
        help="largest step overshoot allowed, a fraction (default 0.10)",
    )
    parser.add_argument(
        "--accept-best",
        action="store_true",
        help="when no gains meet the bounds, write the best stable design (and say what it "
        "misses) instead of failing",
    )
    parser.add_argument(
        "--delays",
        type=_delay_range,
        metavar="LOW-HIGH",
        help="the delay is not known, only its range (for a tuning meant for cameras not "
        "identified yet): the loops assume HIGH frames and the design holds for each",
    )


def _add_calibrate_command(commands: Any) -> None:
    """``camctl calibrate``: the one-shot calibration."""
    cal = commands.add_parser("calibrate", help="calibrate exposure, gain and white balance")
    cal.add_argument("--camera", default=DEFAULT_CAMERA, help=f"default {DEFAULT_CAMERA}")
    cal.add_argument(
        "--config",
        default=DEFAULT_CONFIG,
        help=f"config file to calibrate and update (default {DEFAULT_CONFIG}; "
        "made from the packaged default if missing)",
    )
    cal.add_argument("--tuning", help="tuning file (default: the packaged sim-nao.toml)")
    cal.add_argument("--trace", help="write a JSON-lines trace of every frame here")
    cal.add_argument(
        "--plot", metavar="FILE", help="draw the run: MSV and U/V with their bands, the writes"
    )
    cal.add_argument(
        "--start",
        choices=STARTS,
        default="config",
        help="where to start: the config's settings (default), the camera's "
        "current ones, or the loop controls all at minimum or maximum",
    )
    cal.add_argument(
        "--hold",
        type=positive_int,
        default=5,
        help="frames both loops must stay in band (default 5)",
    )
    cal.add_argument("--max-frames", type=positive_int, default=60)
    cal.add_argument("--verbose", action="store_true", help="one line per frame even off a TTY")
    cal.set_defaults(run=_calibrate)


def _add_identify_command(commands: Any) -> None:
    """``camctl identify``: the camera driven through an excitation and modelled."""
    ident = commands.add_parser(
        "identify", help="drive the camera through an excitation, write its model"
    )
    ident.add_argument("--camera", default=DEFAULT_CAMERA, help=f"default {DEFAULT_CAMERA}")
    ident.add_argument(
        "--config",
        help="config file: start exposure, white-reference rectangle (default: the packaged one)",
    )
    ident.add_argument(
        "--out", default="plant.toml", help="camera model file to write (default plant.toml)"
    )
    ident.add_argument(
        "--max-frames",
        type=positive_int,
        default=IDENTIFY_FRAMES,
        help=f"stop with an error rather than take more frames (default {IDENTIFY_FRAMES})",
    )
    ident.add_argument("--json", action="store_true", help="print the model as JSON")
    ident.add_argument(
        "--then-tune",
        nargs="?",
        const="tuning.toml",
        metavar="FILE",
        help="then design the loops for the model as camctl tune does and write the tuning to "
        "FILE (default tuning.toml): a new camera's first run in one command",
    )
    _add_design_options(ident)
    ident.set_defaults(run=_identify)


def _add_tune_command(commands: Any) -> None:
    """``camctl tune``: the loops designed for a camera model."""
    tune = commands.add_parser("tune", help="design the PI gains for a camera model")
    tune.add_argument("--plant", required=True, help="camera model from camctl identify")
    tune.add_argument("--out", help="write the new tuning file here")
    tune.add_argument("--plot", help="save the exposure loop's step responses (PNG)")
    _add_design_options(tune)
    tune.set_defaults(run=_tune)


def _add_daemon_command(commands: Any) -> None:
    """``camctl daemon``: continuous calibration behind a control socket."""
    daemon = commands.add_parser("daemon", help="continuous calibration with a control socket")
    daemon.add_argument(
        "--camera",
        default="sim://spl?scenario=lighting-step",
        help="camera URI (default sim://spl?scenario=lighting-step)",
    )
    daemon.add_argument(
        "--config", help="config file (default: the packaged one); SIGHUP re-reads it"
    )
    daemon.add_argument("--tuning", help="tuning file (default: the packaged sim-nao.toml)")
    daemon.add_argument(
        "--white",
        choices=("rect", "lut", "none"),
        default="lut",
        help="white reference: the config's rectangle, the pixels the colour "
        "table calls white (default), or none (exposure only)",
    )
    daemon.add_argument(
        "--socket",
        help="control socket path (default $XDG_RUNTIME_DIR/camctl.sock or "
        "/tmp/camctl-UID/camctl.sock)",
    )
    daemon.add_argument("--frames", type=positive_int, help="stop after N frames")
    daemon.add_argument(
        "--rtdb",
        type=positive_int,
        metavar="AGENT",
        help="publish the daemon's state to the robot's real-time database as agent AGENT",
    )
    daemon.add_argument(
        "--fps",
        type=_frame_rate,
        default=30.0,
        help="at most this many frames a second (default 30; the camera may deliver fewer)",
    )
    add_force_option(daemon)
    daemon.set_defaults(run=_daemon)


def _add_clients_command(commands: Any) -> None:
    """``camctl status|lock|unlock|set``: requests to the daemon."""
    for name, summary in (
        ("status", "the daemon's state, settings, MSV, U and V"),
        ("lock", "keep every control as it is"),
        ("unlock", "resume automatic control"),
        ("set", "hold one control (CONTROL=VALUE) or release it (CONTROL=auto)"),
    ):
        client = commands.add_parser(name, help=summary)
        if name == "set":
            client.add_argument("assignment", metavar="CONTROL=VALUE")
        client.add_argument("--socket", help="control socket path")
        client.add_argument("--json", action="store_true", help="print the reply as JSON")
        client.set_defaults(run=_client)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="camctl",
        description="Camera self-calibration "
        "(thesis section 4.4); runs without hardware on sim://.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_calibrate_command(commands)
    _add_identify_command(commands)
    _add_tune_command(commands)
    _add_daemon_command(commands)
    _add_clients_command(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    return run(
        build_parser(),
        argv,
        errors=(ValueError,),
        interrupted="interrupted; the config file is unchanged",
    )


if __name__ == "__main__":
    raise SystemExit(main())
