"""A walking gait for the Bioloid humanoid: joint poses for one step at a time.

One step swings one leg while the other stands, in four poses (degrees, joint space of
``bioloid/data/bioloid-humanoid.toml``):

0. both feet down, the swing leg behind (hip pitch ``-a``), the stance leg ahead (``+a``);
1. weight onto the stance leg (hip and ankle roll), the swing leg's knee bent: foot lifted;
2. mid-swing: both hip pitches at 0 (the stance leg has carried the body ``a`` forward);
3. the swing leg ahead (``+a``) and put down, the stance leg behind (``-a``).

Turning uses the hip yaw the same way: the stance leg's yaw goes from ``+t`` to ``-t`` while its
foot is planted, which turns the body by ``2t``. The stride ``a`` and turn ``t`` per step come
from the command; ``hal.robot_description.Robot.set_pose`` sends each pose in one SYNC_WRITE.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hal.robots.bioloid import LEG_LENGTH_M

#: Hip-to-ankle length of a Bioloid leg, metres.
MAX_STRIDE_DEG = 8.0  # 2 a L = 4.5 cm a step
MAX_TURN_DEG = 10.0  # 2 t = 20 degrees a step
LIFT_KNEE_DEG = 30.0
SWAY_DEG = 8.0
STANDING_KNEE_DEG = 20.0  # a slight crouch


@dataclass(frozen=True, slots=True)
class WalkCommand:
    """``forward`` in [-1, 1] of the longest stride (negative: backwards); ``turn`` in [-1, 1]
    of the fastest turn (positive: left)."""

    forward: float = 0.0
    turn: float = 0.0

    @property
    def is_standing(self) -> bool:
        return self.forward == 0 and self.turn == 0

    def metres_per_step(self) -> float:
        return 2 * math.radians(MAX_STRIDE_DEG * self.forward) * LEG_LENGTH_M

    def radians_per_step(self) -> float:
        return 2 * math.radians(MAX_TURN_DEG * self.turn)


def standing_pose() -> dict[str, float]:
    return {
        **{f"{s}_hip_pitch": STANDING_KNEE_DEG / 2 for s in "rl"},
        **{f"{s}_knee": STANDING_KNEE_DEG for s in "rl"},
        **{f"{s}_ankle_pitch": -STANDING_KNEE_DEG / 2 for s in "rl"},
        **{f"{s}_{j}": 0.0 for s in "rl" for j in ("hip_yaw", "hip_roll", "ankle_roll")},
    }


def _leg(side: str, pitch: float, yaw: float, lift: float, roll: float) -> dict[str, float]:
    base = STANDING_KNEE_DEG / 2
    return {
        f"{side}_hip_pitch": base + pitch + lift / 2,
        f"{side}_knee": STANDING_KNEE_DEG + lift,
        f"{side}_ankle_pitch": -base - pitch - lift / 2,
        f"{side}_hip_yaw": yaw,
        f"{side}_hip_roll": roll,
        f"{side}_ankle_roll": -roll,
    }


def step_poses(command: WalkCommand, swing: str) -> list[dict[str, float]]:
    """The four poses of one step with the ``swing`` leg (``"r"`` or ``"l"``)."""
    if swing not in ("r", "l"):
        raise ValueError(f"swing leg {swing!r}: expected 'r' or 'l'")
    stance = "l" if swing == "r" else "r"
    a = MAX_STRIDE_DEG * min(max(command.forward, -1.0), 1.0)
    t = MAX_TURN_DEG * min(max(command.turn, -1.0), 1.0)
    sway = SWAY_DEG if stance == "l" else -SWAY_DEG
    lift = 0.0 if command.is_standing else LIFT_KNEE_DEG
    phases = (  # swing pitch, swing yaw, swing lift, stance pitch, stance yaw, sway
        (-a, -t, 0.0, a, t, 0.0),
        (-a, -t, lift, a, t, sway),
        (0.0, 0.0, lift, 0.0, 0.0, sway),
        (a, t, 0.0, -a, -t, 0.0),
    )
    return [
        {**_leg(swing, sp, sy, sl, sw), **_leg(stance, tp, ty, 0.0, sw)}
        for sp, sy, sl, tp, ty, sw in phases
    ]
