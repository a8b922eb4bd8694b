"""Mission control's messages, built for the wire and put in one place.

Every message mission control sends leaves through ``Outbox``: it numbers them
(one sequence for the process), puts them on the bus and hands each to the
mission's recording, so what was recorded is exactly what was sent.
"""

import itertools
import logging
import time
from collections.abc import Callable

import numpy as np

from groundstation.mission.geofence import mission_geofence, widened
from groundstation.mission.lifecycle import Mission
from groundstation.mission.tick import TickOutput, TickReport
from groundstation.protocol import (
    Box,
    Keys,
    Message,
    MissionState,
    Plan,
    PlannedPath,
    PlannerStats,
    Setpoint,
    World,
)

_log = logging.getLogger(__name__)

OBSTACLE_HEIGHT_M = 20.0
"""Height of the scenario's boxes in the World message (the planner's are 2D)."""

Put = Callable[[str, Message], None]


class Outbox:
    def __init__(
        self,
        put: Put,
        keys: Keys,
        setpoint_ttl_s: float,
        wall_clock_s: Callable[[], float] = time.time,
    ) -> None:
        self._put = put
        self.wall_clock_s = wall_clock_s
        """What stamps every message (seconds since the Unix epoch): the real
        wall clock; a flight on virtual time passes its own."""
        self._keys = keys
        self._ttl_s = setpoint_ttl_s
        self._seq = itertools.count(1)
        self.sink: Put | None = None
        """Where every sent message is also handed (the mission's recording)."""
        self.fence: tuple[int, str] = (0, "")
        """The leader's (epoch, instance id) that every setpoint carries."""

    def next_seq(self) -> int:
        return next(self._seq)

    def send(self, key: str, message: Message) -> None:
        self._put(key, message)
        sink = self.sink
        if sink is not None:
            try:
                sink(key, message)
            except Exception:
                _log.exception("recording %s failed", key)

    def setpoints(self, mission: Mission, out: TickOutput) -> None:
        stamp = self.wall_clock_s()
        pairs = [
            *zip(out.members, out.commands_mps, strict=True),
            *zip(out.scripted, out.scripted_commands_mps, strict=True),
        ]
        for vehicle_id, command in pairs:
            self.send(
                self._keys.setpoint(vehicle_id),
                Setpoint(
                    seq=self.next_seq(),
                    stamp_s=stamp,
                    vehicle_id=vehicle_id,
                    mission_id=mission.mission_id,
                    velocity_mps=(float(command[0]), float(command[1])),
                    height_m=mission.heights_m[vehicle_id],
                    ttl_s=self._ttl_s,
                    leader_epoch=self.fence[0],
                    leader_id=self.fence[1],
                ),
            )

    def plan(self, mission: Mission, out: TickOutput, tick: int, dt_s: float) -> None:
        paths = out.mean_paths_m
        self.send(
            self._keys.planner_plan,
            Plan(
                seq=self.next_seq(),
                stamp_s=self.wall_clock_s(),
                tick=tick,
                mission_id=mission.mission_id,
                dt_s=dt_s,
                paths=[
                    PlannedPath(
                        vehicle_id=vehicle_id,
                        positions_m=[(float(p[0]), float(p[1])) for p in paths[i]],
                        height_m=mission.heights_m[vehicle_id],
                    )
                    for i, vehicle_id in enumerate(out.members)
                ],
            ),
        )

    def stats(
        self,
        mission: Mission,
        report: TickReport,
        tick: int,
        tick_interval_ms: float,
        deadline_misses: int,
        jitter_ms: float,
    ) -> None:
        self.send(
            self._keys.planner_stats,
            PlannerStats(
                seq=self.next_seq(),
                stamp_s=self.wall_clock_s(),
                tick=tick,
                mission_id=mission.mission_id,
                scenario=mission.scenario.name,
                vehicles=report.vehicles,
                replan_ms=report.replan_ms,
                tick_interval_ms=tick_interval_ms,
                ess=report.ess,
                state_cost=float(np.clip(report.state_cost, -1e9, 1e9)),
                num_samples=report.num_samples,
                horizon_steps=report.horizon_steps,
                deadline_misses=deadline_misses,
                jitter_ms=jitter_ms,
            ),
        )

    def broadcast(self, mission: Mission) -> None:
        """The mission's state and its world (on change and at 1 Hz)."""
        stamp = self.wall_clock_s()
        scenario = mission.scenario
        geometry = scenario.world(mission.params, len(mission.vehicles))
        mission.geofence = widened(
            mission.geofence,
            mission_geofence(
                scenario,
                mission.params,
                list(mission.heights_m.values()),
                mission.start_extent_m,
            ),
        )
        self.send(
            self._keys.mission,
            MissionState(
                seq=self.next_seq(),
                stamp_s=stamp,
                mission_id=mission.mission_id,
                scenario=scenario.name,
                phase=mission.phase,
                parameters=scenario.parameter_values(mission.params),
                vehicles=mission.vehicles,
                reason=mission.reason,
            ),
        )
        self.send(
            self._keys.world,
            World(
                seq=self.next_seq(),
                stamp_s=stamp,
                mission_id=mission.mission_id,
                obstacles=[
                    Box(
                        name=f"obstacle-{i}",
                        min_m=(x0, y0, 0.0),
                        max_m=(x1, y1, OBSTACLE_HEIGHT_M),
                    )
                    for i, (x0, x1, y0, y1) in enumerate(geometry.obstacles)
                ],
                target_m=geometry.target_m,
                geofence=mission.geofence,
                mouse_id=mission.scripted[0] if mission.scripted else None,
            ),
        )
