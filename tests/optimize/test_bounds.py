"""Which bound a solved value sits at, as both optimisers report active constraints."""

from __future__ import annotations

import math

from impulsekit.optimize.bounds import active_side
from impulsekit.optimize.settings import ACTIVE_TOL


def test_active_side_reads_each_bound_relative_to_its_size():
    assert active_side(0.5, 0.5, 0.3) == "equality"  # lo == hi: an equality, wherever the value is
    assert active_side(-1.0, 2.0, -1.0 + 0.5 * ACTIVE_TOL) == "lower"
    assert active_side(-1.0, 2.0, 2.0 - 0.5 * ACTIVE_TOL) == "upper"
    assert active_side(-1.0, 2.0, 0.0) is None
    assert active_side(-1.0, 2.0, -1.0 + 2 * ACTIVE_TOL) is None
    # relative to the bound's size above 1: 1e3 * tol away from 1e6 is at it, 1e3 * tol from 1 is not
    assert active_side(-math.inf, 1e6, 1e6 - 0.5e6 * ACTIVE_TOL) == "upper"
    assert active_side(-math.inf, 1.0, 1.0 - 0.5e6 * ACTIVE_TOL) is None
    assert active_side(-math.inf, math.inf, 1e300) is None  # no finite bound: never active
