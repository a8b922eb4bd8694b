"""SampleBudget: the most samples that keep a tick within its share of the period."""

import pytest

from groundstation.mission.budget import SampleBudget, SampleBudgetConfig

PERIOD_S = 1.0 / 15.0


def test_grants_the_full_count_before_any_observation() -> None:
    assert SampleBudget(PERIOD_S).next_samples(10_000) == 10_000


def test_cuts_at_once_when_ticks_are_too_slow() -> None:
    budget = SampleBudget(PERIOD_S, SampleBudgetConfig(target_fraction=0.6))
    n = budget.next_samples(10_000)
    # 10^4 samples took 80 ms of planning plus 10 ms of other tick work
    budget.observe(n, plan_s=0.080, tick_s=0.090)
    cut = budget.next_samples(10_000)
    # room 0.6 * 66.7 ms - 10 ms = 30 ms at 8 us a sample: 3750 samples
    assert cut == pytest.approx(3750, abs=2)


def test_grows_back_gradually_when_ticks_get_fast() -> None:
    config = SampleBudgetConfig(growth=1.25, smoothing=1.0)
    budget = SampleBudget(PERIOD_S, config)
    budget.next_samples(10_000)
    budget.observe(10_000, plan_s=0.2, tick_s=0.2)
    low = budget.next_samples(10_000)
    budget.observe(low, plan_s=low * 1e-7, tick_s=low * 1e-7)
    assert budget.next_samples(10_000) == pytest.approx(low * 1.25, abs=1)


def test_never_below_the_floor_nor_above_the_configured_count() -> None:
    budget = SampleBudget(PERIOD_S, SampleBudgetConfig(min_fraction=0.1))
    budget.next_samples(10_000)
    budget.observe(10_000, plan_s=5.0, tick_s=6.0)  # hopeless: floor
    assert budget.next_samples(10_000) == 1000
    for _ in range(50):
        n = budget.next_samples(10_000)
        budget.observe(n, plan_s=1e-6, tick_s=1e-6)
    assert budget.next_samples(10_000) == 10_000


def test_ignores_nonsense_observations_and_resets() -> None:
    budget = SampleBudget(PERIOD_S)
    budget.observe(0, plan_s=0.1, tick_s=0.1)
    budget.observe(100, plan_s=float("nan"), tick_s=0.1)
    assert budget.next_samples(5000) == 5000
    budget.observe(5000, plan_s=1.0, tick_s=1.0)
    assert budget.next_samples(5000) < 5000
    budget.reset()
    assert budget.next_samples(5000) == 5000


@pytest.mark.parametrize(
    "kwargs",
    [
        {"target_fraction": 0.0},
        {"target_fraction": 1.5},
        {"min_fraction": 0.0},
        {"growth": 0.5},
        {"smoothing": 0.0},
    ],
)
def test_rejects_bad_tunables(kwargs: dict[str, float]) -> None:
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        SampleBudgetConfig(**kwargs)


def test_rejects_a_bad_period() -> None:
    with pytest.raises(ValueError, match="period_s"):
        SampleBudget(0.0)
