"""Identified parameters of the Ascending Technologies Pelican model.

The numbers are the ones identified by De Nardi et al. (2008) from real flight data
and packaged in the open QRSim simulator, as collected in
``shared/docs/pelican-model.md`` ("the spec" below). They are facts about the
vehicle, not tunables: change them only to model another airframe.

This module is a leaf: numpy only, nothing of the project.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = ["PelicanParams"]


@dataclass(frozen=True)
class PelicanParams:
    """Physical and identified constants of the Pelican model (SI units).

    The identified gains act on the autopilot's raw units (counts); the
    ``*_per_count`` factors convert the SI inputs to those counts exactly as the
    spec's "State and inputs" section does.
    """

    mass_kg: float = 1.68
    """m, take-off mass of the Pelican [kg] (spec, "State and inputs")."""
    gravity_mps2: float = 9.81
    """g, gravitational acceleration [m/s²] (spec)."""

    pitch_limit_rad: float = 0.9
    """Limit of the commanded pitch ``pt`` [rad] (spec, inputs table)."""
    roll_limit_rad: float = 0.9
    """Limit of the commanded roll ``rl`` [rad] (spec, inputs table)."""
    yaw_rate_limit_radps: float = 4.5
    """Limit of the commanded yaw rate ``ya`` [rad/s] (spec, inputs table)."""
    battery_min_v: float = 9.0
    """Lowest battery voltage ``vb`` the identified model accepts [V] (spec)."""
    battery_max_v: float = 12.0
    """Highest battery voltage ``vb`` the identified model accepts [V] (spec)."""

    angle_rad_per_count: float = 4.36332e-4
    """Pitch and roll command resolution, 0.025° per count [rad/count] (spec)."""
    yaw_rate_radps_per_count: float = 2.17109e-3
    """Yaw rate command resolution, 0.12439°/s per count [rad/s/count] (spec)."""
    throttle_counts: float = 4097.0
    """Raw throttle counts at full throttle, ``th_raw = 4097 th`` [count] (spec)."""

    kp0: float = -3.25060e-4
    """Commanded angle per raw count in the roll/pitch loop [rad/count] (spec)."""
    kp1: float = 179.797
    """Roll/pitch loop stiffness on the angle error [1/s²] (spec)."""
    kp2: float = -24.3536
    """Roll/pitch loop damping on the body rate [1/s] (spec)."""
    kr0: float = -4.81783e-3
    """Yaw-rate loop gain on the raw command [rad/s²/count] (spec)."""
    kr1: float = -5.08944
    """Yaw-rate loop damping [1/s] (spec)."""
    rate_limit_radps: float = math.radians(150.0)
    """Roll and pitch rate saturation, 150°/s [rad/s] (spec, "Body rates")."""

    cth0: float = 0.663881
    """Thrust map constant term [N] (spec, ``Cth0``)."""
    cth1: float = 7.44649e-4
    """Thrust map linear term [N/count] (spec, ``Cth1``)."""
    cth2: float = 2.39855e-6
    """Thrust map quadratic term [N/count²] (spec, ``Cth2``)."""
    thrust_relax_below_counts: float = 300.0
    """Raw throttle below which thrust relaxes instead of slewing [count] (spec)."""
    tau0: float = 3.07321
    """First-order thrust relaxation rate below 300 counts [1/s] (spec, ``tau0``)."""
    tau1: float = 46.8004
    """Thrust slew limit above 300 counts [N/s] (spec, ``tau1``)."""
    cvb0: float = -18.0007
    """Battery thrust cap constant term, ``F <= Cvb0 + Cvb1 vb`` [N] (spec)."""
    cvb1: float = 4.23754
    """Battery thrust cap slope [N/V] (spec, ``Cvb1``)."""

    kuv: float = -0.497391
    """Horizontal linear drag on the air-relative body velocity [1/s] (spec)."""
    kw: float = -1.35341
    """Vertical linear drag on the air-relative body velocity [1/s] (spec)."""

    process_noise_std: float = 0.2
    """Std of the white noise added to ``u', v', w', p', q', r'`` (spec), in
    m/s² and rad/s², as drawn once per step of QRSim's integrator."""
    process_noise_reference_rate_hz: float = 50.0
    """Step rate at which QRSim draws ``process_noise_std`` [Hz]. At another step
    rate the per-step std is scaled by ``sqrt(rate_hz / 50)`` so that the noise
    intensity (velocity variance gained per second) is the same as QRSim's."""

    @property
    def weight_n(self) -> float:
        """Weight ``m g`` [N]."""
        return self.mass_kg * self.gravity_mps2

    def thrust_n(self, throttle: float) -> float:
        """Steady thrust of the quadratic map at a throttle in 0..1 [N]."""
        raw = self.throttle_counts * throttle
        return self.cth0 + self.cth1 * raw + self.cth2 * raw * raw

    def throttle_for_thrust(self, thrust_n: float) -> float:
        """Throttle in 0..1 whose steady thrust is ``thrust_n`` (inverse map)."""
        c = self.cth0 - thrust_n
        raw = (-self.cth1 + math.sqrt(self.cth1**2 - 4.0 * self.cth2 * c)) / (
            2.0 * self.cth2
        )
        return raw / self.throttle_counts

    @property
    def hover_throttle(self) -> float:
        """Throttle whose steady thrust equals the weight (about 0.59)."""
        return self.throttle_for_thrust(self.weight_n)

    def battery_thrust_cap_n(self, voltage_v: float) -> float:
        """Largest thrust the battery can give at ``voltage_v`` [N] (spec)."""
        vb = min(max(voltage_v, self.battery_min_v), self.battery_max_v)
        return self.cvb0 + self.cvb1 * vb

    def pack(self) -> npt.NDArray[np.float64]:
        """Pack the constants into the float64 array the kernels read.

        The order is fixed by ``simulator.kernels.layout`` (``P_*`` indices).
        """
        return np.array(
            [
                self.mass_kg,
                self.gravity_mps2,
                self.pitch_limit_rad,
                self.roll_limit_rad,
                self.yaw_rate_limit_radps,
                self.battery_min_v,
                self.battery_max_v,
                self.angle_rad_per_count,
                self.yaw_rate_radps_per_count,
                self.throttle_counts,
                self.kp0,
                self.kp1,
                self.kp2,
                self.kr0,
                self.kr1,
                self.rate_limit_radps,
                self.cth0,
                self.cth1,
                self.cth2,
                self.thrust_relax_below_counts,
                self.tau0,
                self.tau1,
                self.cvb0,
                self.cvb1,
                self.kuv,
                self.kw,
            ],
            dtype=np.float64,
        )
