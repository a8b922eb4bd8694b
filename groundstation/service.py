"""The ground-station service: bus, mission control, planner loop and the mission
archive together.

``GroundstationService`` is what the REST API's lifespan runs (``groundstation
serve`` and ``groundstation demo``). It opens the Zenoh session, warms up the
planner kernels (so the first 15 Hz tick never pays the compile), declares the
planner's liveliness token and starts the loop thread. Every mission is recorded
to ``settings.recordings_dir`` as MCAP.
"""

import logging
import time
from pathlib import Path
from typing import Any

from groundstation.bus import GroundstationBus
from groundstation.mission.budget import SampleBudget
from groundstation.mission.control import MissionControl
from groundstation.mission.mcap_archive import McapArchive
from groundstation.mission.planning import planner_factory_for
from groundstation.mission.runner import PlannerLoop
from groundstation.recording.catalog import default_recordings_dir
from groundstation.settings import GroundstationSettings

_log = logging.getLogger(__name__)


class GroundstationService:
    def __init__(self, settings: GroundstationSettings) -> None:
        self.settings = settings
        self.started_wall_s = time.time()
        self.archive: McapArchive | None = (
            McapArchive(settings.recordings_dir or default_recordings_dir())
            if settings.record_missions
            else None
        )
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
            archive=self.archive,
            seed=settings.planner_seed,
        )
        self.bus.add_state_listener(self.control.record_state)
        self.loop = PlannerLoop(self.control, rate_hz=settings.rate_hz)
        self.control.loop_counters = self.loop.counters
        self._running = False

    def start(self) -> None:
        started = time.perf_counter()
        self.control.warm_up()
        _log.info("planner warm-up %.1f s", time.perf_counter() - started)
        self.bus.declare_planner_alive()
        self.loop.start()
        self._running = True
        if self.archive is not None:
            _log.info("missions are recorded in %s", self.archive.directory)

    @property
    def running(self) -> bool:
        return self._running

    def archive_summaries(self) -> list[dict[str, Any]]:
        """Past missions, newest first: the archive's, else this process's."""
        if self.archive is not None:
            return self.archive.summaries()
        return [
            {"mission_id": k, **v} for k, v in reversed(self.control.summaries.items())
        ]

    def recording_path(self, mission_id: str) -> Path:
        """Raises KeyError: no recording of that mission."""
        if self.archive is None:
            raise KeyError("missions are not recorded (GS_RECORD_MISSIONS=false)")
        return self.archive.recording_path(mission_id)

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
