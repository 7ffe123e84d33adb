"""Maps, impulse geometry and stroke profiles checked against single-point evaluations and eq. (17)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from impulsekit.analysis import ImpulseGeometry, grid, impulse_geometry, impulse_map, stroke_profile
from impulsekit.core.errors import InputError
from impulsekit.posture import PostureSolver


@pytest.fixture(scope="module")
def soft_map(human_arm):
    return impulse_map(human_arm, grid(0.35, 0.65, 0.02), grid(-0.4, 0.4, 0.02), "straight_wrist", workpiece_mass="soft")


def test_map_values_and_extrema_equal_single_point_evaluations(human_arm, soft_map):
    solver = PostureSolver(human_arm, "straight_wrist")
    x, y, best = soft_map.argmax()
    q = solver.posture([x, y])
    assert human_arm.impulse(q, (1, 0), 0.6, 0.35) == pytest.approx(best, rel=1e-12)
    # the maximum is not exceeded at any reachable single point of a finer random sample
    rng = np.random.default_rng(5)
    pts = np.c_[rng.uniform(0.35, 0.65, 200), rng.uniform(-0.4, 0.4, 200)]
    ik = solver.solve(pts)
    vals = human_arm.impulse(ik.q[ik.reachable], (1, 0), 0.6, 0.35)
    assert vals.max() <= best * 1.02  # the grid's resolution
    # reachable mask and NaN agree
    assert np.array_equal(np.isnan(soft_map.impulse), ~soft_map.reachable)
    i, j = 7, 12
    assert soft_map.reachable[i, j]
    q = solver.posture([soft_map.x[j], soft_map.y[i]])
    assert soft_map.impulse[i, j] == pytest.approx(human_arm.impulse(q, (1, 0), 0.6, 0.35), rel=1e-12)


def test_best_stroke_is_the_best_fully_reachable_row(soft_map):
    y, mean = soft_map.best_stroke()
    rows = [(soft_map.y[i], np.mean(soft_map.impulse[i])) for i in range(len(soft_map.y)) if np.all(soft_map.reachable[i])]
    assert rows
    yb, mb = max(rows, key=lambda r: r[1])
    assert (y, mean) == pytest.approx((yb, mb))


def test_hard_material_gives_more_impulse_everywhere(human_arm, soft_map):
    hard = impulse_map(human_arm, soft_map.x, soft_map.y, "straight_wrist", workpiece_mass="hard")
    ok = soft_map.reachable
    assert np.all(hard.impulse[ok] > soft_map.impulse[ok])


def test_geometry_radii_follow_eq_17_and_walker(human_arm):
    q = np.array([-2.4, 2.3, 0.0])
    g = impulse_geometry(human_arm, q, workpiece_mass="soft", restitution=0.3, samples=72)
    # eq. (17) through the generated impulse function (an LDL^T in the casadi graph), not numpy
    wall = human_arm.impulse(np.repeat(q[None], 72, 0), g.directions, speed=1.0, workpiece_mass="wall", restitution=0.3)
    soft = human_arm.impulse(np.repeat(q[None], 72, 0), g.directions, speed=1.0, workpiece_mass="soft", restitution=0.3)
    np.testing.assert_allclose(g.normalized, wall, rtol=1e-10)
    np.testing.assert_allclose(g.normalized_workpiece, soft, rtol=1e-10)
    # Walker's ellipsoid, eq. (15): the impulse r n on its boundary needs a unit joint velocity jump (eq. 6)
    F, jump = human_arm.impulse_vector(np.repeat(q[None], 72, 0), g.directions, velocity=g.directions, workpiece_mass="wall")
    ratio = np.linalg.norm(jump, axis=1) / np.linalg.norm(F, axis=1)
    np.testing.assert_allclose(g.walker * ratio, 1.0, rtol=1e-10)


def test_geometry_area_of_a_circle():
    th = np.linspace(-math.pi, math.pi, 400, endpoint=False)
    d = np.c_[np.cos(th), np.sin(th)]
    r = np.full(400, 0.7)
    # an isotropic arm: r = 1 / lambda = 0.7 kg along every direction, Walker's circle of radius 1 / sqrt(2)
    g = ImpulseGeometry(np.zeros(3), np.zeros(2), d, r, r, r, "soft", 0.0, mobility=np.eye(2) / 0.7, walker_matrix=2 * np.eye(2))
    assert g.area() == pytest.approx(math.pi * 0.49, rel=1e-12)
    assert g.area("walker") == pytest.approx(math.pi * 0.5, rel=1e-12)
    assert g.area("normalized_workpiece") == pytest.approx(math.pi / (1 / 0.7 + 1 / 0.35) ** 2, rel=1e-12)


def test_stroke_profile_chips_and_values(testbed):
    p = stroke_profile(testbed, -0.25, 0.30, 0.40, speed=0.1, period=2.0, workpiece_mass="soft", cycles=2)
    assert p.chip_interval == pytest.approx(1e-3 / 0.1)  # eq. (9)
    cut = p.cutting
    assert cut.sum() == 2 * 101  # 0.1 m at one chip per mm, both ends, two cycles
    assert np.all(p.impulse[~cut] == 0)
    assert p.time[-1] < 2 * 2.0 and np.all(np.diff(p.time) > 0)
    k = 37
    q = PostureSolver(testbed).posture([p.position[k], -0.25])
    assert p.impulse[k] == pytest.approx(testbed.impulse(q, (1, 0), 0.1, 0.35), rel=1e-12)
    with pytest.raises(InputError, match="period: expected at least the cutting time 1 s"):
        stroke_profile(testbed, -0.25, 0.30, 0.40, speed=0.1, period=0.5)


def test_impulse_optimal_map_optimises_along_the_maps_direction(human_arm):
    x, y = grid(0.4, 0.6, 0.1), grid(-0.3, 0.1, 0.2)
    for d in ((0.0, -1.0), (1.0, 0.0)):
        best = impulse_map(human_arm, x, y, "impulse_optimal", direction=d, workpiece_mass="soft")
        assert best.policy.optimize == pytest.approx(d)
        fixed = impulse_map(human_arm, x, y, "straight_wrist", direction=d, workpiece_mass="soft")
        both = best.reachable & fixed.reachable
        assert both.any()
        assert np.all(best.impulse[both] >= fixed.impulse[both] - 1e-9)
