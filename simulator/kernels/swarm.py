"""The swarm step: every vehicle, every internal step, in one compiled loop.

Order of one step of vehicle ``i`` (``dt_s`` each):

1. battery thrust cap (zero once depleted or crashed), thrust update (slew limit or
   relaxation), charge drawn for the new thrust;
2. on the ground: stay put, level and still, unless ``F_next`` exceeds the weight;
3. air velocity: external (set by the caller) plus the MIL-F-8785C mean wind at the
   vehicle's height plus its turbulence, advanced one step;
4. process noise drawn from the vehicle's stream, held over the step;
5. one RK4 step of the 12 other states with ``F_next`` held;
6. ground contact (a landing faster than the limit is a crash), box obstacles;
7. sensors and estimator.

After all vehicles have moved, every pair closer than the collision distance
crashes. A crashed vehicle has its motors off: it falls and stops on the ground.
Steps run outside and vehicles inside, so the pairs are checked at one instant.
"""

from __future__ import annotations

import math

from simulator.kernels.battery import battery_step
from simulator.kernels.jit import B8, F64, I64, U64, kernel
from simulator.kernels.layout import (
    B_V,
    C_AIRSPEED_OFFSET,
    C_ATT_DECIM,
    C_BARO_DECIM,
    C_BAT_ON,
    C_COLL_DIST,
    C_COLL_ON,
    C_GPS_DECIM,
    C_SENS_ON,
    C_TOUCHDOWN_MAX_SPEED,
    C_TURB_MAX_H_FT,
    C_TURB_MIN_H_FT,
    C_TURB_ON,
    C_VEH_RADIUS,
    C_W20,
    C_WIND_COS,
    C_WIND_ON,
    C_WIND_SIN,
    C_Z0_FT,
    CMD_PITCH,
    CMD_ROLL,
    CMD_THROTTLE,
    CMD_YAW_RATE,
    KIND_BATTERY_DEPLETED,
    KIND_CRASH_GROUND,
    KIND_CRASH_OBSTACLE,
    KIND_CRASH_VEHICLE,
    P_G,
    P_MASS,
    P_VB_MAX,
    PHI,
    PSI,
    PX,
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
from simulator.kernels.sensors import common_mode_step, sensors_step
from simulator.kernels.wind import shear_speed_mps, turbulence_step
from simulator.kernels.world import (
    box_hit,
    distance_sq,
    record_event,
    sort_by_north,
    speed_of,
)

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
def air_velocity(
    air: F64,
    x: F64,
    gust: F64,
    air_external: F64,
    cfg: F64,
    dt_s: float,
    streams: U64,
    spares: F64,
    i: int,
    work: F64,
) -> None:
    """Air velocity of vehicle ``i`` for this step, NED, written into ``air`` (3,).

    Advances the vehicle's gust (3,) by one step when turbulence is on.
    """
    for j in range(3):
        air[j] = air_external[j]
    if cfg[C_WIND_ON] <= 0.0:
        return
    height_m = -x[PZ]
    c = cfg[C_WIND_COS]
    s = cfg[C_WIND_SIN]
    mean = shear_speed_mps(height_m, cfg[C_W20], cfg[C_Z0_FT])
    air[0] += mean * c
    air[1] += mean * s
    if cfg[C_TURB_ON] > 0.0:
        turbulence_step(
            gust,
            height_m,
            cfg[C_AIRSPEED_OFFSET] + speed_of(x),
            dt_s,
            cfg[C_W20],
            cfg[C_TURB_MIN_H_FT],
            cfg[C_TURB_MAX_H_FT],
            streams,
            spares,
            i,
            work,
        )
        # Wind frame (along, across to the right, down) to NED.
        air[0] += gust[0] * c - gust[1] * s
        air[1] += gust[0] * s + gust[1] * c
        air[2] += gust[2]


@kernel
def step_swarm(
    n_steps: int,
    step0: int,
    dt_s: float,
    prm: F64,
    cfg: F64,
    state: F64,
    cmd: F64,
    air_external_ned: F64,
    air_ned: F64,
    gust: F64,
    bat: F64,
    sens: F64,
    gps_common_ned: F64,
    on_ground: B8,
    crashed: B8,
    depleted: B8,
    boxes: F64,
    noise_std: float,
    streams: U64,
    spares: F64,
    work: F64,
    scratch: F64,
    specific_force: F64,
    ev_int: I64,
    ev_float: F64,
    ev_count: I64,
    order: I64,
) -> None:
    """Advance all vehicles by ``n_steps`` steps of ``dt_s`` seconds, in place.

    step0: steps taken before this call (sensor schedules and event times).
    prm: packed PelicanParams. cfg: packed SimConfig (``layout.C_*``).
    state: (N, 13). cmd: (N, 4) clamped SI inputs.
    air_external_ned: (N, 3) air velocity set by the caller [m/s], held.
    air_ned: (N, 3) written with the total air velocity of the last step [m/s].
    gust: (N, 3) turbulence state. bat: (N, 3) battery. sens: (N, SENS_SIZE).
    gps_common_ned: (3,) GPS error shared by all receivers.
    on_ground, crashed, depleted: (N,) flags, updated.
    boxes: (B, 6) NED obstacle boxes. noise_std: per-step process noise std.
    streams: (N + 1,) uint64 random streams: one per vehicle, then the world's;
        spares: (N + 1,) their cached normal draws (see ``rng.normal``).
    work: (6, 12) and scratch: (16,) scratch.
    specific_force: (N, 3) written with each vehicle's true accelerometer reading.
    ev_int, ev_float, ev_count: event buffers (see ``world.record_event``).
    order: (N,) vehicle indices sorted by north, kept between calls (collisions).
    """
    n = state.shape[0]
    raw = scratch[0:3]
    noise = scratch[3:9]
    wind_work = scratch[9:15]
    mean_derivative = work[5]
    weight_n = prm[P_MASS] * prm[P_G]
    g = prm[P_G]
    sensors_on = cfg[C_SENS_ON] > 0.0
    battery_on = cfg[C_BAT_ON] > 0.0
    collisions_on = cfg[C_COLL_ON] > 0.0
    att_decim = max(int(cfg[C_ATT_DECIM]), 1)
    baro_decim = max(int(cfg[C_BARO_DECIM]), 1)
    gps_decim = max(int(cfg[C_GPS_DECIM]), 1)
    collision_distance = cfg[C_COLL_DIST]
    collision_d2 = collision_distance * collision_distance
    radius = cfg[C_VEH_RADIUS]
    max_touchdown = cfg[C_TOUCHDOWN_MAX_SPEED]
    for s in range(n_steps):
        k = step0 + s + 1
        t_s = k * dt_s
        att_tick = k % att_decim == 0
        baro_tick = k % baro_decim == 0
        gps_tick = k % gps_decim == 0
        if sensors_on and gps_tick:
            common_mode_step(gps_common_ned, cfg, streams, spares, n)
        for i in range(n):
            x = state[i]
            if crashed[i] or depleted[i]:
                cap = 0.0
            elif battery_on:
                cap = thrust_cap_n(bat[i, B_V], prm)
            else:
                cap = thrust_cap_n(prm[P_VB_MAX], prm)
            x[F] = update_thrust(x[F], cmd[i, CMD_THROTTLE], cap, prm, dt_s)
            if battery_on and battery_step(bat[i], x[F], cfg, dt_s):
                depleted[i] = True
                record_event(
                    ev_int,
                    ev_float,
                    ev_count,
                    KIND_BATTERY_DEPLETED,
                    i,
                    -1,
                    t_s,
                    x,
                    0.0,
                )
            resting = False
            if on_ground[i]:
                if x[F] > weight_n and not crashed[i]:
                    on_ground[i] = False
                else:
                    resting = True
            if resting:
                settle_on_ground(x, 0.0)
                specific_force[i, 0] = 0.0
                specific_force[i, 1] = 0.0
                specific_force[i, 2] = -g
                for j in range(3):
                    air_ned[i, j] = 0.0
            else:
                air_velocity(
                    air_ned[i],
                    x,
                    gust[i],
                    air_external_ned[i],
                    cfg,
                    dt_s,
                    streams,
                    spares,
                    i,
                    wind_work,
                )
                if noise_std > 0.0:
                    for j in range(6):
                        noise[j] = noise_std * normal(streams, spares, i)
                else:
                    for j in range(6):
                        noise[j] = 0.0
                if crashed[i]:
                    raw_commands(0.0, 0.0, 0.0, prm, raw)
                else:
                    raw_commands(
                        cmd[i, CMD_PITCH],
                        cmd[i, CMD_ROLL],
                        cmd[i, CMD_YAW_RATE],
                        prm,
                        raw,
                    )
                rk4_step(
                    x, x[F], raw, air_ned[i], noise, prm, dt_s, work, mean_derivative
                )
                # Accelerometer truth (spec): (u', v', w') - g_b, g_b = D (0, 0, g).
                sphi = math.sin(x[PHI])
                cphi = math.cos(x[PHI])
                sth = math.sin(x[THETA])
                cth = math.cos(x[THETA])
                specific_force[i, 0] = mean_derivative[U] + g * sth
                specific_force[i, 1] = mean_derivative[V] - g * sphi * cth
                specific_force[i, 2] = mean_derivative[W] - g * cphi * cth
                if x[PSI] >= _PI or x[PSI] < -_PI:
                    x[PSI] = (x[PSI] + _PI) % _TWO_PI - _PI
                if x[PZ] > 0.0:
                    speed = speed_of(x)
                    if collisions_on and not crashed[i] and speed > max_touchdown:
                        crashed[i] = True
                        x[PZ] = 0.0
                        record_event(
                            ev_int,
                            ev_float,
                            ev_count,
                            KIND_CRASH_GROUND,
                            i,
                            -1,
                            t_s,
                            x,
                            speed,
                        )
                    settle_on_ground(x, 0.0)
                    on_ground[i] = True
                elif collisions_on and not crashed[i] and boxes.shape[0] > 0:
                    b = box_hit(x, boxes, radius)
                    if b >= 0:
                        crashed[i] = True
                        record_event(
                            ev_int,
                            ev_float,
                            ev_count,
                            KIND_CRASH_OBSTACLE,
                            i,
                            b,
                            t_s,
                            x,
                            speed_of(x),
                        )
            if sensors_on:
                sensors_step(
                    sens[i],
                    x,
                    specific_force[i],
                    gps_common_ned,
                    cfg,
                    g,
                    dt_s,
                    t_s,
                    att_tick,
                    baro_tick,
                    gps_tick,
                    streams,
                    spares,
                    i,
                )
        if collisions_on:
            # Sweep and prune along north: only pairs closer than the collision
            # distance in north can collide, and the sorted order finds them.
            sort_by_north(order, state)
            for a in range(n):
                i = order[a]
                for b in range(a + 1, n):
                    j = order[b]
                    if state[j, PX] - state[i, PX] >= collision_distance:
                        break
                    if crashed[i] and crashed[j]:
                        continue
                    if on_ground[i] and on_ground[j]:
                        continue
                    if distance_sq(state, i, j) >= collision_d2:
                        continue
                    for v, other in ((i, j), (j, i)):
                        if not crashed[v]:
                            crashed[v] = True
                            record_event(
                                ev_int,
                                ev_float,
                                ev_count,
                                KIND_CRASH_VEHICLE,
                                v,
                                other,
                                t_s,
                                state[v],
                                speed_of(state[v]),
                            )
