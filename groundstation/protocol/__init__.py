"""The wire protocol between the planner, the vehicle agents and the operator UI.

This package is a leaf: it imports only the standard library and msgspec, so that
agents on companion computers and the UI import exactly the definitions the planner
uses without loading numba, FastAPI or Viser. Zenoh itself is not imported here
either; ``transport`` only describes session settings. Two modules are left out
of this ``__init__`` on purpose, for the programs' entry points and buses only:
``settings`` (``ZenohSettings`` and its flags, pydantic) and ``zenoh_config``
(the one ``zenoh.Config`` builder, zenoh).
"""

from groundstation.protocol.codec import (
    MAX_PAYLOAD_BYTES,
    DecodeError,
    DecodeFailure,
    decode,
    encode,
)
from groundstation.protocol.keys import DEFAULT_NAMESPACE, Keys, validate_vehicle_id
from groundstation.protocol.messages import (
    COMMAND_REPLY_TIMEOUT_S,
    SCHEMA_VERSION,
    Box,
    Command,
    CommandKind,
    CommandReply,
    Event,
    EventKind,
    Failsafe,
    FlightMode,
    Geofence,
    Message,
    MissionPhase,
    MissionState,
    Plan,
    PlannedPath,
    PlannerStats,
    Setpoint,
    ShardPlan,
    ShardPlanned,
    ShardTick,
    ShardVehicle,
    VehicleState,
    World,
)

__all__ = [
    "COMMAND_REPLY_TIMEOUT_S",
    "DEFAULT_NAMESPACE",
    "MAX_PAYLOAD_BYTES",
    "SCHEMA_VERSION",
    "Box",
    "Command",
    "CommandKind",
    "CommandReply",
    "DecodeError",
    "DecodeFailure",
    "Event",
    "EventKind",
    "Failsafe",
    "FlightMode",
    "Geofence",
    "Keys",
    "Message",
    "MissionPhase",
    "MissionState",
    "Plan",
    "PlannedPath",
    "PlannerStats",
    "Setpoint",
    "ShardPlan",
    "ShardPlanned",
    "ShardTick",
    "ShardVehicle",
    "VehicleState",
    "World",
    "decode",
    "encode",
    "validate_vehicle_id",
]
