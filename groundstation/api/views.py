"""Mission control's records as the REST API's response models."""

from groundstation.mission.control import Mission
from groundstation.mission.registry import CommandResult, IdentityConflict
from groundstation.protocol.rest import (
    CommandResultOut,
    ConflictOut,
    MissionOut,
    MissionRecordOut,
)


def mission_out(mission: Mission) -> MissionOut:
    return MissionOut(
        mission_id=mission.mission_id,
        scenario=mission.scenario.name,
        phase=mission.phase,
        parameters=mission.scenario.parameter_values(mission.params),
        vehicles=mission.vehicles,
        heights_m=mission.heights_m,
        reason=mission.reason,
        mouse_id=mission.scripted[0] if mission.scripted else None,
        scripted=list(mission.scripted),
    )


def record_out(summary: dict[str, object], has_recording: bool) -> MissionRecordOut:
    mission_id = str(summary["mission_id"])
    fields = {k: summary.get(k) for k in ("scenario", "phase", "started_s", "ended_s")}
    return MissionRecordOut(
        mission_id=mission_id,
        scenario=_str_or_none(fields["scenario"]),
        phase=_str_or_none(fields["phase"]),
        reason=str(summary.get("reason") or ""),
        started_s=_float_or_none(fields["started_s"]),
        ended_s=_float_or_none(fields["ended_s"]),
        complete=bool(summary.get("complete", False)),
        summary=dict(summary),
        recording_url=(
            f"/api/v1/missions/{mission_id}/recording" if has_recording else None
        ),
    )


def conflict_out(conflict: IdentityConflict, now_s: float) -> ConflictOut:
    return ConflictOut(
        vehicle_id=conflict.vehicle_id,
        kind=conflict.kind,
        instance_ids=list(conflict.instance_ids),
        age_s=max(0.0, now_s - conflict.since_s),
    )


def command_out(result: CommandResult | None, now_s: float) -> CommandResultOut | None:
    if result is None:
        return None
    return CommandResultOut(
        kind=result.kind,
        accepted=result.accepted,
        reason=result.reason,
        mode=result.mode,
        age_s=max(0.0, now_s - result.at_s),
    )


def _str_or_none(value: object) -> str | None:
    return None if value is None else str(value)


def _float_or_none(value: object) -> float | None:
    return float(value) if isinstance(value, (int, float)) else None
