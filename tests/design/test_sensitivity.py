"""dF/dp against central differences: of re-evaluated models (posture fixed) and of re-solved posture NLPs (posture re-optimised)."""

from __future__ import annotations

import numpy as np
import pytest

import impulsekit as ik
from impulsekit.core.errors import ModelNotParametricError
from impulsekit.design import impulse_sensitivity, optimal_impulse_sensitivity
from impulsekit.design.posture import Impact, PointPosture

H = 1e-6


def _central(f, p: np.ndarray) -> np.ndarray:
    out = []
    for k in range(len(p)):
        up, dn = p.copy(), p.copy()
        up[k] += H
        dn[k] -= H
        out.append((f(up) - f(dn)) / (2 * H))
    return np.array(out)


def _close(got, want):
    assert np.abs(got - want).max() <= 1e-6 * np.abs(want).max(), (got, want)


@pytest.mark.parametrize("which, q", [("human_arm_design", [0.3, 0.8, -0.2]), ("five_bar_design", [1.9, 1.2])])
def test_posture_fixed_against_re_evaluated_models(request, which, q):
    m = ik.load(request.getfixturevalue(which))
    s = impulse_sensitivity(m, q, direction=(1, 0.3), workpiece_mass="hard")
    names = m.parameters.names

    def f(p):  # a new model at p, the posture's independent joints held (a closed chain re-assembled)
        mp = ik.load(m.path, params=dict(zip(names, p)))
        return mp.impulse(q, direction=(1, 0.3), speed=0.6, workpiece_mass="hard", guess=s.posture)

    assert s.impulse == pytest.approx(f(m.params), rel=1e-12)
    _close(s.gradient, _central(f, m.params))
    assert s.mode == "posture fixed" and np.all(np.isfinite(s.relative))


def test_posture_re_optimised_against_re_solved_nlps(human_arm_design):
    m = ik.load(human_arm_design, params={"upper": 0.31, "fore": 0.28})
    point = (0.5, -0.3)
    s = optimal_impulse_sensitivity(m, point, starts=8)
    nlp = PointPosture(m, Impact.of(m))
    _close(s.gradient, _central(lambda p: nlp.solve(p, point, s.posture)["impulse"], m.params))
    # re-optimising the posture is worth something here: the fixed-posture derivative differs
    assert np.abs(s.gradient - s.fixed_gradient).max() > 1e-3 * np.abs(s.gradient).max()


def test_a_model_without_parameters_is_refused():
    with pytest.raises(ModelNotParametricError, match="no parameters"):
        impulse_sensitivity(ik.load("testbed"), [0.1, 0.2, 0.3])
