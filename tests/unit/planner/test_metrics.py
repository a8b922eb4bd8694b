"""Ring metrics on synthetic formations with known answers."""

import math

import numpy as np
import pytest

from groundstation import metrics


def ring(m, radius, steps=5, phase=0.0):
    t = np.arange(steps)[:, None] * 0.1
    ang = 2 * np.pi * np.arange(m)[None, :] / m + phase + t
    return np.stack([radius * np.cos(ang), radius * np.sin(ang)], axis=-1)


def test_perfect_ring():
    pos = ring(10, 7.0)
    assert metrics.radius_mean_m(pos) == pytest.approx(7.0)
    assert metrics.radius_std_m(pos) == pytest.approx(0.0, abs=1e-12)
    assert metrics.angular_gap_cv(pos) == pytest.approx(0.0, abs=1e-9)
    assert metrics.min_separation_m(pos) == pytest.approx(
        2 * 7.0 * math.sin(math.pi / 10)
    )


def test_radius_std_pools_vehicles():
    pos = ring(4, 1.0)
    pos[:, :2] *= 3.0  # two vehicles at radius 3, two at radius 1
    assert metrics.radius_mean_m(pos) == pytest.approx(2.0)
    assert metrics.radius_std_m(pos) == pytest.approx(1.0)


def test_gap_cv_of_a_bunched_formation():
    # three vehicles within a quarter turn: gaps (pi/4, pi/4, 3pi/2)
    ang = np.array([0.0, np.pi / 4, np.pi / 2])
    pos = np.stack([np.cos(ang), np.sin(ang)], axis=-1)[None]
    gaps = np.array([np.pi / 4, np.pi / 4, 1.5 * np.pi])
    assert metrics.angular_gap_cv(pos) == pytest.approx(gaps.std() / (2 * np.pi / 3))


def test_random_bearings_have_large_cv():
    rng = np.random.default_rng(0)
    pos = rng.normal(size=(200, 10, 2))
    assert metrics.angular_gap_cv(pos) > 0.6


def test_single_vehicle_and_bad_shapes():
    pos = ring(1, 2.0)
    assert metrics.angular_gap_cv(pos) == 0.0
    assert metrics.min_separation_m(pos) == math.inf
    with pytest.raises(ValueError, match="shape"):
        metrics.radius_mean_m(np.zeros((3, 2)))


def test_ring_metrics_window():
    pos = np.concatenate([ring(5, 20.0, steps=10), ring(5, 7.0, steps=10)])
    out = metrics.ring_metrics(pos, window_samples=10)
    assert out["radius_mean_m"] == pytest.approx(7.0)
    assert out["min_separation_m"] == pytest.approx(2 * 7.0 * math.sin(math.pi / 5))
