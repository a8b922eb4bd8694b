"""The JSON report of a mission run (``groundstation demo --report FILE``)."""

from typing import Any

import numpy as np

from groundstation import metrics
from groundstation.mission.recorder import RecordedRun
from groundstation.mission.runner import LoopStats
from groundstation.protocol import Event, EventKind, VehicleState

REPORT_WINDOW_S = 20.0
"""The ring metrics are taken over the last this-many seconds of the run."""


def build_report(
    run: RecordedRun,
    loop: LoopStats,
    last_states: dict[str, VehicleState],
    events: list[Event],
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Ring metrics, timing and per-vehicle counters of one run.

    ``radius_*`` and ``angular_gap_cv`` use the last ``REPORT_WINDOW_S`` seconds of
    samples in which every mission vehicle was flying; ``min_separation_m`` uses
    every such sample after take-off (horizontal distance).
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
    report["ticks"] = loop.ticks
    report["deadline_misses"] = loop.deadline_misses
    report["deadline_miss_ratio"] = loop.deadline_miss_ratio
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
    report.update(scenario_metrics(str(report.get("scenario", "")), run))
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


def scenario_metrics(scenario: str, run: RecordedRun) -> dict[str, Any]:
    """What the scenario itself is judged by (DESIGN §1), from the recorded run.

    cat_mouse: ``mouse_inside_fraction`` (share of samples in which the mouse is
    inside the cats' polygon: no angular gap of pi or more between the cats seen
    from the mouse) and ``mean_cat_mouse_distance_m``. drunken: ``route`` (``gap``
    when the vehicle crosses x = 10 m between the wall and the building, ``around``
    otherwise, ``none`` if it never crosses) and ``final_distance_to_target_m``.
    """
    p = run.positions_m
    if p.shape[0] == 0:
        return {}
    if scenario == "cat_mouse" and p.shape[1] >= 2:
        cats, mouse = p[:, :-1, :], p[:, -1, :]
        rel = cats - mouse[:, None, :]
        angles = np.sort(np.arctan2(rel[..., 1], rel[..., 0]), axis=1)
        gaps = np.diff(np.concatenate([angles, angles[:, :1] + 2 * np.pi], axis=1))
        inside = np.max(gaps, axis=1) < np.pi
        return {
            "mouse_inside_fraction": float(np.mean(inside)),
            "mean_cat_mouse_distance_m": float(
                np.mean(np.hypot(rel[..., 0], rel[..., 1]))
            ),
        }
    if scenario == "drunken" and p.shape[1] == 1:
        x, y = p[:, 0, 0], p[:, 0, 1]
        crossing = np.nonzero((x[:-1] < 10.0) & (x[1:] >= 10.0))[0]
        if crossing.size == 0:
            route = "none"
        else:
            y_cross = float(y[crossing[0]])
            route = "gap" if -5.5 <= y_cross <= -4.0 else "around"
        return {
            "route": route,
            "final_distance_to_target_m": float(np.hypot(x[-1] - 20.0, y[-1])),
        }
    return {}
