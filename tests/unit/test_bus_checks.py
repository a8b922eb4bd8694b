"""The bus keeps states and replies to the vehicle id they claim to be from."""

import time

from groundstation.bus import reply_mismatch, state_key_checker
from groundstation.protocol import (
    Command,
    CommandKind,
    CommandReply,
    FlightMode,
    Keys,
    VehicleState,
    encode,
)
from groundstation.protocol.inbox import LatestByKey


def state(vehicle_id: str) -> VehicleState:
    return VehicleState(
        seq=1,
        stamp_s=time.time(),
        vehicle_id=vehicle_id,
        position_m=(0.0, 0.0, 0.0),
        velocity_mps=(0.0, 0.0, 0.0),
        yaw_rad=0.0,
        armed=False,
        mode=FlightMode.LANDED,
    )


def test_a_state_on_another_vehicles_key_is_rejected() -> None:
    keys = Keys()
    inbox = LatestByKey(VehicleState, key_of=state_key_checker(keys))
    assert inbox.offer(keys.state("uav-01"), encode(state("uav-01"))) is not None
    assert inbox.offer(keys.state("uav-01"), encode(state("uav-02"))) is None
    assert inbox.offer("swarm/v1/other/uav-01", encode(state("uav-01"))) is None
    assert set(inbox.snapshot()) == {"uav-01"}
    assert inbox.rejected == {"mismatched_key": 2}


def reply(vehicle_id: str, kind: CommandKind | None) -> CommandReply:
    return CommandReply(
        seq=1,
        stamp_s=time.time(),
        vehicle_id=vehicle_id,
        kind=kind,
        accepted=True,
        mode=FlightMode.LANDED,
    )


def test_a_reply_must_answer_its_command() -> None:
    command = Command(
        seq=1, stamp_s=time.time(), vehicle_id="uav-01", kind=CommandKind.LAND
    )
    assert reply_mismatch(command, reply("uav-01", CommandKind.LAND)) is None
    assert reply_mismatch(command, reply("uav-01", None)) is None
    assert "uav-02" in (
        reply_mismatch(command, reply("uav-02", CommandKind.LAND)) or ""
    )
    assert "takeoff" in (
        reply_mismatch(command, reply("uav-01", CommandKind.TAKEOFF)) or ""
    )
