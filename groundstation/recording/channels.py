"""What a mission recording holds: one MCAP channel per Zenoh key, and its schema.

A channel's topic is the Zenoh key relative to the namespace root ``{namespace}/v1/``
(``vehicle/uav-01/state``, ``planner/plan``, ``mission``, ...), its message encoding
is ``json`` (the wire bytes themselves) and its schema is the message type's JSON
schema (encoding ``jsonschema``, every ``$ref`` inlined), so Foxglove opens and plots
a recording without help. Two record types are not wire messages and are never
replayed: ``mission/phase`` (``PhaseRecord``) and ``api/action`` (``ApiAction``).

``RecordingMetadata`` is the MCAP metadata record named ``mission`` at the start of
every file. This module is pure data: msgspec and the protocol only.
"""

import json
import re
from typing import Any

import msgspec

from groundstation.protocol import messages
from groundstation.protocol.keys import PROTOCOL_VERSION_CHUNK

MESSAGE_ENCODING = "json"
SCHEMA_ENCODING = "jsonschema"
METADATA_NAME = "mission"
"""Name of the MCAP metadata record that holds ``RecordingMetadata``."""
FORMAT_VERSION = 1
"""Bumped when the layout of a recording changes incompatibly."""

PHASE_TOPIC = "mission/phase"
ACTION_TOPIC = "api/action"


class PhaseRecord(msgspec.Struct, frozen=True, kw_only=True):
    """One mission phase transition, on ``mission/phase``."""

    mission_id: str
    phase: messages.MissionPhase
    previous: messages.MissionPhase | None = None
    reason: str = ""
    stamp_s: float
    """Wall clock, seconds since the Unix epoch."""


class ApiAction(msgspec.Struct, frozen=True, kw_only=True):
    """One operator action through the REST API, on ``api/action``."""

    who: str
    """The API client's identity (token name, user)."""
    what: str
    """The action: ``start``, ``stop``, ``update``, ``land_all``, ``command``..."""
    detail: dict[str, Any] | str = ""
    """The request, JSON-able."""
    outcome: str = ""
    """What came of it: ``accepted``, ``rejected: <why>``, ..."""
    stamp_s: float
    """Wall clock, seconds since the Unix epoch."""


class MissionMetadata(msgspec.Struct, frozen=True, kw_only=True):
    """What the caller knows of a mission when its recording starts."""

    scenario: str
    parameters: dict[str, Any] = {}
    """The scenario's parameters, JSON-able."""
    vehicles: list[str] = []


class RecordingMetadata(msgspec.Struct, frozen=True, kw_only=True):
    """The ``mission`` metadata record of a recording."""

    mission_id: str
    namespace: str
    scenario: str
    parameters: dict[str, Any] = {}
    vehicles: list[str] = []
    software_version: str = ""
    started_at_s: float
    """Wall clock when the recording started, seconds since the Unix epoch."""
    format_version: int = FORMAT_VERSION

    @property
    def root(self) -> str:
        """The Zenoh key root ``{namespace}/v1`` the topics are relative to."""
        return f"{self.namespace}/{PROTOCOL_VERSION_CHUNK}"

    def to_mcap(self) -> dict[str, str]:
        """MCAP metadata is string to string: each field as its JSON text, strings
        as themselves."""
        out: dict[str, str] = {}
        for name, value in msgspec.structs.asdict(self).items():
            out[name] = value if isinstance(value, str) else json.dumps(value)
        return out

    @classmethod
    def from_mcap(cls, data: dict[str, str]) -> "RecordingMetadata":
        """The inverse of ``to_mcap``.

        Raises:
            ValueError: a field is missing or of the wrong type.
        """
        fields: dict[str, Any] = {}
        for name in cls.__struct_fields__:
            if name not in data:
                continue
            text = data[name]
            if name in ("mission_id", "namespace", "scenario", "software_version"):
                fields[name] = text
            else:
                try:
                    fields[name] = json.loads(text)
                except json.JSONDecodeError as exc:
                    raise ValueError(f"metadata {name!r}: {exc}") from None
        try:
            return msgspec.convert(fields, cls)
        except msgspec.ValidationError as exc:
            raise ValueError(f"invalid recording metadata: {exc}") from None


Record = messages.Message | PhaseRecord | ApiAction
"""Anything ``MissionRecording.record`` takes."""

_VEHICLE_TOPIC = re.compile(r"^vehicle/([A-Za-z0-9_-]{1,64})/(state|setpoint|event)$")
_VEHICLE_TYPES: dict[str, type[Any]] = {
    "state": messages.VehicleState,
    "setpoint": messages.Setpoint,
    "event": messages.Event,
}
_FIXED_TYPES: dict[str, type[Any]] = {
    "planner/plan": messages.Plan,
    "planner/stats": messages.PlannerStats,
    "mission": messages.MissionState,
    "world": messages.World,
    PHASE_TOPIC: PhaseRecord,
    ACTION_TOPIC: ApiAction,
}
_RECORD_TOPICS = frozenset({PHASE_TOPIC, ACTION_TOPIC})


def topic_type(topic: str) -> type[Any] | None:
    """The record type a topic carries, or None for a topic a recording does not
    have (commands, liveliness, anything unknown)."""
    fixed = _FIXED_TYPES.get(topic)
    if fixed is not None:
        return fixed
    match = _VEHICLE_TOPIC.fullmatch(topic)
    return _VEHICLE_TYPES[match.group(2)] if match else None


def is_wire_topic(topic: str) -> bool:
    """True for a topic of Zenoh traffic (replayed), False for the ground
    station's own records and unknown topics."""
    return topic not in _RECORD_TOPICS and topic_type(topic) is not None


def topic_of_key(root: str, key: str) -> str | None:
    """The topic of a Zenoh key under ``root`` (``swarm/v1``), or None when the
    key is not under it or not recorded."""
    prefix = f"{root}/"
    if not key.startswith(prefix):
        return None
    topic = key[len(prefix) :]
    return topic if topic_type(topic) is not None else None


def schema_name(record_type: type[Any]) -> str:
    """The MCAP schema name of a record type, e.g. ``pi_swarm.VehicleState``."""
    return f"pi_swarm.{record_type.__name__}"


def schema_bytes(record_type: type[Any]) -> bytes:
    """The JSON schema of ``record_type`` with every ``$ref`` inlined: one
    self-contained object schema, as JSON bytes."""
    cached = _schemas.get(record_type)
    if cached is None:
        schema = msgspec.json.schema(record_type)
        defs: dict[str, Any] = schema.get("$defs", {})
        root = _inline(schema, defs, depth=0)
        root.pop("$defs", None)
        cached = _schemas[record_type] = json.dumps(root, sort_keys=True).encode()
    return cached


_schemas: dict[type[Any], bytes] = {}


def _inline(node: Any, defs: dict[str, Any], depth: int) -> Any:
    if depth > 32:  # the protocol has no recursive types
        raise ValueError("schema nesting too deep (a recursive type?)")
    if isinstance(node, dict):
        ref = node.get("$ref")
        if isinstance(ref, str) and ref.startswith("#/$defs/"):
            target = _inline(defs[ref.removeprefix("#/$defs/")], defs, depth + 1)
            extra = {k: v for k, v in node.items() if k != "$ref"}
            return {**target, **_inline(extra, defs, depth + 1)}
        out = {k: _inline(v, defs, depth + 1) for k, v in node.items() if k != "$defs"}
        pattern = out.get("pattern")
        if isinstance(pattern, str):
            # Python's end anchor \Z is no ECMA-262 regex; JSON Schema uses those.
            out["pattern"] = pattern.replace("\\Z", "$")
        return out
    if isinstance(node, list):
        return [_inline(item, defs, depth + 1) for item in node]
    return node
