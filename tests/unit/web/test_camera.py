"""Camera presets frame whatever flies: a 7 m ring, a 100 m ring, a high vehicle."""

import math

import numpy as np
import pytest

from groundstation.protocol import Box, FlightMode, VehicleState, World
from web.camera import (
    DEFAULT_FOV_RAD,
    fit_view,
    follow_view,
    moved_enough,
    points_of_interest,
    top_view,
)
from web.fleet_view import FleetView


def ring(radius_m: float, count: int, height_m: float) -> np.ndarray:
    angles = np.linspace(0.0, 2.0 * math.pi, count, endpoint=False)
    return np.stack(
        [
            radius_m * np.cos(angles),
            radius_m * np.sin(angles),
            np.full(count, height_m),
        ],
        axis=1,
    )


def in_view(points: np.ndarray, position, look_at, fov_rad: float) -> bool:
    """Every point within the (square) view cone of the camera."""
    axis = np.asarray(look_at) - np.asarray(position)
    axis /= np.linalg.norm(axis)
    rays = points - np.asarray(position)
    cos = rays @ axis / np.linalg.norm(rays, axis=1)
    return bool(np.all(cos >= math.cos(fov_rad / 2.0)))


@pytest.mark.parametrize(
    ("radius_m", "count", "height_m"),
    [(7.0, 10, 3.0), (100.0, 100, 5.0), (7.0, 3, 15.0)],
)
def test_fit_view_shows_every_point(
    radius_m: float, count: int, height_m: float
) -> None:
    points = ring(radius_m, count, height_m)
    pose = fit_view(points)
    assert in_view(points, pose.position_m, pose.look_at_m, DEFAULT_FOV_RAD)
    assert pose.position_m[2] > height_m  # from above


def test_top_view_looks_down() -> None:
    pose = top_view(ring(7.0, 10, 3.0))
    dx, dy, dz = np.subtract(pose.look_at_m, pose.position_m)
    assert dz < 0
    assert abs(dz) > 50 * math.hypot(dx, dy)


def test_follow_view_looks_at_the_vehicle() -> None:
    pose = follow_view((10.0, 20.0, 5.0))
    assert pose.look_at_m == (10.0, 20.0, 5.0)
    assert pose.position_m[1] < 20.0
    assert pose.position_m[2] > 5.0


def test_points_of_interest_hold_vehicles_and_the_world() -> None:
    fleet = FleetView(clock=lambda: 0.0)
    assert points_of_interest(fleet.snapshot()).tolist() == [[0.0, 0.0, 0.0]]
    fleet.update_state(
        VehicleState(
            vehicle_id="uav-01",
            seq=1,
            stamp_s=1.0,
            position_m=(1.0, 2.0, 9.0),
            velocity_mps=(0.0, 0.0, 0.0),
            yaw_rad=0.0,
            armed=True,
            mode=FlightMode.TRACKING,
        )
    )
    fleet.update_world(
        World(
            seq=1,
            stamp_s=1.0,
            mission_id="m-1",
            obstacles=[Box(min_m=(8, -4, 0), max_m=(12, 6, 10))],
            target_m=(20.0, 0.0),
        )
    )
    points = points_of_interest(fleet.snapshot()).tolist()
    for point in (
        [1.0, 2.0, 9.0],
        [1.0, 2.0, 0.0],
        [12.0, 6.0, 10.0],
        [20.0, 0.0, 0.0],
    ):
        assert point in points


def test_auto_frame_waits_for_a_real_change() -> None:
    pose = fit_view(ring(7.0, 10, 3.0))
    assert moved_enough(None, pose)
    assert not moved_enough(pose, fit_view(ring(7.0, 10, 3.1)))
    assert moved_enough(pose, fit_view(ring(30.0, 10, 3.0)))


def test_the_missions_ring_is_framed_not_only_the_vehicles_on_it() -> None:
    from groundstation.protocol import MissionPhase, MissionState

    fleet = FleetView(clock=lambda: 0.0)
    fleet.update_state(
        VehicleState(
            vehicle_id="uav-01",
            seq=1,
            stamp_s=1.0,
            position_m=(100.0, 0.0, 5.0),
            velocity_mps=(0.0, 0.0, 0.0),
            yaw_rad=0.0,
            armed=True,
            mode=FlightMode.TRACKING,
        )
    )
    fleet.update_mission(
        MissionState(
            seq=1,
            stamp_s=1.0,
            mission_id="m-1",
            scenario="holding",
            phase=MissionPhase.RUNNING,
            parameters={"radius_m": 100.0},
            vehicles=["uav-01"],
        )
    )
    points = points_of_interest(fleet.snapshot())
    assert [-100.0, 0.0, 0.0] in points.tolist()
    pose = fit_view(points)
    assert in_view(
        ring(100.0, 100, 5.0), pose.position_m, pose.look_at_m, DEFAULT_FOV_RAD
    )
