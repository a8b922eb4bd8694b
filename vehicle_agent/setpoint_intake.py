"""The agent's intake of the planner's setpoints: taken, checked, counted.

Each tick the agent polls the link's newest setpoint. A new one is checked
against the agent's flight limits (``safety.setpoint_rejection``), then for
currency (``currency.SetpointGate``: stamp, fence, sequence, mission). A setpoint
that passes becomes the one the vehicle tracks, with its arrival time; one that
fails is counted (received, rejected, and of those not current) and reported at
most once per ``rejection_event_interval_s``. Freshness is judged against the
setpoint's own ``ttl_s``, capped by ``FailsafeLimits.max_setpoint_ttl_s``, and
only for a setpoint that arrived since the vehicle started flying.

Not thread-safe: the agent calls it under its lock.
"""

import logging
import math
from typing import Protocol

from groundstation.protocol import Setpoint
from groundstation.protocol.inbox import Received
from vehicle_agent import safety
from vehicle_agent.clock import Clock
from vehicle_agent.currency import SetpointGate
from vehicle_agent.safety import FailsafeLimits

_log = logging.getLogger(__name__)

DEFAULT_TTL_S = 0.5
"""The time-to-live the failsafes assume before any setpoint arrived [s]."""


class SetpointSource(Protocol):
    """Where setpoints come from (the agent's link)."""

    def latest_setpoint(self) -> Received[Setpoint] | None:
        """The newest decoded setpoint for this vehicle, with its arrival time."""
        ...

    def setpoint_decode_rejections(self) -> int:
        """Setpoint payloads the codec rejected so far."""
        ...


class SetpointIntake:
    """The newest valid, current setpoint and the counts of what was refused."""

    def __init__(
        self,
        vehicle_id: str,
        source: SetpointSource,
        clock: Clock,
        limits: FailsafeLimits,
        *,
        rejection_event_interval_s: float,
    ) -> None:
        self._vehicle_id = vehicle_id
        self._source = source
        self._clock = clock
        self._limits = limits
        self._rejection_event_interval_s = rejection_event_interval_s
        self._gate = SetpointGate(limits.max_clock_skew_s)
        self._last_entry: Received[Setpoint] | None = None
        self._setpoint: Setpoint | None = None
        self._arrival_s: float | None = None
        self._received = 0
        self._rejected = 0
        self._not_current = 0
        self._last_rejection_event_s = -math.inf

    @property
    def setpoint(self) -> Setpoint | None:
        """The newest setpoint taken; None before the first."""
        return self._setpoint

    @property
    def ttl_s(self) -> float:
        """The newest setpoint's time-to-live (``DEFAULT_TTL_S`` before one) [s]."""
        return self._setpoint.ttl_s if self._setpoint is not None else DEFAULT_TTL_S

    @property
    def received(self) -> int:
        """Setpoints taken."""
        return self._received

    @property
    def rejected(self) -> int:
        """Codec rejections plus flight-limit and currency rejections."""
        return self._rejected + self._source.setpoint_decode_rejections()

    @property
    def not_current(self) -> int:
        """Rejections for currency (of those in ``rejected``)."""
        return self._not_current

    def poll(self, now_s: float) -> str | None:
        """Take the link's newest setpoint if it is new, valid and current.

        Args:
            now_s: the agent's monotonic clock [s].

        Returns:
            The detail of a SETPOINT_REJECTED event when one is due (a rejection,
            at most one per ``rejection_event_interval_s``), else None.
        """
        entry = self._source.latest_setpoint()
        if entry is None or entry is self._last_entry:
            return None
        self._last_entry = entry
        reason = safety.setpoint_rejection(
            entry.message, self._vehicle_id, self._limits
        )
        if reason is None:
            reason = self._gate.refusal(entry.message, self._clock.wall_s())
            if reason is not None:
                self._not_current += 1
                reason = f"not current: {reason}"
        if reason is None:
            self._received += 1
            self._setpoint = entry.message
            self._arrival_s = min(entry.received_monotonic_s, now_s)
            return None
        self._rejected += 1
        if now_s - self._last_rejection_event_s < self._rejection_event_interval_s:
            return None
        self._last_rejection_event_s = now_s
        _log.warning("%s: setpoint rejected: %s", self._vehicle_id, reason)
        return f"{reason} ({self.rejected} rejected so far)"

    def arrival_since_s(self, flying_since_s: float) -> float | None:
        """Arrival of the newest setpoint taken if it came at or after
        ``flying_since_s`` (when the vehicle started flying), else None [s]."""
        if self._arrival_s is None or self._arrival_s < flying_since_s:
            return None
        return self._arrival_s

    def is_fresh(self, now_s: float, flying_since_s: float) -> bool:
        """A setpoint arrived since ``flying_since_s`` and is within its capped
        time-to-live at ``now_s``."""
        arrival_s = self.arrival_since_s(flying_since_s)
        if arrival_s is None or self._setpoint is None:
            return False
        ttl_s = min(self._setpoint.ttl_s, self._limits.max_setpoint_ttl_s)
        return now_s - arrival_s <= ttl_s
