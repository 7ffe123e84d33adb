"""Bounds of an NLP as the optimisers read them: the scale violations are relative to, the
largest violation of a solution, and which bound a solved value sits at."""

from __future__ import annotations

import math

import numpy as np

from impulsekit.optimize.settings import ACTIVE_TOL


def bound_scale(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The scale of each bound pair, ``max(1, |lo|, |hi|)`` over the finite ones: violations are relative to it.

    Parameters
    ----------
    lo, hi : ndarray
        Lower and upper bounds (infinite where absent).

    Returns
    -------
    ndarray
        The scales, at least 1.
    """
    return np.maximum(1.0, np.maximum(np.where(np.isfinite(lo), np.abs(lo), 0.0), np.where(np.isfinite(hi), np.abs(hi), 0.0)))


def bound_violation(q, lbx, ubx, g, lbg, ubg, sx=None, sg=None) -> float:
    """Largest bound violation of x and g, each relative to max(1, |bound|); inf if anything is not finite.

    Parameters
    ----------
    q : ndarray, shape (n,)
        The variables.
    lbx, ubx : ndarray, shape (n,)
        Their bounds.
    g : ndarray, shape (k,)
        The constraint values.
    lbg, ubg : ndarray, shape (k,)
        Their bounds.
    sx, sg : ndarray, optional
        The bounds' scales (:func:`bound_scale`), when already known.

    Returns
    -------
    float
        The violation, 0 when feasible.
    """
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(g))):
        return math.inf
    sx = bound_scale(lbx, ubx) if sx is None else sx
    v = float(np.max(np.maximum(lbx - q, q - ubx) / sx, initial=0.0))
    if g.size:
        sg = bound_scale(lbg, ubg) if sg is None else sg
        v = max(v, float(np.max(np.maximum(lbg - g, g - ubg) / sg, initial=0.0)))
    return max(v, 0.0)


def active_side(lo: float, hi: float, value: float) -> str | None:
    """Which bound ``value`` sits at: ``"equality"`` (lo == hi), ``"lower"``, ``"upper"`` or None.

    A bound is reached within ``ACTIVE_TOL`` relative to its size (at least 1).

    Parameters
    ----------
    lo, hi : float
        The bounds (either may be infinite).
    value : float
        The solved value.

    Returns
    -------
    str or None
        The side, or None when neither bound is reached.
    """
    if lo == hi:
        return "equality"
    if math.isfinite(lo) and abs(value - lo) <= ACTIVE_TOL * max(1.0, abs(lo)):
        return "lower"
    if math.isfinite(hi) and abs(value - hi) <= ACTIVE_TOL * max(1.0, abs(hi)):
        return "upper"
    return None
