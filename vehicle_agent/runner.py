"""The loop that ticks a process's agents at a fixed rate, and steps the world.

One thread runs every agent of the process (one, or N with ``--swarm N``) at
``rate_hz`` against an injected clock: each period it ticks every agent, then calls
the steppers (``SimWorld.advance`` for the sim backend) with the period, then sleeps
until the next deadline. A period that overruns by more than a few periods resyncs
the schedule instead of bursting to catch up, and is logged.
"""

import logging
import threading
import time
from collections.abc import Callable, Sequence

from vehicle_agent.agent import VehicleAgent
from vehicle_agent.clock import Clock

_log = logging.getLogger(__name__)

Stepper = Callable[[float], None]
"""Called with the loop period [s] after every agent has ticked."""


class AgentLoop:
    """Ticks agents and steppers at ``rate_hz`` until ``stop`` is set."""

    def __init__(
        self,
        agents: Sequence[VehicleAgent],
        clock: Clock,
        *,
        rate_hz: float = 50.0,
        steppers: Sequence[Stepper] = (),
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if not rate_hz > 0.0:
            raise ValueError("rate_hz must be > 0")
        self._agents = list(agents)
        self._clock = clock
        self._period_s = 1.0 / rate_hz
        self._steppers = list(steppers)
        self._sleep = sleep
        self.overruns = 0

    def add_stepper(self, stepper: Stepper) -> None:
        """Call ``stepper`` too, after the others, from the next period on."""
        self._steppers.append(stepper)

    def run_once(self) -> None:
        """One period's work, without waiting."""
        for agent in self._agents:
            try:
                agent.tick()
            except Exception:
                _log.exception("%s: tick failed", agent.vehicle_id)
        for stepper in self._steppers:
            stepper(self._period_s)

    def run(self, stop: threading.Event) -> None:
        """Run until ``stop`` is set."""
        deadline_s = self._clock.monotonic_s()
        while not stop.is_set():
            self.run_once()
            deadline_s += self._period_s
            late_s = self._clock.monotonic_s() - deadline_s
            if late_s > 5.0 * self._period_s:
                self.overruns += 1
                _log.warning("loop %.0f ms behind schedule: resyncing", late_s * 1e3)
                deadline_s = self._clock.monotonic_s()
            elif late_s < 0.0:
                stop.wait(-late_s)
