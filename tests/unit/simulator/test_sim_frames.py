"""NED <-> ENU conversions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from simulator import frames


def test_position_swap_and_flip() -> None:
    np.testing.assert_array_equal(frames.ned_to_enu([1.0, 2.0, 3.0]), [2.0, 1.0, -3.0])
    np.testing.assert_array_equal(frames.enu_to_ned([2.0, 1.0, -3.0]), [1.0, 2.0, 3.0])
    many = np.arange(12.0).reshape(4, 3)
    np.testing.assert_array_equal(frames.enu_to_ned(frames.ned_to_enu(many)), many)


@pytest.mark.parametrize(
    ("psi_ned", "yaw_enu"),
    [
        (0.0, math.pi / 2),  # north
        (math.pi / 2, 0.0),  # east
        (math.pi, -math.pi / 2),  # south
        (-math.pi / 2, -math.pi),  # west, wrapped into [-pi, pi)
    ],
)
def test_yaw_conversion(psi_ned: float, yaw_enu: float) -> None:
    assert frames.yaw_ned_to_enu(psi_ned) == pytest.approx(yaw_enu)
    assert frames.yaws_ned_to_enu(np.array([psi_ned]))[0] == pytest.approx(yaw_enu)
    back = frames.yaw_enu_to_ned(yaw_enu)
    assert math.cos(back - psi_ned) == pytest.approx(1.0)


def test_wrap() -> None:
    assert frames.wrap_angle_rad(3 * math.pi) == pytest.approx(-math.pi)
    assert frames.wrap_angle_rad(0.1 - 2 * math.pi) == pytest.approx(0.1)
