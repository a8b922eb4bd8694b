"""A ground-station service over the in-memory bus: what the API's lifespan runs in
unit tests (``create_app(settings, service_factory=...)``), with the real mission
control, planner loop object and MCAP archive."""

import time
from pathlib import Path
from typing import Any

from groundstation.mission.clock import ManualClock
from groundstation.mission.mcap_archive import McapArchive
from groundstation.mission.planning import InlineExecutor
from groundstation.mission.runner import PlannerLoop
from groundstation.settings import GroundstationSettings
from tests.unit.mission.conftest import make_control
from tests.unit.mission.fakes import FakeBus

TOKEN = "test-token-123"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


class FakeService:
    def __init__(
        self, settings: GroundstationSettings, vehicles: list[str], **control: Any
    ) -> None:
        self.settings = settings
        self.clock = ManualClock(100.0)
        self.bus = FakeBus(vehicles, self.clock)
        self.archive = (
            McapArchive(settings.recordings_dir)
            if settings.recordings_dir is not None
            else None
        )
        control.setdefault("command_executor", InlineExecutor())
        self.control = make_control(self.bus, archive=self.archive, **control)
        self.loop = PlannerLoop(self.control)
        self.control.loop_counters = self.loop.counters
        self.started_wall_s = time.time()
        self.running = False
        self.closed = False

    def role(self) -> tuple[str, str, str | None]:
        return ("leader", "gs-test", "gs-test (epoch 1)")

    def planner_shards(self) -> list[str] | None:
        return None

    def planner_shard_refusals(self) -> dict[str, int] | None:
        return None

    def start(self) -> None:
        self.running = True

    def close(self) -> None:
        self.running = False
        self.closed = True
        self.control.close()

    def tick(self, count: int = 1) -> None:
        """Advance the loop: the agents' states received, a tick, its stats."""
        for _ in range(count):
            self.clock.advance(1.0 / 15.0)
            for vehicle_id, entry in self.bus.latest_states().items():
                self.control.record_state(
                    self.bus.keys.state(vehicle_id), entry.message
                )
            report = self.control.tick(self.clock.now_s())
            if report is not None:
                self.control.publish_stats(report, 66.7, 0, 0.1)

    def archive_summaries(self) -> list[dict[str, Any]]:
        return self.archive.summaries() if self.archive is not None else []

    def recording_path(self, mission_id: str) -> Path:
        if self.archive is None:
            raise KeyError(mission_id)
        return self.archive.recording_path(mission_id)


def settings_for(recordings_dir: Path | None = None) -> GroundstationSettings:
    return GroundstationSettings(api_token=TOKEN, recordings_dir=recordings_dir)


def factory(vehicles: list[str], holder: list[FakeService], **control: Any):
    def build(settings: GroundstationSettings) -> FakeService:
        service = FakeService(settings, vehicles, **control)
        holder.append(service)
        return service

    return build
