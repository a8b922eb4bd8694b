"""Health, the planner's timing and the scenarios (read-only, no token), and the
credential check a client makes before it offers its operator the controls."""

import time

from fastapi import APIRouter, Response

from groundstation.api.deps import AUTH, Service
from groundstation.api.views import conflict_out
from groundstation.protocol import MissionPhase
from groundstation.protocol.rest import Health, PlannerStatsOut, ScenarioOut
from groundstation.scenarios import get_scenario, scenario_names

router = APIRouter(prefix="/api/v1")


@router.get("/health", response_model=Health)
def health(service: Service) -> Health:
    mission = service.control.current()
    registry = service.bus.registry
    now = registry.now_s()
    conflicts = registry.conflicts(now)
    role, instance_id, leader = service.role()
    return Health(
        status="ok" if service.running else "starting",
        planner_running=service.running,
        vehicles_alive=len(service.bus.alive_vehicles()),
        mission_phase=mission.phase if mission else MissionPhase.IDLE,
        uptime_s=time.time() - service.started_wall_s,
        conflicts=[conflict_out(c, now) for _, c in sorted(conflicts.items())],
        role=role,
        instance_id=instance_id,
        leader=leader,
        planner_shards=service.planner_shards(),
        planner_shard_refusals=service.planner_shard_refusals(),
    )


@router.get(
    "/auth",
    status_code=204,
    response_class=Response,
    dependencies=AUTH,
    responses={401: {"description": "the token is missing or wrong"}},
)
def auth() -> Response:
    """204 when the bearer token is the operator's, 401 otherwise; changes nothing.

    The operator page asks this at login, so that a wrong token is told at once
    rather than at the first command."""
    return Response(status_code=204)


@router.get("/scenarios", response_model=list[ScenarioOut])
def scenarios() -> list[ScenarioOut]:
    return [
        ScenarioOut(
            name=s.name,
            description=s.description,
            min_vehicles=s.min_vehicles,
            max_vehicles=s.max_vehicles,
            parameters=s.parameters_schema(),
        )
        for s in map(get_scenario, scenario_names())
    ]


@router.get("/planner/stats", response_model=PlannerStatsOut)
def planner_stats(service: Service) -> PlannerStatsOut:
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
        commands_clamped=service.control.commands_clamped,
    )
