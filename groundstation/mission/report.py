"""The summary of a mission: computed for every mission when it ends, kept with its
recording (``GET /api/v1/missions``) and written by ``groundstation demo --report``.
"""

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from groundstation import metrics
from groundstation.mission.lifecycle import Mission
from groundstation.mission.recorder import RecordedRun
from groundstation.protocol import Event, EventKind, VehicleState


@dataclass(frozen=True)
class LoopCounters:
    """The planner loop's counters at one moment (``PlannerLoop.counters``)."""

    ticks: int
    deadline_misses: int
    jitter_ms_p50: float = 0.0
    jitter_ms_p99: float = 0.0

    def since(self, start: "LoopCounters") -> "LoopCounters":
        """The counts between ``start`` and now; the jitter is this one's."""
        return LoopCounters(
            ticks=self.ticks - start.ticks,
            deadline_misses=self.deadline_misses - start.deadline_misses,
            jitter_ms_p50=self.jitter_ms_p50,
            jitter_ms_p99=self.jitter_ms_p99,
        )


REPORT_WINDOW_S = 20.0
"""The ring metrics are taken over the last this-many seconds of the run."""


def build_report(
    run: RecordedRun,
    loop: LoopCounters | None,
    last_states: dict[str, VehicleState],
    events: list[Event],
    extra: dict[str, Any] | None = None,
    scenario_metrics: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Ring metrics, timing, per-vehicle counters and the scenario's own metrics
    (``Scenario.metrics``) of one run; ``loop`` None: no loop counters.

    ``radius_*`` and ``angular_gap_cv`` use the last ``REPORT_WINDOW_S`` seconds of
    samples in which every mission vehicle was flying; ``min_separation_m`` uses
    every such sample after take-off (horizontal distance). A scenario metric of
    the same name (the holding pattern's, over the whole run and so over the
    ring's forming too) does not replace them.
    """
    report: dict[str, Any] = dict(extra or {})
    report["mission_id"] = run.mission_id
    report["vehicles"] = run.vehicles
    report["samples"] = int(run.times_s.size)
    ring: dict[str, float | None]
    if run.times_s.size >= 2:
        window = run.times_s >= run.times_s[-1] - REPORT_WINDOW_S
        ring = dict(metrics.ring_metrics(run.positions_m[window]))
        ring["min_separation_m"] = metrics.min_separation_m(run.positions_m)
        report["running_s"] = float(run.times_s[-1] - run.times_s[0])
    else:
        ring = {
            k: None
            for k in (
                "radius_mean_m",
                "radius_std_m",
                "angular_gap_cv",
                "min_separation_m",
            )
        }
        report["running_s"] = 0.0
    report.update(ring)
    replan = run.replan_ms if run.replan_ms.size else np.zeros(1)
    report["replan_ms_p50"] = float(np.percentile(replan, 50))
    report["replan_ms_p99"] = float(np.percentile(replan, 99))
    samples = run.replan_samples if run.replan_samples.size else np.zeros(1)
    report["replan_samples_p50"] = int(np.percentile(samples, 50))
    report["replan_samples_min"] = int(samples.min())
    if loop is not None:
        report["ticks"] = loop.ticks
        report["deadline_misses"] = loop.deadline_misses
        report["deadline_miss_ratio"] = (
            loop.deadline_misses / loop.ticks if loop.ticks else 0.0
        )
        report["jitter_ms_p50"] = loop.jitter_ms_p50
        report["jitter_ms_p99"] = loop.jitter_ms_p99
    report["setpoints_received"] = {
        v: (last_states[v].setpoints_received if v in last_states else 0)
        for v in run.vehicles
    }
    report["setpoints_rejected"] = {
        v: (last_states[v].setpoints_rejected if v in last_states else 0)
        for v in run.vehicles
    }
    # the scenario's metrics take the whole run; where one names a ring metric the
    # report already takes over its window, the window's value stands
    report.update({k: v for k, v in (scenario_metrics or {}).items() if k not in ring})
    report["failsafe_events"] = [
        {
            "vehicle_id": e.vehicle_id,
            "kind": e.kind.value,
            "failsafe": e.failsafe.value if e.failsafe else None,
            "detail": e.detail,
            "stamp_s": e.stamp_s,
        }
        for e in events
        if e.kind
        in (EventKind.FAILSAFE_ENTERED, EventKind.FAILSAFE_LEFT, EventKind.CRASHED)
    ]
    return report


def mission_summary(
    mission: Mission,
    run: RecordedRun,
    loop: LoopCounters | None,
    last_states: dict[str, VehicleState],
    events: list[Event],
    commands_clamped: int = 0,
) -> dict[str, Any]:
    """The summary kept with a mission's recording: its report, its scenario's
    metrics, its phases, the agents' events of its vehicles while it flew."""
    positions = run.positions_m
    return build_report(
        run,
        loop,
        last_states,
        [
            e
            for e in events
            if e.vehicle_id in mission.vehicles and e.stamp_s >= mission.started_wall_s
        ],
        extra={
            "scenario": mission.scenario.name,
            "parameters": mission.scenario.parameter_values(mission.params),
            "phase": mission.phase.value,
            "reason": mission.reason,
            "started_s": mission.started_wall_s,
            "ended_s": time.time(),
            "seed": mission.seed,
            "num_vehicles": len(mission.vehicles),
            "commands_clamped": commands_clamped,
            "phases": [
                {"phase": c.phase.value, "reason": c.reason, "stamp_s": c.stamp_s}
                for c in mission.history
            ],
            "complete": True,
        },
        scenario_metrics=(
            mission.scenario.metrics(mission.params, run.vehicles, positions)
            if positions.shape[0]
            else {}
        ),
    )
