"""Whether a setpoint is current: the agent's defence against stale and replayed
streams (docs/architecture.md, "Failsafes").

A setpoint is current when

- its stamp is within ``max_clock_skew_s`` of the agent's wall clock (a recorded
  stream played back later carries old stamps);
- within the mission the agent follows, its sequence number is above the last one
  taken (a replay of the same mission's earlier setpoints);
- for a different mission, its stamp is newer than the last setpoint taken (a new
  mission replaces the old one; an older mission's stream never does).

Before all three, the fence: each setpoint carries its ground station's fencing
token (``leader_epoch``, ``leader_id``). The gate follows the highest token it has
seen: a lower one is refused (a deposed leader that still sends), a higher one
starts a new stream (the standby took over: same mission, its own sequence).

A planner that has gone away is caught apart from this: its liveliness token goes
and the planner-lost failsafe lands the vehicle, whatever setpoints still arrive.

``SetpointGate`` is pure bookkeeping over the fence and those three numbers; the
agent calls it under its lock with its own clock.
"""

from dataclasses import dataclass

from groundstation.protocol import Setpoint


@dataclass
class SetpointGate:
    """The mission, sequence and stamp of the last current setpoint taken."""

    max_clock_skew_s: float
    fence: tuple[int, str] = (0, "")
    """The highest (leader epoch, leader id) taken."""
    mission_id: str | None = None
    last_seq: int = -1
    last_stamp_s: float = float("-inf")

    def refusal(self, setpoint: Setpoint, wall_now_s: float) -> str | None:
        """Why ``setpoint`` is not current, or None; takes it if it is.

        Args:
            setpoint: a setpoint that passed the flight-limit checks.
            wall_now_s: the agent's wall clock [s since the Unix epoch].
        """
        skew_s = setpoint.stamp_s - wall_now_s
        if not abs(skew_s) <= self.max_clock_skew_s:
            return (
                f"stamp {skew_s:+.1f} s from the agent's clock "
                f"(limit {self.max_clock_skew_s:.1f} s)"
            )
        fence = (setpoint.leader_epoch, setpoint.leader_id)
        if fence < self.fence:
            return (
                f"from a deposed leader: fence {fence[0]}/{fence[1] or '-'} "
                f"below {self.fence[0]}/{self.fence[1] or '-'}"
            )
        if fence > self.fence:
            self.fence = fence
            self.last_seq = -1  # the new leader's own sequence
        elif setpoint.mission_id == self.mission_id:
            if setpoint.seq <= self.last_seq:
                return f"sequence {setpoint.seq} not above {self.last_seq}"
        elif setpoint.stamp_s <= self.last_stamp_s:
            return f"mission {setpoint.mission_id!r} is older than {self.mission_id!r}"
        self.mission_id = setpoint.mission_id
        self.last_seq = setpoint.seq
        self.last_stamp_s = setpoint.stamp_s
        return None
