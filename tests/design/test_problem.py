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


def test_physical_validity_is_a_constraint_of_the_design(tmp_path):
    """A link's Izz the optimiser wants larger than the triangle inequality allows (Ixx + Iyy = 0.02): held there, and reported."""
    from impulsekit.modeling import derive
    from impulsekit.modeling.spec import parse_spec

    spec = {"name": "valid", "planar": True, "parameters": {"izz": {"value": 0.01, "bounds": [0.001, 0.1], "unit": "kg m^2"}},
            "chain": [{"name": "arm", "link": [
                {"name": "l1", "joint": {"name": "j1", "type": "revolute", "limits": [-3, 3]}, "mass": 1.0, "com": [0.15, 0, 0],
                 "inertia": [0.01, 0.01, "izz"]},
                {"name": "l2", "joint": {"name": "j2", "type": "revolute", "xyz": [0.3, 0, 0], "limits": [0.1, 3]}, "mass": 0.8,
                 "com": [0.12, 0, 0], "inertia": [0.003, 0.003, 0.005]}]}],
            "contact": {"chain": "arm", "link": "l2", "xyz": [0.25, 0, 0]}}
    m = ik.load(derive.derive(parse_spec(spec), tmp_path / "valid"))
    res = design(m, [(0.35, -0.2)], starts=1)
    assert res.params[0] == pytest.approx(0.02, abs=1e-7)
    # a lower bound (row >= 0): d(mean F)/d(bound) < 0, tightening it would cost impulse
    assert any(a.name == "validity: triangle inequality Izz <= Ixx + Iyy of arm/l1" and a.multiplier < 0 for a in res.active), res.active
