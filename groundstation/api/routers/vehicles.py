"""The vehicles: their latest states, and commands answered with the agent's ack."""

import concurrent.futures
import contextlib
import time
from typing import Annotated

from fastapi import APIRouter, HTTPException, Path

from groundstation.api.deps import AUTH, Caller, Service
from groundstation.api.views import command_out, conflict_out
from groundstation.bus import CommandError
from groundstation.mission.control import MissionError
from groundstation.protocol import Command, CommandKind
from groundstation.protocol.rest import (
    VEHICLE_ID_PATTERN,
    VehicleCommandOut,
    VehicleCommandRequest,
    VehicleOut,
)
from groundstation.service import GroundstationService

router = APIRouter(prefix="/api/v1")


@router.get("/vehicles", response_model=list[VehicleOut])
def vehicles(service: Service) -> list[VehicleOut]:
    alive = set(service.bus.alive_vehicles())
    lost = service.bus.lost_vehicles()
    states = service.bus.latest_states()
    now = time.monotonic()
    registry = service.bus.registry
    registry_now = registry.now_s()
    conflicts = registry.conflicts(registry_now)
    out = []
    for vehicle_id in sorted(alive | set(states) | set(lost)):
        entry = states.get(vehicle_id)
        s = entry.message if entry else None
        conflict = conflicts.get(vehicle_id)
        out.append(
            VehicleOut(
                vehicle_id=vehicle_id,
                alive=vehicle_id in alive,
                lost_age_s=(
                    max(0.0, now - lost[vehicle_id])
                    if vehicle_id in lost and vehicle_id not in alive
                    else None
                ),
                state_age_s=now - entry.received_monotonic_s if entry else None,
                mode=s.mode if s else None,
                failsafe=s.failsafe if s else None,
                armed=s.armed if s else None,
                position_m=s.position_m if s else None,
                velocity_mps=s.velocity_mps if s else None,
                battery_fraction=s.battery_fraction if s else None,
                position_valid=s.position_valid if s else None,
                setpoints_received=s.setpoints_received if s else None,
                setpoints_rejected=s.setpoints_rejected if s else None,
                setpoints_not_current=s.setpoints_not_current if s else None,
                instance_id=(s.instance_id or None) if s else None,
                conflict=conflict_out(conflict, registry_now) if conflict else None,
                last_command=command_out(
                    registry.last_command(vehicle_id), registry_now
                ),
            )
        )
    return out


def send_command(
    service: GroundstationService,
    vehicle_id: str,
    kind: CommandKind,
    height_m: float | None,
) -> VehicleCommandOut:
    """Query the agent and return its ack (or why none came), recorded."""
    command = Command(
        seq=0,
        stamp_s=time.time(),
        vehicle_id=vehicle_id,
        kind=kind,
        height_m=height_m,
    )
    try:
        reply = service.bus.send_command(command)
    except CommandError as exc:
        service.bus.registry.record_failure(vehicle_id, kind, str(exc))
        return VehicleCommandOut(
            vehicle_id=vehicle_id, accepted=False, reason=str(exc), mode=None
        )
    service.bus.registry.record_reply(vehicle_id, kind, reply)
    return VehicleCommandOut(
        vehicle_id=vehicle_id,
        accepted=reply.accepted,
        reason=reply.reason,
        mode=reply.mode,
    )


@router.post(
    "/vehicles/{vehicle_id}/commands",
    response_model=VehicleCommandOut,
    dependencies=AUTH,
)
def vehicle_command(
    vehicle_id: Annotated[str, Path(pattern=VEHICLE_ID_PATTERN)],
    body: VehicleCommandRequest,
    service: Service,
    who: Caller,
) -> VehicleCommandOut:
    if vehicle_id not in service.bus.alive_vehicles():
        raise HTTPException(404, f"vehicle {vehicle_id!r} is not alive")
    out = send_command(service, vehicle_id, body.kind, body.height_m)
    service.control.note_action(
        who,
        "command",
        {"vehicle_id": vehicle_id, "kind": body.kind.value, "height_m": body.height_m},
        "accepted" if out.accepted else f"refused: {out.reason}",
    )
    return out


@router.post(
    "/emergency/land-all",
    response_model=list[VehicleCommandOut],
    dependencies=AUTH,
)
def land_all(service: Service, who: Caller) -> list[VehicleCommandOut]:
    # the mission may end between the check and the stop: land everyone anyway
    with contextlib.suppress(MissionError):
        service.control.stop(time.monotonic(), "emergency land-all")
    alive = service.bus.alive_vehicles()
    # all at once: one dead agent's timeout must not delay the others' LAND
    with concurrent.futures.ThreadPoolExecutor(
        max_workers=max(1, min(32, len(alive))), thread_name_prefix="land-all"
    ) as pool:
        out = list(
            pool.map(lambda v: send_command(service, v, CommandKind.LAND, None), alive)
        )
    service.control.note_action(
        who,
        "land_all",
        {"vehicles": [o.vehicle_id for o in out]},
        f"{sum(o.accepted for o in out)}/{len(out)} accepted",
    )
    return out
