"""The iLQG baseline flown by the benchmarks' closed loop in place of PI."""

from __future__ import annotations

import dataclasses

import numpy as np

from groundstation.benchmarks.point_mass import fly_point_masses
from groundstation.benchmarks.reproduce import drunken, holding
from groundstation.benchmarks.reproduce.ilqg_planner import IlqgPlanner, swirl_controls
from groundstation.benchmarks.scenario_verdicts import ARRIVED_WITHIN_M, classify_route
from groundstation.planner.costs import DrunkenQuadrotorParams
from groundstation.planner.mppi import PathIntegralPlanner
from groundstation.scenarios.drunken import drunken_config
from groundstation.scenarios.holding import holding_pattern_params


def test_the_reference_flown_without_noise_takes_the_gap_and_arrives() -> None:
    cost = DrunkenQuadrotorParams()
    cfg = dataclasses.replace(
        drunken_config(0, noise_variance=1e-3), num_samples=64, command_lead_s=None
    )
    planner = IlqgPlanner(cfg, 1, cost, drunken.ilqg_problems(cfg.dt_s), "reference")
    run = fly_point_masses(
        cfg,
        cost,
        [[0.0, 0.0]],
        20.0,
        process_noise_variance=0.0,
        stop_within_m=ARRIVED_WITHIN_M,
        target_m=cost.target_m,
        planner=planner,
    )
    verdict = classify_route(run.positions_m[:, 0], cost)
    assert verdict["route"] == "gap"
    assert verdict["arrived"]
    assert planner.reference is not None
    assert np.isfinite(run.state_cost).all()


def test_mpc_replans_every_tick_and_reports_the_exact_state_cost() -> None:
    cost = holding_pattern_params(10)
    cfg = holding._config(0, 64, horizon_steps=30)
    planner = holding._ilqg_planner(cfg, cost)
    p = 7.0 * np.stack([np.cos(np.arange(10) * 0.6), np.sin(np.arange(10) * 0.6)], 1)
    v = np.zeros_like(p)
    first = planner.plan(p, v)
    second = planner.plan(p + 0.1, v)
    assert first.tick == 0
    assert second.tick == 1
    assert first.mean_path_m.shape == (10, 31, 2)
    assert np.isfinite(first.velocity_command_mps).all()
    # the PI planner's own r(x) of the same state
    reference = PathIntegralPlanner(cfg, 10, cost).plan(p, v)
    assert first.state_cost == reference.state_cost


def test_swirl_controls_are_tangential() -> None:
    p = np.array([[3.0, 0.0], [0.0, -2.0]])
    u = swirl_controls(p, 4, 1.5)
    assert u.shape == (4, 4)
    np.testing.assert_allclose(u[0], [0.0, 1.5, 1.5, 0.0], atol=1e-12)
