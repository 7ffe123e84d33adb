"""Angle wrapping of impulsekit.core.angles."""

import math

import numpy as np

from impulsekit.core.angles import angle_distance, wrap_into_limits, wrap_into_range, wrap_smooth, wrap_to_pi

A = np.linspace(-20, 20, 4001)


def test_wrap_to_pi_lands_in_range_and_keeps_the_angle():
    w = wrap_to_pi(A)
    assert np.all(w >= -math.pi) and np.all(w < math.pi)
    np.testing.assert_allclose(np.cos(w), np.cos(A), atol=1e-12)
    np.testing.assert_allclose(np.sin(w), np.sin(A), atol=1e-12)
    np.testing.assert_allclose(wrap_to_pi(w), w, atol=0)
    assert isinstance(wrap_to_pi(3 * math.pi), float) and wrap_to_pi(3 * math.pi) == -math.pi


def test_wrap_smooth_matches_wrap_to_pi_away_from_the_cut():
    w = wrap_smooth(A, np.arctan2, np.sin, np.cos)
    away = np.abs(np.abs(wrap_to_pi(A)) - math.pi) > 1e-9
    np.testing.assert_allclose(w[away], wrap_to_pi(A)[away], atol=1e-12)


def test_wrap_into_range_of_a_full_turn():
    lo, hi = -1.0, -1.0 + 2 * math.pi
    w = wrap_into_range(A, lo, hi)
    assert np.all(w >= lo) and np.all(w <= hi)
    np.testing.assert_allclose(np.cos(w), np.cos(A), atol=1e-12)


def test_wrap_into_limits_prefers_the_representative_inside_the_limits():
    limits = np.array([[0.0, 4.0], [-0.5, 0.5], [-np.inf, np.inf]])
    q = np.array([[-3.0, 2 * math.pi + 0.25, 7.0], [3.5, 3.0, -7.0]])
    w = wrap_into_limits(q, ["revolute", "revolute", "prismatic"], limits)
    np.testing.assert_allclose(w[0], [2 * math.pi - 3.0, 0.25, 7.0])
    np.testing.assert_allclose(w[1], [3.5, wrap_to_pi(3.0), -7.0])  # no representative of 3.0 in [-0.5, 0.5]


def test_angle_distance_is_the_shortest_way_round():
    d = angle_distance(np.array([0.1, 2 * math.pi - 0.1, 4 * math.pi + 0.2, -0.3, 5.0]), np.array([2 * math.pi] * 4 + [np.inf]))
    np.testing.assert_allclose(d, [0.1, 0.1, 0.2, 0.3, 5.0], atol=1e-12)


def test_wrap_into_range_of_an_unlimited_joint():
    """A revolute joint without limits (continuous, or a moving base's yaw) wraps into [-pi, pi), not to NaN (optimize printed nan)."""
    w = wrap_into_range(A, -math.inf, math.inf)
    assert np.all(np.isfinite(w)) and np.all(w >= -math.pi) and np.all(w < math.pi)
    np.testing.assert_allclose(np.cos(w), np.cos(A), atol=1e-12)
    np.testing.assert_allclose(np.sin(w), np.sin(A), atol=1e-12)
    mixed = wrap_into_range(np.stack([A, A], axis=-1), np.array([-1.0, -math.inf]), np.array([-1.0 + 2 * math.pi, math.inf]))
    np.testing.assert_allclose(mixed[..., 0], wrap_into_range(A, -1.0, -1.0 + 2 * math.pi))
    np.testing.assert_allclose(mixed[..., 1], w)
