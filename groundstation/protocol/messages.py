"""Messages exchanged over Zenoh, one definition for every process
(docs/architecture.md, "Wire protocol").

Leaf module: imports the standard library and msgspec only. Every message is a
frozen msgspec Struct encoded as a JSON object with a ``type`` tag, the schema
version, the sender's sequence number and a wall-clock timestamp. Every number is
SI and the frame is ENU in the mission's local frame unless the field name says
otherwise. The annotations carry the validation: decoding with ``codec.decode``
rejects wrong types, missing fields, non-finite numbers and out-of-range values.
Unknown fields are ignored, so a newer sender may add optional fields within the
same schema version.

New enum values (docs/architecture.md, "Protocol evolution: new enum values"): the
enums that describe (``FlightMode``, ``Failsafe``, ``EventKind``, ``MissionPhase``)
may gain members within a schema version. A decoder maps a value it does not know
to the enum's ``UNKNOWN`` member, so an older agent, UI or standby keeps every
message of a newer sender and reads only that field as "unknown"; ``UNKNOWN`` is a
decoder's fallback and ``codec.encode`` never sends it. ``CommandKind`` instructs
and stays closed: a command of a kind the agent does not know is rejected whole,
never guessed. Removing or renaming a member, or a new required field, is
incompatible: bump SCHEMA_VERSION.
"""

import contextlib
import enum
import itertools
import math
import threading
from collections.abc import Iterator
from typing import Annotated

import msgspec

SCHEMA_VERSION = 1
"""Bumped on any incompatible change; also visible in the key space (``v1``)."""

# Bounds for the wire, generous on purpose: they reject garbage (1e300, negative
# counts), not unusual flights. Agents apply their own, tighter flight limits.
Coordinate_m = Annotated[float, msgspec.Meta(ge=-1.0e5, le=1.0e5)]
Speed_mps = Annotated[float, msgspec.Meta(ge=-100.0, le=100.0)]
Height_m = Annotated[float, msgspec.Meta(ge=-1.0e3, le=1.0e4)]
Angle_rad = Annotated[float, msgspec.Meta(ge=-4.0 * math.pi, le=4.0 * math.pi)]
Stamp_s = Annotated[float, msgspec.Meta(ge=0.0, le=1.0e11)]
Duration_s = Annotated[float, msgspec.Meta(gt=0.0, le=60.0)]
Fraction = Annotated[float, msgspec.Meta(ge=0.0, le=1.0)]
Count = Annotated[int, msgspec.Meta(ge=0, le=2**53)]
Seq = Annotated[int, msgspec.Meta(ge=0, le=2**53)]
Schema = Annotated[int, msgspec.Meta(ge=1, le=SCHEMA_VERSION)]
VehicleId = Annotated[str, msgspec.Meta(pattern=r"^[A-Za-z0-9_-]{1,64}\Z")]
Name = Annotated[str, msgspec.Meta(min_length=0, max_length=128)]
Text = Annotated[str, msgspec.Meta(max_length=1024)]
Real = Annotated[float, msgspec.Meta(ge=-1.0e9, le=1.0e9)]

Vec2_m = tuple[Coordinate_m, Coordinate_m]
Vec3_m = tuple[Coordinate_m, Coordinate_m, Height_m]
Vec2_mps = tuple[Speed_mps, Speed_mps]
Vec3_mps = tuple[Speed_mps, Speed_mps, Speed_mps]


UNKNOWN_VALUE = "unknown"
"""The value an open enum's decoder gives a member it does not know."""


class OpenEnum(enum.StrEnum):
    """A wire enum that may gain members within a schema version: decoded, an
    unknown value becomes the subclass's ``UNKNOWN`` member (only while decoding a
    message; in Python code an unknown value is still a ValueError)."""

    @classmethod
    def _missing_(cls, value: object) -> "OpenEnum | None":
        if isinstance(value, str) and getattr(_decoding, "active", False):
            return cls(UNKNOWN_VALUE)
        return None


class FlightMode(OpenEnum):
    """What the agent is doing with its vehicle."""

    DISARMED = "disarmed"
    LANDED = "landed"
    TAKEOFF = "takeoff"
    HOVER = "hover"
    TRACKING = "tracking"
    HOLD = "hold"
    LANDING = "landing"
    RETURNING = "returning"
    """Flying back to its launch point to land there (battery low, operator RTL)."""
    CRASHED = "crashed"
    PILOT = "pilot"
    """The autopilot flies in a mode the agent did not ask for (a pilot's LOITER,
    ALT_HOLD, another ground station's switch): the agent sends nothing and
    switches no mode until it is given GUIDED back."""
    UNKNOWN = UNKNOWN_VALUE
    """A mode of a newer agent: read as in the air and not under the plan."""


class Failsafe(OpenEnum):
    """The agent's failsafes (docs/architecture.md, "Failsafes"); it reports the one
    in force."""

    SETPOINT_STALE = "setpoint_stale"
    LINK_LOST = "link_lost"
    PLANNER_LOST = "planner_lost"
    GEOFENCE = "geofence"
    BATTERY_LOW = "battery_low"
    BATTERY_CRITICAL = "battery_critical"
    AUTOPILOT_LINK_LOST = "autopilot_link_lost"
    EMERGENCY = "emergency"
    IDLE_TIMEOUT = "idle_timeout"
    """Hovered after take-off without ever receiving a setpoint: landing."""
    POSITION_INVALID = "position_invalid"
    """The position estimate is invalid (EKF flags, no GPS fix, NaN or stale)."""
    AGENT_FAULT = "agent_fault"
    """The agent's own control tick failed: holding on the last good reading."""
    DUPLICATE_ID = "duplicate_id"
    """Another agent process claims this vehicle id: not flown until resolved."""
    UNKNOWN = UNKNOWN_VALUE
    """A failsafe of a newer agent: in force, not named here."""


class EventKind(OpenEnum):
    FAILSAFE_ENTERED = "failsafe_entered"
    FAILSAFE_LEFT = "failsafe_left"
    MODE_CHANGED = "mode_changed"
    SETPOINT_REJECTED = "setpoint_rejected"
    CRASHED = "crashed"
    BATTERY = "battery"
    LINK = "link"
    COMMAND_RESULT = "command_result"
    """What the flight controller answered to a manoeuvre the agent started by
    itself (a failsafe's land or return): its result code and reason."""
    AUTOPILOT_TEXT = "autopilot_text"
    """A STATUSTEXT of the vehicle's autopilot (notice or more severe), in
    ``detail`` with its severity: ``WARNING: PreArm: Need Position Estimate``."""
    UNKNOWN = UNKNOWN_VALUE
    """An event of a newer sender; its text still says what happened."""


class CommandKind(enum.StrEnum):
    ARM = "arm"
    DISARM = "disarm"
    TAKEOFF = "takeoff"
    LAND = "land"
    HOLD = "hold"
    KILL = "kill"
    """Disarm in the air: the operator's last resort."""
    RESET = "reset"
    """Clear a latched land failsafe once the vehicle is on the ground."""
    RTL = "rtl"
    """Return to the launch point and land there."""


class MissionPhase(OpenEnum):
    """A mission's life: preflight, take-off, running, landing, then done or
    aborted; ``idle`` when no mission is active."""

    IDLE = "idle"
    PREFLIGHT = "preflight"
    TAKEOFF = "takeoff"
    RUNNING = "running"
    LANDING = "landing"
    DONE = "done"
    """Landed after a stop (an operator's, the demo's end, a shutdown)."""
    ABORTED = "aborted"
    """Landed after a failure (preflight or take-off timed out); ``reason`` says."""
    UNKNOWN = UNKNOWN_VALUE
    """A phase of a newer ground station."""


class _Message(msgspec.Struct, frozen=True, kw_only=True, tag_field="type"):
    schema: Schema = SCHEMA_VERSION
    seq: Seq
    stamp_s: Stamp_s
    """Sender wall clock, seconds since the Unix epoch."""

    def __post_init__(self) -> None:
        # Built in Python, a float may be NaN, which no Meta bound sees (NaN
        # compares false): caught here. Decoded from JSON it cannot be: JSON has no
        # NaN and every float on the wire is bounded (1e999 parses to inf, which
        # fails its bound), so ``codec.decode`` skips the walk (tests/property
        # mutates every number of every message to hold this).
        if not getattr(_decoding, "active", False):
            _require_finite(self)


_decoding = threading.local()


@contextlib.contextmanager
def decoding_json() -> Iterator[None]:
    """Within: messages being built are decoded from JSON (``codec.decode``)."""
    _decoding.active = True
    try:
        yield
    finally:
        _decoding.active = False


def require_known(message: msgspec.Struct) -> None:
    """Raise ValueError where a message carries an open enum's ``UNKNOWN``: a
    decoder's fallback, never sent (``codec.encode``)."""
    for field in message.__struct_fields__:
        value = getattr(message, field)
        if isinstance(value, OpenEnum) and value == UNKNOWN_VALUE:
            raise ValueError(f"{field}: {UNKNOWN_VALUE!r} is a decoder's fallback")
        if isinstance(value, msgspec.Struct):
            require_known(value)
        elif isinstance(value, tuple):
            for item in value:
                if isinstance(item, msgspec.Struct):
                    require_known(item)


def _require_finite(value: object) -> None:
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError("non-finite number")
    elif isinstance(value, (tuple, list)):
        try:
            # numbers only (a position, a path's point): one C call, not one per
            # item; the sum is not finite exactly when an item is not
            total = math.fsum(value)
        except (TypeError, OverflowError):
            try:  # a list of points (a path): still one call
                total = math.fsum(itertools.chain.from_iterable(value))
            except (TypeError, OverflowError):  # nested, mixed, or huge: one by one
                for item in value:
                    _require_finite(item)
                return
        if not math.isfinite(total):
            raise ValueError("non-finite number")
    elif isinstance(value, dict):
        for item in value.values():
            _require_finite(item)
    elif isinstance(value, msgspec.Struct):
        for field in value.__struct_fields__:
            _require_finite(getattr(value, field))


class VehicleState(_Message, frozen=True, kw_only=True, tag="vehicle_state"):
    """Put by each agent on ``Keys.state(vehicle_id)`` at 20-50 Hz."""

    vehicle_id: VehicleId
    position_m: Vec3_m
    """ENU position in the mission frame; the third value is the height."""
    velocity_mps: Vec3_mps
    yaw_rad: Angle_rad
    """Heading, ENU convention: 0 facing east, counter-clockwise positive."""
    armed: bool
    mode: FlightMode
    failsafe: Failsafe | None = None
    battery_fraction: Fraction = 1.0
    setpoints_received: Count = 0
    setpoints_rejected: Count = 0
    target_height_m: Height_m | None = None
    setpoints_not_current: Count = 0
    """Setpoints refused as not current (older mission, sequence not above the
    last, stamp too far from the agent's clock); also in ``setpoints_rejected``."""
    position_valid: bool = True
    """The vehicle's position estimate is usable (EKF, GPS fix, finite, fresh)."""
    instance_id: Name = ""
    """A random id of the agent process, new at each start: two instance ids on one
    vehicle id mean two agents claim the vehicle."""
    prearm_ok: bool | None = None
    """The autopilot's own pre-arm checks pass (SYS_STATUS); None: not reported."""
    sensors_unhealthy: Annotated[tuple[Name, ...], msgspec.Meta(max_length=32)] = ()
    """The autopilot's sensors and subsystems that are enabled and report
    unhealthy (SYS_STATUS), by their MAVLink names without the prefix."""


class Setpoint(_Message, frozen=True, kw_only=True, tag="setpoint"):
    """Put by the planner on ``Keys.setpoint(vehicle_id)`` at 15 Hz."""

    vehicle_id: VehicleId
    mission_id: Name
    velocity_mps: Vec2_mps
    """Target horizontal velocity (east, north)."""
    height_m: Height_m
    heading_rad: Angle_rad | None = None
    ttl_s: Duration_s = 0.5
    """After this long without a newer setpoint the agent holds position."""
    leader_epoch: Count = 0
    """The fencing token of the ground station that leads (``leadership``): its
    epoch, with ``leader_id`` to break a tie. An agent follows the highest
    (epoch, id) it has seen and refuses setpoints of a lower one, so a deposed
    leader that still sends is never flown."""
    leader_id: Name = ""


COMMAND_REPLY_TIMEOUT_S = 10.0
"""How long a command's sender waits for the agent's reply [s]: an agent with an
autopilot answers once the autopilot acknowledged (a take-off is a mode change, an
arm and a take-off command, each up to three tries of 1 s)."""


class Command(_Message, frozen=True, kw_only=True, tag="command"):
    """Sent as the payload of a query to ``Keys.cmd(vehicle_id)``."""

    vehicle_id: VehicleId
    kind: CommandKind
    height_m: Height_m | None = None
    """Take-off height; required for ``takeoff``."""
    mission_id: Name = ""


class CommandReply(_Message, frozen=True, kw_only=True, tag="command_reply"):
    """The agent's answer to a Command."""

    vehicle_id: VehicleId
    kind: CommandKind | None
    """The command answered; None when the query's payload was not a Command."""
    accepted: bool
    reason: Text = ""
    mode: FlightMode


class Event(_Message, frozen=True, kw_only=True, tag="event"):
    """Put by the agent on ``Keys.event(vehicle_id)`` when something changes."""

    vehicle_id: VehicleId
    kind: EventKind
    failsafe: Failsafe | None = None
    mode: FlightMode | None = None
    detail: Text = ""
    position_m: Vec3_m | None = None


class PlannerStats(_Message, frozen=True, kw_only=True, tag="planner_stats"):
    """Put by the planner on ``Keys.planner_stats`` every tick."""

    tick: Count
    mission_id: Name
    scenario: Name
    vehicles: Count
    replan_ms: Annotated[float, msgspec.Meta(ge=0.0, le=1.0e6)]
    tick_interval_ms: Annotated[float, msgspec.Meta(ge=0.0, le=1.0e6)]
    ess: Annotated[float, msgspec.Meta(ge=0.0, le=1.0e9)]
    state_cost: Real
    num_samples: Count
    horizon_steps: Count
    deadline_misses: Count
    jitter_ms: Annotated[float, msgspec.Meta(ge=0.0, le=1.0e6)]


class PlannedPath(msgspec.Struct, frozen=True, kw_only=True):
    vehicle_id: VehicleId
    positions_m: Annotated[list[Vec2_m], msgspec.Meta(max_length=1024)]
    height_m: Height_m


class Plan(_Message, frozen=True, kw_only=True, tag="plan"):
    """Each vehicle's mean planned path, put on ``Keys.planner_plan``."""

    tick: Count
    mission_id: Name
    dt_s: Duration_s
    paths: Annotated[list[PlannedPath], msgspec.Meta(max_length=1024)]


class MissionState(_Message, frozen=True, kw_only=True, tag="mission_state"):
    """Put by mission control on ``Keys.mission`` on change and at 1 Hz."""

    mission_id: Name
    scenario: Name
    phase: MissionPhase
    parameters: Annotated[dict[Name, bool | Real | Name], msgspec.Meta(max_length=64)]
    """The scenario's parameters: numbers, and choices such as a formation."""
    vehicles: Annotated[list[VehicleId], msgspec.Meta(max_length=1024)]
    reason: Text = ""
    """Why the mission is landing or ended early (empty for a normal run)."""
    origin_lat_deg: Annotated[float, msgspec.Meta(ge=-90.0, le=90.0)] | None = None
    origin_lon_deg: Annotated[float, msgspec.Meta(ge=-180.0, le=180.0)] | None = None
    origin_alt_m: Height_m | None = None


class Box(msgspec.Struct, frozen=True, kw_only=True):
    """An axis-aligned obstacle, ENU metres."""

    name: Name = ""
    min_m: Vec3_m
    max_m: Vec3_m


class Geofence(msgspec.Struct, frozen=True, kw_only=True):
    radius_m: Annotated[float, msgspec.Meta(gt=0.0, le=1.0e5)]
    floor_m: Height_m
    ceiling_m: Height_m


class World(_Message, frozen=True, kw_only=True, tag="world"):
    """The mission's geometry, put on ``Keys.world`` on change and at 1 Hz."""

    mission_id: Name
    obstacles: Annotated[list[Box], msgspec.Meta(max_length=256)] = []
    target_m: Vec2_m | None = None
    geofence: Geofence | None = None
    mouse_id: VehicleId | None = None


class ShardVehicle(msgspec.Struct, frozen=True, kw_only=True):
    """One vehicle of a ShardTick: where it is and which shard plans it."""

    vehicle_id: VehicleId
    shard: Name
    """The planner shard that plans it ("" for none: a neighbour only)."""
    position_m: Vec2_m
    """East, north, compensated for the state's age."""
    velocity_mps: Vec2_mps


PlannerSetting = (
    bool | Annotated[int, msgspec.Meta(ge=-(2**63), le=2**63 - 1)] | Real | Name | None
)
"""A PlannerConfig field or a cost parameter on the wire."""


class ShardTick(_Message, frozen=True, kw_only=True, tag="shard_tick"):
    """Put by the leading ground station on ``Keys.shard_tick`` once a tick: every
    planner shard plans its vehicles of this tick (``groundstation.sharding``)."""

    tick: Count
    mission_id: Name
    leader_epoch: Count = 0
    """The fencing token of the sender (as in Setpoint): a shard plans only for
    the highest (epoch, id) it has seen."""
    leader_id: Name = ""
    shards: Annotated[list[Name], msgspec.Meta(max_length=256)]
    """The shards of this tick's assignment, in order (a shard's index seeds its
    noise)."""
    num_samples: Count
    config: Annotated[dict[Name, PlannerSetting], msgspec.Meta(max_length=64)]
    """The planner's settings (``PlannerConfig`` fields)."""
    cost_kind: Name
    cost: Annotated[dict[Name, PlannerSetting], msgspec.Meta(max_length=64)]
    """The state cost's parameters (``costs.cost_to_wire``)."""
    world: Annotated[list[Real], msgspec.Meta(max_length=64)] = []
    """The scenario's moving world (the mouse), as ``set_world_state`` takes it."""
    vehicles: Annotated[list[ShardVehicle], msgspec.Meta(max_length=1024)]


class ShardPlanned(msgspec.Struct, frozen=True, kw_only=True):
    vehicle_id: VehicleId
    command_mps: Vec2_mps
    path_m: Annotated[list[Vec2_m], msgspec.Meta(max_length=1024)]
    """The planned mean path at the plan's start and each of its steps."""


class ShardPlan(_Message, frozen=True, kw_only=True, tag="shard_plan"):
    """A shard's plan of one ShardTick, put on ``Keys.shard_plan(shard)``; its
    stamp is the tick's. The other shards plan against its paths."""

    tick: Count
    mission_id: Name
    shard: Name
    dt_s: Duration_s
    vehicles: Annotated[list[ShardPlanned], msgspec.Meta(max_length=1024)]
    replan_ms: Annotated[float, msgspec.Meta(ge=0.0, le=1.0e6)]
    ess: Annotated[float, msgspec.Meta(ge=0.0, le=1.0e9)]
    state_cost: Real
    num_samples: Count
    neighbours: Count
    """Vehicles of other shards it planned against."""
    neighbour_pairs: Count
    """(own, neighbour) pair terms it evaluated."""


Message = (
    VehicleState
    | Setpoint
    | Command
    | CommandReply
    | Event
    | PlannerStats
    | Plan
    | MissionState
    | World
    | ShardTick
    | ShardPlan
)
