"""A robot described by a file: which servo is which joint, and how it is mounted.

The description (TOML, as pypot's robot configs do in JSON) names each joint, its servo id, an
``offset`` (degrees from the servo's centre to the joint's zero), a ``direction`` (+1, or -1
for a servo mounted mirrored) and joint ``limits`` in degrees::

    format = "humanoid-vision-robot"
    version = 1
    name = "Bioloid humanoid"

    [servos.head_pan]
    id = 19
    offset = 0.0
    direction = 1
    limits = [-90.0, 90.0]

``Robot`` drives the joints through a ``hal.servo.ServoBus``: a whole pose in one SYNC_WRITE,
positions read back joint by joint (AX servos have no sync read).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from common.datafile import Checker, parse_toml
from hal.errors import HalError
from hal.servo import ServoBus

FORMAT = "humanoid-vision-robot"


class RobotDescriptionError(HalError, ValueError):
    """A robot description file is malformed; the message names the file and the field."""


class JointLimitError(HalError, ValueError):
    """A pose asks a joint to go beyond its limits."""


@dataclass(frozen=True, slots=True)
class Joint:
    name: str
    id: int
    offset: float = 0.0
    direction: int = 1
    limits: tuple[float, float] = (-150.0, 150.0)

    def to_servo(self, angle: float) -> float:
        """Joint angle (degrees) -> servo goal position (degrees from the servo's centre)."""
        lo, hi = self.limits
        if not lo <= angle <= hi:
            raise JointLimitError(
                f"joint {self.name!r}: {angle:.1f} deg is outside its limits {lo:g}..{hi:g}"
            )
        return self.direction * angle + self.offset

    def from_servo(self, position: float) -> float:
        return (position - self.offset) * self.direction


@dataclass(frozen=True)
class RobotDescription:
    name: str
    joints: dict[str, Joint]
    baudrate: int = 1_000_000

    @property
    def ids(self) -> list[int]:
        return sorted(j.id for j in self.joints.values())


def load_robot_description(path: str | Path) -> RobotDescription:
    """Read and check a description file (see the module docstring)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise RobotDescriptionError(f"cannot read {path}: {exc.strerror}") from None
    return parse_robot_description(parse_toml(text, str(path), RobotDescriptionError), str(path))


_TOP_KEYS = ("format", "version", "name", "baudrate", "servos")
_SERVO_KEYS = ("id", "offset", "direction", "limits")


def parse_robot_description(data: Mapping[str, Any], source: str) -> RobotDescription:
    """Check decoded description data (see the module docstring) and build the description."""
    check = Checker(source, RobotDescriptionError)
    top = check.table(data, "top level", _TOP_KEYS)
    if top.get("format") != FORMAT or top.get("version") != 1:
        raise check.fail(
            "format",
            f"found format {top.get('format')!r} version {top.get('version')!r}",
            f'start the file with format = "{FORMAT}" and version = 1',
        )
    servos = top.get("servos")
    if not isinstance(servos, Mapping) or not servos:
        raise check.fail("servos", "no servos", "describe each joint as a [servos.NAME] table")
    joints: dict[str, Joint] = {}
    seen: dict[int, str] = {}
    for name, entry in servos.items():
        where = f"servos.{name}"
        entry = check.table(entry, where, _SERVO_KEYS)
        if "id" not in entry:
            raise check.fail(f"{where}.id", "missing", "give the servo's id, 0..253")
        servo_id = check.integer(entry["id"], f"{where}.id", 0, 253)
        if servo_id in seen:
            raise check.fail(
                f"{where}.id", f"id {servo_id} is also {seen[servo_id]!r}", "give each its own id"
            )
        seen[servo_id] = name
        direction = entry.get("direction", 1)
        if direction not in (1, -1) or isinstance(direction, bool):
            raise check.fail(
                f"{where}.direction", f"{direction!r}", "1, or -1 for a mirrored servo"
            )
        offset = check.number(entry.get("offset", 0.0), f"{where}.offset", -150, 150, " degrees")
        limits = entry.get("limits", [-150.0, 150.0])
        if not (isinstance(limits, list) and len(limits) == 2):
            raise check.fail(f"{where}.limits", f"{limits!r}", "[low, high] in degrees")
        low, high = (check.number(v, f"{where}.limits", -150, 150, " degrees") for v in limits)
        if not low < high:
            raise check.fail(f"{where}.limits", f"{limits!r}", "[low, high] with low < high")
        joints[name] = Joint(name, servo_id, offset, direction, (low, high))
    baudrate = check.integer(top.get("baudrate", 1_000_000), "baudrate", 9600, 4_500_000, " bps")
    return RobotDescription(str(top.get("name", source)), joints, baudrate)


class Robot:
    """Joints of a described robot on a servo bus.

    Parameters
    ----------
    bus : ServoBus
        The servos.
    description : RobotDescription
        Which joint is which servo.
    """

    def __init__(self, bus: ServoBus, description: RobotDescription) -> None:
        self.bus = bus
        self.description = description
        self.joints = description.joints

    def start(self, speed_deg_s: float = 0.0) -> None:
        """Prepare every servo: return delay 0 (the factory's 500 us makes polling slow: pypot
        does the same), moving speed (0 = as fast as it goes), torque on."""
        ids = self.description.ids
        for servo_id in ids:
            self.bus.write(servo_id, "return_delay", 0)
        self.bus.sync_write("moving_speed", dict.fromkeys(ids, speed_deg_s))
        self.bus.sync_write("torque_enable", dict.fromkeys(ids, 1))
        # A SYNC_WRITE has no reply; a read behind them returns only once the bus has handled
        # them, so nothing sent next (the first pose) can be taken for them or overtake them.
        self.bus.read(ids[-1], "torque_enable")

    def relax(self) -> None:
        """Torque off on every servo."""
        self.bus.sync_write("torque_enable", dict.fromkeys(self.description.ids, 0))

    def set_pose(self, pose: Mapping[str, float]) -> None:
        """Send joint angles (degrees) as one SYNC_WRITE of goal positions.

        Raises
        ------
        JointLimitError
            An angle is beyond its joint's limits (nothing is sent then).
        KeyError
            A joint the robot does not have.
        """
        unknown = set(pose) - set(self.joints)
        if unknown:
            raise KeyError(
                f"unknown joint {', '.join(sorted(unknown))}; this robot has "
                f"{', '.join(self.joints)}"
            )
        goals = {self.joints[n].id: self.joints[n].to_servo(a) for n, a in pose.items()}
        self.bus.sync_write("goal_position", goals)

    def loads(self, names: list[str] | None = None) -> dict[str, float]:
        """Present loads in percent of each servo's maximum torque (sign: the direction it is
        pushed, as the servo reports it), read servo by servo."""
        chosen = names or list(self.joints)
        raw = self.bus.read_many([self.joints[n].id for n in chosen], "present_load")
        return {n: float(raw[self.joints[n].id]) for n in chosen}

    def positions(self, names: list[str] | None = None) -> dict[str, float]:
        """Present joint angles in degrees, read servo by servo."""
        chosen = names or list(self.joints)
        raw = self.bus.read_many([self.joints[n].id for n in chosen], "present_position")
        return {n: self.joints[n].from_servo(raw[self.joints[n].id]) for n in chosen}
