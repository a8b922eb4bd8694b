"""Frames at the MAVLink edge: the one place where NED meets the project's ENU.

ArduCopter speaks north-east-down in its EKF's local frame (LOCAL_POSITION_NED,
velocity targets), headings clockwise from north, and WGS84 for its origin. The
project speaks east-north-up in the mission's frame, headings counter-clockwise
from east. The mission frame and a vehicle's EKF frame differ by where the EKF
origin lies: ``MissionFrame`` holds that offset (from the EKF origin's WGS84
position and the mission's origin, or as given), and converts both ways.

The geodetic conversion is a local tangent plane on the WGS84 ellipsoid (radii
of curvature at the mission origin), good to centimetres over the few kilometres
a mission spans.
"""

import math
from dataclasses import dataclass

_WGS84_A_M = 6_378_137.0
_WGS84_E2 = 6.69437999014e-3

Vec3 = tuple[float, float, float]


def ned_to_enu(vector_ned: Vec3) -> Vec3:
    """(north, east, down) -> (east, north, up)."""
    n, e, d = vector_ned
    return (e, n, -d)


def enu_to_ned(vector_enu: Vec3) -> Vec3:
    """(east, north, up) -> (north, east, down)."""
    e, n, u = vector_enu
    return (n, e, -u)


def yaw_ned_to_enu(yaw_ned_rad: float) -> float:
    """Clockwise from north -> counter-clockwise from east, wrapped to [-pi, pi)."""
    return (math.pi / 2.0 - yaw_ned_rad + math.pi) % (2.0 * math.pi) - math.pi


def yaw_enu_to_ned(yaw_enu_rad: float) -> float:
    """Counter-clockwise from east -> clockwise from north, wrapped to [-pi, pi)."""
    return (math.pi / 2.0 - yaw_enu_rad + math.pi) % (2.0 * math.pi) - math.pi


def geodetic_offset_enu_m(
    lat_deg: float, lon_deg: float, origin_lat_deg: float, origin_lon_deg: float
) -> tuple[float, float]:
    """(east, north) of a WGS84 point from an origin [m], local tangent plane."""
    lat0 = math.radians(origin_lat_deg)
    s = math.sin(lat0)
    w = math.sqrt(1.0 - _WGS84_E2 * s * s)
    meridian_m = _WGS84_A_M * (1.0 - _WGS84_E2) / (w**3)
    prime_vertical_m = _WGS84_A_M / w
    north = math.radians(lat_deg - origin_lat_deg) * meridian_m
    dlon = (lon_deg - origin_lon_deg + 180.0) % 360.0 - 180.0
    east = math.radians(dlon) * prime_vertical_m * math.cos(lat0)
    return east, north


def euler_to_quaternion(
    roll_rad: float, pitch_rad: float, yaw_rad: float
) -> list[float]:
    """Aviation roll, pitch, yaw (NED, Z-Y-X) -> quaternion [w, x, y, z]."""
    cr, sr = math.cos(roll_rad / 2.0), math.sin(roll_rad / 2.0)
    cp, sp = math.cos(pitch_rad / 2.0), math.sin(pitch_rad / 2.0)
    cy, sy = math.cos(yaw_rad / 2.0), math.sin(yaw_rad / 2.0)
    return [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]


@dataclass(frozen=True)
class MissionFrame:
    """Where a vehicle's EKF origin lies in the mission frame (ENU metres)."""

    origin_enu_m: tuple[float, float] = (0.0, 0.0)
    """(east, north) of the EKF origin in the mission frame [m]; heights are the
    EKF's own (above where it booted), never shifted by terrain."""

    def position_enu_m(self, position_ned_m: Vec3) -> Vec3:
        """An EKF-frame NED position -> the mission frame, ENU."""
        e, n, u = ned_to_enu(position_ned_m)
        return (e + self.origin_enu_m[0], n + self.origin_enu_m[1], u)
