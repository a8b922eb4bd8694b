"""``create_app(service)``: the versioned REST API over a running ground station.

Every error is an RFC 9457 problem-details JSON body with a proper status code;
mutating endpoints need ``Authorization: Bearer <token>``. Handlers are plain
``def`` so FastAPI runs them on its thread pool: a command query to an agent (up
to 2 s) never blocks the event loop, and the planner runs in its own thread with
the GIL released by its kernels.
"""

import hmac
import time
from typing import Annotated, Any

from fastapi import Depends, FastAPI, HTTPException, Request, status
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from starlette.exceptions import HTTPException as StarletteHTTPException

from groundstation.api.schemas import (
    CommandResultOut,
    ConflictOut,
    Health,
    MissionOut,
    MissionRequest,
    MissionUpdate,
    PlannerStatsOut,
    Problem,
    ScenarioOut,
    VehicleCommandOut,
    VehicleCommandRequest,
    VehicleOut,
)
from groundstation.bus import CommandError
from groundstation.mission.control import Mission, MissionError
from groundstation.mission.registry import CommandResult, IdentityConflict
from groundstation.mission.scenarios import get_scenario, scenario_names
from groundstation.protocol import Command, CommandKind, MissionPhase
from groundstation.protocol.keys import validate_vehicle_id
from groundstation.service import GroundstationService

_PROBLEM = "application/problem+json"
_bearer = HTTPBearer(auto_error=False)


def _problem(status_code: int, title: str, detail: str = "") -> JSONResponse:
    body = Problem(title=title, status=status_code, detail=detail)
    return JSONResponse(body.model_dump(), status_code=status_code, media_type=_PROBLEM)


def _mission_out(mission: Mission) -> MissionOut:
    return MissionOut(
        mission_id=mission.mission_id,
        scenario=mission.scenario.name,
        phase=mission.phase,
        parameters=mission.scenario.parameter_values(mission.params),
        vehicles=mission.vehicles,
        heights_m=mission.heights_m,
        reason=mission.reason,
        mouse_id=mission.mouse_id,
    )


def _conflict_out(conflict: IdentityConflict, now_s: float) -> ConflictOut:
    return ConflictOut(
        vehicle_id=conflict.vehicle_id,
        kind=conflict.kind,
        instance_ids=list(conflict.instance_ids),
        age_s=max(0.0, now_s - conflict.since_s),
    )


def _command_out(result: CommandResult | None, now_s: float) -> CommandResultOut | None:
    if result is None:
        return None
    return CommandResultOut(
        kind=result.kind,
        accepted=result.accepted,
        reason=result.reason,
        mode=result.mode,
        age_s=max(0.0, now_s - result.at_s),
    )


def create_app(service: GroundstationService, api_token: str) -> FastAPI:
    """The FastAPI application serving ``service``.

    Args:
        service: a started ground-station service.
        api_token: the bearer token mutating endpoints require.
    """
    if len(api_token) < 8:
        raise ValueError("api_token must be at least 8 characters")
    app = FastAPI(
        title="PI swarm ground station",
        version="1",
        description="Start, change and stop path-integral missions; watch vehicles.",
        responses={
            400: {"model": Problem},
            401: {"model": Problem},
            404: {"model": Problem},
            409: {"model": Problem},
            422: {"model": Problem},
        },
    )

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, exc: StarletteHTTPException) -> Any:
        title = {
            401: "Unauthorized",
            404: "Not Found",
            409: "Conflict",
            405: "Method Not Allowed",
        }.get(exc.status_code, "Error")
        return _problem(exc.status_code, title, str(exc.detail))

    @app.exception_handler(RequestValidationError)
    async def _validation_error(request: Request, exc: RequestValidationError) -> Any:
        parts = [
            f"{'.'.join(str(p) for p in err['loc'])}: {err['msg']}"
            for err in exc.errors()
        ]
        return _problem(422, "Invalid request", "; ".join(parts))

    def require_token(
        credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
    ) -> None:
        if credentials is None or not hmac.compare_digest(
            credentials.credentials.encode(), api_token.encode()
        ):
            raise HTTPException(
                status.HTTP_401_UNAUTHORIZED,
                "a valid 'Authorization: Bearer <token>' header is required",
            )

    auth = [Depends(require_token)]

    @app.get("/api/v1/health", response_model=Health)
    def health() -> Health:
        mission = service.control.current()
        registry = service.bus.registry
        now = registry.now_s()
        conflicts = registry.conflicts(now)
        return Health(
            status="ok" if service.running else "starting",
            planner_running=service.running,
            vehicles_alive=len(service.bus.alive_vehicles()),
            mission_phase=mission.phase if mission else MissionPhase.IDLE,
            uptime_s=time.time() - service.started_wall_s,
            conflicts=[_conflict_out(c, now) for _, c in sorted(conflicts.items())],
        )

    @app.get("/api/v1/vehicles", response_model=list[VehicleOut])
    def vehicles() -> list[VehicleOut]:
        alive = set(service.bus.alive_vehicles())
        states = service.bus.latest_states()
        now = time.monotonic()
        registry = service.bus.registry
        registry_now = registry.now_s()
        conflicts = registry.conflicts(registry_now)
        out = []
        for vehicle_id in sorted(alive | set(states)):
            entry = states.get(vehicle_id)
            s = entry.message if entry else None
            conflict = conflicts.get(vehicle_id)
            out.append(
                VehicleOut(
                    vehicle_id=vehicle_id,
                    alive=vehicle_id in alive,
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
                    conflict=(
                        _conflict_out(conflict, registry_now) if conflict else None
                    ),
                    last_command=_command_out(
                        registry.last_command(vehicle_id), registry_now
                    ),
                )
            )
        return out

    @app.get("/api/v1/scenarios", response_model=list[ScenarioOut])
    def scenarios() -> list[ScenarioOut]:
        return [
            ScenarioOut(
                name=s.name, description=s.description, parameters=s.parameter_schema()
            )
            for s in map(get_scenario, scenario_names())
        ]

    @app.post(
        "/api/v1/missions",
        response_model=MissionOut,
        status_code=201,
        dependencies=auth,
    )
    def start_mission(body: MissionRequest) -> MissionOut:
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
        return _mission_out(mission)

    @app.get("/api/v1/missions/current", response_model=MissionOut)
    def current_mission() -> MissionOut:
        mission = service.control.current()
        if mission is None:
            raise HTTPException(404, "no mission is active")
        return _mission_out(mission)

    @app.patch("/api/v1/missions/current", response_model=MissionOut, dependencies=auth)
    def update_mission(body: MissionUpdate) -> MissionOut:
        try:
            return _mission_out(service.control.update_parameters(body.parameters))
        except MissionError as exc:
            raise HTTPException(404, str(exc)) from None
        except ValueError as exc:
            raise HTTPException(422, str(exc)) from None

    @app.post(
        "/api/v1/missions/current/stop",
        response_model=MissionOut,
        status_code=202,
        dependencies=auth,
    )
    def stop_mission() -> MissionOut:
        try:
            return _mission_out(
                service.control.stop(time.monotonic(), "stopped by operator")
            )
        except MissionError as exc:
            raise HTTPException(404, str(exc)) from None

    @app.post(
        "/api/v1/emergency/land-all",
        response_model=list[VehicleCommandOut],
        dependencies=auth,
    )
    def land_all() -> list[VehicleCommandOut]:
        if service.control.current() is not None:
            service.control.stop(time.monotonic(), "emergency land-all")
        return [
            _command(v, CommandKind.LAND, None) for v in service.bus.alive_vehicles()
        ]

    def _command(
        vehicle_id: str, kind: CommandKind, height_m: float | None
    ) -> VehicleCommandOut:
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

    @app.post(
        "/api/v1/vehicles/{vehicle_id}/commands",
        response_model=VehicleCommandOut,
        dependencies=auth,
    )
    def vehicle_command(
        vehicle_id: str, body: VehicleCommandRequest
    ) -> VehicleCommandOut:
        try:
            validate_vehicle_id(vehicle_id)
        except ValueError as exc:
            raise HTTPException(422, str(exc)) from None
        if vehicle_id not in service.bus.alive_vehicles():
            raise HTTPException(404, f"vehicle {vehicle_id!r} is not alive")
        return _command(vehicle_id, body.kind, body.height_m)

    @app.get("/api/v1/planner/stats", response_model=PlannerStatsOut)
    def planner_stats() -> PlannerStatsOut:
        s = service.loop.stats()
        return PlannerStatsOut(
            ticks=s.ticks,
            running_ticks=s.running_ticks,
            deadline_misses=s.deadline_misses,
            deadline_miss_ratio=s.deadline_miss_ratio,
            jitter_ms_p50=s.jitter_ms_p50,
            jitter_ms_p99=s.jitter_ms_p99,
            replan_ms_p50=s.replan_ms_p50,
            replan_ms_p99=s.replan_ms_p99,
        )

    return app
