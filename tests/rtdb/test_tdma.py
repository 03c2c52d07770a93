"""The adaptive TDMA round on simulated time: a team of four, one leaving and coming back,
delays on every frame, lost frames."""

from __future__ import annotations

import numpy as np

from rtdb.tdma import Round

MS = 1_000_000
PERIOD = 100 * MS


def run_team(agents, rounds, *, starts=None, latency_ns=200_000, drop=0.0, down=None, seed=0):
    """Every agent sends at its slot; the others hear it ``latency_ns`` later unless the frame
    is dropped. ``down``: {agent: (from_round, to_round)} while it is off. Returns the send
    times of each agent."""
    rng = np.random.default_rng(seed)
    starts = starts or {a: int(rng.integers(0, PERIOD)) for a in agents}
    team = {a: Round(a, PERIOD, start_ns=starts[a]) for a in agents}
    sends = {a: [] for a in agents}
    pending = []  # (arrival, receiver, sender)
    nxt = {a: team[a].next_send_ns(0) for a in agents}
    end = rounds * PERIOD
    while True:
        a = min(nxt, key=nxt.get)
        now = nxt[a]
        if now > end:
            break
        for arrival, receiver, sender in sorted(p for p in pending if p[0] <= now):
            team[receiver].heard(sender, arrival)
        pending = [p for p in pending if p[0] > now]
        off = down and a in down and down[a][0] * PERIOD <= now < down[a][1] * PERIOD
        if not off:
            sends[a].append(now)
            for b in agents:
                if b != a and not (
                    down and b in down and down[b][0] * PERIOD <= now < down[b][1] * PERIOD
                ):
                    if rng.uniform() >= drop:
                        pending.append((now + latency_ns, b, a))
        elif down[a][1] * PERIOD <= now + PERIOD:
            team[a] = Round(a, PERIOD, start_ns=now)  # it comes back knowing nothing
        team[a].advance()
        nxt[a] = team[a].next_send_ns(now + 1)
    return sends, team


def gaps_in(sends, lo_ns, hi_ns):
    times = sorted(t for ts in sends.values() for t in ts if lo_ns <= t < hi_ns)
    return np.diff(times)


def test_four_agents_spread_their_slots_evenly_whoever_started_first():
    sends, _ = run_team([1, 2, 3, 4], 60)
    gaps = gaps_in(sends, 40 * PERIOD, 60 * PERIOD)
    # Steady state: one send every Ttup/4, within a millisecond, and no two at once.
    assert np.abs(gaps - PERIOD / 4).max() < 1 * MS, gaps / MS
    assert gaps.min() > 20 * MS


def test_slots_re_form_when_an_agent_falls_silent_and_when_it_comes_back():
    sends, team = run_team([1, 2, 3, 4], 120, down={3: (40, 80)})
    # Silent for 10 rounds, then three slots of a third of the round each.
    three = gaps_in({a: t for a, t in sends.items() if a != 3}, 60 * PERIOD, 80 * PERIOD)
    assert np.abs(three - PERIOD / 3).max() < 1 * MS, three / MS
    # Back from round 80: four even slots again within ten rounds.
    four = gaps_in(sends, 95 * PERIOD, 120 * PERIOD)
    assert np.abs(four - PERIOD / 4).max() < 1 * MS, four / MS
    assert team[1].reforms >= 2


def test_a_delay_on_every_frame_moves_the_whole_round_and_keeps_the_spacing():
    sends, _ = run_team([1, 2, 3, 4], 60, latency_ns=7 * MS)
    gaps = gaps_in(sends, 40 * PERIOD, 60 * PERIOD)
    assert np.abs(gaps - PERIOD / 4).max() < 2 * MS, gaps / MS


def test_a_fifth_of_the_frames_lost_still_leaves_the_slots_apart():
    sends, _ = run_team([1, 2, 3, 4], 80, drop=0.2, seed=3)
    gaps = gaps_in(sends, 50 * PERIOD, 80 * PERIOD)
    assert gaps.min() > 20 * MS and np.abs(gaps - PERIOD / 4).max() < 2 * MS


def test_a_frame_read_late_counts_all_its_time_in_flight():
    """A frame read past its sender's slot (the receiver busy for 20 ms of a 25 ms slot, four
    agents in a round of 100 ms) spent those 20 ms and more: its records are that much older.
    One read just before the sender's slot as this agent places it was sent early: none."""
    me = Round(1, PERIOD, start_ns=0)
    for sender in (2, 3, 4):
        me.heard(sender, 0)
    slot = me.slot_ns(3, 0)  # agent 3's slot begins half a round in: 50 ms
    assert slot == 50 * MS
    assert me.since_slot_ns(3, slot + 2 * MS) == 2 * MS
    assert me.since_slot_ns(3, slot + 30 * MS) == 30 * MS  # past its 25 ms slot
    assert me.since_slot_ns(3, slot - 2 * MS) == 0  # sent a little early
    assert me.since_slot_ns(5, slot) == 0  # not in the round
