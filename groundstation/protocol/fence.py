"""The leader's fencing token's epoch: the milliseconds of the claimant's wall
clock at its claim (or one above the highest epoch it saw, if that is higher).

An epoch can therefore never be honestly far ahead of another process's clock:
processes that fly together agree on the time within the agents' clock-skew limit
(their setpoints' stamps are checked against it). Every process that follows the
highest fence it has seen refuses an epoch too far ahead of its own clock (the
agents and the planner shards: more than their skew limit; the ground stations'
election, more loosely, ``leadership.CLAIM_AHEAD_LIMIT_S``): one forged message
with a huge epoch would otherwise lock every future leader out.
"""

import math
from dataclasses import dataclass

EPOCHS_PER_S = 1000
"""An epoch counts milliseconds of wall time."""

MAX_EPOCH_AHEAD_S = 2.0
"""How far ahead of a process's clock an epoch may be, where the process has no
clock-skew limit of its own (the agents' default ``max_clock_skew_s``) [s]."""


def epoch_at(wall_s: float) -> int:
    """The epoch of a claim made at this wall time [s since the Unix epoch]."""
    return int(wall_s * EPOCHS_PER_S)


def epoch_refusal(epoch: int, wall_now_s: float, max_ahead_s: float) -> str | None:
    """Why a fence with this epoch cannot be followed at wall_now_s, or None."""
    ahead_s = (epoch - epoch_at(wall_now_s)) / EPOCHS_PER_S
    if ahead_s <= max_ahead_s:
        return None
    return (
        f"fence epoch {epoch} is {ahead_s:.1f} s ahead of this clock "
        f"(limit {max_ahead_s:.1f} s)"
    )


FENCE_HOLD_S = 3.0
"""How long a fence followed keeps a lower one out after it was last taken [s]:
several setpoint lifetimes, so that a leader whose stream pauses (a lossy link)
is not replaced by a deposed leader that still sends, and far shorter than a
vehicle may hold before its link-lost failsafe lands it."""


@dataclass
class FenceFollower:
    """The highest fence seen, as an agent or a planner shard follows it: a lower
    fence is refused while the followed one was taken within ``hold_s`` (a deposed
    leader that still sends); an epoch more than ``max_ahead_s`` ahead of the
    clock never is taken (forged). After ``hold_s`` without the followed fence, a
    lower one is taken: the leader it belongs to is the one still sending, and a
    forged fence that was taken locks nobody out for longer than that."""

    max_ahead_s: float
    hold_s: float = FENCE_HOLD_S
    fence: tuple[int, str] = (0, "")
    """The (epoch, leader id) followed."""
    taken_s: float = -math.inf
    """Wall time it was last taken [s]."""
    ahead: int = 0
    """Fences refused for an epoch too far ahead of the clock."""

    def refusal(self, fence: tuple[int, str], wall_now_s: float) -> str | None:
        """Why this fence cannot be followed now, or None (nothing is taken)."""
        ahead = epoch_refusal(fence[0], wall_now_s, self.max_ahead_s)
        if ahead is not None:
            self.ahead += 1
            return ahead
        if fence < self.fence and wall_now_s - self.taken_s <= self.hold_s:
            return (
                f"from a deposed leader: fence {fence[0]}/{fence[1] or '-'} "
                f"below {self.fence[0]}/{self.fence[1] or '-'}"
            )
        return None

    def take(self, fence: tuple[int, str], wall_now_s: float) -> bool:
        """Follow this fence (``refusal`` said None); True if it is another."""
        changed = fence != self.fence
        self.fence = fence
        self.taken_s = wall_now_s
        return changed
