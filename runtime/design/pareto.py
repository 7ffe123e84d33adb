"""The Pareto front of a design: the best mean impulse against a budget (total mass by default), by sweeping the budget's bound.

Each point of the front is a design optimum (:class:`~impulsekit.design.problem.DesignProblem`)
with one more budget ``EXPR <= B``, solved for each B in turn from the previous optimum's
postures; a bound no design within the parameters' bounds meets is reported as infeasible,
not skipped silently.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from impulsekit.core.errors import InfeasibleError
from impulsekit.design.posture import Impact
from impulsekit.design.problem import DesignProblem, DesignResult
from impulsekit.model import Model


@dataclass(frozen=True)
class ParetoPoint:
    """One bound of the sweep and its optimum.

    Parameters
    ----------
    bound : float
        The budget's bound B.
    result : DesignResult or None
        The optimum under ``EXPR <= B``; None when no design meets it.
    """

    bound: float
    result: DesignResult | None


def pareto_front(model: Model, points, task: Impact, bounds, expression: str = "total_mass", budgets=(), efforts: bool = True,
                 starts: int = 3) -> list[ParetoPoint]:
    """The optimum for each bound of ``expression <= bound`` (the first solved from ``starts`` starts, the rest warm-started).

    Parameters
    ----------
    model : Model
        A parametric model.
    points : array_like, shape (K, m)
        The task points, m.
    task : Impact
        The contact task.
    bounds : sequence of float
        The budget's bounds, in the order solved.
    expression : str, optional
        The swept quantity (default ``total_mass``, kg).
    budgets : sequence of str, optional
        Further budgets held at every point.
    efforts : bool, optional
        Effort limits on the holding torques.
    starts : int, optional
        Starts of the first solve.

    Returns
    -------
    list of ParetoPoint
        In the order of ``bounds``.
    """
    out, postures, warm = [], None, False
    for b in bounds:
        prob = DesignProblem(model, points, task, [*budgets, f"{expression} <= {float(b)!r}"], efforts)
        if postures is None:  # the existing optimiser's postures at the defaults, once for the whole sweep
            postures = prob.posture_starts(np.array(model.parameters.defaults))
        try:
            res = prob.solve(1 if warm else starts, postures=postures)
        except InfeasibleError:
            out.append(ParetoPoint(float(b), None))
            continue
        postures, warm = res.postures, True
        out.append(ParetoPoint(float(b), res))
    return out


def front_arrays(front: list[ParetoPoint]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The feasible points of a front as arrays.

    Parameters
    ----------
    front : list of ParetoPoint
        :func:`pareto_front`'s points.

    Returns
    -------
    bounds, masses, impulses : ndarray
        Each feasible point's bound, total mass at the optimum (kg) and mean impulse (N s).
    """
    ok = [p for p in front if p.result is not None]
    return (np.array([p.bound for p in ok]), np.array([p.result.total_mass for p in ok]), np.array([p.result.objective for p in ok]))
