"""The mission's geofence, published with its World (docs/architecture.md,
"Mission lifecycle" and "Failsafes").

Agents fly inside the stricter of this fence and their own local limit (by default
100 m around the origin, 0.3 to 35 m high). The fence of a mission leaves room
around what the scenario flies by design (``Scenario.world(...).extent_m``) and
where its vehicles stood when it started (real vehicles start where they were put):

- radius: ``FENCE_SCALE`` times the extent plus ``FENCE_MARGIN_M``. The holding
  pattern (ring d = 7 m up to ten vehicles, take-off circle 7.3 m at ten): about
  21 m; the 100-vehicle ring (d = 100 m, take-off on the ring): 160 m; cat and
  mouse (arena d = 30 m): 55 m; the drunken quadrotor (target 20 m east, wall to
  16 m): 40 m.
- ceiling: the highest assigned height plus ``CEILING_MARGIN_M`` (16 m for three
  vehicles, 22.5 m from sixteen on, where the heights cycle).
- floor: the ground (``FLOOR_M``); vehicles take off and land through it, and the
  agents' own floor applies above it.

Within one mission the fence never shrinks: a parameter change that makes the
scenario smaller would otherwise put flying vehicles outside it at once.
"""

from typing import Any

from groundstation.protocol import Geofence
from groundstation.scenarios import Scenario

FENCE_SCALE = 1.5
"""Radius of the fence per metre of the scenario's extent."""
FENCE_MARGIN_M = 10.0
"""Added to the scaled extent [m]."""
CEILING_MARGIN_M = 10.0
"""Room above the highest assigned height [m]."""
FLOOR_M = 0.0
"""The fence's floor: the ground [m]."""
MAX_RADIUS_M = 1.0e5
"""The largest radius the wire protocol carries (``Geofence.radius_m``) [m]."""


def mission_geofence(
    scenario: Scenario[Any],
    params: Any,
    heights_m: list[float],
    start_extent_m: float = 0.0,
) -> Geofence:
    """The fence of a mission flying ``scenario`` with ``params`` at ``heights_m``,
    its vehicles at most ``start_extent_m`` from the origin at its start.

    Raises:
        ValueError: no heights (a mission has at least one vehicle).
    """
    if not heights_m:
        raise ValueError("a mission's geofence needs at least one vehicle height")
    design_m = scenario.world(params, len(heights_m)).extent_m
    extent_m = max(design_m, start_extent_m)
    return Geofence(
        radius_m=min(FENCE_SCALE * extent_m + FENCE_MARGIN_M, MAX_RADIUS_M),
        floor_m=FLOOR_M,
        ceiling_m=max(heights_m) + CEILING_MARGIN_M,
    )


def widened(previous: Geofence | None, fence: Geofence) -> Geofence:
    """The smallest fence holding both ``previous`` and ``fence``."""
    if previous is None:
        return fence
    return Geofence(
        radius_m=max(previous.radius_m, fence.radius_m),
        floor_m=min(previous.floor_m, fence.floor_m),
        ceiling_m=max(previous.ceiling_m, fence.ceiling_m),
    )
