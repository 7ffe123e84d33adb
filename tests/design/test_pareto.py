"""The Pareto front of impulse against total mass: each point an optimum meeting its budget, the front non-decreasing, an unmeetable budget said so."""

from __future__ import annotations

import impulsekit as ik
from impulsekit.design.pareto import front_arrays, pareto_front
from impulsekit.design.posture import Impact


def _mass(upper: float, fore: float) -> float:
    """The design example's total mass (Table 1's densities), written out independently of the manifest's expressions."""
    return 2.10 * upper / 0.33 + 1.274 * fore / 0.26 + 1.70


def test_front_over_total_mass(human_arm_design):
    m = ik.load(human_arm_design)
    front = pareto_front(m, [(0.5, -0.3)], Impact.of(m), [3.5, 4.5, 5.5], starts=2)
    assert front[0].result is None  # below the lightest arm the bounds allow (3.71 kg)
    bounds, masses, values = front_arrays(front)
    assert list(bounds) == [4.5, 5.5]
    for p in front[1:]:
        r = p.result
        assert abs(r.total_mass - _mass(*r.params)) < 1e-9 and r.total_mass <= p.bound + 1e-7
    assert values[1] >= values[0]
