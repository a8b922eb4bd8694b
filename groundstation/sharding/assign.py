"""Which shard plans which vehicle: recursive coordinate bisection.

The vehicles are cut in two along the axis of their larger spread, in proportion
to the shards on each side, and each side again, until every side has one shard:
balanced counts (they differ by at most one), and compact regions, so that most
neighbours share a shard and the pair terms across borders are few.
"""

from collections.abc import Mapping, Sequence

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def bisect(
    vehicle_ids: Sequence[str], positions_m: FloatArray, shards: Sequence[str]
) -> dict[str, str]:
    """{vehicle id: shard} for the vehicles at positions_m (M, 2) [m].

    Ties are broken by the vehicle id, so the same input gives the same answer.

    Raises:
        ValueError: no shard, a repeated shard, or positions of the wrong shape.
    """
    if not shards:
        raise ValueError("no shard to assign vehicles to")
    if len(set(shards)) != len(shards):
        raise ValueError(f"repeated shard in {list(shards)}")
    p = np.asarray(positions_m, dtype=np.float64).reshape(-1, 2)
    if p.shape[0] != len(vehicle_ids):
        raise ValueError(f"{len(vehicle_ids)} vehicles but {p.shape[0]} positions")
    out: dict[str, str] = {}
    _split(list(range(len(vehicle_ids))), p, list(vehicle_ids), list(shards), out)
    return out


def _split(
    rows: list[int],
    p: FloatArray,
    ids: list[str],
    shards: list[str],
    out: dict[str, str],
) -> None:
    if len(shards) == 1 or not rows:
        for r in rows:
            out[ids[r]] = shards[0]
        return
    half = len(shards) // 2
    n_left = round(len(rows) * half / len(shards))
    spread = np.ptp(p[rows], axis=0)
    axis = int(np.argmax(spread))
    ordered = sorted(rows, key=lambda r: (p[r, axis], ids[r]))
    _split(ordered[:n_left], p, ids, shards[:half], out)
    _split(ordered[n_left:], p, ids, shards[half:], out)


class Assignment:
    """The current assignment, kept until the vehicles or the shards change.

    A vehicle that changes shard loses its warm start (it lives in its shard), so
    the assignment is redrawn only when it must be: a shard came or went, or a
    vehicle joined or left.
    """

    def __init__(self) -> None:
        self._of: dict[str, str] = {}
        self._shards: tuple[str, ...] = ()
        self.changes = 0
        """Times the assignment was redrawn."""

    @property
    def shards(self) -> tuple[str, ...]:
        return self._shards

    @property
    def of(self) -> Mapping[str, str]:
        """{vehicle id: shard}."""
        return self._of

    def update(
        self,
        vehicle_ids: Sequence[str],
        positions_m: FloatArray,
        shards: Sequence[str],
    ) -> bool:
        """Redraw if the vehicles or the shards changed; True if it was redrawn."""
        shards_now = tuple(sorted(shards))
        if shards_now == self._shards and set(vehicle_ids) == set(self._of):
            return False
        self._of = bisect(vehicle_ids, positions_m, shards_now)
        self._shards = shards_now
        self.changes += 1
        return True

    def members(self, shard: str) -> list[str]:
        return [v for v, s in self._of.items() if s == shard]
