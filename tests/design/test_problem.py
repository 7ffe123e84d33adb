"""The design optimum against a dense grid over two parameters, each grid point's posture solved by the existing optimiser."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import impulsekit as ik
from impulsekit.core.errors import InputError
from impulsekit.design import DesignProblem, design
from impulsekit.design.posture import Impact
from impulsekit.optimize import optimize
from impulsekit.optimize.regions import Point

POINT = (0.5, -0.3)
BOUNDS = {"upper": (0.3, 0.4), "fore": (0.2, 0.3)}
BUDGET = "upper + fore <= 0.59"
STEP = 0.025


def _grid_impulse(folder, a, b):
    """The existing posture optimiser at the model with these two lengths."""
    m = ik.load(folder, params={"upper": a, "fore": b})
    return optimize(m, region=Point(POINT), direction="x", speed=0.6, workpiece_mass="soft", starts=4).raise_for_status().impulse


def test_design_optimum_beats_a_dense_grid_and_lies_within_its_resolution(human_arm_design):
    m = ik.load(human_arm_design)
    res = design(m, [POINT], budgets=[BUDGET], bounds=BOUNDS, starts=3)
    grid = [(a, b) for a, b in itertools.product(np.arange(0.3, 0.4 + 1e-9, STEP), np.arange(0.2, 0.3 + 1e-9, STEP)) if a + b <= 0.59 + 1e-12]
    values = [_grid_impulse(human_arm_design, a, b) for a, b in grid]
    best = int(np.argmax(values))
    assert res.objective >= values[best] - 1e-9, (res.param_dict, res.objective, grid[best], values[best])
    assert np.abs(res.params - np.array(grid[best])).max() <= STEP + 1e-9, (res.params, grid[best])
    # the optimum is real: the existing optimiser at the optimal lengths finds the same impulse
    assert _grid_impulse(human_arm_design, *res.params) == pytest.approx(res.objective, rel=1e-6)
    # the budget is active, and its multiplier is the rate at which relaxing it buys impulse
    (b,) = [a for a in res.active if a.name == f"budget {BUDGET}"]
    h = 1e-4
    up, dn = (DesignProblem(m, [POINT], Impact.of(m), budgets=[f"upper + fore <= {0.59 + s}"], bounds=BOUNDS).solve(1, res.postures).objective
              for s in (h, -h))
    assert b.multiplier == pytest.approx((up - dn) / (2 * h), rel=1e-3)


def test_bad_design_inputs_are_one_typed_error(human_arm_design):
    m = ik.load(human_arm_design)
    task = Impact.of(m)
    with pytest.raises(InputError, match="expected EXPRESSION <= NUMBER"):
        DesignProblem(m, [POINT], task, budgets=["upper + fore"])
    with pytest.raises(InputError, match="the name 'elbow', which is not a parameter"):
        DesignProblem(m, [POINT], task, budgets=["elbow <= 1"])
    with pytest.raises(InputError, match="points: expected K >= 1 finite points of 2 coordinates"):
        DesignProblem(m, [(0.5, -0.3, 0.0)], task)
    with pytest.raises(InputError, match=r"bounds: upper: expected lower < upper within the spec's \[0.2, 0.45\]"):
        DesignProblem(m, [POINT], task, bounds={"upper": (0.1, 0.3)})
