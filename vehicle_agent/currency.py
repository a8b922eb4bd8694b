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
Two bounds keep one forged setpoint from locking every leader out: an epoch more
than ``max_clock_skew_s`` ahead of the agent's clock is refused (an epoch is the
claimant's clock in ms, ``groundstation.protocol.fence``), and the fence followed
is held only ``FENCE_HOLD_S`` past its last current setpoint; after that a lower
fence's stream is taken (its leader is the one that still sends). The rule is
``protocol.fence.FenceFollower``, which the planner shards follow too.

A planner that has gone away is caught apart from this: its liveliness token goes
and the planner-lost failsafe lands the vehicle, whatever setpoints still arrive.

``SetpointGate`` is pure bookkeeping over the fence and those three numbers; the
agent calls it under its lock with its own clock.
"""

from dataclasses import dataclass, field

from groundstation.protocol import Setpoint
from groundstation.protocol.fence import FenceFollower


@dataclass
class SetpointGate:
    """The mission, sequence and stamp of the last current setpoint taken."""

    max_clock_skew_s: float
    mission_id: str | None = None
    last_seq: int = -1
    last_stamp_s: float = float("-inf")
    fences: FenceFollower = field(init=False)

    def __post_init__(self) -> None:
        self.fences = FenceFollower(max_ahead_s=self.max_clock_skew_s)

    @property
    def fence(self) -> tuple[int, str]:
        """The highest (leader epoch, leader id) taken."""
        return self.fences.fence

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
        refusal = self.fences.refusal(fence, wall_now_s)
        if refusal is not None:
            return refusal
        if fence == self.fence and setpoint.mission_id == self.mission_id:
            if setpoint.seq <= self.last_seq:
                return f"sequence {setpoint.seq} not above {self.last_seq}"
        elif fence == self.fence and setpoint.stamp_s <= self.last_stamp_s:
            return f"mission {setpoint.mission_id!r} is older than {self.mission_id!r}"
        self.mission_id = setpoint.mission_id
        self.last_seq = setpoint.seq
        self.last_stamp_s = setpoint.stamp_s
        self.fences.take(fence, wall_now_s)
        return None
