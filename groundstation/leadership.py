"""Which ground station leads: one liveliness token, and a fencing token in every
setpoint (a hot standby; docs/architecture.md, "Hot standby").

Every ``groundstation serve`` stands for election on its namespace. A leader holds
the liveliness token ``planner/leader/<epoch>/<instance>``; the highest claim
present, ordered by (epoch, instance id), leads. The others are standbys: they
keep the vehicles' states and the leader's mission state and world (the service
mirrors them), plan nothing and refuse the operators' requests. When the leader's
token goes (its process died: its router sees the session close at once; its host
went silent: after Zenoh's lease), a standby claims with a higher epoch, adopts the
mirrored mission and sends setpoints carrying its new fence. Agents follow the
highest fence they have seen (``vehicle_agent.currency``), so a deposed leader
that still sends is ignored, and step down: a leader that sees a higher claim
than its own follows it.

Every instance also holds a candidate's token, ``planner/leader/0/<instance>``
(epoch 0 is never a claim): a leader shut down on purpose hands over, rather than
landing the swarm, when it sees a standby's.

An epoch is ``max(highest epoch seen + 1, wall clock in ms)``: it grows within a
cluster by the rule and across restarts by the clock, which agents require to
agree with theirs anyway (their stamp check). A claim more than
``CLAIM_AHEAD_LIMIT_S`` ahead of this clock is forged, and ignored: it would
lead forever, and push every later claim's epoch above what agents follow.
``Election`` holds the rules and no I/O; ``Leadership`` runs them over a bus.
"""

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from groundstation.protocol import Keys, validate_vehicle_id
from groundstation.protocol.fence import epoch_at, epoch_refusal

_log = logging.getLogger(__name__)

STARTUP_WAIT_S = 1.0
"""How long a starting instance listens for an existing leader's token before it
claims [s]: the liveliness history's answer crosses the router in milliseconds."""
RECHECK_PERIOD_S = 0.5
"""The election is also re-evaluated this often, whatever the tokens do [s]."""
CLAIM_AHEAD_LIMIT_S = 30.0
"""A claim whose epoch is further ahead of this clock is forged, and ignored [s].
Looser than the agents' limit (``protocol.fence.MAX_EPOCH_AHEAD_S``): a leader
whose clock is a few seconds ahead must still be followed by the standbys, or
two instances would lead (its agents will say its stamps are off)."""


@dataclass(frozen=True, order=True)
class Fence:
    """A leader's fencing token: higher (epoch, instance id) wins."""

    epoch: int
    instance_id: str

    def __str__(self) -> str:
        return f"{self.instance_id} (epoch {self.epoch})"


def next_epoch(highest_seen: int, wall_now_s: float) -> int:
    """The epoch of a new claim: above every one seen, and the clock's ms."""
    return max(highest_seen + 1, epoch_at(wall_now_s))


class Election:
    """The rules, over the claims seen; mutated by one caller at a time."""

    def __init__(self, instance_id: str) -> None:
        self.instance_id = validate_vehicle_id(instance_id)
        self.claims: set[Fence] = set()
        self.candidates: set[str] = set()
        """Instances standing for election (epoch-0 tokens), this one included."""
        self.highest_epoch = 0
        self.mine: Fence | None = None
        """This instance's claim while it leads."""
        self.claims_refused = 0
        """Claims whose epoch was too far ahead of this clock (forged)."""

    def seen(
        self, fence: Fence, present: bool, wall_now_s: float | None = None
    ) -> str | None:
        """A claim's (or, at epoch 0, a candidate's) token appeared or went.
        Returns why a claim that appeared is not counted (its epoch is more than
        CLAIM_AHEAD_LIMIT_S ahead of wall_now_s), or None."""
        if present and wall_now_s is not None:
            refusal = epoch_refusal(fence.epoch, wall_now_s, CLAIM_AHEAD_LIMIT_S)
            if refusal is not None:
                self.claims_refused += 1
                return refusal
        if fence.epoch == 0:
            if present:
                self.candidates.add(fence.instance_id)
            else:
                self.candidates.discard(fence.instance_id)
            return None
        if present:
            self.claims.add(fence)
            self.highest_epoch = max(self.highest_epoch, fence.epoch)
        else:
            self.claims.discard(fence)
        return None

    def decide(self, wall_now_s: float, may_claim: bool) -> Fence | None:
        """Who leads now (this instance's own fence when it does), claiming when
        no other claim is present and ``may_claim``; None: nobody yet."""
        others = [c for c in self.claims if c.instance_id != self.instance_id]
        top = max(others, default=None)
        if self.mine is not None:
            if top is not None and top > self.mine:
                self.mine = None  # a higher claim: step down
                return top
            return self.mine
        if top is not None:
            return top
        if not may_claim:
            return None
        self.mine = Fence(next_epoch(self.highest_epoch, wall_now_s), self.instance_id)
        self.highest_epoch = self.mine.epoch
        return self.mine


class LeaderBus(Protocol):
    keys: Keys

    def watch_liveliness(
        self, key_expr: str, callback: Callable[[str, bool], None]
    ) -> None: ...

    def declare_token(self, key: str) -> Any: ...


class Leadership:
    """Runs the election over a bus; calls ``on_lead(fence)`` when this instance
    starts leading and ``on_follow(leader or None)`` when it stops (or, at start,
    when another leads). Callbacks run one at a time, on Zenoh's or the checker's
    thread: keep them short."""

    def __init__(
        self,
        bus: LeaderBus,
        instance_id: str,
        on_lead: Callable[[Fence], None],
        on_follow: Callable[[Fence | None], None],
        startup_wait_s: float = STARTUP_WAIT_S,
        wall_clock: Callable[[], float] = time.time,
    ) -> None:
        self._bus = bus
        self._keys = bus.keys
        self._election = Election(instance_id)
        self._on_lead = on_lead
        self._on_follow = on_follow
        self._startup_wait_s = startup_wait_s
        self._wall_clock = wall_clock
        self._lock = threading.RLock()
        self._may_claim = False
        self._leader: Fence | None = None
        self._decided = False
        self._token: Any = None
        self._candidate_token: Any = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.took_over_at_s: float | None = None
        """Wall time this instance last started leading [s]."""

    @property
    def instance_id(self) -> str:
        return self._election.instance_id

    @property
    def leader(self) -> Fence | None:
        with self._lock:
            return self._leader

    def standbys(self) -> list[str]:
        """The other instances standing for election now, sorted."""
        with self._lock:
            me = self._election.instance_id
            return sorted(c for c in self._election.candidates if c != me)

    @property
    def leading(self) -> bool:
        with self._lock:
            return self._leader is not None and self._leader == self._election.mine

    def start(self) -> None:
        """Listen for claims, wait ``startup_wait_s``, then decide (returns after the
        first decision: leading, or following the leader found)."""
        self._bus.watch_liveliness(self._keys.all_leaders, self._on_token)
        self._candidate_token = self._bus.declare_token(
            self._keys.leader(0, self.instance_id)
        )
        self._stop.wait(self._startup_wait_s)
        with self._lock:
            self._may_claim = True
            self._evaluate()
        self._thread = threading.Thread(
            target=self._recheck, name="leadership", daemon=True
        )
        self._thread.start()

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        with self._lock:
            self._release_token()
            if self._candidate_token is not None:
                self._candidate_token.undeclare()
                self._candidate_token = None

    # -- internals ------------------------------------------------------------

    def _on_token(self, key: str, present: bool) -> None:
        parsed = self._keys.leader_of(key)
        if parsed is None:
            _log.warning("ignored a leader token on %s: not <epoch>/<instance>", key)
            return
        with self._lock:
            refusal = self._election.seen(Fence(*parsed), present, self._wall_clock())
            if refusal is not None:
                _log.warning("ignored the leader claim %s: %s", key, refusal)
                return
            self._evaluate()

    def _recheck(self) -> None:
        while not self._stop.wait(RECHECK_PERIOD_S):
            with self._lock:
                self._evaluate()

    def _evaluate(self) -> None:
        """Decide and act on a change (the caller holds the lock)."""
        if self._stop.is_set():
            return
        was_leading = self.leading
        leader = self._election.decide(self._wall_clock(), self._may_claim)
        if self._decided and leader == self._leader:
            return
        if leader is None and not self._may_claim:
            return  # still listening for a leader at start
        self._leader = leader
        self._decided = True
        if leader is not None and leader == self._election.mine:
            self._release_token()
            self._token = self._bus.declare_token(
                self._keys.leader(leader.epoch, leader.instance_id)
            )
            self.took_over_at_s = self._wall_clock()
            _log.warning("%s leads the namespace", leader)
            self._on_lead(leader)
            return
        self._release_token()
        if was_leading:
            _log.warning("stepping down: %s leads", leader)
        else:
            _log.info("standby: %s leads", leader)
        self._on_follow(leader)

    def _release_token(self) -> None:
        if self._token is not None:
            try:
                self._token.undeclare()
            except Exception:
                _log.exception("could not undeclare the leader token")
            self._token = None
