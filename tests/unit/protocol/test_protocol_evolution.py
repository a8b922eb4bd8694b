"""The rule for new enum values (groundstation/protocol/messages.py; docs/
architecture.md, "Protocol evolution"): messages of a newer sender, with enum
values and fields this version does not know, decode here with those values as
``UNKNOWN``; a command of an unknown kind is rejected whole; ``UNKNOWN`` is never
sent.

``golden_newer/`` holds such messages as a newer ground station or agent would send
them (written by hand: values and fields that do not exist in this version).
"""

from pathlib import Path

import msgspec
import pytest

from groundstation.protocol import DecodeError, decode, encode
from groundstation.protocol.codec import DecodeFailure
from groundstation.protocol.messages import (
    Command,
    CommandKind,
    CommandReply,
    Event,
    EventKind,
    Failsafe,
    FlightMode,
    Message,
    MissionPhase,
    MissionState,
    VehicleState,
)
from tests.unit.protocol.protocol_samples import SAMPLES

NEWER = Path(__file__).parent / "golden_newer"


def _newer(tag: str) -> bytes:
    return (NEWER / f"{tag}.json").read_bytes().strip()


def test_a_newer_agents_state_keeps_everything_but_the_unknown_values() -> None:
    state = decode(_newer("vehicle_state"), VehicleState)
    assert state.mode is FlightMode.UNKNOWN
    assert state.failsafe is Failsafe.UNKNOWN
    # everything this version knows is read as sent
    assert state.position_m == (7.25, -3.5, 2.0)
    assert state.armed
    assert state.setpoints_received == 1200
    # and through the union a receiver uses
    assert decode(_newer("vehicle_state"), Message) == state


def test_a_newer_senders_event_mission_and_reply_decode_with_unknown_values() -> None:
    event = decode(_newer("event"), Event)
    assert (event.kind, event.failsafe, event.mode) == (
        EventKind.UNKNOWN,
        Failsafe.UNKNOWN,
        FlightMode.UNKNOWN,
    )
    assert event.detail == "motor 2 hot"
    mission = decode(_newer("mission_state"), MissionState)
    assert mission.phase is MissionPhase.UNKNOWN
    assert list(mission.vehicles) == ["uav-01", "uav-02", "uav-03"]
    reply = decode(_newer("command_reply"), CommandReply)
    assert reply.kind is CommandKind.TAKEOFF
    assert reply.mode is FlightMode.UNKNOWN


def test_a_command_of_an_unknown_kind_is_rejected_not_guessed() -> None:
    with pytest.raises(DecodeError) as caught:
        decode(_newer("command"), Command)
    assert caught.value.failure is DecodeFailure.INVALID


def test_unknown_is_never_sent() -> None:
    state = SAMPLES["vehicle_state"]
    assert isinstance(state, VehicleState)
    for bad in (
        msgspec.structs.replace(state, mode=FlightMode.UNKNOWN),
        msgspec.structs.replace(state, failsafe=Failsafe.UNKNOWN),
    ):
        with pytest.raises(ValueError, match="decoder's fallback"):
            encode(bad)


def test_in_python_an_unknown_value_is_still_an_error() -> None:
    with pytest.raises(ValueError, match="warp"):
        FlightMode("warp")
    assert FlightMode("unknown") is FlightMode.UNKNOWN


@pytest.mark.parametrize(
    ("enum_type", "field", "tag"),
    [
        (FlightMode, "mode", "vehicle_state"),
        (Failsafe, "failsafe", "vehicle_state"),
        (EventKind, "kind", "event"),
        (MissionPhase, "phase", "mission_state"),
    ],
)
def test_every_known_value_decodes_as_itself(
    enum_type: type[FlightMode], field: str, tag: str
) -> None:
    base = SAMPLES[tag]
    for member in enum_type:
        if member.value == "unknown":
            continue
        message = msgspec.structs.replace(base, **{field: member})
        decoded = decode(encode(message), type(base))
        assert getattr(decoded, field) is member
