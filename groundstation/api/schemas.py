"""REST request and response models (pydantic), apart from the wire protocol.

They change for operators' reasons, the wire messages for vehicles' reasons.
"""

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from groundstation.protocol import CommandKind, FlightMode, MissionPhase


class Problem(BaseModel):
    """RFC 9457 problem details, the body of every error."""

    type: str = "about:blank"
    title: str
    status: int
    detail: str = ""


class Health(BaseModel):
    status: str
    planner_running: bool
    vehicles_alive: int
    mission_phase: MissionPhase
    uptime_s: float


class VehicleOut(BaseModel):
    vehicle_id: str
    alive: bool
    state_age_s: float | None
    mode: FlightMode | None
    failsafe: str | None
    armed: bool | None
    position_m: tuple[float, float, float] | None
    velocity_mps: tuple[float, float, float] | None
    battery_fraction: float | None
    setpoints_received: int | None
    setpoints_rejected: int | None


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
