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

import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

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
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise RobotDescriptionError(f"cannot read {path}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise RobotDescriptionError(f"{path}: not valid TOML ({exc})") from None
    return parse_robot_description(data, str(path))


def parse_robot_description(data: Mapping[str, Any], source: str) -> RobotDescription:
    def fail(field: str, problem: str) -> RobotDescriptionError:
        return RobotDescriptionError(f"{source}: {field}: {problem}")

    if data.get("format") != FORMAT or data.get("version") != 1:
        raise fail("format", f'expected format = "{FORMAT}" and version = 1')
    servos = data.get("servos")
    if not isinstance(servos, dict) or not servos:
        raise fail("servos", "no [servos.NAME] tables")
    joints: dict[str, Joint] = {}
    seen: dict[int, str] = {}
    for name, entry in servos.items():
        where = f"servos.{name}"
        unknown = set(entry) - {"id", "offset", "direction", "limits"}
        if unknown:
            raise fail(where, f"unknown key {', '.join(sorted(unknown))}")
        servo_id = entry.get("id")
        if not isinstance(servo_id, int) or not 0 <= servo_id <= 253:
            raise fail(f"{where}.id", "an integer 0..253 is required")
        if servo_id in seen:
            raise fail(f"{where}.id", f"id {servo_id} is also {seen[servo_id]!r}")
        seen[servo_id] = name
        direction = entry.get("direction", 1)
        if direction not in (1, -1):
            raise fail(f"{where}.direction", "1 or -1")
        offset = entry.get("offset", 0.0)
        if not isinstance(offset, int | float) or not -150 <= offset <= 150:
            raise fail(f"{where}.offset", "degrees in -150..150")
        limits = entry.get("limits", [-150.0, 150.0])
        if (
            not isinstance(limits, list)
            or len(limits) != 2
            or not all(isinstance(v, int | float) for v in limits)
            or not limits[0] < limits[1]
        ):
            raise fail(f"{where}.limits", "[low, high] in degrees with low < high")
        joints[name] = Joint(name, servo_id, float(offset), direction, (limits[0], limits[1]))
    return RobotDescription(str(data.get("name", source)), joints, int(data.get("baudrate", 1e6)))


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

    def positions(self, names: list[str] | None = None) -> dict[str, float]:
        """Present joint angles in degrees, read servo by servo."""
        chosen = names or list(self.joints)
        raw = self.bus.read_many([self.joints[n].id for n in chosen], "present_position")
        return {n: self.joints[n].from_servo(raw[self.joints[n].id]) for n in chosen}
