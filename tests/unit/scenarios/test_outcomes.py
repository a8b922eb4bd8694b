"""The paper's outcomes on point masses, over several seeds, as ``groundstation bench
scenarios`` judges them (``scenario_checks``): the drunken quadrotor takes the gap at
low noise and goes round at high noise (8 seeds); four cats hold the mouse with
H = 2 s on most of 6 seeds, over the bench's full 60 s, and lose it more often with
H = 1 s. ``make test`` runs these again at the other vector width, whose noise
streams differ."""

import dataclasses

import pytest

from groundstation.benchmarks.scenario_checks import (
    QUICK,
    check_cat_mouse,
    check_drunken,
)

pytestmark = pytest.mark.slow

BUDGET = dataclasses.replace(
    QUICK,
    cat_mouse_seeds=tuple(range(6)),
    cat_mouse_s=60.0,
    drunken_seeds=tuple(range(8)),
)


def test_the_drunken_quadrotors_route_follows_the_noise_over_eight_seeds():
    result = check_drunken("point_mass", BUDGET)
    assert result.passed, result.summary


def test_the_cats_hold_the_mouse_at_two_seconds_and_not_at_one_over_six_seeds():
    result = check_cat_mouse("point_mass", BUDGET)
    assert result.passed, result.summary
