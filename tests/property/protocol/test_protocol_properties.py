"""Property tests of the wire protocol (hypothesis, explicit strategies).

- every message survives encode -> decode for any valid field values;
- any bytes given to ``decode`` either decode or raise ``DecodeError``;
- a valid payload with one number replaced by NaN, an infinity, an overflow, a
  huge value or a value of the wrong type is rejected with the right reason.
"""

import json
import math
import typing
from collections.abc import Iterator

import msgspec
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from groundstation.protocol import (
    Box,
    Command,
    CommandKind,
    CommandReply,
    DecodeError,
    DecodeFailure,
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
    ShardPlan,
    ShardPlanned,
    ShardTick,
    ShardVehicle,
    VehicleState,
    World,
    decode,
    encode,
)
from groundstation.protocol.messages import UNKNOWN_VALUE, Message, OpenEnum

ALL_TYPES = typing.get_args(Message)
PROPERTY_SETTINGS = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)


def floats(low: float, high: float, *, exclude_min: bool = False) -> st.SearchStrategy:
    return st.floats(
        min_value=low,
        max_value=high,
        exclude_min=exclude_min,
        allow_nan=False,
        allow_infinity=False,
    )


coordinate = floats(-1.0e5, 1.0e5)
speed = floats(-100.0, 100.0)
height = floats(-1.0e3, 1.0e4)
angle = floats(-4.0 * math.pi, 4.0 * math.pi)
stamp = floats(0.0, 1.0e11)
duration = floats(0.0, 60.0, exclude_min=True)
fraction = floats(0.0, 1.0)
real = floats(-1.0e9, 1.0e9)
milliseconds = floats(0.0, 1.0e6)
count = st.integers(0, 2**53)
schema = st.just(1)
vehicle_id = st.text(
    alphabet="ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-",
    min_size=1,
    max_size=64,
)
name = st.text(max_size=128)
text = st.text(max_size=200)
vec2_m = st.tuples(coordinate, coordinate)
vec3_m = st.tuples(coordinate, coordinate, height)
vec2_mps = st.tuples(speed, speed)
vec3_mps = st.tuples(speed, speed, speed)
header = {"schema": schema, "seq": count, "stamp_s": stamp}


def _sent(enum_type: type[OpenEnum]) -> st.SearchStrategy[OpenEnum]:
    """The members a sender may send: all but the decoders' UNKNOWN fallback."""
    return st.sampled_from([m for m in enum_type if m != UNKNOWN_VALUE])


vehicle_state = st.builds(
    VehicleState,
    **header,
    vehicle_id=vehicle_id,
    position_m=vec3_m,
    velocity_mps=vec3_mps,
    yaw_rad=angle,
    armed=st.booleans(),
    mode=_sent(FlightMode),
    failsafe=st.none() | _sent(Failsafe),
    battery_fraction=fraction,
    setpoints_received=count,
    setpoints_rejected=count,
    target_height_m=st.none() | height,
)
setpoint = st.builds(
    Setpoint,
    **header,
    vehicle_id=vehicle_id,
    mission_id=name,
    velocity_mps=vec2_mps,
    height_m=height,
    heading_rad=st.none() | angle,
    ttl_s=duration,
)
command = st.builds(
    Command,
    **header,
    vehicle_id=vehicle_id,
    kind=st.sampled_from(CommandKind),
    height_m=st.none() | height,
    mission_id=name,
)
command_reply = st.builds(
    CommandReply,
    **header,
    vehicle_id=vehicle_id,
    kind=st.sampled_from(CommandKind),
    accepted=st.booleans(),
    reason=text,
    mode=_sent(FlightMode),
)
event = st.builds(
    Event,
    **header,
    vehicle_id=vehicle_id,
    kind=_sent(EventKind),
    failsafe=st.none() | _sent(Failsafe),
    mode=st.none() | _sent(FlightMode),
    detail=text,
    position_m=st.none() | vec3_m,
)
planner_stats = st.builds(
    PlannerStats,
    **header,
    tick=count,
    mission_id=name,
    scenario=name,
    vehicles=count,
    replan_ms=milliseconds,
    tick_interval_ms=milliseconds,
    ess=floats(0.0, 1.0e9),
    state_cost=real,
    num_samples=count,
    horizon_steps=count,
    deadline_misses=count,
    jitter_ms=milliseconds,
)
planned_path = st.builds(
    PlannedPath,
    vehicle_id=vehicle_id,
    positions_m=st.lists(vec2_m, max_size=8),
    height_m=height,
)
plan = st.builds(
    Plan,
    **header,
    tick=count,
    mission_id=name,
    dt_s=duration,
    paths=st.lists(planned_path, max_size=4),
)
mission_state = st.builds(
    MissionState,
    **header,
    mission_id=name,
    scenario=name,
    phase=_sent(MissionPhase),
    parameters=st.dictionaries(name, real, max_size=8),
    vehicles=st.lists(vehicle_id, max_size=8),
    origin_lat_deg=st.none() | floats(-90.0, 90.0),
    origin_lon_deg=st.none() | floats(-180.0, 180.0),
    origin_alt_m=st.none() | height,
)
box = st.builds(Box, name=name, min_m=vec3_m, max_m=vec3_m)
geofence = st.builds(
    Geofence,
    radius_m=floats(0.0, 1.0e5, exclude_min=True),
    floor_m=height,
    ceiling_m=height,
)
world = st.builds(
    World,
    **header,
    mission_id=name,
    obstacles=st.lists(box, max_size=4),
    target_m=st.none() | vec2_m,
    geofence=st.none() | geofence,
    mouse_id=st.none() | vehicle_id,
)

setting = st.booleans() | st.integers(-(2**63), 2**63 - 1) | real | name | st.none()
shard_vehicle = st.builds(
    ShardVehicle,
    vehicle_id=vehicle_id,
    shard=name,
    position_m=vec2_m,
    velocity_mps=vec2_mps,
)
shard_tick = st.builds(
    ShardTick,
    **header,
    tick=count,
    mission_id=name,
    leader_epoch=count,
    leader_id=name,
    shards=st.lists(name, max_size=4),
    num_samples=count,
    config=st.dictionaries(name, setting, max_size=6),
    cost_kind=name,
    cost=st.dictionaries(name, setting, max_size=6),
    world=st.lists(real, max_size=4),
    vehicles=st.lists(shard_vehicle, max_size=4),
)
shard_planned = st.builds(
    ShardPlanned,
    vehicle_id=vehicle_id,
    command_mps=vec2_mps,
    path_m=st.lists(vec2_m, max_size=8),
)
shard_plan = st.builds(
    ShardPlan,
    **header,
    tick=count,
    mission_id=name,
    shard=name,
    dt_s=duration,
    vehicles=st.lists(shard_planned, max_size=4),
    replan_ms=milliseconds,
    ess=floats(0.0, 1.0e9),
    state_cost=real,
    num_samples=count,
    neighbours=count,
    neighbour_pairs=count,
)

STRATEGIES: dict[type, st.SearchStrategy] = {
    VehicleState: vehicle_state,
    Setpoint: setpoint,
    Command: command,
    CommandReply: command_reply,
    Event: event,
    PlannerStats: planner_stats,
    Plan: plan,
    MissionState: mission_state,
    World: world,
    ShardTick: shard_tick,
    ShardPlan: shard_plan,
}
any_message = st.one_of(*STRATEGIES.values())


def test_every_message_type_has_a_strategy() -> None:
    assert set(STRATEGIES) == set(ALL_TYPES)


# --- round trip -----------------------------------------------------------------


@pytest.mark.parametrize("message_type", ALL_TYPES, ids=lambda t: t.__name__)
@PROPERTY_SETTINGS
@given(data=st.data())
def test_every_message_survives_encode_decode(
    message_type: type, data: st.DataObject
) -> None:
    message = data.draw(STRATEGIES[message_type])
    payload = encode(message)
    assert decode(payload, message_type) == message
    assert decode(payload, Message) == message  # type: ignore[arg-type]
    assert encode(decode(payload, message_type)) == payload


# --- arbitrary input --------------------------------------------------------------

json_scalar = (
    st.none()
    | st.booleans()
    | st.integers()
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=20)
)
json_value = st.recursive(
    json_scalar,
    lambda inner: (
        st.lists(inner, max_size=4)
        | st.dictionaries(st.text(max_size=12), inner, max_size=6)
    ),
    max_leaves=20,
)


@st.composite
def message_like_json(draw: st.DrawFn) -> bytes:
    """A JSON object shaped like a message: a real tag, random field values."""
    message_type = draw(st.sampled_from(ALL_TYPES))
    fields = draw(
        st.dictionaries(
            st.sampled_from(message_type.__struct_fields__), json_value, max_size=12
        )
    )
    tag = message_type.__struct_config__.tag
    return json.dumps({"type": tag, **fields}).encode()


@st.composite
def corrupted_payload(draw: st.DrawFn) -> bytes:
    """A valid payload with a few bytes replaced, inserted or cut."""
    payload = bytearray(encode(draw(any_message)))
    for _ in range(draw(st.integers(1, 4))):
        index = draw(st.integers(0, len(payload) - 1))
        action = draw(st.sampled_from(["replace", "insert", "delete", "truncate"]))
        byte = draw(st.integers(0, 255))
        if action == "replace":
            payload[index] = byte
        elif action == "insert":
            payload.insert(index, byte)
        elif action == "delete" and len(payload) > 1:
            del payload[index]
        elif action == "truncate":
            del payload[index:]
        if not payload:
            break
    return bytes(payload)


arbitrary_payload = (
    st.binary(max_size=512)
    | st.text(max_size=200).map(str.encode)
    | json_value.map(lambda value: json.dumps(value).encode())
    | message_like_json()
    | corrupted_payload()
)


@pytest.mark.parametrize(
    "message_type", [*ALL_TYPES, Message], ids=lambda t: getattr(t, "__name__", "union")
)
@PROPERTY_SETTINGS
@given(payload=arbitrary_payload)
def test_any_bytes_decode_or_raise_decode_error(
    message_type: type, payload: bytes
) -> None:
    failure: DecodeError | None = None
    try:
        message = decode(payload, message_type)
    except DecodeError as error:
        failure = error
    if failure is not None:
        assert failure.failure in set(DecodeFailure)
        assert failure.detail
    else:
        # Whatever decodes is a well-formed message that encodes again.
        assert isinstance(message, msgspec.Struct)
        decode(encode(message), type(message))


# --- single-field mutations ------------------------------------------------------

Path = tuple[str | int, ...]


def _number_paths(value: object, path: Path = ()) -> Iterator[Path]:
    """Paths to every number (not bool) in decoded JSON, dict keys excluded."""
    if isinstance(value, bool):
        return
    if isinstance(value, (int, float)):
        yield path
    elif isinstance(value, list):
        for index, item in enumerate(value):
            yield from _number_paths(item, (*path, index))
    elif isinstance(value, dict):
        for key, item in value.items():
            yield from _number_paths(item, (*path, key))


def _set(document: typing.Any, path: Path, value: object) -> None:
    for step in path[:-1]:
        document = document[step]
    document[path[-1]] = value


PLACEHOLDER = "\u0000replace-me\u0000"
MUTATIONS: dict[str, tuple[str, DecodeFailure]] = {
    # name: (JSON text of the replacement, expected failure)
    "nan": ("NaN", DecodeFailure.MALFORMED),  # not JSON at all
    "infinity": ("Infinity", DecodeFailure.MALFORMED),
    "-infinity": ("-Infinity", DecodeFailure.MALFORMED),
    "overflow": ("1e999", DecodeFailure.INVALID),  # parses to inf, then rejected
    "-overflow": ("-1e999", DecodeFailure.INVALID),
    "huge": ("1e300", DecodeFailure.INVALID),  # beyond every bound on the wire
    "-huge": ("-1e300", DecodeFailure.INVALID),
    "huge-int": (str(10**40), DecodeFailure.INVALID),
    "string": ('"1.0"', DecodeFailure.INVALID),
    "bool": ("true", DecodeFailure.INVALID),
    "list": ("[1.0]", DecodeFailure.INVALID),
    "object": ('{"value": 1.0}', DecodeFailure.INVALID),
}


SCALAR_CHOICES = {"string", "bool"}
"""Mutations that a field of ``bool | number | text`` accepts: a scenario's
parameters in ``MissionState`` (numbers, and choices such as a formation), the
planner settings and cost of a ``ShardTick``."""


def _admits_any_scalar(message: object, path: Path) -> bool:
    if isinstance(message, ShardTick):  # planner settings: numbers, bools, text
        return path[:1] in (("config",), ("cost",))
    return isinstance(message, MissionState) and path[:1] == ("parameters",)


@PROPERTY_SETTINGS
@given(data=st.data(), mutation=st.sampled_from(sorted(MUTATIONS)))
def test_a_mutated_number_is_rejected_with_its_reason(
    data: st.DataObject, mutation: str
) -> None:
    message = data.draw(any_message)
    document = json.loads(encode(message))
    paths = [
        p
        for p in _number_paths(document)
        if not (mutation in SCALAR_CHOICES and _admits_any_scalar(message, p))
    ]
    assume(paths)
    path = data.draw(st.sampled_from(paths))
    _set(document, path, PLACEHOLDER)
    replacement, expected = MUTATIONS[mutation]
    payload = json.dumps(document).replace(json.dumps(PLACEHOLDER), replacement)
    with pytest.raises(DecodeError) as info:
        decode(payload.encode(), type(message))
    assert info.value.failure is expected, (path, info.value.detail)


def test_a_parameter_may_be_a_number_a_switch_or_a_choice() -> None:
    """The case the property once drew: a scenario parameter turned to ``true``
    is still a valid MissionState (bool | number | text); elsewhere it is not."""
    message = MissionState(
        seq=0,
        stamp_s=0.0,
        mission_id="",
        scenario="",
        phase=MissionPhase.IDLE,
        parameters={"x": 0.0},
        vehicles=[],
    )
    document = json.loads(encode(message))
    document["parameters"]["x"] = True
    assert decode(json.dumps(document).encode(), MissionState).parameters == {"x": True}
    document["stamp_s"] = True
    with pytest.raises(DecodeError):
        decode(json.dumps(document).encode(), MissionState)
