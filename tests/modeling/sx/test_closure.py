"""A closed chain's recorded reference posture: rounded as documented, closing the loops, its condition number right."""

from __future__ import annotations

import json
from decimal import Decimal

import numpy as np
import pytest

import impulsekit as ik
from impulsekit.modeling.sx.closure import CONDITION_DIGITS, REFERENCE_DECIMALS

CLOSED = ["dual_arm", "five_bar", "rrr3"]


@pytest.mark.parametrize("name", CLOSED)
def test_reference_is_rounded_closes_and_its_condition_is_lapacks(name):
    m = ik.load(name)
    closure = json.loads((m.path / "manifest.json").read_text())["closure"]
    ref = closure["reference"]
    for v in ref:  # at most REFERENCE_DECIMALS decimals, as written
        assert -Decimal(repr(v)).as_tuple().exponent <= REFERENCE_DECIMALS, v
    cond = closure["condition_at_reference"]
    assert len(Decimal(repr(cond)).as_tuple().digits) <= CONDITION_DIGITS
    h, A = (np.asarray(x, dtype=float) for x in m.function("closure")(ref))
    # the dependent joints were solved to 30 digits, then rounded: the loops close to the rounding
    assert np.max(np.abs(h)) < 1e-11
    Ap = A[:, closure["dependent_index"]]
    sv = np.linalg.svd(Ap, compute_uv=False)
    assert cond == pytest.approx(sv[0] / sv[-1], rel=10.0 ** (1 - CONDITION_DIGITS))


def _circle(offset: float):
    import casadi as ca

    x = ca.SX.sym("x", 2)
    h = ca.vertcat(x[0] ** 2 + x[1] ** 2 - 1 + offset)
    return ca.Function("h", [x], [h]), ca.Function("A", [x], [ca.jacobian(h, x)])


def test_polish_solves_the_dependent_joints_and_rounds_them_both_ways():
    import mpmath

    from impulsekit.modeling.sx.closure import polish_dependent

    h, A = _circle(0.0)

    def exact(phi):  # the same closure in mpmath
        return mpmath.matrix([phi[0] ** 2 + phi[1] ** 2 - 1]), mpmath.matrix([[2 * phi[0], 2 * phi[1]]])

    start = np.array([0.6, 0.8 + 3e-11])  # within the assembly tolerance, not on the circle
    for how in (exact, None):
        ref = polish_dependent(start, [1], how, h, A)
        assert ref.tolist() == [0.6, 0.8]  # the root 0.8, rounded to 12 decimals: exactly the double 0.8
    # no posture closes x0^2 + x1^2 + 1 = 0: reported as None, not as a posture
    h, A = _circle(2.0)
    assert polish_dependent(start, [1], None, h, A) is None
