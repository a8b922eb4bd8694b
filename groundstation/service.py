"""The ground-station service: bus, mission control, planner loop and the mission
archive together.

``GroundstationService`` is what the REST API's lifespan runs (``groundstation
serve`` and ``groundstation demo``). It opens the Zenoh session, warms up the
planner kernels (so the first 15 Hz tick never pays the compile), stands for
election (``leadership``) and starts the loop thread. The leader declares the
planner's liveliness token and flies the mission; a standby mirrors the leader's
mission state and world, and takes the mission over when the leader's token goes.
Every mission is recorded to ``settings.recordings_dir`` as MCAP.
"""

import logging
import secrets
import threading
import time
from pathlib import Path
from typing import Any, Literal, TypeVar

from groundstation.bus import GroundstationBus
from groundstation.leadership import Fence, Leadership
from groundstation.mission.budget import SampleBudget
from groundstation.mission.control import MissionControl
from groundstation.mission.mcap_archive import McapArchive
from groundstation.mission.planning import PlannerFactory, planner_factory_for
from groundstation.mission.runner import PlannerLoop
from groundstation.protocol import DecodeError, MissionState, World, decode
from groundstation.recording.catalog import default_recordings_dir
from groundstation.settings import GroundstationSettings
from groundstation.sharding.planner import Refusals, ShardedFactory
from groundstation.sharding.remote import RemoteShards

_log = logging.getLogger(__name__)

_Mirrored = TypeVar("_Mirrored", MissionState, World)

SHARD_DEADLINE_FRACTION = 0.6
"""With planner shards, a tick waits this part of its period for their plans."""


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
        self.shards: RemoteShards | None = None
        self.shard_refusals: Refusals | None = None
        factory: PlannerFactory = planner_factory_for(settings.planner_mode)
        if settings.planner_shards:
            self.shards = RemoteShards(
                self.bus, deadline_s=SHARD_DEADLINE_FRACTION / settings.rate_hz
            )
            factory = ShardedFactory(
                self.shards,
                mission_id=self._mission_id,
                fence=lambda: self.control.fence,
                mode=settings.planner_mode,
            )
            self.shard_refusals = factory.refusals
        self.control = MissionControl(
            self.bus,
            period_s=1.0 / settings.rate_hz,
            setpoint_ttl_s=settings.setpoint_ttl_s,
            planner_factory=factory,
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
        self.instance_id = settings.instance_id or f"gs-{secrets.token_hex(4)}"
        self.leadership = Leadership(
            self.bus, self.instance_id, on_lead=self._lead, on_follow=self._follow
        )
        self._mirror_lock = threading.Lock()
        self._mirrored: MissionState | None = None
        self._mirrored_world: World | None = None
        self._running = False

    def _mission_id(self) -> str:
        mission = self.control.current()
        return mission.mission_id if mission is not None else ""

    def start(self) -> None:
        started = time.perf_counter()
        self.control.warm_up()
        _log.info("planner warm-up %.1f s", time.perf_counter() - started)
        self.control.follow(None)
        self.bus.subscribe(self.bus.keys.mission, self._on_mission)
        self.bus.subscribe(self.bus.keys.world, self._on_world)
        self.leadership.start()
        self.loop.start()
        self._running = True
        if self.archive is not None:
            _log.info("missions are recorded in %s", self.archive.directory)

    @property
    def running(self) -> bool:
        return self._running

    def planner_shards(self) -> list[str] | None:
        """The planner shards alive (empty: this process plans); None: unsharded."""
        return None if self.shards is None else self.shards.remote_shards()

    def planner_shard_refusals(self) -> dict[str, int] | None:
        """Plans refused so far, by shard; None: unsharded."""
        refusals = self.shard_refusals
        return None if refusals is None else refusals.by_shard()

    def role(self) -> tuple[Literal["leader", "standby"], str, str | None]:
        """(leader or standby, this instance's id, who leads or None)."""
        leader = self.leadership.leader
        return (
            "leader" if self.leadership.leading else "standby",
            self.instance_id,
            str(leader) if leader is not None else None,
        )

    # -- leadership (Zenoh's or the election's thread) -----------------------

    def _lead(self, fence: Fence) -> None:
        with self._mirror_lock:
            mirrored, world = self._mirrored, self._mirrored_world
        self.control.lead(
            fence.epoch, fence.instance_id, mirrored, world, time.monotonic()
        )
        self.bus.declare_planner_alive()

    def _follow(self, leader: Fence | None) -> None:
        self.bus.undeclare_planner_alive()
        self.control.follow(str(leader) if leader is not None else None)

    def _on_mission(self, sample: Any) -> None:
        state = self._mirrored_message(sample, MissionState)
        if state is not None:
            with self._mirror_lock:
                self._mirrored = state

    def _on_world(self, sample: Any) -> None:
        world = self._mirrored_message(sample, World)
        if world is not None:
            with self._mirror_lock:
                self._mirrored_world = world

    def _mirrored_message(self, sample: Any, kind: type[_Mirrored]) -> _Mirrored | None:
        """The leader's message in ``sample`` for a standby to keep; None while
        this instance leads (its own) or when it does not decode."""
        if self.leadership.leading:
            return None
        try:
            return decode(sample.payload.to_bytes(), kind)
        except DecodeError as exc:
            _log.warning("ignored a %s: %s", kind.__name__, exc)
            return None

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
        standbys = self.leadership.standbys()
        if self._running and self.leadership.leading:
            mission = self.control.current()
            if mission is not None and standbys:
                _log.warning(
                    "shutting down with mission %s active: handing it over to the "
                    "standby (%s)",
                    mission.mission_id,
                    ", ".join(standbys),
                )
            elif mission is not None:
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
        self.leadership.close()  # the leader's token goes: a standby takes over
        self.control.close()
        self.bus.close()
        self._running = False
