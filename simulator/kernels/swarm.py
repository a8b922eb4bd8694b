"""The swarm step: every vehicle, every internal step, in one compiled loop.

Order of one step of vehicle ``i`` (``dt_s`` each):

1. thrust update (slew limit or relaxation, battery cap): ``F_next``;
2. on the ground: stay put, level and still, unless ``F_next`` exceeds the weight;
3. process noise drawn from the vehicle's stream, held over the step;
4. one RK4 step of the 12 other states with ``F_next`` held;
5. ground contact: a vehicle that ends the step below ground is put on it, level,
   with zero velocity and rates.

The loop runs steps outside and vehicles inside so that, later, every vehicle's
position at the same instant is available for collision checks.
"""

from __future__ import annotations

import math

from simulator.kernels.jit import B8, F64, U64, kernel
from simulator.kernels.layout import (
    CMD_PITCH,
    CMD_ROLL,
    CMD_THROTTLE,
    CMD_YAW_RATE,
    P_G,
    P_MASS,
    PHI,
    PSI,
    PZ,
    THETA,
    F,
    P,
    Q,
    R,
    U,
    V,
    W,
)
from simulator.kernels.rigid_body import (
    raw_commands,
    rk4_step,
    thrust_cap_n,
    update_thrust,
)
from simulator.kernels.rng import normal

_PI = math.pi
_TWO_PI = 2.0 * math.pi


@kernel
def settle_on_ground(x: F64, ground_z_ned_m: float) -> None:
    """Put the vehicle of state row ``x`` (13,) at rest on the ground, level."""
    x[PZ] = ground_z_ned_m
    x[PHI] = 0.0
    x[THETA] = 0.0
    x[U] = 0.0
    x[V] = 0.0
    x[W] = 0.0
    x[P] = 0.0
    x[Q] = 0.0
    x[R] = 0.0


@kernel
def step_swarm(
    n_steps: int,
    dt_s: float,
    prm: F64,
    state: F64,
    cmd: F64,
    air_ned_mps: F64,
    battery_v: F64,
    on_ground: B8,
    noise_std: float,
    streams: U64,
    work: F64,
    scratch: F64,
    specific_force_body_mps2: F64,
) -> None:
    """Advance all vehicles by ``n_steps`` steps of ``dt_s`` seconds, in place.

    prm: packed PelicanParams. state: (N, 13). cmd: (N, 4) clamped SI inputs.
    air_ned_mps: (N, 3) air velocity per vehicle, held over the call.
    battery_v: (N,) battery voltage feeding the thrust cap.
    on_ground: (N,) resting-on-ground flags, updated.
    noise_std: per-step std of the process noise (0 switches it off).
    streams: (N,) uint64 random streams, one per vehicle, advanced.
    work: (6, 12) scratch for RK4 (stages, temporary, mean derivative).
    scratch: (12,) scratch for the raw commands (3) and the noise (6).
    specific_force_body_mps2: (N, 3) written with the last step's accelerometer
        truth ``(u', v', w') - g_b``.
    """
    n = state.shape[0]
    raw = scratch[0:3]
    noise = scratch[3:9]
    mean_derivative = work[5]
    weight_n = prm[P_MASS] * prm[P_G]
    g = prm[P_G]
    for _ in range(n_steps):
        for i in range(n):
            x = state[i]
            cap = thrust_cap_n(battery_v[i], prm)
            x[F] = update_thrust(x[F], cmd[i, CMD_THROTTLE], cap, prm, dt_s)
            if on_ground[i]:
                if x[F] > weight_n:
                    on_ground[i] = False
                else:
                    settle_on_ground(x, 0.0)
                    specific_force_body_mps2[i, 0] = 0.0
                    specific_force_body_mps2[i, 1] = 0.0
                    specific_force_body_mps2[i, 2] = -g
                    continue
            if noise_std > 0.0:
                for j in range(6):
                    noise[j] = noise_std * normal(streams, i)
            else:
                for j in range(6):
                    noise[j] = 0.0
            raw_commands(
                cmd[i, CMD_PITCH], cmd[i, CMD_ROLL], cmd[i, CMD_YAW_RATE], prm, raw
            )
            rk4_step(
                x, x[F], raw, air_ned_mps[i], noise, prm, dt_s, work, mean_derivative
            )
            # Accelerometer truth (spec): (u', v', w') - g_b, g_b = D (0, 0, g).
            sphi = math.sin(x[PHI])
            cphi = math.cos(x[PHI])
            sth = math.sin(x[THETA])
            cth = math.cos(x[THETA])
            specific_force_body_mps2[i, 0] = mean_derivative[U] + g * sth
            specific_force_body_mps2[i, 1] = mean_derivative[V] - g * sphi * cth
            specific_force_body_mps2[i, 2] = mean_derivative[W] - g * cphi * cth
            if x[PSI] >= _PI or x[PSI] < -_PI:
                x[PSI] = (x[PSI] + _PI) % _TWO_PI - _PI
            if x[PZ] > 0.0:
                settle_on_ground(x, 0.0)
                on_ground[i] = True
