"""Formation transit: slots, its kernel cost, and the closed loop on point masses."""

import dataclasses

import numpy as np
import pytest

from groundstation.benchmarks.point_mass import fly_point_masses
from groundstation.planner import costs, kernels
from groundstation.planner.costs import FormationTransitParams
from groundstation.scenarios import get_scenario
from groundstation.scenarios.formation import (
    FormationParams,
    assign_slots,
    heading_axes,
    slot_offsets_m,
)

SC = get_scenario("formation")


def test_the_kernel_constant_agrees() -> None:
    assert costs.COST_FORMATION == kernels.COST_FORMATION


def test_heading_is_compass_clockwise_from_north() -> None:
    forward, right = heading_axes(90.0)
    np.testing.assert_allclose(forward, [1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(right, [0.0, -1.0], atol=1e-12)
    forward, right = heading_axes(0.0)
    np.testing.assert_allclose(forward, [0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(right, [1.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("formation", ["line", "wedge"])
def test_slots_are_centred_and_spaced(formation: str) -> None:
    params = FormationParams(formation=formation, spacing_m=4.0, heading_deg=30.0)
    slots = slot_offsets_m(params, 6)
    np.testing.assert_allclose(slots.mean(axis=0), 0.0, atol=1e-12)
    gaps = np.hypot(*(slots[:, None] - slots[None]).transpose(2, 0, 1))
    assert np.min(gaps + 1e9 * np.eye(6)) == pytest.approx(4.0)
    _, right = heading_axes(30.0)
    assert np.all(np.diff(slots @ right) > 0.0)  # sorted by lateral coordinate


def test_line_abreast_lies_across_the_heading() -> None:
    params = FormationParams(formation="line", spacing_m=3.0, heading_deg=90.0)
    slots = slot_offsets_m(params, 3)
    np.testing.assert_allclose(slots, [[0.0, 3.0], [0.0, 0.0], [0.0, -3.0]], atol=1e-12)


def test_slots_are_assigned_without_crossing() -> None:
    params = FormationParams(formation="line", heading_deg=90.0)  # lateral: south
    p = np.array([[0.0, -5.0], [3.0, 5.0], [-2.0, 0.5]])
    slots = assign_slots(params, p)
    # the northernmost vehicle takes the northernmost slot, and so on
    assert slots[1, 1] > slots[2, 1] > slots[0, 1]
    # side by side (same lateral coordinate): the one ahead takes the apex
    wedge = FormationParams(formation="wedge", heading_deg=90.0)
    ring = SC.layout_m(6)
    cost = SC.cost(wedge, 6, ring)
    apex = int(np.argmax(np.array(cost.slot_offsets_m)[:, 0]))
    assert apex == 0  # the vehicle on the east axis, ahead of the one on the west
    np.testing.assert_allclose(
        np.array(SC.cost(wedge, 6).slot_offsets_m), np.array(cost.slot_offsets_m)
    )


def test_the_block_cost_matches_its_formula() -> None:
    rng = np.random.default_rng(3)
    m = 4
    p = rng.normal(0.0, 5.0, (m, 2))
    v = rng.normal(0.0, 2.0, (m, 2))
    slots = tuple(tuple(s) for s in rng.normal(0.0, 3.0, (m, 2)))
    cost = FormationTransitParams(goal_m=(10.0, -4.0), slot_offsets_m=slots)
    s = np.array(slots)
    g = np.array(cost.goal_m)
    d2 = np.sum((p - g - s) ** 2, axis=1) + cost.goal_soft_m**2
    goal = cost.goal_weight * (np.sqrt(d2) - cost.goal_soft_m)
    form = cost.formation_weight * np.sum((p - p.mean(axis=0) - s) ** 2, axis=1)
    speed = np.exp(np.hypot(*v.T) - cost.vmax_mps)
    i, j = np.triu_indices(m, 1)
    pair = cost.c_hit / np.hypot(*(p[i] - p[j]).T)
    expected = float(np.sum(goal + form + speed) + np.sum(pair))
    kind, packed = cost.pack()
    lanes = kernels.LANES
    pairs = np.zeros((m * (m - 1) // 2, 2), dtype=np.int64)
    kernels.all_pairs(m, pairs)
    got = kernels.state_cost32(
        kind,
        packed,
        p,
        v,
        np.zeros(kernels.WORLD_ROWS),
        pairs,
        np.zeros((4, m, lanes), np.float32),
        np.zeros((kernels.WORLD_ROWS, lanes), np.float32),
        np.zeros((m, lanes), np.float32),
    )
    assert got == pytest.approx(expected, rel=1e-5)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("formation", ["line", "wedge"])
def test_six_vehicles_fly_from_the_ring_to_the_goal_in_formation(
    formation: str, seed: int
) -> None:
    """On every seed, at either vector width (``make test`` runs it at both): the
    planner's noise streams differ between widths, and an outcome must not hang on
    one stream."""
    params = SC.parse_parameters({"formation": formation}, 6)
    start = SC.layout_m(6)
    cost = SC.cost(params, 6, start)
    config = SC.planner_config(seed)
    run = fly_point_masses(config, cost, start, 25.0, seed=1000 + seed)
    got = SC.metrics(params, [f"v{i}" for i in range(6)], run.positions_m)
    assert got["centroid_distance_to_goal_m"] < 2.0, got
    assert got["formation_rms_error_m"] < 1.0, got
    assert got["min_separation_m"] > 2.0, got


def test_swarm_mode_flies_the_formation_too() -> None:
    params = SC.default_params(6)
    start = SC.layout_m(6)
    cfg = dataclasses.replace(SC.planner_config(0), mode="swarm", num_samples=2000)
    run = fly_point_masses(cfg, SC.cost(params, 6, start), start, 3.0, seed=1000)
    assert np.isfinite(run.positions_m).all()
    assert run.positions_m[-1].mean(axis=0)[0] > 1.0  # under way east
