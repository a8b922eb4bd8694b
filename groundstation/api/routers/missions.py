"""Missions: start (idempotent), the current one (read, change, stop), past ones
with their summaries and recordings."""

import time
from typing import Annotated, Any

from fastapi import APIRouter, Header, HTTPException, Path, Request, Response
from fastapi.responses import FileResponse, JSONResponse

from groundstation.api.deps import AUTH, Caller, Service
from groundstation.api.idempotency import (
    IdempotencyStore,
    KeyReused,
    fingerprint,
    valid_key,
)
from groundstation.api.views import mission_out, record_out
from groundstation.mission.control import MissionError
from groundstation.protocol.keys import validate_vehicle_id
from groundstation.protocol.rest import (
    MissionOut,
    MissionRecordOut,
    MissionRequest,
    MissionUpdate,
)
from groundstation.service import GroundstationService

router = APIRouter(prefix="/api/v1/missions")

MissionId = Annotated[str, Path(pattern=r"^m-[0-9a-f]{10}$")]


def _start(service: GroundstationService, body: MissionRequest) -> MissionOut:
    try:
        if body.vehicles is not None:
            for vehicle_id in body.vehicles:
                validate_vehicle_id(vehicle_id)
        mission = service.control.start(
            body.scenario, body.parameters, body.vehicles, time.monotonic()
        )
    except KeyError as exc:
        raise HTTPException(404, str(exc.args[0])) from None
    except ValueError as exc:
        raise HTTPException(422, str(exc)) from None
    except MissionError as exc:
        raise HTTPException(409, str(exc)) from None
    return mission_out(mission)


@router.post(
    "",
    response_model=MissionOut,
    status_code=201,
    dependencies=AUTH,
    responses={409: {"description": "a mission is active, or a conflict"}},
)
def start_mission(
    body: MissionRequest,
    request: Request,
    service: Service,
    who: Caller,
    idempotency_key: Annotated[
        str | None, Header(pattern=r"^[\x21-\x7e]{1,255}$")
    ] = None,
) -> Any:
    """Start a mission. With an ``Idempotency-Key`` a retry returns the first
    response instead of starting another; 409 while a mission is active."""
    detail = body.model_dump(mode="json")
    if idempotency_key is None:
        return _recorded_start(service, body, who, detail)
    if not valid_key(idempotency_key):
        raise HTTPException(422, "Idempotency-Key: 1 to 255 printable ASCII characters")
    store: IdempotencyStore = request.app.state.idempotency
    key_print = fingerprint(detail)
    with store.lock:
        try:
            stored = store.lookup(idempotency_key, key_print)
        except KeyReused as exc:
            raise HTTPException(422, str(exc)) from None
        if stored is not None:
            return JSONResponse(
                stored.body,
                status_code=stored.status_code,
                headers={"Idempotent-Replayed": "true"},
            )
        out = _recorded_start(service, body, who, detail)
        store.store(idempotency_key, key_print, 201, out.model_dump(mode="json"))
    return out


def _recorded_start(
    service: GroundstationService, body: MissionRequest, who: str, detail: Any
) -> MissionOut:
    try:
        out = _start(service, body)
    except HTTPException as exc:
        service.control.note_action(who, "start", detail, f"{exc.status_code}")
        raise
    service.control.note_action(who, "start", detail, f"started {out.mission_id}")
    return out


@router.get("", response_model=list[MissionRecordOut])
def missions(service: Service) -> list[MissionRecordOut]:
    """The current mission (if any) and every past one, newest first."""
    out = []
    current = service.control.current()
    if current is not None:
        out.append(
            MissionRecordOut(
                mission_id=current.mission_id,
                scenario=current.scenario.name,
                phase=current.phase.value,
                reason=current.reason,
                started_s=current.started_wall_s,
                recording_url=_recording_url(service, current.mission_id),
            )
        )
    for summary in service.archive_summaries():
        if current is not None and summary.get("mission_id") == current.mission_id:
            continue
        out.append(record_out(summary, has_recording=True))
    return out


@router.get("/current", response_model=MissionOut)
def current_mission(service: Service) -> MissionOut:
    mission = service.control.current()
    if mission is None:
        raise HTTPException(404, "no mission is active")
    return mission_out(mission)


@router.patch("/current", response_model=MissionOut, dependencies=AUTH)
def update_mission(body: MissionUpdate, service: Service, who: Caller) -> MissionOut:
    try:
        out = mission_out(service.control.update_parameters(body.parameters))
    except MissionError as exc:
        raise HTTPException(404, str(exc)) from None
    except ValueError as exc:
        service.control.note_action(who, "update", body.parameters, "422")
        raise HTTPException(422, str(exc)) from None
    service.control.note_action(who, "update", body.parameters, "applied")
    return out


@router.post(
    "/current/stop", response_model=MissionOut, status_code=202, dependencies=AUTH
)
def stop_mission(service: Service, who: Caller) -> MissionOut:
    try:
        out = mission_out(service.control.stop(time.monotonic(), "stopped by operator"))
    except MissionError as exc:
        raise HTTPException(404, str(exc)) from None
    service.control.note_action(who, "stop", {}, "landing")
    return out


@router.get("/{mission_id}", response_model=MissionRecordOut)
def mission(mission_id: MissionId, service: Service) -> MissionRecordOut:
    for summary in service.archive_summaries():
        if summary.get("mission_id") == mission_id:
            return record_out(summary, has_recording=True)
    current = service.control.current()
    if current is not None and current.mission_id == mission_id:
        return MissionRecordOut(
            mission_id=mission_id,
            scenario=current.scenario.name,
            phase=current.phase.value,
            started_s=current.started_wall_s,
            recording_url=_recording_url(service, mission_id),
        )
    raise HTTPException(404, f"no mission {mission_id!r}")


@router.get(
    "/{mission_id}/recording",
    response_class=FileResponse,
    responses={200: {"content": {"application/octet-stream": {}}}},
)
def recording(mission_id: MissionId, service: Service) -> Response:
    """The mission's MCAP file (while it flies: what is written so far)."""
    try:
        path = service.recording_path(mission_id)
    except KeyError:
        raise HTTPException(404, f"no recording of mission {mission_id!r}") from None
    return FileResponse(
        path, media_type="application/octet-stream", filename=f"{mission_id}.mcap"
    )


def _recording_url(service: GroundstationService, mission_id: str) -> str | None:
    try:
        service.recording_path(mission_id)
    except KeyError:
        return None
    return f"/api/v1/missions/{mission_id}/recording"
