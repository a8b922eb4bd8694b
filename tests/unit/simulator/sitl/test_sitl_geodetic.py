"""Flat-earth ENU <-> WGS84."""

from __future__ import annotations

import math

import pytest

from simulator.sitl.geodetic import (
    EARTH_RADIUS_M,
    GeodeticPoint,
    enu_to_geodetic,
    geodetic_to_enu,
)

CMAC = GeodeticPoint(-35.363261, 149.165230, 584.0)


def test_origin_maps_to_itself() -> None:
    assert enu_to_geodetic(CMAC, 0.0, 0.0, 0.0) == CMAC


def test_arducopter_scale() -> None:
    # ArduPilot's LATLON_TO_M: 0.011131884502145034 m per 1e-7 degree of latitude.
    north = enu_to_geodetic(CMAC, 0.0, 1000.0, 0.0)
    metres_per_deg = 1000.0 / (north.lat_deg - CMAC.lat_deg)
    assert metres_per_deg == pytest.approx(0.011131884502145034 * 1e7, rel=1e-9)
    assert metres_per_deg == pytest.approx(math.radians(1.0) * EARTH_RADIUS_M)


def test_longitude_shrinks_with_latitude() -> None:
    east = enu_to_geodetic(CMAC, 1000.0, 0.0, 0.0)
    north = enu_to_geodetic(CMAC, 0.0, 1000.0, 0.0)
    ratio = (north.lat_deg - CMAC.lat_deg) / (east.lon_deg - CMAC.lon_deg)
    assert ratio == pytest.approx(math.cos(math.radians(CMAC.lat_deg)))


@pytest.mark.parametrize("offset", [(12.5, -300.0, 7.0), (-2500.0, 4000.0, -20.0)])
def test_round_trip(offset: tuple[float, float, float]) -> None:
    point = enu_to_geodetic(CMAC, *offset)
    assert point.alt_m == pytest.approx(CMAC.alt_m + offset[2])
    assert geodetic_to_enu(CMAC, point) == pytest.approx(offset, abs=1e-6)


def test_antimeridian_wraps() -> None:
    origin = GeodeticPoint(0.0, 179.9999, 0.0)
    point = enu_to_geodetic(origin, 100.0, 0.0, 0.0)
    assert -180.0 <= point.lon_deg < -179.9
    assert geodetic_to_enu(origin, point)[0] == pytest.approx(100.0)


def test_parse() -> None:
    assert GeodeticPoint.parse("-35.36, 149.16, 584") == GeodeticPoint(
        -35.36, 149.16, 584.0
    )


@pytest.mark.parametrize("text", ["1,2", "a,b,c", "91,0,0", "0,200,0", "nan,0,0"])
def test_parse_rejects(text: str) -> None:
    with pytest.raises(ValueError, match=r"."):
        GeodeticPoint.parse(text)
