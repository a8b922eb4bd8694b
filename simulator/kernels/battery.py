"""Battery of one vehicle: charge used, open-circuit voltage and sag under load.

A linear open-circuit voltage between the empty and full voltages, an internal
resistance for the sag, and a current that grows with thrust as the power of an
ideal rotor does (``P ~ F^1.5``, momentum theory), scaled so that hovering draws
the configured hover current. The voltage feeds the spec's thrust cap.
"""

from __future__ import annotations

from simulator.kernels.jit import F64, kernel
from simulator.kernels.layout import (
    B_I,
    B_SOC,
    B_V,
    C_BAT_CAPACITY_AS,
    C_BAT_EMPTY_V,
    C_BAT_FULL_V,
    C_BAT_HOVER_F,
    C_BAT_HOVER_I,
    C_BAT_IDLE_I,
    C_BAT_R,
)


@kernel
def battery_step(bat: F64, thrust_n: float, cfg: F64, dt_s: float) -> bool:
    """Draw one step's charge for ``thrust_n`` and update the voltage, in place.

    bat: (3,) charge fraction, terminal voltage [V], current [A].

    Returns:
        True on the step where the charge reaches zero.
    """
    ratio = max(thrust_n, 0.0) / cfg[C_BAT_HOVER_F]
    current = cfg[C_BAT_IDLE_I] + cfg[C_BAT_HOVER_I] * ratio * ratio**0.5
    had_charge: bool = bat[B_SOC] > 0.0
    soc: float = max(bat[B_SOC] - current * dt_s / cfg[C_BAT_CAPACITY_AS], 0.0)
    bat[B_SOC] = soc
    bat[B_I] = current
    open_circuit = cfg[C_BAT_EMPTY_V] + (cfg[C_BAT_FULL_V] - cfg[C_BAT_EMPTY_V]) * soc
    bat[B_V] = open_circuit - cfg[C_BAT_R] * current
    return had_charge and soc <= 0.0
