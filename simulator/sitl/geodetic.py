"""Local ENU <-> geodetic coordinates by the flat-earth approximation.

ArduPilot's ``Location`` offsets use the same approximation: latitude is scaled
by ``LATLON_TO_M = 0.011131884502145034`` m per 1e-7 degree (a sphere of radius
``RADIUS_OF_EARTH = 6378100`` m), and a degree of longitude shrinks with
``cos(latitude)`` of the origin. Using ArduPilot's own sphere keeps a ground
station's distances between our positions the same as the autopilot's. Good to
centimetres over the few kilometres a mission spans.

Leaf module: stdlib only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["EARTH_RADIUS_M", "GeodeticPoint", "enu_to_geodetic", "geodetic_to_enu"]

EARTH_RADIUS_M = 6_378_100.0
"""ArduPilot's ``RADIUS_OF_EARTH`` [m] (``AP_Math/definitions.h``)."""


@dataclass(frozen=True)
class GeodeticPoint:
    """A WGS84 position: latitude and longitude [deg], altitude AMSL [m]."""

    lat_deg: float
    """Latitude [deg], -90..90."""
    lon_deg: float
    """Longitude [deg], -180..180."""
    alt_m: float
    """Altitude above mean sea level [m]."""

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) for v in (self.lat_deg, self.lon_deg, self.alt_m)):
            raise ValueError(f"non-finite geodetic point {self}")
        if not -89.0 <= self.lat_deg <= 89.0:
            raise ValueError(f"latitude must be within ±89 deg, got {self.lat_deg}")
        if not -180.0 <= self.lon_deg <= 180.0:
            raise ValueError(f"longitude must be within ±180 deg, got {self.lon_deg}")

    @classmethod
    def parse(cls, text: str) -> GeodeticPoint:
        """Parse ``"LAT,LON,ALT"`` (degrees, degrees, metres), e.g. the CLI's --home.

        Raises:
            ValueError: for anything else.
        """
        parts = [p.strip() for p in text.split(",")]
        if len(parts) != 3:
            raise ValueError(f"expected LAT,LON,ALT, got {text!r}")
        lat, lon, alt = (float(p) for p in parts)
        return cls(lat, lon, alt)


def enu_to_geodetic(
    origin: GeodeticPoint, east_m: float, north_m: float, up_m: float
) -> GeodeticPoint:
    """The geodetic point at an ENU offset from ``origin`` (flat earth).

    Args:
        origin: the point at ENU (0, 0, 0).
        east_m: offset east [m].
        north_m: offset north [m].
        up_m: offset up [m].
    """
    lat = origin.lat_deg + math.degrees(north_m / EARTH_RADIUS_M)
    lon = origin.lon_deg + math.degrees(
        east_m / (EARTH_RADIUS_M * math.cos(math.radians(origin.lat_deg)))
    )
    lon = (lon + 180.0) % 360.0 - 180.0
    return GeodeticPoint(lat, lon, origin.alt_m + up_m)


def geodetic_to_enu(
    origin: GeodeticPoint, point: GeodeticPoint
) -> tuple[float, float, float]:
    """The ENU offset ``(east_m, north_m, up_m)`` of ``point`` from ``origin``."""
    dlon = (point.lon_deg - origin.lon_deg + 180.0) % 360.0 - 180.0
    north = math.radians(point.lat_deg - origin.lat_deg) * EARTH_RADIUS_M
    east = math.radians(dlon) * EARTH_RADIUS_M * math.cos(math.radians(origin.lat_deg))
    return (east, north, point.alt_m - origin.alt_m)
