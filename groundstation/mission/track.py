"""What goes into the current mission's recording (its ``MissionTrack``).

Mission control opens one track per mission in its ``MissionArchive`` and feeds it
from every thread: the messages its outbox sends (the planner loop's), the vehicle
states received and the agents' events (Zenoh's), the phase changes, the API
actions. States and setpoints are thinned to a budget over all vehicles, evenly
per vehicle; everything else is recorded whole. With no archive, nothing is.
Mission control opens and detaches the track under its lock; the feeding calls
take none (a track's calls never block for long and never raise).
"""

import logging
import math
import time
from typing import Any

from groundstation.mission.archive import MissionArchive, MissionTrack
from groundstation.mission.lifecycle import Mission, PhaseChange
from groundstation.protocol import Event, Keys, Message, Setpoint, VehicleState

__all__ = ["RECORDED_PER_VEHICLE_KIND_PER_S", "TrackFeed"]

_log = logging.getLogger(__name__)

RECORDED_PER_VEHICLE_KIND_PER_S = 500.0
"""States, and setpoints, recorded per second over all vehicles: ten vehicles are
recorded whole (states at 50 Hz, setpoints at 15 Hz); a hundred at 5 Hz each. The
MCAP writer costs the ground station's Python about 30 us a message: the
100-vehicle demo recording every message missed 23-27 % of its deadlines against
2-13 % without recording (docs/missions.md)."""


class TrackFeed:
    """The current mission's track, or none, and what is fed into it."""

    def __init__(
        self,
        archive: MissionArchive | None,
        keys: Keys,
        budget_per_s: float = RECORDED_PER_VEHICLE_KIND_PER_S,
    ) -> None:
        """
        Args:
            archive: where each mission is recorded (None: nowhere).
            budget_per_s: states (and setpoints) recorded per second over all
                vehicles, thinned evenly beyond.
        """
        self._archive = archive
        self._keys = keys
        self._budget_per_s = budget_per_s
        self._track: MissionTrack | None = None
        self._recorded_s: dict[tuple[str, str], float] = {}

    def open(self, mission: Mission) -> bool:
        """Open ``mission``'s track; False when there is none (no archive, or
        the archive failed to open it: logged, and the mission flies on)."""
        if self._archive is None:
            return False
        try:
            track = self._archive.open(mission, self._keys)
        except Exception:
            _log.exception("mission %s: recording not opened", mission.mission_id)
            return False
        self._track = track
        return True

    def detach(self) -> MissionTrack | None:
        """Stop feeding the track; the caller closes it (with its summary)."""
        track, self._track = self._track, None
        return track

    def state(self, key: str, state: VehicleState, mission: Mission | None) -> None:
        """A vehicle state as received, thinned beyond the budget over
        ``mission``'s vehicles (the current mission; None: not recorded)."""
        track = self._track
        if track is not None and self._thinned_ok("state", state.vehicle_id, mission):
            track.message(key, state)

    def sent(self, key: str, message: Message, mission: Mission | None) -> None:
        """A message the outbox sent, setpoints thinned as the states are."""
        track = self._track
        if track is None:
            return
        if isinstance(message, Setpoint) and not self._thinned_ok(
            "setpoint", message.vehicle_id, mission
        ):
            return
        track.message(key, message)

    def event(self, event: Event) -> None:
        """An agent's event, on its vehicle's event key."""
        track = self._track
        if track is not None:
            track.message(self._keys.event(event.vehicle_id), event)

    def phase(self, change: PhaseChange) -> None:
        track = self._track
        if track is not None:
            track.phase(change)

    def action(self, who: str, what: str, detail: dict[str, Any], outcome: str) -> None:
        """An API action (who did what, and how it went)."""
        track = self._track
        if track is not None:
            track.action(who, what, detail, outcome)

    def _thinned_ok(self, kind: str, vehicle_id: str, mission: Mission | None) -> bool:
        """Whether this vehicle's next message of ``kind`` is recorded: every one
        while the mission's vehicles send fewer than the budget, else evenly."""
        if mission is None:
            return False
        interval_s = len(mission.vehicles) / self._budget_per_s
        now_s = time.monotonic()
        slot = (kind, vehicle_id)
        if now_s - self._recorded_s.get(slot, -math.inf) < interval_s * 0.9:
            return False
        self._recorded_s[slot] = now_s
        return True
