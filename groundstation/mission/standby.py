"""Mission control's side of the hot standby: leading or standing by
(docs/architecture.md, "Hot standby").

Who leads is decided elsewhere: ``groundstation.leadership`` runs the election
(claims, epochs, tokens) and calls the service back, which calls
``MissionControl.lead`` or ``follow``. This module holds what those do with the
outcome, and no I/O: ``Role`` is whether this instance stands by (then every
operator request is refused, naming the leader), ``takeover`` reads the mission
the previous leader was flying out of its last ``MissionState`` and ``World``
(which the service mirrors) into what a new leader flies on, and the reasons
written into the mission's record. ``MissionControl`` applies them under its
lock, with the same record and planner machinery as a mission it starts.
"""

import logging
from dataclasses import dataclass
from typing import Any

from groundstation.mission.lifecycle import ENDED, MissionError
from groundstation.protocol import Geofence, MissionPhase, MissionState, World
from groundstation.scenarios import Scenario, get_scenario

__all__ = ["Role", "Takeover", "handover_reason", "takeover", "takeover_reason"]

_log = logging.getLogger(__name__)


class Role:
    """Whether this instance leads, as the election last said (a new one stands
    by until it is told otherwise: ``GroundstationService.start`` follows first)."""

    def __init__(self) -> None:
        self.standby: str | None = None
        """Set while another instance leads (``follow``): why requests are refused."""

    def follow(self, leader: str | None) -> None:
        """Stand by: requests are refused from now on, naming ``leader``."""
        self.standby = (
            f"this ground station is a standby: {leader} leads; send requests "
            "to the leader"
            if leader is not None
            else "this ground station is a standby: no leader elected yet"
        )

    def lead(self) -> None:
        """Lead: requests are answered from now on."""
        self.standby = None

    def refuse(self) -> None:
        """Raise MissionError while standing by."""
        standby = self.standby
        if standby is not None:
            raise MissionError(standby)


@dataclass(frozen=True)
class Takeover:
    """A mission the previous leader was flying, parsed for the new one: the
    same id, scenario, parameters, vehicles, phase and reason, and its fence
    when the mirrored world was this mission's."""

    mission_id: str
    scenario: Scenario[Any]
    params: Any
    vehicles: list[str]
    phase: MissionPhase
    reason: str
    geofence: Geofence | None


def takeover(mirrored: MissionState, world: World | None) -> Takeover | None:
    """What a new leader takes over of ``mirrored``: None when it had not begun
    or has ended, or when its scenario or parameters do not parse here (logged)."""
    if mirrored.phase in (MissionPhase.IDLE, *ENDED):
        return None
    try:
        scenario = get_scenario(mirrored.scenario)
        params = scenario.parse_parameters(mirrored.parameters, len(mirrored.vehicles))
    except (KeyError, ValueError) as exc:
        _log.error("mission %s not taken over: %s", mirrored.mission_id, exc)
        return None
    return Takeover(
        mission_id=mirrored.mission_id,
        scenario=scenario,
        params=params,
        vehicles=list(mirrored.vehicles),
        phase=mirrored.phase,
        reason=mirrored.reason,
        geofence=(
            world.geofence
            if world is not None and world.mission_id == mirrored.mission_id
            else None
        ),
    )


def takeover_reason(epoch: int, leader_id: str) -> str:
    """The reason of a taken-over mission's phase change (its phase unchanged)."""
    return f"taken over by {leader_id} (epoch {epoch})"


def handover_reason(leader: str | None) -> str:
    """The reason a deposed leader writes into the mission it lets go."""
    return f"handed over to {leader}"
