"""The vehicles: their latest states, and commands answered with the agent's ack."""

import time
from typing import Annotated

from fastapi import APIRouter, HTTPException, Path

from groundstation.api.deps import AUTH, Caller, Service
from groundstation.api.views import command_out, conflict_out
from groundstation.mission.commands import Outcome
from groundstation.mission.control import MissionError
from groundstation.protocol.rest import (
    VEHICLE_ID_PATTERN,
    VehicleCommandOut,
    VehicleCommandRequest,
    VehicleOut,
)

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


def command_result(outcome: Outcome) -> VehicleCommandOut:
    """The agent's ack of a command, or why none came."""
    reply = outcome.reply
    if reply is None:
        return VehicleCommandOut(
            vehicle_id=outcome.command.vehicle_id,
            accepted=False,
            reason=outcome.error,
            mode=None,
        )
    return VehicleCommandOut(
        vehicle_id=reply.vehicle_id,
        accepted=reply.accepted,
        reason=reply.reason,
        mode=reply.mode,
    )


def _role(service: Service) -> str:
    return "standby" if service.control.standby is not None else "leader"


@router.post(
    "/vehicles/{vehicle_id}/commands",
    response_model=VehicleCommandOut,
    dependencies=AUTH,
    responses={409: {"description": "a standby: only KILL (and land-all) are sent"}},
)
def vehicle_command(
    vehicle_id: Annotated[str, Path(pattern=VEHICLE_ID_PATTERN)],
    body: VehicleCommandRequest,
    service: Service,
    who: Caller,
) -> VehicleCommandOut:
    """Send one command and answer with the agent's ack. A standby sends only
    KILL (409 for the rest); every command goes through mission control's
    dispatcher, numbered, retried where it is a LAND or a KILL, and recorded."""
    if vehicle_id not in service.bus.alive_vehicles():
        raise HTTPException(404, f"vehicle {vehicle_id!r} is not alive")
    detail = {
        "vehicle_id": vehicle_id,
        "kind": body.kind.value,
        "height_m": body.height_m,
        "role": _role(service),
    }
    try:
        outcome = service.control.command_vehicle(vehicle_id, body.kind, body.height_m)
    except MissionError as exc:
        service.control.note_action(who, "command", detail, f"refused: {exc}")
        raise HTTPException(409, str(exc)) from None
    out = command_result(outcome)
    service.control.note_action(
        who,
        "command",
        detail,
        "accepted" if out.accepted else f"refused: {out.reason}",
    )
    return out


@router.post(
    "/emergency/land-all",
    response_model=list[VehicleCommandOut],
    dependencies=AUTH,
)
def land_all(service: Service, who: Caller) -> list[VehicleCommandOut]:
    """LAND to every live vehicle at once, from the leader or a standby (safety
    first: recorded with the role that sent it); the leader ends its mission."""
    role = _role(service)
    out = [command_result(o) for o in service.control.land_all(time.monotonic())]
    service.control.note_action(
        who,
        "land_all",
        {"vehicles": [o.vehicle_id for o in out], "role": role},
        f"{sum(o.accepted for o in out)}/{len(out)} accepted",
    )
    return out
