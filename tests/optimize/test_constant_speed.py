"""The constant-speed stroke's path derivatives where the posture policy changes branch (issue 26 item 2).

On a UR5 the policy's inverse kinematics at x + delta of one knot took another branch: the central
difference read the 3 rad jump as d2q/dx2 = 3e8 and the stroke (and ``trajectory``, which starts
from it) ended in "qdd: expected joint values within +-1e+06". A jump is no path derivative: the
stroke is reported unreachable there, naming the knot.
"""

from __future__ import annotations

import numpy as np
import pytest

import impulsekit.optimize.constant_speed as cs
from impulsekit.model import load
from impulsekit.posture.result import IKResult


@pytest.fixture(scope="module")
def human():
    return load("human_arm")


def test_a_branch_jump_of_the_policy_is_reported_not_differenced(human, monkeypatch):
    x = np.linspace(0.40, 0.60, 5)
    smooth = cs.constant_speed_stroke(human, x, -0.3, 1.0)
    assert smooth.reachable and np.all(np.isfinite(smooth.qdd))
    real = cs.posture_solver

    def jumping(model, policy=None):
        inner = real(model, policy)

        class Jumping:
            def solve(self, targets):
                r = inner.solve(targets)
                q = r.q.copy()
                q[2 * x.size + 3, 0] += 3.0  # the posture at x + delta of knot 3: another branch
                return IKResult(q, r.reachable, r.reason)

        return Jumping()

    monkeypatch.setattr(cs, "posture_solver", jumping)
    s = cs.constant_speed_stroke(human, x, -0.3, 1.0)
    assert not s.reachable and not s.feasible
    assert s.binding == "the policy's posture jumps near knot 3"
    np.testing.assert_allclose(s.q, smooth.q)  # the postures themselves stay (a start for the stroke OCP)
    assert cs.best_constant_speed(human, x, [-0.3]) is None
