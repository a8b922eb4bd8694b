"""One fixed, fully populated instance of every wire message.

Shared by the round-trip and golden-bytes tests. Every optional field is set to a
non-default value so the golden files pin the encoding of every field. Change a
value here only together with the golden files (``REGEN_GOLDEN=1``).
"""

from groundstation.protocol import (
    Box,
    Command,
    CommandKind,
    CommandReply,
    Event,
    EventKind,
    Failsafe,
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
from groundstation.protocol.messages import Message

STAMP_S = 1_700_000_000.125

SAMPLES: dict[str, Message] = {
    "vehicle_state": VehicleState(
        seq=42,
        stamp_s=STAMP_S,
        vehicle_id="uav-01",
        position_m=(7.25, -3.5, 2.0),
        velocity_mps=(0.5, -0.25, 0.0),
        yaw_rad=1.5707963267948966,
        armed=True,
        mode=FlightMode.TRACKING,
        failsafe=Failsafe.SETPOINT_STALE,
        battery_fraction=0.875,
        setpoints_received=1200,
        setpoints_rejected=3,
        target_height_m=2.5,
    ),
    "setpoint": Setpoint(
        seq=7,
        stamp_s=STAMP_S,
        vehicle_id="uav-01",
        mission_id="m-20240101-01",
        velocity_mps=(1.25, -0.75),
        height_m=2.5,
        heading_rad=-0.5,
        ttl_s=0.25,
    ),
    "command": Command(
        seq=3,
        stamp_s=STAMP_S,
        vehicle_id="uav-02",
        kind=CommandKind.TAKEOFF,
        height_m=3.0,
        mission_id="m-20240101-01",
    ),
    "command_reply": CommandReply(
        seq=4,
        stamp_s=STAMP_S,
        vehicle_id="uav-02",
        kind=CommandKind.TAKEOFF,
        accepted=False,
        reason="not armed",
        mode=FlightMode.LANDED,
    ),
    "event": Event(
        seq=9,
        stamp_s=STAMP_S,
        vehicle_id="uav-03",
        kind=EventKind.FAILSAFE_ENTERED,
        failsafe=Failsafe.PLANNER_LOST,
        mode=FlightMode.LANDING,
        detail="no planner liveliness for 5.0 s",
        position_m=(1.0, 2.0, 3.0),
    ),
    "planner_stats": PlannerStats(
        seq=1000,
        stamp_s=STAMP_S,
        tick=999,
        mission_id="m-20240101-01",
        scenario="holding",
        vehicles=10,
        replan_ms=12.5,
        tick_interval_ms=66.625,
        ess=312.75,
        state_cost=-1234.5,
        num_samples=2000,
        horizon_steps=30,
        deadline_misses=2,
        jitter_ms=0.375,
    ),
    "plan": Plan(
        seq=1001,
        stamp_s=STAMP_S,
        tick=999,
        mission_id="m-20240101-01",
        dt_s=0.1,
        paths=[
            PlannedPath(
                vehicle_id="uav-01",
                positions_m=[(0.0, 0.0), (0.5, 0.25), (1.0, 0.5)],
                height_m=2.0,
            ),
            PlannedPath(vehicle_id="uav-02", positions_m=[], height_m=3.0),
        ],
    ),
    "mission_state": MissionState(
        seq=11,
        stamp_s=STAMP_S,
        mission_id="m-20240101-01",
        scenario="holding",
        phase=MissionPhase.RUNNING,
        parameters={"radius_m": 8.0, "lambda": 0.5, "gamma": 1.0},
        vehicles=["uav-01", "uav-02", "uav-03"],
        origin_lat_deg=47.397742,
        origin_lon_deg=8.545594,
        origin_alt_m=488.0,
    ),
    "world": World(
        seq=12,
        stamp_s=STAMP_S,
        mission_id="m-20240101-01",
        obstacles=[
            Box(name="pillar", min_m=(-1.0, -1.0, 0.0), max_m=(1.0, 1.0, 5.0)),
            Box(min_m=(4.0, 4.0, 0.0), max_m=(5.0, 6.0, 2.5)),
        ],
        target_m=(3.0, -4.0),
        geofence=Geofence(radius_m=50.0, floor_m=0.5, ceiling_m=20.0),
        mouse_id="uav-03",
    ),
}
