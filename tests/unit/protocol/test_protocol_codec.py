"""Codec: round trips, and every kind of malformed input as a typed DecodeError."""

import json
import math
import typing

import msgspec
import pytest

from groundstation.protocol import (
    MAX_PAYLOAD_BYTES,
    Command,
    DecodeError,
    DecodeFailure,
    Plan,
    Setpoint,
    VehicleState,
    World,
    decode,
    encode,
)
from groundstation.protocol.messages import Message
from tests.unit.protocol.protocol_samples import SAMPLES

ALL_TYPES = typing.get_args(Message)
SETPOINT = SAMPLES["setpoint"]
SETPOINT_JSON = json.loads(encode(SETPOINT))


def _with(base: dict[str, object], **changes: object) -> bytes:
    return json.dumps({**base, **changes}).encode()


def _without(base: dict[str, object], field: str) -> bytes:
    return json.dumps({k: v for k, v in base.items() if k != field}).encode()


def _failure(payload: bytes, message_type: type = Setpoint) -> DecodeFailure:
    with pytest.raises(DecodeError) as info:
        decode(payload, message_type)
    return info.value.failure


# --- round trips -------------------------------------------------------------


@pytest.mark.parametrize("tag", sorted(SAMPLES))
def test_every_message_round_trips(tag: str) -> None:
    message = SAMPLES[tag]
    assert decode(encode(message), type(message)) == message


@pytest.mark.parametrize("tag", sorted(SAMPLES))
def test_every_message_round_trips_through_the_union(tag: str) -> None:
    message = SAMPLES[tag]
    decoded = decode(encode(message), Message)  # type: ignore[arg-type]
    assert type(decoded) is type(message)
    assert decoded == message


def test_round_trip_with_only_required_fields() -> None:
    minimal = Command(seq=0, stamp_s=0.0, vehicle_id="a", kind="land")  # type: ignore[arg-type]
    assert decode(encode(minimal), Command) == minimal


@pytest.mark.parametrize("wrap", [bytes, bytearray, memoryview])
def test_decode_accepts_any_bytes_like(wrap: type) -> None:
    assert decode(wrap(encode(SETPOINT)), Setpoint) == SETPOINT


def test_encoding_is_compact_json() -> None:
    payload = encode(SETPOINT)
    assert b" " not in payload
    assert json.loads(payload)["type"] == "setpoint"


def test_unknown_fields_are_ignored_for_forward_compatibility() -> None:
    payload = _with(SETPOINT_JSON, added_in_v1_1={"x": [1, 2]}, note="hi")
    assert decode(payload, Setpoint) == SETPOINT


def test_defaults_fill_missing_optional_fields() -> None:
    base = {k: v for k, v in SETPOINT_JSON.items() if k not in ("ttl_s", "schema")}
    decoded = decode(json.dumps(base).encode(), Setpoint)
    assert decoded.ttl_s == 0.5
    assert decoded.schema == 1


# --- encode refuses what could not decode -----------------------------------


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_messages_cannot_be_built_with_non_finite_numbers(bad: float) -> None:
    with pytest.raises(ValueError, match="non-finite"):
        msgspec.structs.replace(SETPOINT, height_m=bad)
    with pytest.raises(ValueError, match="non-finite"):
        msgspec.structs.replace(SETPOINT, velocity_mps=(0.0, bad))


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_encode_refuses_non_finite_numbers(bad: float) -> None:
    # Frozen structs check their fields when built, but their lists and dicts
    # stay mutable: a NaN put there afterwards must still not reach the wire.
    plan = msgspec.structs.replace(SAMPLES["plan"], paths=list(SAMPLES["plan"].paths))
    plan.paths.append(msgspec.structs.replace(plan.paths[0], positions_m=[(0.0, 0.0)]))
    plan.paths[-1].positions_m.append((0.0, bad))
    with pytest.raises(ValueError, match="non-finite"):
        encode(plan)
    mission = msgspec.structs.replace(SAMPLES["mission_state"], parameters={})
    mission.parameters["gamma"] = bad
    with pytest.raises(ValueError, match="non-finite"):
        encode(mission)


# --- non-finite and out-of-range numbers --------------------------------------


@pytest.mark.parametrize("literal", [b"NaN", b"Infinity", b"-Infinity", b"nan"])
def test_non_finite_literals_are_malformed_json(literal: bytes) -> None:
    payload = encode(SETPOINT).replace(b'"height_m":2.5', b'"height_m":' + literal)
    assert _failure(payload) is DecodeFailure.MALFORMED


@pytest.mark.parametrize("literal", [b"1e999", b"-1e999", b"1E400"])
def test_numbers_that_overflow_to_infinity_are_invalid(literal: bytes) -> None:
    payload = encode(SETPOINT).replace(b'"height_m":2.5', b'"height_m":' + literal)
    assert _failure(payload) is DecodeFailure.INVALID


def test_overflowing_number_in_a_dict_value_is_invalid() -> None:
    payload = encode(SAMPLES["mission_state"]).replace(b"8.0", b"1e999", 1)
    assert _failure(payload, type(SAMPLES["mission_state"])) is DecodeFailure.INVALID


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("height_m", 1.0e4 + 1),  # above Height_m
        ("height_m", -1.0e3 - 1),
        ("velocity_mps", [100.5, 0.0]),  # above Speed_mps
        ("heading_rad", 13.0),  # beyond 4 pi
        ("ttl_s", 0.0),  # Duration_s is > 0
        ("ttl_s", 61.0),
        ("seq", -1),
        ("seq", 2**53 + 1),
        ("seq", 10**40),
        ("stamp_s", -0.001),
        ("stamp_s", 1.0e12),
        ("schema", 0),
        ("schema", 2),  # a newer schema is refused, not misread
        ("mission_id", "x" * 129),
    ],
)
def test_out_of_range_values_are_invalid(field: str, value: object) -> None:
    assert _failure(_with(SETPOINT_JSON, **{field: value})) is DecodeFailure.INVALID


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("battery_fraction", 1.01),
        ("battery_fraction", -0.01),
        ("setpoints_received", -1),
        ("position_m", [1.0e5 + 1, 0.0, 0.0]),
    ],
)
def test_out_of_range_state_values_are_invalid(field: str, value: object) -> None:
    base = json.loads(encode(SAMPLES["vehicle_state"]))
    payload = _with(base, **{field: value})
    assert _failure(payload, VehicleState) is DecodeFailure.INVALID


def test_geofence_radius_must_be_positive() -> None:
    base = json.loads(encode(SAMPLES["world"]))
    base["geofence"]["radius_m"] = 0.0
    assert _failure(json.dumps(base).encode(), World) is DecodeFailure.INVALID


def test_list_length_limits_are_enforced() -> None:
    base = json.loads(encode(SAMPLES["plan"]))
    base["paths"][0]["positions_m"] = [[0.0, 0.0]] * 1025
    assert _failure(json.dumps(base).encode(), Plan) is DecodeFailure.INVALID


# --- missing fields and wrong types -----------------------------------------


@pytest.mark.parametrize(
    "field", ["seq", "stamp_s", "vehicle_id", "mission_id", "velocity_mps", "height_m"]
)
def test_missing_required_fields_are_invalid(field: str) -> None:
    assert _failure(_without(SETPOINT_JSON, field)) is DecodeFailure.INVALID


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("height_m", "2.5"),
        ("height_m", None),
        ("height_m", [2.5]),
        ("seq", 1.5),
        ("seq", True),
        ("stamp_s", False),
        ("vehicle_id", 1),
        ("velocity_mps", [1.0]),
        ("velocity_mps", [1.0, 2.0, 3.0]),
        ("velocity_mps", {"e": 1.0, "n": 2.0}),
        ("velocity_mps", "1,2"),
        ("heading_rad", "north"),
        ("mission_id", None),
    ],
)
def test_wrong_types_are_invalid(field: str, value: object) -> None:
    assert _failure(_with(SETPOINT_JSON, **{field: value})) is DecodeFailure.INVALID


def test_unknown_command_kinds_are_invalid_and_other_enums_fall_back() -> None:
    base = json.loads(encode(SAMPLES["command"]))
    assert _failure(_with(base, kind="fly"), Command) is DecodeFailure.INVALID
    state = json.loads(encode(SAMPLES["vehicle_state"]))
    # test_protocol_evolution: the describing enums map unknown values to UNKNOWN
    assert decode(_with(state, mode="warp"), VehicleState).mode == "unknown"
    assert _failure(_with(state, mode=7), VehicleState) is DecodeFailure.INVALID


def test_wrong_type_in_a_nested_optional_object_is_invalid() -> None:
    base = json.loads(encode(SAMPLES["world"]))
    assert _failure(_with(base, geofence=5), World) is DecodeFailure.INVALID


@pytest.mark.parametrize(("tag", "field"), [("plan", "paths"), ("world", "obstacles")])
def test_wrong_type_inside_a_list_of_objects_is_invalid(tag: str, field: str) -> None:
    base = json.loads(encode(SAMPLES[tag]))
    payload = _with(base, **{field: [5]})
    assert _failure(payload, type(SAMPLES[tag])) is DecodeFailure.INVALID


# --- wrong shape ----------------------------------------------------------------


@pytest.mark.parametrize("tag", ["world", "vehicle_state", "unknown", ""])
def test_wrong_tag_is_malformed(tag: str) -> None:
    assert _failure(_with(SETPOINT_JSON, type=tag)) is DecodeFailure.MALFORMED


def test_unknown_tag_in_the_union_is_malformed() -> None:
    payload = _with(SETPOINT_JSON, type="teleport")
    assert _failure(payload, Message) is DecodeFailure.MALFORMED  # type: ignore[arg-type]


def test_missing_tag_is_rejected_by_the_union() -> None:
    with pytest.raises(DecodeError):
        decode(_without(SETPOINT_JSON, "type"), Message)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "payload", [b"[]", b"[1, 2]", b"5", b"-1.5", b'"setpoint"', b"null", b"true"]
)
@pytest.mark.parametrize("message_type", ALL_TYPES)
def test_non_object_json_is_malformed(payload: bytes, message_type: type) -> None:
    assert _failure(payload, message_type) is DecodeFailure.MALFORMED


@pytest.mark.parametrize("cut", [0, 1, 10, -1, -2, -20])
def test_truncated_json_is_malformed(cut: int) -> None:
    payload = encode(SETPOINT)[:cut]
    assert _failure(payload) is DecodeFailure.MALFORMED


@pytest.mark.parametrize(
    "payload",
    [
        b"not json",
        b"{'type': 'setpoint'}",
        b'{"type":"setpoint",}',
        b"\xef\xbb\xbf{}",  # BOM
        b"\x00\x01\x02",
        b"{" * 1000,
        b"[" * 100_000,
    ],
)
def test_garbage_is_malformed(payload: bytes) -> None:
    assert _failure(payload) is DecodeFailure.MALFORMED


@pytest.mark.parametrize(
    "bad", [b"\xff", b"\xc3\x28", b"\xed\xa0\x80", b"\xf0\x28\x8c\xbc", b"\x80"]
)
def test_invalid_utf8_is_malformed(bad: bytes) -> None:
    payload = encode(SETPOINT).replace(b"m-20240101-01", b"m-" + bad)
    assert _failure(payload) is DecodeFailure.MALFORMED


def test_trailing_data_is_malformed() -> None:
    assert _failure(encode(SETPOINT) + b"{}") is DecodeFailure.MALFORMED


# --- size -------------------------------------------------------------------------


def test_payload_over_the_limit_is_oversized_before_parsing() -> None:
    payload = b" " * (MAX_PAYLOAD_BYTES + 1)
    assert _failure(payload) is DecodeFailure.OVERSIZED
    padded = encode(SETPOINT) + b" " * (MAX_PAYLOAD_BYTES + 1)
    assert _failure(padded) is DecodeFailure.OVERSIZED


def test_payload_at_the_limit_is_parsed() -> None:
    payload = encode(SETPOINT)
    padded = payload + b" " * (MAX_PAYLOAD_BYTES - len(payload))
    assert len(padded) == MAX_PAYLOAD_BYTES
    assert decode(padded, Setpoint) == SETPOINT


def test_a_hundred_vehicle_plan_fits_the_limit() -> None:
    path = SAMPLES["plan"].paths[0]
    paths = [
        msgspec.structs.replace(
            path, vehicle_id=f"uav-{i:03d}", positions_m=[(12345.678, -9876.543)] * 30
        )
        for i in range(100)
    ]
    plan = msgspec.structs.replace(SAMPLES["plan"], paths=paths)
    assert len(encode(plan)) < MAX_PAYLOAD_BYTES
    assert decode(encode(plan), Plan) == plan


# --- vehicle ids --------------------------------------------------------------------


@pytest.mark.parametrize(
    "vehicle_id", ["", "uav/01", "uav*", "uav 01", "uav$", "uav?", "u" * 65, "ü"]
)
def test_bad_vehicle_id_is_invalid(vehicle_id: str) -> None:
    payload = _with(SETPOINT_JSON, vehicle_id=vehicle_id)
    assert _failure(payload) is DecodeFailure.INVALID


def test_vehicle_id_with_trailing_newline_is_invalid() -> None:
    payload = _with(SETPOINT_JSON, vehicle_id="uav-01\n")
    assert _failure(payload) is DecodeFailure.INVALID


def test_bad_vehicle_id_in_a_nested_path_is_invalid() -> None:
    base = json.loads(encode(SAMPLES["plan"]))
    base["paths"][1]["vehicle_id"] = "a/b"
    assert _failure(json.dumps(base).encode(), Plan) is DecodeFailure.INVALID


# --- the error itself -----------------------------------------------------------


def test_decode_error_carries_reason_and_detail() -> None:
    with pytest.raises(DecodeError) as info:
        decode(_with(SETPOINT_JSON, height_m="x"), Setpoint)
    error = info.value
    assert isinstance(error, ValueError)
    assert error.failure is DecodeFailure.INVALID
    assert "height_m" in error.detail
    assert str(error).startswith("invalid: ")
    assert error.__cause__ is None  # `from None`: one clean line in logs


def test_failure_values_are_stable_strings() -> None:
    # Receivers count rejections by these strings; they are part of the API.
    assert [f.value for f in DecodeFailure] == ["oversized", "malformed", "invalid"]
