"""Camera presets: where each browser's camera goes to show what matters.

Pure geometry, so that it is tested without a browser: ``points_of_interest``
collects what is flying (and the scenario's world: boxes, target), ``fit_view``
frames them from the south and above, ``top_view`` from straight above,
``follow_view`` from behind one vehicle. The session applies a pose to its own
client's camera only (``client.camera``); other browsers keep theirs.
"""

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from web.fleet_view import FleetSnapshot

Point3_m = tuple[float, float, float]

DEFAULT_FOV_RAD = math.radians(50.0)
"""Viser's default vertical field of view."""
MIN_RADIUS_M = 6.0
"""The smallest scene a preset frames: one vehicle on the ground still shows its
surroundings."""
ELEVATION_RAD = math.radians(35.0)
"""How far above the horizon the fitted camera looks down."""
AZIMUTH_RAD = math.radians(-90.0)
"""Where the fitted camera stands, seen from the centre: south (ENU angle)."""
MARGIN = 1.25
"""The framed sphere's radius is grown by this much, so nothing touches the edge."""


@dataclass(frozen=True)
class CameraPose:
    position_m: Point3_m
    look_at_m: Point3_m


def points_of_interest(snapshot: FleetSnapshot) -> npt.NDArray[np.float64]:
    """(N, 3) ENU points to frame: every vehicle (and its ground point, so that its
    height reads), the mission's ring, the world's boxes' corners and the target;
    the origin if none."""
    points: list[Point3_m] = []
    for view in snapshot.vehicles.values():
        east, north, up = view.state.position_m
        points.append((east, north, up))
        points.append((east, north, 0.0))
    if snapshot.mission is not None and snapshot.vehicles:
        radius = snapshot.mission.message.parameters.get("radius_m")
        if isinstance(radius, int | float) and not isinstance(radius, bool):
            r = float(radius)
            points += [(r, 0.0, 0.0), (-r, 0.0, 0.0), (0.0, r, 0.0), (0.0, -r, 0.0)]
    if snapshot.world is not None:
        world = snapshot.world.message
        for box in world.obstacles:
            points.append(box.min_m)
            points.append(box.max_m)
        if world.target_m is not None:
            points.append((world.target_m[0], world.target_m[1], 0.0))
    if not points:
        points.append((0.0, 0.0, 0.0))
    return np.asarray(points, dtype=np.float64)


def _sphere(points: npt.ArrayLike) -> tuple[npt.NDArray[np.float64], float]:
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    centre = (pts.min(axis=0) + pts.max(axis=0)) / 2.0
    radius = float(np.max(np.linalg.norm(pts - centre, axis=1)))
    return centre, max(radius * MARGIN, MIN_RADIUS_M)


def _distance_m(radius_m: float, fov_rad: float, aspect: float) -> float:
    """How far from the centre a sphere of ``radius_m`` fits the view."""
    vertical = fov_rad / 2.0
    horizontal = math.atan(math.tan(vertical) * max(aspect, 1e-3))
    return radius_m / math.sin(min(vertical, horizontal))


def fit_view(
    points: npt.ArrayLike, fov_rad: float = DEFAULT_FOV_RAD, aspect: float = 1.0
) -> CameraPose:
    """A pose that shows every point, looking down at ``ELEVATION_RAD``."""
    centre, radius = _sphere(points)
    distance = _distance_m(radius, fov_rad, aspect)
    direction = np.array(
        [
            math.cos(ELEVATION_RAD) * math.cos(AZIMUTH_RAD),
            math.cos(ELEVATION_RAD) * math.sin(AZIMUTH_RAD),
            math.sin(ELEVATION_RAD),
        ]
    )
    position = centre + distance * direction
    return CameraPose(_point(position), _point(centre))


def top_view(
    points: npt.ArrayLike, fov_rad: float = DEFAULT_FOV_RAD, aspect: float = 1.0
) -> CameraPose:
    """Straight down on every point (a hair south, so that north stays up)."""
    centre, radius = _sphere(points)
    distance = _distance_m(radius, fov_rad, aspect)
    position = centre + np.array([0.0, -0.01 * distance, distance])
    return CameraPose(_point(position), _point(centre))


def follow_view(position_m: Point3_m, distance_m: float = 10.0) -> CameraPose:
    """From the south of one vehicle and above it, looking at it."""
    east, north, up = position_m
    return CameraPose(
        (
            east,
            north - distance_m * math.cos(ELEVATION_RAD),
            up + distance_m * math.sin(ELEVATION_RAD),
        ),
        position_m,
    )


def moved_enough(
    old: CameraPose | None, new: CameraPose, fraction: float = 0.2
) -> bool:
    """Whether ``new`` differs from ``old`` by more than ``fraction`` of its
    distance: the auto-frame does not nudge the camera at every tick."""
    if old is None:
        return True
    old_pos, new_pos = np.asarray(old.position_m), np.asarray(new.position_m)
    old_at, new_at = np.asarray(old.look_at_m), np.asarray(new.look_at_m)
    scale = max(float(np.linalg.norm(new_pos - new_at)), 1e-6)
    change = max(
        float(np.linalg.norm(new_pos - old_pos)), float(np.linalg.norm(new_at - old_at))
    )
    return change > fraction * scale


def _point(v: npt.NDArray[np.float64]) -> Point3_m:
    return (float(v[0]), float(v[1]), float(v[2]))
