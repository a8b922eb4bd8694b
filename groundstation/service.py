"""The ground-station service: bus, mission control and planner loop together.

``GroundstationService`` is what ``groundstation serve`` and ``groundstation demo``
run, and what the REST API talks to. It opens the Zenoh session, warms up the
planner kernels (so the first 15 Hz tick never pays the compile), declares the
planner's liveliness token and starts the loop thread.
"""

import logging
import time

from groundstation.bus import GroundstationBus
from groundstation.mission.budget import SampleBudget
from groundstation.mission.control import MissionControl, planner_factory_for
from groundstation.mission.runner import PlannerLoop
from groundstation.settings import GroundstationSettings

_log = logging.getLogger(__name__)


class GroundstationService:
    def __init__(self, settings: GroundstationSettings) -> None:
        self.settings = settings
        self.started_wall_s = time.time()
        self.bus = GroundstationBus(settings.endpoints(), settings.keys())
        self.control = MissionControl(
            self.bus,
            period_s=1.0 / settings.rate_hz,
            setpoint_ttl_s=settings.setpoint_ttl_s,
            planner_factory=planner_factory_for(settings.planner_mode),
            sample_budget=(
                SampleBudget(1.0 / settings.rate_hz)
                if settings.adaptive_samples
                else None
            ),
        )
        self.loop = PlannerLoop(self.control, rate_hz=settings.rate_hz)
        self._running = False

    def start(self) -> None:
        started = time.perf_counter()
        self.control.warm_up()
        _log.info("planner warm-up %.1f s", time.perf_counter() - started)
        self.bus.declare_planner_alive()
        self.loop.start()
        self._running = True

    @property
    def running(self) -> bool:
        return self._running

    def close(self) -> None:
        if self._running:
            mission = self.control.current()
            if mission is not None:
                _log.warning(
                    "shutting down with mission %s active: landing all",
                    mission.mission_id,
                )
                try:
                    self.control.stop(time.monotonic(), "ground station shut down")
                    time.sleep(0.3)  # let the LAND commands go out
                except Exception:
                    _log.exception("could not land the vehicles")
        self.loop.stop()
        self.control.close()
        self.bus.close()
        self._running = False
