"""The adaptive TDMA round of a team (thesis section 3.5, after CAMBADA's adaptive TDMA).

The team update period ``Ttup`` is divided into one slot per agent running; each agent sends
one frame at the start of its slot. Three rules make the round adapt:

* **Who runs.** An agent is running while it has been heard within the last ``silent_rounds``
  rounds; the slots are re-formed (their number and each agent's index, by agent number)
  whenever one joins or falls silent.
* **Phase.** Each frame heard says when its sender's slot began by the sender's clock as seen
  here. Its offset from where this agent expects that slot is how far this agent's round is
  off the team's; once a round, the round start moves by half the median of the offsets
  heard. So the agents' slots spread evenly whoever started first, and when delays hit every
  frame of a round, every agent's round moves later with them, which is the thesis's Fig. 3.10.
* **Reserve.** A slot's frame must go out within its first ``send_within`` share, so a late
  frame never runs into the next agent's slot; one that would is sent in the next round.

Times are nanoseconds on one monotonic clock; nothing here sleeps or touches a socket
(``rtdb.comm`` does), so the schedule is tested on simulated time.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass, field


@dataclass
class Round:
    """One agent's view of the team's round."""

    agent: int
    period_ns: int = 100_000_000
    silent_rounds: int = 10
    start_ns: int = 0  # this agent's current round start
    heard_ns: dict[int, int] = field(default_factory=dict)  # agent -> when last heard
    offsets_ns: list[int] = field(default_factory=list)  # heard this round
    reforms: int = 0  # times the slots were re-formed
    _running: list[int] = field(default_factory=list)

    def active(self, now_ns: int) -> list[int]:
        """The agents running: this one, and those heard within ``silent_rounds`` rounds."""
        horizon = now_ns - self.silent_rounds * self.period_ns
        return sorted({self.agent, *(a for a, t in self.heard_ns.items() if t >= horizon)})

    def slot_ns(self, agent: int, now_ns: int) -> int:
        """Where ``agent``'s slot begins in this round, by this agent's clock."""
        running = self.active(now_ns)
        return self.start_ns + running.index(agent) * self.period_ns // len(running)

    def next_send_ns(self, now_ns: int) -> int:
        """When this agent's next slot begins (at or after ``now_ns``)."""
        running = self.active(now_ns)
        if running != self._running:
            if self._running:
                self.reforms += 1
            self._running = running
            self.offsets_ns.clear()  # measured against the old slots
        while True:
            at = self.slot_ns(self.agent, now_ns)
            if at >= now_ns:
                return at
            self.advance()

    def advance(self) -> None:
        """On to the next round: apply the phase correction of the frames heard in this one."""
        if self.offsets_ns:
            self.start_ns += int(statistics.median(self.offsets_ns)) // 2
        self.offsets_ns.clear()
        self.start_ns += self.period_ns

    def since_slot_ns(self, agent: int, now_ns: int) -> int:
        """How long ago ``agent``'s latest slot began, as this agent's round places it: the
        time a frame heard now spent between being sent and arriving (0 for an agent not yet
        in the slots).

        A frame read later than its slot's length after it began (a receiver or a network
        busy for that long) still spent that long: up to half a round it counts whole. Read
        in the round's second half, it was sent a little before its slot as this agent
        places it (the two rounds' phases are not yet one): no time in flight."""
        if agent not in self.active(now_ns):
            return 0
        since = (now_ns - self.slot_ns(agent, now_ns)) % self.period_ns
        return since if since < self.period_ns // 2 else 0

    def heard(self, agent: int, at_ns: int) -> None:
        """A frame from ``agent`` arrived at ``at_ns`` (sent at its slot's start)."""
        before = self.active(at_ns)
        self.heard_ns[agent] = at_ns
        if self.active(at_ns) != before:
            return  # the slots change at the next send: this frame says nothing of them
        offset = at_ns - self.slot_ns(agent, at_ns)
        half = self.period_ns // 2  # an offset is the nearest round's
        offset = (offset + half) % self.period_ns - half
        self.offsets_ns.append(offset)
