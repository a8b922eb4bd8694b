"""The REST API's request and response models (pydantic), apart from the wire
messages: they change for operators' reasons, the wire messages for vehicles'.

One definition for the server (``groundstation.api``) and its clients (the web UI's
``api_client``), so that neither guesses the other's shapes.
"""

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from groundstation.protocol.messages import (
    CommandKind,
    Failsafe,
    FlightMode,
    MissionPhase,
)

ParameterValue = bool | float | str
"""A scenario parameter: a number, a choice (a formation) or a switch."""

VEHICLE_ID_PATTERN = r"^[A-Za-z0-9_-]{1,64}$"
"""A vehicle id, as the wire protocol allows it (``messages.VehicleId``)."""
VehicleIdText = Annotated[str, Field(pattern=VEHICLE_ID_PATTERN)]


class Problem(BaseModel):
    """RFC 9457 problem details, the body of every error."""

    type: str = "about:blank"
    title: str
    status: int
    detail: str = ""


class ConflictOut(BaseModel):
    """Several agent processes claim one vehicle id: it is not flown."""

    vehicle_id: str
    kind: str = Field(description="duplicate_id")
    instance_ids: list[str] = Field(
        description="The claiming agent instances, oldest first."
    )
    age_s: float = Field(description="Seconds since the conflict was seen first.")


class CommandResultOut(BaseModel):
    """The last command sent to a vehicle and how it went."""

    kind: CommandKind
    accepted: bool
    reason: str = Field(description="The agent's refusal text or the delivery error.")
    mode: FlightMode | None
    age_s: float


class Health(BaseModel):
    status: str
    planner_running: bool
    vehicles_alive: int
    mission_phase: MissionPhase
    uptime_s: float
    conflicts: list[ConflictOut] = Field(
        default_factory=list, description="Vehicle ids claimed by several agents."
    )
    role: Literal["leader", "standby"] = Field(
        default="leader",
        description="Whether this ground station flies (leader) or is a hot "
        "standby that refuses mission requests.",
    )
    instance_id: str = Field(default="", description="This instance's election name.")
    leader: str | None = Field(
        default=None, description="Who leads, with its epoch; None before a leader."
    )
    planner_shards: list[str] | None = Field(
        default=None,
        description="The planner-shard processes alive (serve --planner-shards; "
        "empty: this ground station plans itself); None: no sharding.",
    )
    planner_shard_refusals: dict[str, int] | None = Field(
        default=None,
        description="Plans refused so far, by shard (a plan that did not answer "
        "its tick exactly: this ground station planned that shard's vehicles "
        "instead); None: no sharding.",
    )


class VehicleOut(BaseModel):
    vehicle_id: str
    alive: bool
    lost_age_s: float | None = Field(
        default=None,
        description="Seconds since its agent's liveliness token went away "
        "(None while alive, or never seen leaving).",
    )
    state_age_s: float | None
    mode: FlightMode | None
    failsafe: Failsafe | None
    armed: bool | None
    position_m: tuple[float, float, float] | None
    velocity_mps: tuple[float, float, float] | None
    battery_fraction: float | None
    position_valid: bool | None = None
    setpoints_received: int | None
    setpoints_rejected: int | None
    setpoints_not_current: int | None = None
    instance_id: str | None = Field(
        default=None, description="The agent process behind the latest state."
    )
    conflict: ConflictOut | None = None
    last_command: CommandResultOut | None = None


class ScenarioOut(BaseModel):
    name: str
    description: str
    min_vehicles: int
    max_vehicles: int | None
    parameters: dict[str, Any] = Field(
        description="The JSON schema of the scenario's parameters (bounds, "
        "defaults, descriptions, choices)."
    )


class MissionRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    scenario: str = Field(min_length=1, max_length=64)
    parameters: dict[str, ParameterValue] = Field(default_factory=dict, max_length=64)
    vehicles: list[VehicleIdText] | None = Field(
        default=None,
        max_length=1024,
        description="Vehicle ids; all live vehicles when omitted.",
    )


class MissionUpdate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    parameters: dict[str, ParameterValue] = Field(max_length=64)


class MissionOut(BaseModel):
    mission_id: str
    scenario: str
    phase: MissionPhase
    parameters: dict[str, ParameterValue]
    vehicles: list[str]
    heights_m: dict[str, float]
    reason: str
    mouse_id: str | None = None
    scripted: list[str] = Field(
        default_factory=list,
        description="Vehicles flown by a law of the scenario (the mouse).",
    )


class MissionRecordOut(BaseModel):
    """A past (or the current) mission and its summary."""

    mission_id: str
    scenario: str | None = None
    phase: str | None = Field(
        default=None, description="done, aborted, or the current mission's phase."
    )
    reason: str = ""
    started_s: float | None = None
    ended_s: float | None = None
    complete: bool = Field(
        default=False,
        description="False: the ground station stopped before the mission ended.",
    )
    summary: dict[str, Any] = Field(
        default_factory=dict,
        description="The mission's report: ring metrics, timing, the scenario's "
        "own metrics, failsafe events.",
    )
    recording_url: str | None = None


class JournalEntryOut(BaseModel):
    """One entry of the live stream (``GET /api/v1/events``)."""

    seq: int
    kind: Literal["vehicle_event", "phase", "command", "action"]
    stamp_s: float
    data: dict[str, Any]


class TelemetryVehicle(BaseModel):
    vehicle_id: str
    mode: FlightMode
    failsafe: Failsafe | None
    position_m: tuple[float, float, float]
    velocity_mps: tuple[float, float, float]
    battery_fraction: float | None
    state_age_s: float


class TelemetryOut(BaseModel):
    """The vehicles' latest states (the stream's ``telemetry`` event)."""

    stamp_s: float
    vehicles: list[TelemetryVehicle]


class VehicleCommandRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    kind: CommandKind
    height_m: float | None = Field(default=None, ge=0.5, le=100.0)


class VehicleCommandOut(BaseModel):
    vehicle_id: str
    accepted: bool
    reason: str
    mode: FlightMode | None


class PlannerStatsOut(BaseModel):
    ticks: int
    running_ticks: int
    deadline_misses: int
    deadline_miss_ratio: float
    jitter_ms_p50: float
    jitter_ms_p99: float
    replan_ms_p50: float
    replan_ms_p99: float
    commands_clamped: int = Field(
        default=0,
        description="Setpoints whose speed was cut to the agents' limit.",
    )
