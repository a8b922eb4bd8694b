"""The leader election's rules, and the Leadership runner over a fake bus."""

import threading
from typing import Any

import pytest

from groundstation.leadership import Election, Fence, Leadership, next_epoch
from groundstation.protocol import Keys

NOW_S = 1.8e9


def test_the_first_claim_takes_the_clock_epoch() -> None:
    e = Election("gs-a")
    assert e.decide(NOW_S, may_claim=False) is None
    fence = e.decide(NOW_S, may_claim=True)
    assert fence == Fence(int(NOW_S * 1000), "gs-a")
    assert e.mine == fence


def test_a_standby_follows_the_claim_it_sees_and_claims_above_it_when_it_goes() -> None:
    e = Election("gs-b")
    leader = Fence(int(NOW_S * 1000) + 5_000, "gs-a")  # a leader clock ahead of ours
    e.seen(leader, True)
    assert e.decide(NOW_S, may_claim=True) == leader
    assert e.mine is None
    e.seen(leader, False)
    mine = e.decide(NOW_S, may_claim=True)
    assert mine is not None
    assert mine.instance_id == "gs-b"
    assert mine > leader, "the takeover's fence is above the deposed leader's"


def test_a_leader_steps_down_for_a_higher_claim_and_keeps_a_lower_one_out() -> None:
    e = Election("gs-a")
    mine = e.decide(NOW_S, may_claim=True)
    assert mine is not None
    e.seen(mine, True)  # its own token, echoed
    e.seen(Fence(mine.epoch - 1, "gs-z"), True)
    assert e.decide(NOW_S, may_claim=True) == mine
    higher = Fence(mine.epoch, "gs-b")  # same epoch, higher id
    e.seen(higher, True)
    assert e.decide(NOW_S, may_claim=True) == higher
    assert e.mine is None


def test_candidates_at_epoch_0_are_never_claims() -> None:
    e = Election("gs-a")
    e.seen(Fence(0, "gs-b"), True)
    assert e.candidates == {"gs-b"}
    assert e.decide(NOW_S, may_claim=True) == Fence(int(NOW_S * 1000), "gs-a")
    e.seen(Fence(0, "gs-b"), False)
    assert e.candidates == set()


def test_epochs_grow_by_the_rule_when_the_clock_is_behind() -> None:
    assert next_epoch(10, 0.001) == 11
    assert next_epoch(10, 1.0) == 1000
    assert Fence(5, "a") < Fence(5, "b") < Fence(6, "a")


def test_leader_keys_round_trip_and_junk_is_not_a_claim() -> None:
    keys = Keys()
    key = keys.leader(123, "gs-a")
    assert key == "swarm/v1/planner/leader/123/gs-a"
    assert keys.leader_of(key) == (123, "gs-a")
    assert keys.leader_of("swarm/v1/planner/leader/x/gs-a") is None
    assert keys.leader_of("swarm/v1/planner/alive") is None
    with pytest.raises(ValueError, match="invalid"):
        keys.leader(1, "a/b")


class _Token:
    def __init__(self, bus: "_Bus", key: str) -> None:
        self.bus, self.key = bus, key

    def undeclare(self) -> None:
        self.bus.tokens.discard(self.key)
        self.bus.deliver(self.key, False)


class _Bus:
    """Liveliness between Leadership instances in one process."""

    def __init__(self) -> None:
        self.keys = Keys()
        self.tokens: set[str] = set()
        self.watchers: list[Any] = []
        self.lock = threading.RLock()

    def watch_liveliness(self, key_expr: str, callback: Any) -> None:
        with self.lock:
            self.watchers.append(callback)
            for key in sorted(self.tokens):
                callback(key, True)

    def declare_token(self, key: str) -> _Token:
        self.tokens.add(key)
        self.deliver(key, True)
        return _Token(self, key)

    def deliver(self, key: str, present: bool) -> None:
        with self.lock:
            for watcher in list(self.watchers):
                watcher(key, present)


def test_two_instances_one_leads_and_the_other_takes_over_when_it_goes() -> None:
    bus = _Bus()
    log: list[tuple[str, str, str | None]] = []

    def runner(name: str) -> Leadership:
        return Leadership(
            bus,
            name,
            on_lead=lambda f: log.append((name, "lead", f.instance_id)),
            on_follow=lambda f: log.append(
                (name, "follow", f.instance_id if f else None)
            ),
            startup_wait_s=0.01,
        )

    a, b = runner("gs-a"), runner("gs-b")
    a.start()
    b.start()
    try:
        assert a.leading
        assert not b.leading
        assert b.leader == a.leader
        assert log == [("gs-a", "lead", "gs-a"), ("gs-b", "follow", "gs-a")]
        assert a.standbys() == ["gs-b"]
        assert b.standbys() == ["gs-a"]
        first = a.leader
        assert first is not None
        a.close()  # its token goes, as when its process dies
        assert b.leading
        assert b.leader is not None
        assert b.leader > first
        assert log[-1] == ("gs-b", "lead", "gs-b")
        # gs-a comes back with its old claim: it is below gs-b's and stays out
        c = runner("gs-c")
        c.start()
        assert c.leader == b.leader
        assert b.leading
        c.close()
    finally:
        a.close()
        b.close()


def test_a_claim_far_ahead_of_the_clock_is_ignored_and_leads_nobody() -> None:
    from groundstation.leadership import CLAIM_AHEAD_LIMIT_S

    e = Election("gs-a")
    forged = Fence(2**53, "gs-x")
    reason = e.seen(forged, True, NOW_S)
    assert reason is not None
    assert "ahead of this clock" in reason
    assert e.claims_refused == 1
    assert e.highest_epoch == 0, "a forged epoch must not push later claims up"
    mine = e.decide(NOW_S, may_claim=True)
    assert mine == Fence(int(NOW_S * 1000), "gs-a")
    # a leader whose clock is a little ahead is still followed
    skewed = Fence(int((NOW_S + CLAIM_AHEAD_LIMIT_S - 1.0) * 1000), "gs-b")
    assert e.seen(skewed, True, NOW_S) is None
    assert e.decide(NOW_S, may_claim=True) == skewed
