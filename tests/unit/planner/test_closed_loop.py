"""Closed loop on the point-mass test bed with the tuned defaults."""

import dataclasses

import numpy as np
import pytest

from groundstation.benchmarks.tuning import (
    IDEAL,
    LAGGED,
    is_ring,
    run_closed_loop,
    score,
)
from groundstation.scenarios.holding import (
    holding_pattern_config,
    holding_pattern_params,
    takeoff_layout_m,
)


def test_state_cost_falls_over_a_closed_loop_run():
    cfg = holding_pattern_config(num_samples=1000)
    run = run_closed_loop(
        cfg, 3, LAGGED, 12.0, takeoff_layout_m(3), holding_pattern_params(3)
    )
    early = run.state_cost[:15].mean()
    late = run.state_cost[-45:].mean()
    assert late < early
    assert np.isfinite(run.positions_m).all()


@pytest.mark.slow
@pytest.mark.parametrize("vehicles", [3, 10])
@pytest.mark.parametrize(
    ("vehicle", "lead"), [(LAGGED, 0.6), (IDEAL, None)], ids=["lag", "ideal"]
)
def test_defaults_form_the_ring(vehicles, vehicle, lead):
    """The defaults lead a ~0.6 s velocity lag; an ideal tracker needs no lead."""
    cfg = dataclasses.replace(holding_pattern_config(), seed=11, command_lead_s=lead)
    run = run_closed_loop(
        cfg,
        vehicles,
        vehicle,
        90.0,
        takeoff_layout_m(vehicles),
        holding_pattern_params(vehicles),
        sim_seed=7,
    )
    metrics = score(run, cfg.replan_period_s)
    assert is_ring(metrics), metrics
