"""REST request and response models (pydantic), apart from the wire protocol.

They change for operators' reasons, the wire messages for vehicles' reasons.
"""

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from groundstation.protocol import CommandKind, Failsafe, FlightMode, MissionPhase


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


class VehicleOut(BaseModel):
    vehicle_id: str
    alive: bool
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
    parameters: dict[str, dict[str, Any]]


class MissionRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    scenario: str = Field(min_length=1, max_length=64)
    parameters: dict[str, float] = Field(default_factory=dict)
    vehicles: list[str] | None = Field(
        default=None, description="Vehicle ids; all live vehicles when omitted."
    )


class MissionUpdate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    parameters: dict[str, float]


class MissionOut(BaseModel):
    mission_id: str
    scenario: str
    phase: MissionPhase
    parameters: dict[str, float]
    vehicles: list[str]
    heights_m: dict[str, float]
    reason: str
    mouse_id: str | None = None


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
