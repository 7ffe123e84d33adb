"""How a stroke's solve is labelled (issue 26 item 4): optimal, infeasible only when IPOPT converged to an
infeasible point, otherwise "did not converge" with the violation.

"optimal" and "infeasible" on purpose are in tests/optimize/test_torque.py (the spec's limits; spec*0.01).
"""

from __future__ import annotations

import pytest

from impulsekit.model import load
from impulsekit.optimize.trajectory import TrajectoryOptimizer

LINE, KNOTS = (0.40, 0.60), 8


@pytest.fixture(scope="module")
def human():
    return load("human_arm")


def test_only_a_converged_infeasibility_is_called_infeasible(human, monkeypatch):
    """A failed restoration phase (on the xArm7 at violation 1.16e-10) is "did not converge", not "no stroke satisfies the limits"."""
    import impulsekit.optimize.trajectory as tr

    opt = TrajectoryOptimizer(human)
    ocp = opt.ocp(KNOTS, "total", None, False, 1e-3)
    real = ocp.solver

    class Restoration:
        def __call__(self, **kw):
            return real(**kw)

        def stats(self):
            return {**real.stats(), "return_status": "Restoration_Failed"}

    real_warm = ocp.warm_solver()  # the default solve's second stage (from the knots-only answer) is a warm re-solve

    class WarmRestoration(Restoration):
        def __call__(self, **kw):
            return real_warm(**kw)

        def stats(self):
            return {**real_warm.stats(), "return_status": "Restoration_Failed"}

    monkeypatch.setattr(ocp, "solver", Restoration())
    monkeypatch.setattr(ocp, "warm_solver", WarmRestoration)
    res = opt.solve(x=LINE, height=-0.3, knots=KNOTS, compare=False)
    assert res.status == "failed" and "did not converge (Restoration_Failed" in res.message
    assert "Restoration_Failed" not in tr.INFEASIBLE_STATUSES
    # not converged on purpose: three iterations, the violation reported
    few = TrajectoryOptimizer(human, {"ipopt.max_iter": 3}).solve(x=LINE, height=-0.3, knots=KNOTS, compare=False)
    assert few.status == "failed" and few.message.startswith("IPOPT did not converge (Maximum_Iterations_Exceeded, violation ")
    assert float(few.message.rsplit("violation ", 1)[1].rstrip(")")) == pytest.approx(few.settings["violation"], rel=1e-2)


@pytest.mark.parametrize("bad", [-1, 1.5, True, "2"])
def test_collocate_must_be_a_whole_number(human, bad):
    from impulsekit.core.errors import InputError

    with pytest.raises(InputError, match=r"collocate: expected a whole number >= 0 of interior instants per segment, got "):
        TrajectoryOptimizer(human, collocate=bad)
