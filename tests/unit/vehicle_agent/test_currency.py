"""SetpointGate: stale stamps, replayed sequences and older missions are refused."""

import msgspec

from tests.unit.vehicle_agent.agent_fakes import setpoint
from vehicle_agent.currency import SetpointGate

NOW = 1.7e9


def _sp(seq: int, stamp_s: float = NOW, mission_id: str = "m1"):
    return msgspec.structs.replace(
        setpoint(seq=seq), stamp_s=stamp_s, mission_id=mission_id
    )


def test_a_growing_sequence_is_current():
    gate = SetpointGate(max_clock_skew_s=2.0)
    for seq in range(1, 5):
        assert gate.refusal(_sp(seq, NOW + 0.1 * seq), NOW + 0.1 * seq) is None


def test_a_replayed_sequence_is_refused():
    gate = SetpointGate(max_clock_skew_s=2.0)
    assert gate.refusal(_sp(5), NOW) is None
    reason = gate.refusal(_sp(5), NOW)
    assert reason == "sequence 5 not above 5"
    assert gate.refusal(_sp(3), NOW) is not None
    assert gate.refusal(_sp(6), NOW) is None


def test_a_stamp_far_from_the_agents_clock_is_refused_either_way():
    gate = SetpointGate(max_clock_skew_s=2.0)
    assert "from the agent's clock" in (gate.refusal(_sp(1, NOW - 3.0), NOW) or "")
    assert "from the agent's clock" in (gate.refusal(_sp(2, NOW + 3.0), NOW) or "")
    assert gate.refusal(_sp(3, NOW - 1.9), NOW) is None


def test_a_newer_mission_replaces_the_old_one_an_older_one_never_does():
    gate = SetpointGate(max_clock_skew_s=2.0)
    assert gate.refusal(_sp(100, NOW, "old"), NOW) is None
    # A new mission (its own numbering, a newer stamp) takes over.
    assert gate.refusal(_sp(1, NOW + 0.5, "new"), NOW + 0.5) is None
    # The old mission's stream, even with a higher sequence, is refused.
    reason = gate.refusal(_sp(101, NOW + 0.4, "old"), NOW + 0.6)
    assert reason is not None
    assert "older" in reason
    assert gate.refusal(_sp(2, NOW + 0.7, "new"), NOW + 0.7) is None


def test_a_refused_setpoint_changes_nothing():
    gate = SetpointGate(max_clock_skew_s=2.0)
    assert gate.refusal(_sp(5), NOW) is None
    assert gate.refusal(_sp(9, NOW - 10.0), NOW) is not None
    assert gate.refusal(_sp(6), NOW) is None  # 9 was never taken


def _led(seq: int, epoch: int, leader: str, stamp_s: float = NOW):
    return msgspec.structs.replace(
        _sp(seq, stamp_s), leader_epoch=epoch, leader_id=leader
    )


def test_a_new_leaders_stream_is_taken_with_its_own_sequence():
    gate = SetpointGate(max_clock_skew_s=2.0)
    assert gate.refusal(_led(900, 10, "gs-a"), NOW) is None
    # the standby took over the same mission: its sequence starts low
    assert gate.refusal(_led(3, 11, "gs-b", NOW + 0.1), NOW + 0.1) is None
    assert gate.refusal(_led(4, 11, "gs-b", NOW + 0.2), NOW + 0.2) is None
    assert gate.fence == (11, "gs-b")


def test_a_deposed_leader_is_refused_whatever_its_sequence():
    gate = SetpointGate(max_clock_skew_s=2.0)
    assert gate.refusal(_led(1, 11, "gs-b"), NOW) is None
    reason = gate.refusal(_led(10_000, 10, "gs-a", NOW + 0.1), NOW + 0.1)
    assert reason is not None
    assert "deposed leader" in reason
    # a tie in epoch is broken by the id
    assert gate.refusal(_led(10_001, 11, "gs-a", NOW + 0.2), NOW + 0.2) is not None
    assert gate.refusal(_led(2, 11, "gs-b", NOW + 0.3), NOW + 0.3) is None


def test_an_unfenced_stream_is_refused_once_a_fenced_one_was_taken():
    gate = SetpointGate(max_clock_skew_s=2.0)
    assert gate.refusal(_sp(1), NOW) is None  # (0, "") before any leader
    assert gate.refusal(_led(2, 5, "gs-a"), NOW) is None
    assert gate.refusal(_sp(3), NOW) is not None


def test_a_forged_epoch_far_ahead_of_the_clock_is_refused_and_counted():
    gate = SetpointGate(max_clock_skew_s=2.0)
    legit = int(NOW * 1000) - 60_000  # claimed a minute ago
    assert gate.refusal(_led(1, legit, "gs-a"), NOW) is None
    forged = _led(2, 2**53, "gs-x", NOW + 0.05)
    reason = gate.refusal(forged, NOW + 0.05)
    assert reason is not None
    assert "ahead of this clock" in reason
    assert gate.fences.ahead == 1
    assert gate.refusal(_led(3, legit, "gs-a", NOW + 0.1), NOW + 0.1) is None
    assert gate.fence == (legit, "gs-a")


def test_a_forged_fence_within_the_skew_locks_the_leader_out_for_the_hold_only():
    from groundstation.protocol.fence import FENCE_HOLD_S

    gate = SetpointGate(max_clock_skew_s=2.0)
    legit = int(NOW * 1000) - 60_000
    assert gate.refusal(_led(1, legit, "gs-a"), NOW) is None
    # one forged setpoint, its epoch just inside the skew limit, is taken
    assert gate.refusal(_led(2, int(NOW * 1000) + 1_900, "gs-x"), NOW) is None
    # the leader's stream is refused while the forged fence is held
    t = NOW + FENCE_HOLD_S - 0.1
    assert "deposed" in (gate.refusal(_led(3, legit, "gs-a", t), t) or "")
    # and taken again once the forged fence was not seen for the hold
    t = NOW + FENCE_HOLD_S + 0.1
    assert gate.refusal(_led(4, legit, "gs-a", t), t) is None
    assert gate.fence == (legit, "gs-a")
    # a leader that keeps sending holds its fence: a deposed one stays out
    for k in range(1, 40):
        t = NOW + FENCE_HOLD_S + 0.1 + k / 15
        assert gate.refusal(_led(4 + k, legit, "gs-a", t), t) is None
        assert gate.refusal(_led(k, legit - 1, "gs-old", t), t) is not None
