"""The agent's outgoing events, numbered and stamped as they happen.

Every part of the agent that has something to tell the operator (a mode change, a
failsafe entered or left, a setpoint rejected, an autopilot's text or result)
queues an ``Event`` here, under the agent's lock; the next tick takes the queue and
publishes it outside the lock. One queue keeps one sequence, in the order things
happened.
"""

from groundstation.protocol import Event, EventKind, Failsafe, FlightMode
from vehicle_agent.clock import Clock
from vehicle_agent.vehicle import Vec3

MAX_DETAIL_CHARS = 1000
"""An event's detail is cut to this many characters (the wire's bound)."""


class EventQueue:
    """Events waiting for the next tick to publish them; not thread-safe."""

    def __init__(self, vehicle_id: str, clock: Clock) -> None:
        self._vehicle_id = vehicle_id
        self._clock = clock
        self._seq = 0
        self._pending: list[Event] = []

    def queue(
        self,
        kind: EventKind,
        *,
        mode: FlightMode,
        position_m: Vec3 | None,
        failsafe: Failsafe | None = None,
        detail: str = "",
    ) -> None:
        """Queue one event, stamped with the wall clock now.

        Args:
            kind: what happened.
            mode: the agent's flight mode the event reports.
            position_m: where the vehicle was (ENU [m]); None if unknown.
            failsafe: the failsafe entered or left, if any.
            detail: words for the operator, cut to ``MAX_DETAIL_CHARS``.
        """
        self._seq += 1
        self._pending.append(
            Event(
                seq=self._seq,
                stamp_s=self._clock.wall_s(),
                vehicle_id=self._vehicle_id,
                kind=kind,
                failsafe=failsafe,
                mode=mode,
                detail=detail[:MAX_DETAIL_CHARS],
                position_m=position_m,
            )
        )

    @property
    def waiting(self) -> bool:
        """Events are queued (the next state goes out with them)."""
        return bool(self._pending)

    def take(self) -> list[Event]:
        """The queued events, oldest first; the queue is empty after."""
        events, self._pending = self._pending, []
        return events
