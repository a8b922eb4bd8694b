"""The one place where the simulator converts between NED and ENU.

The Pelican model is written in NED (x north, y east, z down) with ZYX Euler angles
and a forward-right-down body frame; the rest of the system speaks ENU (x east,
y north, z up) around the mission origin. Every conversion at the simulator's
boundary goes through these functions, so a sign error can live in one place only.

Conventions kept across the boundary:

- positions and velocities: ``(e, n, u) = (y_ned, x_ned, -z_ned)``, and back;
- heading: ``yaw_enu = pi/2 - psi_ned`` wrapped to ``[-pi, pi)``: ENU yaw is
  counter-clockwise from east, NED yaw clockwise from north;
- roll and pitch are *not* converted: they stay the aviation angles of the model
  (positive roll lowers the right side, positive pitch raises the nose) and so do
  the body rates ``(p, q, r)`` of the forward-right-down body frame.

Leaf module: numpy only.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

__all__ = [
    "enu_to_ned",
    "ned_to_enu",
    "wrap_angle_rad",
    "yaw_enu_to_ned",
    "yaw_ned_to_enu",
    "yaws_ned_to_enu",
]

FloatArray = npt.NDArray[np.float64]


def ned_to_enu(vector_ned: npt.ArrayLike) -> FloatArray:
    """Convert positions or velocities from NED to ENU.

    Args:
        vector_ned: array of shape (..., 3), NED components.

    Returns:
        A new float64 array of shape (..., 3), ENU components.
    """
    v = np.asarray(vector_ned, dtype=np.float64)
    out = np.empty_like(v)
    out[..., 0] = v[..., 1]
    out[..., 1] = v[..., 0]
    out[..., 2] = -v[..., 2]
    return out


def enu_to_ned(vector_enu: npt.ArrayLike) -> FloatArray:
    """Convert positions or velocities from ENU to NED.

    Args:
        vector_enu: array of shape (..., 3), ENU components.

    Returns:
        A new float64 array of shape (..., 3), NED components.
    """
    # The swap of the first two axes and the flip of the third is an involution.
    return ned_to_enu(vector_enu)


def wrap_angle_rad(angle_rad: float) -> float:
    """Wrap an angle to ``[-pi, pi)`` [rad]."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def yaw_ned_to_enu(psi_ned_rad: float) -> float:
    """NED heading (clockwise from north) to ENU yaw (counter-clockwise from east)."""
    return wrap_angle_rad(0.5 * math.pi - psi_ned_rad)


def yaw_enu_to_ned(yaw_enu_rad: float) -> float:
    """ENU yaw (counter-clockwise from east) to NED heading (clockwise from north)."""
    return wrap_angle_rad(0.5 * math.pi - yaw_enu_rad)


def yaws_ned_to_enu(psi_ned_rad: npt.ArrayLike) -> FloatArray:
    """Array form of :func:`yaw_ned_to_enu`, any shape [rad]."""
    yaw = 0.5 * np.pi - np.asarray(psi_ned_rad, dtype=np.float64)
    return np.asarray((yaw + np.pi) % (2.0 * np.pi) - np.pi, dtype=np.float64)
