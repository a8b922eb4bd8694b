"""Commands from mission control to agents, sent off the planner loop.

``CommandDispatcher`` submits each command query to a thread pool (a slow or dead
agent never stalls the 15 Hz loop) and, when the loop reaps the finished ones, logs
every reply and records it in the vehicle registry, so that a refusal and its
reason show in the API (``GET /api/v1/vehicles``, ``last_command``). A command that
got no valid reply (a lost query, a restarting agent) is sent again up to its
retries; a refusal is an answer and is not retried. ``call`` does the same on the
caller's thread and returns the outcome (an operator's command: the API answers
with the agent's reply).
"""

import concurrent.futures
import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass

from groundstation.mission.registry import VehicleRegistry
from groundstation.protocol import Command, CommandReply

_log = logging.getLogger(__name__)

SendCommand = Callable[[Command, float], CommandReply]
"""``bus.send_command``: the reply, or an exception when none came."""


@dataclass(frozen=True)
class Outcome:
    """How one command ended: the agent's reply, or why none came."""

    command: Command
    reply: CommandReply | None
    error: str = ""
    attempts: int = 1


OnOutcome = Callable[[Outcome], None]


@dataclass
class _InFlight:
    command: Command
    future: concurrent.futures.Future[CommandReply]
    retries_left: int
    attempts: int


class CommandDispatcher:
    """Command queries in flight, their replies logged and recorded."""

    def __init__(
        self,
        send: SendCommand,
        registry: VehicleRegistry,
        pool: concurrent.futures.Executor,
        timeout_s: float,
        on_outcome: OnOutcome | None = None,
    ) -> None:
        self._send = send
        self._registry = registry
        self._pool = pool
        self._timeout_s = timeout_s
        self._on_outcome = on_outcome
        self._lock = threading.Lock()
        self._pending: list[_InFlight] = []

    def submit(self, command: Command, retries: int = 0) -> None:
        """Send ``command`` on the pool (any thread); ``reap`` handles the reply.

        retries: how many more times to send it when no valid reply comes.
        """
        future = self._pool.submit(self._send, command, self._timeout_s)
        with self._lock:
            self._pending.append(_InFlight(command, future, retries, 1))

    def call(self, command: Command, retries: int = 0) -> Outcome:
        """Send ``command`` and wait for its outcome (this thread), sending it
        again up to ``retries`` times while no valid reply comes; logged and
        recorded as ``reap`` records the others."""
        attempts = 0
        while True:
            attempts += 1
            future: concurrent.futures.Future[CommandReply] = (
                concurrent.futures.Future()
            )
            try:
                future.set_result(self._send(command, self._timeout_s))
            except Exception as exc:  # CommandError, or a bus that is closing
                future.set_exception(exc)
                if attempts <= retries:
                    _log.warning(
                        "%s %s: no valid reply (%s): sending it again",
                        command.vehicle_id,
                        command.kind,
                        exc,
                    )
                    continue
            return self._handle(_InFlight(command, future, 0, attempts))

    @property
    def in_flight(self) -> int:
        with self._lock:
            return len(self._pending)

    def reap(self) -> None:
        """Log and record the replies of the finished commands; resend the lost."""
        with self._lock:
            done = [f for f in self._pending if f.future.done()]
            self._pending = [f for f in self._pending if not f.future.done()]
        for flight in done:
            if flight.future.cancelled():
                continue
            exc = flight.future.exception()
            if exc is not None and flight.retries_left > 0:
                _log.warning(
                    "%s %s: no valid reply (%s): sending it again",
                    flight.command.vehicle_id,
                    flight.command.kind,
                    exc,
                )
                future = self._pool.submit(self._send, flight.command, self._timeout_s)
                with self._lock:
                    self._pending.append(
                        _InFlight(
                            flight.command,
                            future,
                            flight.retries_left - 1,
                            flight.attempts + 1,
                        )
                    )
                continue
            self._handle(flight)

    def _handle(self, flight: _InFlight) -> Outcome:
        command, future = flight.command, flight.future
        vehicle_id, kind = command.vehicle_id, command.kind
        exc = future.exception()
        if exc is not None:
            _log.warning("%s %s: no valid reply: %s", vehicle_id, kind, exc)
            self._registry.record_failure(vehicle_id, kind, str(exc))
            outcome = Outcome(command, None, str(exc), flight.attempts)
            self._notify(outcome)
            return outcome
        reply = future.result()
        self._registry.record_reply(vehicle_id, kind, reply)
        outcome = Outcome(command, reply, "", flight.attempts)
        self._notify(outcome)
        if reply.accepted:
            _log.info("%s accepted %s (mode %s)", vehicle_id, kind, reply.mode)
        else:
            _log.warning(
                "%s refused %s (mode %s): %s",
                vehicle_id,
                kind,
                reply.mode,
                reply.reason or "no reason given",
            )
        return outcome

    def _notify(self, outcome: Outcome) -> None:
        if self._on_outcome is None:
            return
        try:
            self._on_outcome(outcome)
        except Exception:
            _log.exception("command outcome listener failed")
