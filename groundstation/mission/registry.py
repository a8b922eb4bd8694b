"""The vehicle registry: what the ground station knows of each vehicle id beyond its
latest state: who claims it (agent instance ids) and how its last command went.

Duplicate identity (docs/architecture.md, "Failsafes"): every agent process names
itself with a random ``instance_id`` in its VehicleStates. Two processes claiming one
vehicle id put states with two instance ids on one key, interleaved. A restart is not
a conflict: the old instance stops before the new one starts, so the ids switch once.
The registry declares a conflict when the states switch back to an instance seen
within ``window_s`` at least ``returns_to_conflict`` times within that window, and
clears it once only one instance has put a state for ``window_s``. A vehicle in
conflict is not flown (mission control) and is reported by the API.

Thread-safe: ``observe`` runs on Zenoh's threads (it only updates a few dicts and
logs on a change); the readers run on the planner loop and the API's threads.
"""

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from groundstation.protocol import CommandKind, CommandReply, FlightMode, VehicleState

_log = logging.getLogger(__name__)

DUPLICATE_ID = "duplicate_id"
"""The kind of :class:`IdentityConflict` (as in ``Failsafe.DUPLICATE_ID``)."""


@dataclass(frozen=True)
class IdentityConflict:
    """Several agent processes put states for one vehicle id."""

    vehicle_id: str
    instance_ids: tuple[str, ...]
    """The instances seen within the window, the oldest (first seen) first."""
    since_s: float
    """Monotonic time the conflict was declared [s]."""
    kind: str = DUPLICATE_ID


@dataclass(frozen=True)
class CommandResult:
    """How the last command to a vehicle went: the agent's reply, or why none came."""

    kind: CommandKind
    accepted: bool
    reason: str
    """The agent's refusal text, or the delivery error; empty when accepted."""
    mode: FlightMode | None
    """The vehicle's mode in the reply; None when no reply came."""
    at_s: float
    """Monotonic time the result arrived [s]."""


MAX_INSTANCES = 8
"""Instances of one vehicle id tracked within the window; a state of one more is
counted and taken as one more switch (a vehicle that churns its instance id on
every state is in conflict, and costs the registry no more than 8 of them)."""


@dataclass
class _Identity:
    first_seen_s: dict[str, float] = field(default_factory=dict)
    last_seen_s: dict[str, float] = field(default_factory=dict)
    current: str = ""
    returns_s: list[float] = field(default_factory=list)
    """Times the states switched back to an instance seen within the window."""
    conflict: IdentityConflict | None = None
    untracked: int = 0
    """States of an instance not tracked: MAX_INSTANCES were already."""


class VehicleRegistry:
    """Identity conflicts and last command results per vehicle id."""

    def __init__(
        self,
        clock: Callable[[], float] = time.monotonic,
        window_s: float = 3.0,
        returns_to_conflict: int = 4,
    ) -> None:
        if not window_s > 0.0 or returns_to_conflict < 1:
            raise ValueError("need window_s > 0 and returns_to_conflict >= 1")
        self._clock = clock
        self._window_s = window_s
        self._returns = returns_to_conflict
        self._lock = threading.Lock()
        self._identities: dict[str, _Identity] = {}
        self._commands: dict[str, CommandResult] = {}

    def now_s(self) -> float:
        """The registry's clock (the bus's monotonic clock) [s]."""
        return self._clock()

    # -- identity ------------------------------------------------------------

    def observe(self, state: VehicleState, now_s: float | None = None) -> None:
        """Note the instance behind one accepted state (never raises)."""
        instance = state.instance_id
        if not instance:
            return  # an agent that does not name its instance: nothing to compare
        now = self._clock() if now_s is None else now_s
        with self._lock:
            identity = self._identities.setdefault(state.vehicle_id, _Identity())
            previous = identity.last_seen_s.get(instance)
            if previous is None and len(identity.last_seen_s) >= MAX_INSTANCES:
                self._expire(identity, now)
            if previous is None and len(identity.last_seen_s) >= MAX_INSTANCES:
                identity.untracked += 1
                self._switched(identity, now)
            else:
                identity.first_seen_s.setdefault(instance, now)
                identity.last_seen_s[instance] = now
                if instance != identity.current:
                    if (
                        identity.current
                        and previous is not None
                        and now - previous <= self._window_s
                    ):
                        self._switched(identity, now)
                    identity.current = instance
            started = self._update(state.vehicle_id, identity, now)
        self._said(started)

    def _switched(self, identity: _Identity, now_s: float) -> None:
        """The states switched back to an instance seen within the window; only
        the last ``returns_to_conflict`` switches matter."""
        identity.returns_s.append(now_s)
        del identity.returns_s[: -self._returns]

    def _expire(self, identity: _Identity, now_s: float) -> None:
        horizon = now_s - self._window_s
        for instance, seen in list(identity.last_seen_s.items()):
            if seen < horizon:
                del identity.last_seen_s[instance]
                identity.first_seen_s.pop(instance, None)

    @staticmethod
    def _said(started: IdentityConflict | None) -> None:
        if started is not None:
            _log.error(
                "vehicle %s is claimed by %d agent processes (instances %s): "
                "not flown until only one is left",
                started.vehicle_id,
                len(started.instance_ids),
                ", ".join(started.instance_ids),
            )

    def _update(
        self, vehicle_id: str, identity: _Identity, now_s: float
    ) -> IdentityConflict | None:
        """Expire old sightings, declare or clear the conflict; the new one, if any."""
        horizon = now_s - self._window_s
        self._expire(identity, now_s)
        identity.returns_s = [t for t in identity.returns_s if t >= horizon]
        recent = sorted(identity.last_seen_s, key=identity.first_seen_s.__getitem__)
        if identity.conflict is None:
            if len(recent) >= 2 and len(identity.returns_s) >= self._returns:
                identity.conflict = IdentityConflict(vehicle_id, tuple(recent), now_s)
                return identity.conflict
        elif len(recent) <= 1:
            _log.warning(
                "vehicle %s: only instance %s is left: conflict resolved",
                vehicle_id,
                recent[0] if recent else "(none)",
            )
            identity.conflict = None
            identity.returns_s.clear()
        elif tuple(recent) != identity.conflict.instance_ids:
            identity.conflict = IdentityConflict(
                vehicle_id, tuple(recent), identity.conflict.since_s
            )
        return None

    def conflict(
        self, vehicle_id: str, now_s: float | None = None
    ) -> IdentityConflict | None:
        """The vehicle's identity conflict now, or None."""
        now = self._clock() if now_s is None else now_s
        with self._lock:
            identity = self._identities.get(vehicle_id)
            if identity is None:
                return None
            self._update(vehicle_id, identity, now)
            return identity.conflict

    def conflicts(self, now_s: float | None = None) -> dict[str, IdentityConflict]:
        """Every vehicle id in conflict now."""
        now = self._clock() if now_s is None else now_s
        with self._lock:
            out = {}
            for vehicle_id, identity in self._identities.items():
                self._update(vehicle_id, identity, now)
                if identity.conflict is not None:
                    out[vehicle_id] = identity.conflict
            return out

    def instance(self, vehicle_id: str) -> str | None:
        """The instance id of the vehicle's latest state, if it names one."""
        with self._lock:
            identity = self._identities.get(vehicle_id)
            return (identity.current or None) if identity else None

    # -- commands ------------------------------------------------------------

    def record_reply(
        self, vehicle_id: str, kind: CommandKind, reply: CommandReply
    ) -> CommandResult:
        """Note the agent's reply to a ``kind`` command; the result stored."""
        result = CommandResult(
            kind=kind,
            accepted=reply.accepted,
            reason=reply.reason,
            mode=reply.mode,
            at_s=self._clock(),
        )
        with self._lock:
            self._commands[vehicle_id] = result
        return result

    def record_failure(
        self, vehicle_id: str, kind: CommandKind, reason: str
    ) -> CommandResult:
        """Note a ``kind`` command that got no valid reply, and why."""
        result = CommandResult(
            kind=kind, accepted=False, reason=reason, mode=None, at_s=self._clock()
        )
        with self._lock:
            self._commands[vehicle_id] = result
        return result

    def last_command(self, vehicle_id: str) -> CommandResult | None:
        with self._lock:
            return self._commands.get(vehicle_id)


def conflict_refusal(
    conflicts: dict[str, IdentityConflict], vehicles: list[str]
) -> str | None:
    """Why a mission cannot fly ``vehicles`` (ids claimed by several agents)."""
    claimed = [conflicts[v] for v in vehicles if v in conflicts]
    if not claimed:
        return None
    return (
        "duplicate vehicle id: "
        + "; ".join(
            f"{c.vehicle_id} is claimed by {len(c.instance_ids)} agent "
            f"processes (instances {', '.join(c.instance_ids)})"
            for c in claimed
        )
        + ". Stop the extra agent process; the vehicle can fly once only "
        "one instance has reported for a few seconds"
    )
