"""Numba kernels of the path-integral planner: array functions only, no state, no I/O.

With ``kernels_math.py`` (noise, float32 math) and ``kernels_cost.py`` (scenario
costs) these are the only modules of ``groundstation`` that import numba. Each is a
deterministic function of its array and scalar inputs and of a seed; the
orchestration (buffers, configuration, warm start) lives in ``mppi.py``.

Dimension legend (short names are allowed inside kernels only):

    K  samples (sampled noise sequences)        T  horizon steps of dt seconds
    M  vehicles                                 D  = 2 control dims (east, north)
    C  chunks: the K samples are cut into C fixed, contiguous chunks; a chunk is the
       unit of parallel work, so results do not depend on the number of threads.

Model (the paper's Eq. 3, discretised with semi-implicit Euler, per vehicle):

    v_{s+1} = v_s + u_s dt + dxi_s,    dxi_s ~ N(0, sigma_u^2 dt I)
    p_{s+1} = p_s + v_{s+1} dt

Path cost of sample k under the importance control u (DESIGN section 5):

    S_k = sum_s [ r(x_{s+1}) dt + 1/2 u_s' R u_s dt + gamma u_s' R dxi_{k,s} ],
    R = lambda / sigma_u^2 I

The state cost is evaluated at x_1 .. x_T: r(x_0) is the same for every sample and does
not change the weights. The weighted noise sum_k w_k dxi_k is accumulated on the fly,
chunk by chunk, with a running minimum cost (a streaming log-sum-exp), so the noise is
never stored for all samples: the working set of a chunk is T x M x D numbers.

Noise comes from a counter-based generator: sample k, step t, vehicle m hashes
counter(k, t, m) under a key derived from (seed, tick), turned into two Gaussians by
Box-Muller, one per control dim (kernels_math.gaussian_pair32). The same seed and
tick give the same numbers whatever the number of threads.

Threading: see ``groundstation.planner`` (OMP_WAIT_POLICY=PASSIVE by default).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from groundstation.planner.kernels_cost import (
    COST_CAT_MOUSE as COST_CAT_MOUSE,
)
from groundstation.planner.kernels_cost import (
    COST_DRUNKEN as COST_DRUNKEN,
)
from groundstation.planner.kernels_cost import (
    COST_HOLDING as COST_HOLDING,
)
from groundstation.planner.kernels_cost import (
    COST_QUADRATIC as COST_QUADRATIC,
)
from groundstation.planner.kernels_cost import (
    KILLED,
    block_advance_world,
    block_state_cost,
)
from groundstation.planner.kernels_cost import (
    WORLD_ROWS as WORLD_ROWS,
)
from groundstation.planner.kernels_cost import (
    state_cost as state_cost,
)
from groundstation.planner.kernels_cost import (
    state_cost32 as state_cost32,
)
from groundstation.planner.kernels_math import (
    LANES as LANES,
)
from groundstation.planner.kernels_math import (
    exp32,
    gaussian_pair32,
    key_words,
)
from groundstation.planner.kernels_math import (
    gaussian_array as gaussian_array,
)
from groundstation.planner.kernels_math import (
    hash32 as hash32,
)
from groundstation.planner.kernels_math import (
    math32_array as math32_array,
)
from groundstation.planner.kernels_math import (
    splitmix64 as splitmix64,
)


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def _start_block(
    p0: np.ndarray,
    v0: np.ndarray,
    world0: np.ndarray,
    st: np.ndarray,
    world: np.ndarray,
    lane: np.ndarray,
) -> None:
    """Every lane of the block starts at (p0, v0, world0); cost accumulators zeroed."""
    for m in range(p0.shape[0]):
        for ln in range(LANES):
            st[0, m, ln] = p0[m, 0]
            st[1, m, ln] = p0[m, 1]
            st[2, m, ln] = v0[m, 0]
            st[3, m, ln] = v0[m, 1]
            lane[0, m, ln] = 0.0
            lane[1, m, ln] = 0.0
    for w in range(world0.shape[0]):
        for ln in range(LANES):
            world[w, ln] = world0[w]


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def _step_block(
    b0: int,
    t: int,
    u: np.ndarray,
    sig: np.float32,
    dt32: np.float32,
    stride: np.uint32,
    k0: np.uint32,
    k1: np.uint32,
    k2: np.uint32,
    k3: np.uint32,
    st: np.ndarray,
    xi: np.ndarray,
    lane: np.ndarray,
) -> None:
    """Draw step t's noise of samples b0 .. b0 + LANES - 1 and integrate the model.

    Writes xi[t] (M, 2, LANES); adds u_t' dxi (without R) to lane[1] per vehicle.
    Two lane loops per vehicle (noise, then dynamics) keep LLVM's alias checks few
    enough that both vectorise.
    """
    n_veh = u.shape[1]
    for m in range(n_veh):
        ux = np.float32(u[t, m, 0])
        uy = np.float32(u[t, m, 1])
        dvx = ux * dt32
        dvy = uy * dt32
        off = np.uint32(t * n_veh + m)
        xtm = xi[t, m]
        for ln in range(LANES):
            ctr = np.uint32(np.uint32(b0 + ln) * stride + off)
            g0, g1 = gaussian_pair32(ctr, k0, k1, k2, k3)
            xtm[0, ln] = sig * g0
            xtm[1, ln] = sig * g1
        for ln in range(LANES):
            e0 = xtm[0, ln]
            e1 = xtm[1, ln]
            lane[1, m, ln] += ux * e0 + uy * e1
            st[2, m, ln] += dvx + e0
            st[3, m, ln] += dvy + e1
            st[0, m, ln] += st[2, m, ln] * dt32
            st[1, m, ln] += st[3, m, ln] * dt32


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def _weigh_lanes(
    s_row: np.ndarray,
    w_row: np.ndarray,
    m_lo: int,
    m_hi: int,
    xi: np.ndarray,
    lam: float,
    stats: np.ndarray,
    acc: np.ndarray,
) -> None:
    """Fold one block's path costs s_row (LANES,) into a streaming weighted sum.

    stats: (3,) running (c, sum w, sum w^2) with w = exp(-(S - c)/lam), c the running
    minimum; acc: (T, M, 2) running sum of w dxi over vehicles m_lo .. m_hi - 1;
    w_row: (LANES,) f32 scratch. Killed lanes (S = inf) get weight 0.
    """
    bmin = np.inf
    for ln in range(LANES):
        bmin = min(bmin, s_row[ln])
    if not bmin < np.inf:
        return
    c = stats[0]
    if bmin < c:
        scale = math.exp(-(c - bmin) / lam)
        c = bmin
        stats[0] = c
        stats[1] *= scale
        stats[2] *= scale * scale
        for t in range(acc.shape[0]):
            for m in range(m_lo, m_hi):
                acc[t, m, 0] *= scale
                acc[t, m, 1] *= scale
    z0 = 0.0
    z2 = 0.0
    inv = 1.0 / lam
    for ln in range(LANES):
        w = exp32(np.float32(max(-(s_row[ln] - c) * inv, -100.0)))
        w = w if s_row[ln] < np.inf else np.float32(0.0)
        w_row[ln] = w
        z0 += float(w)
        z2 += float(w * w)
    stats[1] += z0
    stats[2] += z2
    for t in range(acc.shape[0]):
        for m in range(m_lo, m_hi):
            a0 = np.float32(0.0)
            a1 = np.float32(0.0)
            for ln in range(LANES):
                a0 += w_row[ln] * xi[t, m, 0, ln]
                a1 += w_row[ln] * xi[t, m, 1, ln]
            acc[t, m, 0] += a0
            acc[t, m, 1] += a1


@njit(cache=True, nogil=True, parallel=True, fastmath=True, error_model="numpy")
def sample_and_weigh(
    p0: np.ndarray,
    v0: np.ndarray,
    world0: np.ndarray,
    u: np.ndarray,
    kind: int,
    params: np.ndarray,
    pairs: np.ndarray,
    n_pairs: int,
    per_vehicle: bool,
    dt: float,
    noise_variance: float,
    lam: float,
    gamma: float,
    seed: int,
    tick: int,
    scratch_state: np.ndarray,
    scratch_world: np.ndarray,
    scratch_xi: np.ndarray,
    scratch_lane: np.ndarray,
    scratch_cost: np.ndarray,
    out_cost: np.ndarray,
    out_acc: np.ndarray,
    out_stats: np.ndarray,
) -> None:
    """Roll out K noisy control sequences, cost them, accumulate weighted noise.

    Samples run LANES at a time in lock-step (float32, so the loops over lanes are
    SIMD); chunk j holds samples [j * chunk, (j + 1) * chunk), chunk a multiple of
    LANES; lanes past K get an infinite cost and no weight.

    Exact mode (per_vehicle False): one path cost S_k per joint sample, the pair terms
    counted once, one set of weights for every vehicle. Swarm mode (per_vehicle True):
    each vehicle i gets its own local path cost S_k^i (its own terms and all its pair
    terms from the pair list) and its own weights, which it uses for its own controls.

    p0, v0: (M, 2) start state (f64); world0: (W,) scenario world state (f64);
    u: (T, M, 2) importance control [m/s^2]; kind, params: state cost;
    pairs: (P, 2) int64 pair list, the first n_pairs used;
    dt: step [s]; noise_variance: sigma_u^2 [m^2/s^3]; lam: temperature lambda;
    gamma: weight of the importance-sampling term; seed, tick: select the noise.
    scratch_state: (C, 4, M, LANES) f32; scratch_world: (C, W, LANES) f32;
    scratch_xi: (C, T, M, 2, LANES) f32; scratch_lane: (C, 2, M, LANES) f32;
    scratch_cost: (C, M + 1, LANES) f64 (all overwritten).
    out_cost: (K,) S_k (exact) or sum_i S_k^i (swarm); out_acc: (C, T, M, 2) the
    chunks' sums of w dxi; out_stats: (C, G, 3) per chunk and weight group
    (G = 1 exact, M swarm): (minimum S, sum of w, sum of w^2), w = exp(-(S - min)/lam).
    """
    n_samples = out_cost.shape[0]
    n_chunks = out_acc.shape[0]
    n_steps = u.shape[0]
    n_veh = u.shape[1]
    per_chunk = (n_samples + n_chunks - 1) // n_chunks
    chunk = ((per_chunk + LANES - 1) // LANES) * LANES
    sig = np.float32(math.sqrt(noise_variance * dt))
    dt32 = np.float32(dt)
    r_gain = lam / noise_variance
    cross = gamma * r_gain
    both = np.float32(1.0) if per_vehicle else np.float32(0.0)
    k0, k1, k2, k3 = key_words(seed, tick)
    stride = np.uint32(n_steps * n_veh)
    for j in prange(n_chunks):
        st = scratch_state[j]
        world = scratch_world[j]
        xi = scratch_xi[j]
        lane = scratch_lane[j]
        cost = scratch_cost[j]
        acc = out_acc[j]
        stats = out_stats[j]
        acc[:] = 0.0
        for g in range(stats.shape[0]):
            stats[g, 0] = np.inf
            stats[g, 1] = 0.0
            stats[g, 2] = 0.0
        lo = j * chunk
        hi = min(n_samples, lo + chunk)
        for b0 in range(lo, hi, LANES):
            _start_block(p0, v0, world0, st, world, lane)
            for m in range(n_veh + 1):
                for ln in range(LANES):
                    cost[m, ln] = 0.0
            for t in range(n_steps):
                _step_block(b0, t, u, sig, dt32, stride, k0, k1, k2, k3, st, xi, lane)
                block_advance_world(kind, params, st[0], st[1], world, dt)
                block_state_cost(
                    kind,
                    params,
                    st[0],
                    st[1],
                    st[2],
                    st[3],
                    world,
                    pairs,
                    n_pairs,
                    both,
                    lane[0],
                )
                if per_vehicle:
                    for m in range(n_veh):
                        for ln in range(LANES):
                            cost[m, ln] += dt * lane[0, m, ln] + cross * lane[1, m, ln]
                            lane[0, m, ln] = 0.0
                            lane[1, m, ln] = 0.0
                else:
                    for m in range(n_veh):
                        for ln in range(LANES):
                            cost[0, ln] += dt * lane[0, m, ln] + cross * lane[1, m, ln]
                            lane[0, m, ln] = 0.0
                            lane[1, m, ln] = 0.0
            rows = n_veh if per_vehicle else 1
            for g in range(rows):
                ctrl = 0.0
                for t in range(n_steps):
                    for m in range(n_veh):
                        if per_vehicle and m != g:
                            continue
                        ctrl += u[t, m, 0] * u[t, m, 0] + u[t, m, 1] * u[t, m, 1]
                ctrl *= 0.5 * r_gain * dt
                for ln in range(LANES):
                    s = cost[g, ln] + ctrl
                    cost[g, ln] = s if s < KILLED and b0 + ln < hi else np.inf
            for ln in range(LANES):
                if b0 + ln < hi:
                    total = 0.0
                    for g in range(rows):
                        total += cost[g, ln]
                    out_cost[b0 + ln] = total
            w_row = cost[n_veh]
            if per_vehicle:
                for m in range(n_veh):
                    _weigh_lanes(cost[m], w_row, m, m + 1, xi, lam, stats[m], acc)
            else:
                _weigh_lanes(cost[0], w_row, 0, n_veh, xi, lam, stats[0], acc)


@njit(cache=True, nogil=True)
def combine_chunks(
    stats: np.ndarray,
    acc: np.ndarray,
    lam: float,
    dt: float,
    u: np.ndarray,
    out_ustar: np.ndarray,
) -> tuple[float, float]:
    """Merge the chunks into u* = u + (1/dt) sum_k w_k dxi_k; return (ESS, min S).

    stats: (C, G, 3) and acc: (C, T, M, 2) from sample_and_weigh; u: (T, M, 2);
    out_ustar: (T, M, 2) written. G = 1: one set of weights for all vehicles; G = M:
    group g is vehicle g, and the ESS returned is the mean over vehicles, min S the
    sum of the vehicles' minima. A group whose samples were all killed keeps u
    (u* = u) and counts ESS 0.
    """
    n_chunks = stats.shape[0]
    n_groups = stats.shape[1]
    n_steps = u.shape[0]
    n_veh = u.shape[1]
    out_ustar[:] = u
    ess_sum = 0.0
    cmin_sum = 0.0
    for g in range(n_groups):
        m_lo = 0 if n_groups == 1 else g
        m_hi = n_veh if n_groups == 1 else g + 1
        c = np.inf
        for j in range(n_chunks):
            c = min(c, stats[j, g, 0])
        cmin_sum += c
        if not c < np.inf:
            continue
        z0 = 0.0
        z2 = 0.0
        for j in range(n_chunks):
            if not stats[j, g, 0] < np.inf:
                continue
            z0 += math.exp(-(stats[j, g, 0] - c) / lam) * stats[j, g, 1]
        inv = 1.0 / (z0 * dt)
        for j in range(n_chunks):
            if not stats[j, g, 0] < np.inf:
                continue
            f = math.exp(-(stats[j, g, 0] - c) / lam)
            z2 += f * f * stats[j, g, 2]
            for t in range(n_steps):
                for m in range(m_lo, m_hi):
                    out_ustar[t, m, 0] += f * acc[j, t, m, 0] * inv
                    out_ustar[t, m, 1] += f * acc[j, t, m, 1] * inv
        ess_sum += z0 * z0 / z2
    return ess_sum / n_groups, cmin_sum


@njit(cache=True, nogil=True)
def all_pairs(num_vehicles: int, out_pairs: np.ndarray) -> int:
    """Write every pair (i, j), i < j, into out_pairs (>= M(M-1)/2, 2); return count."""
    q = 0
    for i in range(num_vehicles):
        for j in range(i + 1, num_vehicles):
            out_pairs[q, 0] = i
            out_pairs[q, 1] = j
            q += 1
    return q


@njit(cache=True, nogil=True)
def neighbour_pairs(p: np.ndarray, radius: float, out_pairs: np.ndarray) -> int:
    """Pairs (i < j) closer than radius now [m]; return their count.

    p: (M, 2) positions; out_pairs: (M(M-1)/2, 2) int64, the first count rows written.
    """
    q = 0
    r2 = radius * radius
    for i in range(p.shape[0]):
        for j in range(i + 1, p.shape[0]):
            dx = p[i, 0] - p[j, 0]
            dy = p[i, 1] - p[j, 1]
            if dx * dx + dy * dy < r2:
                out_pairs[q, 0] = i
                out_pairs[q, 1] = j
                q += 1
    return q


@njit(cache=True, nogil=True)
def rollout_mean(
    p0: np.ndarray, v0: np.ndarray, u: np.ndarray, dt: float, out_path: np.ndarray
) -> None:
    """Noise-free rollout of u from (p0, v0).

    p0, v0: (M, 2); u: (T, M, 2); out_path: (M, T + 1, 2) positions, out_path[:, 0] = p0
    """
    n_steps = u.shape[0]
    for m in range(p0.shape[0]):
        px = p0[m, 0]
        py = p0[m, 1]
        vx = v0[m, 0]
        vy = v0[m, 1]
        out_path[m, 0, 0] = px
        out_path[m, 0, 1] = py
        for t in range(n_steps):
            vx += u[t, m, 0] * dt
            vy += u[t, m, 1] * dt
            px += vx * dt
            py += vy * dt
            out_path[m, t + 1, 0] = px
            out_path[m, t + 1, 1] = py


@njit(cache=True, nogil=True)
def shift_control(
    ustar: np.ndarray, shift: float, repeat_last: bool, out_u: np.ndarray
) -> None:
    """Next importance control: out_u[s] = ustar at step s + shift, the tail filled.

    ustar, out_u: (T, M, 2) (distinct arrays); shift >= 0 in steps (the replan period
    over dt), fractional shifts interpolate linearly between steps. Past the end of
    ustar the control is ustar[T - 1] if repeat_last, else zero.
    """
    n_steps = ustar.shape[0]
    for t in range(n_steps):
        pos = t + shift
        i0 = math.floor(pos)
        frac = pos - i0
        for m in range(ustar.shape[1]):
            for d in range(2):
                if i0 < n_steps:
                    a = ustar[i0, m, d]
                elif repeat_last:
                    a = ustar[n_steps - 1, m, d]
                else:
                    a = 0.0
                if i0 + 1 < n_steps:
                    b = ustar[i0 + 1, m, d]
                elif repeat_last:
                    b = ustar[n_steps - 1, m, d]
                else:
                    b = 0.0
                out_u[t, m, d] = a + frac * (b - a) if frac > 0.0 else a


@njit(cache=True, nogil=True)
def propagate_state(
    p: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    duration: float,
    out_p: np.ndarray,
    out_v: np.ndarray,
) -> None:
    """Constant-acceleration prediction over `duration` seconds (latency compensation).

    p, v, a: (M, 2); out_p, out_v: (M, 2) written (may alias p and v).
    """
    for m in range(p.shape[0]):
        for d in range(2):
            out_p[m, d] = p[m, d] + v[m, d] * duration + 0.5 * a[m, d] * duration**2
            out_v[m, d] = v[m, d] + a[m, d] * duration


@njit(cache=True, nogil=True)
def velocity_command(
    v_ref: np.ndarray, u0: np.ndarray, lead: float, out_cmd: np.ndarray
) -> None:
    """out_cmd = v_ref + u0 * lead, all (M, 2): the paper's v_t' = v_t + (t'-t) u*_t."""
    for m in range(v_ref.shape[0]):
        out_cmd[m, 0] = v_ref[m, 0] + u0[m, 0] * lead
        out_cmd[m, 1] = v_ref[m, 1] + u0[m, 1] * lead


@njit(cache=True, nogil=True)
def all_finite(a: np.ndarray) -> bool:
    """True if every element of the (M, 2) array is finite."""
    for m in range(a.shape[0]):
        for d in range(a.shape[1]):
            if not math.isfinite(a[m, d]):
                return False
    return True


@njit(cache=True, nogil=True)
def normalized_weights(costs: np.ndarray, lam: float, out_w: np.ndarray) -> float:
    """w_k = exp(-(S_k - min S)/lam) / sum; return ESS = 1 / sum w^2.

    costs: (K,) path costs (inf: killed); out_w: (K,) written. If every cost is
    infinite the weights are zero and the ESS is 0.
    """
    c = np.inf
    for k in range(costs.shape[0]):
        c = min(c, costs[k])
    if not c < np.inf:
        out_w[:] = 0.0
        return 0.0
    z = 0.0
    for k in range(costs.shape[0]):
        w = math.exp(-(costs[k] - c) / lam)
        out_w[k] = w
        z += w
    z2 = 0.0
    for k in range(costs.shape[0]):
        out_w[k] /= z
        z2 += out_w[k] * out_w[k]
    return 1.0 / z2


@njit(cache=True, nogil=True)
def swirl_control(p: np.ndarray, accel: float, out_u: np.ndarray) -> None:
    """Tangential prior control: out_u[t, m] = accel * (counter-clockwise unit tangent).

    p: (M, 2) positions [m]; out_u: (T, M, 2) written [m/s^2]; a vehicle at the
    origin gets zero. accel = 0 leaves out_u unchanged.
    """
    if accel == 0.0:
        return
    for m in range(p.shape[0]):
        r = math.sqrt(p[m, 0] * p[m, 0] + p[m, 1] * p[m, 1])
        tx = -p[m, 1] / r if r > 0.0 else 0.0
        ty = p[m, 0] / r if r > 0.0 else 0.0
        for t in range(out_u.shape[0]):
            out_u[t, m, 0] = accel * tx
            out_u[t, m, 1] = accel * ty
