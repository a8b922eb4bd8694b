"""The planner on every scenario's cost, swarm mode and the NumPy baseline."""

import dataclasses

import numpy as np
import pytest

from groundstation.benchmarks.baseline import NumpyPathIntegral
from groundstation.planner import kernels
from groundstation.planner.costs import (
    CatMouseParams,
    DrunkenQuadrotorParams,
    HoldingPatternParams,
)
from groundstation.planner.mppi import PathIntegralPlanner, PlannerConfig
from groundstation.scenarios import get_scenario, scenario_names
from groundstation.scenarios.cat_mouse import mouse_flee_velocity_mps
from groundstation.scenarios.holding import holding_pattern_config, takeoff_layout_m


@pytest.mark.parametrize("name", scenario_names())
def test_every_scenario_plans_finite_commands(name):
    sc = get_scenario(name)
    m = sc.max_vehicles or 4
    params = sc.default_params(m)
    layout = sc.layout_m(m)
    ids = [f"v{i}" for i in range(m)]
    roles = sc.roles(ids)
    planned = len(roles.planned)
    p = layout[:planned]
    cfg = dataclasses.replace(sc.planner_config(0), num_samples=512)
    planner = PathIntegralPlanner(cfg, planned, sc.cost(params, planned, p))
    world = sc.world_state(params, layout[planned:])
    if world is not None:
        planner.set_world_state(world)
    out = planner.plan(p, np.zeros_like(p))
    assert np.isfinite(out.velocity_command_mps).all()
    assert 1.0 <= out.ess <= cfg.num_samples


def test_switching_scenarios_on_a_running_planner():
    planner = PathIntegralPlanner(PlannerConfig(num_samples=256), 4)
    p = takeoff_layout_m(4)
    first = planner.plan(p, np.zeros_like(p))
    planner.set_cost(CatMouseParams())
    planner.set_world_state([0.0, 10.0])
    second = planner.plan(p, np.zeros_like(p))
    planner.set_cost(HoldingPatternParams())
    third = planner.plan(p, np.zeros_like(p))
    assert second.state_cost > first.state_cost  # the mouse-distance term
    assert third.state_cost == pytest.approx(first.state_cost)


def test_mouse_flees_away_from_the_cats():
    cats = np.array([[-1.0, 0.0], [0.0, -1.0]])
    v = mouse_flee_velocity_mps(cats, [0.0, 0.0], 3.0)
    assert np.hypot(*v) == pytest.approx(3.0)
    np.testing.assert_allclose(v / 3.0, [np.sqrt(0.5), np.sqrt(0.5)])


def test_rollout_mouse_moves_by_the_same_law():
    lanes = kernels.LANES
    cats = np.array([[-1.0, 0.5], [2.0, -1.0], [0.3, 3.0]])
    mouse = np.array([0.2, 0.1])
    px = np.repeat(cats[:, :1], lanes, axis=1).astype(np.float32)
    py = np.repeat(cats[:, 1:], lanes, axis=1).astype(np.float32)
    world = np.zeros((kernels.WORLD_ROWS, lanes), np.float32)
    world[0] = mouse[0]
    world[1] = mouse[1]
    params = CatMouseParams().pack()[1]
    kernels.block_advance_world(kernels.COST_CAT_MOUSE, params, px, py, world, 0.1)
    expected = mouse + 0.1 * mouse_flee_velocity_mps(cats, mouse, 3.0)
    np.testing.assert_allclose(world[:2, 0], expected, rtol=1e-5)


def test_obstacles_kill_samples():
    cfg = PlannerConfig(num_samples=256, initial_swirl_mps2=0.0)
    planner = PathIntegralPlanner(cfg, 1, DrunkenQuadrotorParams())
    inside = planner.plan([[10.0, 0.0]], [[0.0, 0.0]])
    assert inside.state_cost == np.inf
    assert inside.ess == 0.0
    assert np.isinf(planner.sample_costs).all()
    np.testing.assert_array_equal(inside.first_control_mps2, 0.0)
    planner.reset()
    outside = planner.plan([[0.0, 0.0]], [[0.0, 0.0]])
    assert np.isfinite(outside.state_cost)
    assert outside.ess >= 1.0


def test_swarm_mode_uses_local_pairs_and_matches_exact_for_one_vehicle():
    m = 30
    cfg = dataclasses.replace(
        holding_pattern_config(num_samples=1024), mode="swarm", neighbour_radius_m=8.0
    )
    planner = PathIntegralPlanner(cfg, m, HoldingPatternParams(radius_m=30.0))
    p = takeoff_layout_m(m)
    out = planner.plan(p, np.zeros_like(p))
    assert 0 < planner.num_pairs < m * (m - 1) // 2
    assert 1.0 <= out.ess <= cfg.num_samples
    assert np.isfinite(out.velocity_command_mps).all()
    one = [[3.0, 1.0]], [[0.5, 0.0]]
    exact = PathIntegralPlanner(dataclasses.replace(cfg, mode="exact"), 1).plan(*one)
    swarm = PathIntegralPlanner(cfg, 1).plan(*one)
    np.testing.assert_allclose(
        exact.velocity_command_mps, swarm.velocity_command_mps, rtol=1e-6
    )


def test_numpy_baseline_estimates_the_same_control():
    cfg = PlannerConfig(num_samples=20_000, initial_swirl_mps2=0.0, temperature=0.5)
    p = takeoff_layout_m(3)
    v = np.array([[0.5, 0.0], [0.0, -0.5], [0.2, 0.2]])
    numba_u, numpy_u = [], []
    for seed in range(3):
        c = dataclasses.replace(cfg, seed=seed)
        numba_u.append(PathIntegralPlanner(c, 3).plan(p, v).first_control_mps2)
        base = NumpyPathIntegral(c, 3)
        base.plan(p, v)
        numpy_u.append(base.first_control)
    np.testing.assert_allclose(
        np.mean(numba_u, axis=0), np.mean(numpy_u, axis=0), atol=0.08
    )


def _neighbour_spacing_m(p):
    return float(np.linalg.norm(p[1] - p[0]))


def test_takeoff_circle_is_the_ring_beyond_ten_vehicles():
    # up to ten vehicles: 4.5 m apart (ten on the 7.3 m circle the ring settles at)
    ten = takeoff_layout_m(10)
    assert _neighbour_spacing_m(ten) == pytest.approx(4.5)
    np.testing.assert_allclose(np.hypot(*ten.T), 4.5 / (2 * np.sin(np.pi / 10)))
    # beyond ten the ring has d = M metres, and they start on it, evenly
    for m in (11, 30, 100):
        p = takeoff_layout_m(m)
        np.testing.assert_allclose(np.hypot(*p.T), float(m))
        assert _neighbour_spacing_m(p) == pytest.approx(2 * m * np.sin(np.pi / m))
    # an explicit spacing is kept at any size
    assert _neighbour_spacing_m(takeoff_layout_m(100, 4.5)) == pytest.approx(4.5)
    assert takeoff_layout_m(1).tolist() == [[0.0, 0.0]]
