"""Commands from mission control to agents, sent off the planner loop.

``CommandDispatcher`` submits each command query to a thread pool (a slow or dead
agent never stalls the 15 Hz loop) and, when the loop reaps the finished ones, logs
every reply and records it in the vehicle registry, so that a refusal and its
reason show in the API (``GET /api/v1/vehicles``, ``last_command``).
"""

import concurrent.futures
import logging
from collections.abc import Callable

from groundstation.mission.registry import VehicleRegistry
from groundstation.protocol import Command, CommandReply

_log = logging.getLogger(__name__)

SendCommand = Callable[[Command, float], CommandReply]
"""``bus.send_command``: the reply, or an exception when none came."""


class CommandDispatcher:
    """Command queries in flight, their replies logged and recorded."""

    def __init__(
        self,
        send: SendCommand,
        registry: VehicleRegistry,
        pool: concurrent.futures.Executor,
        timeout_s: float,
    ) -> None:
        self._send = send
        self._registry = registry
        self._pool = pool
        self._timeout_s = timeout_s
        self._pending: list[tuple[Command, concurrent.futures.Future[CommandReply]]]
        self._pending = []

    def submit(self, command: Command) -> None:
        """Send ``command`` on the pool; its reply is handled by ``reap``."""
        self._pending.append(
            (command, self._pool.submit(self._send, command, self._timeout_s))
        )

    def reap(self) -> None:
        """Log and record the replies of the finished commands."""
        still = []
        for command, future in self._pending:
            if not future.done():
                still.append((command, future))
            elif future.cancelled():
                continue
            else:
                self._handle(command, future)
        self._pending = still

    def _handle(
        self, command: Command, future: concurrent.futures.Future[CommandReply]
    ) -> None:
        vehicle_id, kind = command.vehicle_id, command.kind
        exc = future.exception()
        if exc is not None:
            _log.warning("%s %s: no valid reply: %s", vehicle_id, kind, exc)
            self._registry.record_failure(vehicle_id, kind, str(exc))
            return
        reply = future.result()
        self._registry.record_reply(vehicle_id, kind, reply)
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
