"""Valid instances of every record type a recording holds, and a recording of them."""

import time
from pathlib import Path

from groundstation.protocol import (
    Event,
    EventKind,
    FlightMode,
    Geofence,
    MissionPhase,
    MissionState,
    Plan,
    PlannedPath,
    PlannerStats,
    Setpoint,
    VehicleState,
    World,
)
from groundstation.recording.channels import (
    ApiAction,
    MissionMetadata,
    PhaseRecord,
    Record,
)
from groundstation.recording.writer import MissionRecording

MISSION_ID = "m-0123456789"
VEHICLES = ("uav-01", "uav-02", "uav-03")
METADATA = MissionMetadata(
    scenario="holding", parameters={"radius_m": 4.0}, vehicles=list(VEHICLES)
)


def state(vehicle_id: str, seq: int, stamp_s: float | None = None) -> VehicleState:
    return VehicleState(
        seq=seq,
        stamp_s=time.time() if stamp_s is None else stamp_s,
        vehicle_id=vehicle_id,
        position_m=(0.1 * seq, -0.05 * seq, 2.0),
        velocity_mps=(0.5, -0.25, 0.0),
        yaw_rad=0.25,
        armed=True,
        mode=FlightMode.TRACKING,
    )


def one_of_each(seq: int, stamp_s: float | None = None) -> list[tuple[str, Record]]:
    """(topic, record) for every topic of a three-vehicle mission."""
    now = time.time() if stamp_s is None else stamp_s
    out: list[tuple[str, Record]] = []
    for vid in VEHICLES:
        out.append((f"vehicle/{vid}/state", state(vid, seq, now)))
        out.append(
            (
                f"vehicle/{vid}/setpoint",
                Setpoint(
                    seq=seq,
                    stamp_s=now,
                    vehicle_id=vid,
                    mission_id=MISSION_ID,
                    velocity_mps=(1.0, 0.5),
                    height_m=2.0,
                ),
            )
        )
        out.append(
            (
                f"vehicle/{vid}/event",
                Event(
                    seq=seq,
                    stamp_s=now,
                    vehicle_id=vid,
                    kind=EventKind.MODE_CHANGED,
                    mode=FlightMode.TRACKING,
                ),
            )
        )
    out += [
        (
            "planner/plan",
            Plan(
                seq=seq,
                stamp_s=now,
                tick=seq,
                mission_id=MISSION_ID,
                dt_s=0.1,
                paths=[
                    PlannedPath(
                        vehicle_id=vid, positions_m=[(0.0, 0.0), (1.0, 1.0)], height_m=2
                    )
                    for vid in VEHICLES
                ],
            ),
        ),
        (
            "planner/stats",
            PlannerStats(
                seq=seq,
                stamp_s=now,
                tick=seq,
                mission_id=MISSION_ID,
                scenario="holding",
                vehicles=3,
                replan_ms=9.5,
                tick_interval_ms=66.7,
                ess=120.0,
                state_cost=12.5,
                num_samples=512,
                horizon_steps=20,
                deadline_misses=0,
                jitter_ms=0.5,
            ),
        ),
        (
            "mission",
            MissionState(
                seq=seq,
                stamp_s=now,
                mission_id=MISSION_ID,
                scenario="holding",
                phase=MissionPhase.RUNNING,
                parameters={"radius_m": 4.0},
                vehicles=list(VEHICLES),
            ),
        ),
        (
            "world",
            World(
                seq=seq,
                stamp_s=now,
                mission_id=MISSION_ID,
                target_m=(1.0, 2.0),
                geofence=Geofence(radius_m=50.0, floor_m=0.0, ceiling_m=10.0),
            ),
        ),
        (
            "mission/phase",
            PhaseRecord(
                mission_id=MISSION_ID,
                phase=MissionPhase.RUNNING,
                previous=MissionPhase.TAKEOFF,
                reason="all hovering",
                stamp_s=now,
            ),
        ),
        (
            "api/action",
            ApiAction(
                who="operator",
                what="update",
                detail={"radius_m": 5.0},
                outcome="accepted",
                stamp_s=now,
            ),
        ),
    ]
    return out


TOPIC_COUNT = len(one_of_each(0))


def open_recording(directory: Path, **kwargs: object) -> MissionRecording:
    return MissionRecording(
        directory / f"{MISSION_ID}.mcap", MISSION_ID, "swarm", METADATA, **kwargs
    )
