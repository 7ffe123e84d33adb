"""Start postures of a multi-start solve and the distinct answers among its starts.

Seeds are Halton points inside the joint limits (deterministic: the same starts every run);
:func:`distinct_picks` and :func:`distinct_optima` tell postures apart modulo 2 pi for
revolute joints."""

from __future__ import annotations

import math

import numpy as np

from impulsekit.core.angles import angle_distance
from impulsekit.core.halton import halton
from impulsekit.optimize.results import StartResult
from impulsekit.optimize.settings import DISTINCT_TOL


def seed_postures(lbx: np.ndarray, ubx: np.ndarray, count: int, skip: int = 0, joint_types=None) -> np.ndarray:
    """``count`` deterministic low-discrepancy postures inside the limits (infinite ranges: +-pi rad, +-1 m).

    Parameters
    ----------
    lbx : ndarray, shape (N,)
        Lower joint limits, rad or m (may be -inf).
    ubx : ndarray, shape (N,)
        Upper joint limits (may be inf).
    count : int
        Postures wanted.
    skip : int, default 0
        Halton points skipped first.
    joint_types : list of str, optional
        "revolute" or "prismatic" per joint; default all revolute.

    Returns
    -------
    ndarray, shape (count, N)
        The postures, strictly inside the limits (2 % margin).
    """
    types = joint_types or ["revolute"] * len(lbx)
    span = np.array([math.pi if t == "revolute" else 1.0 for t in types])
    lo = np.where(np.isfinite(lbx), lbx, np.minimum(-span, ubx - 2 * span))
    hi = np.where(np.isfinite(ubx), ubx, np.maximum(span, lo + 2 * span))
    return lo + (hi - lo) * (0.02 + 0.96 * halton(count, len(lbx), skip))


def distinct_picks(Q: np.ndarray, score: np.ndarray, count: int, period: np.ndarray, tol: float = 0.5) -> list[int]:
    """Indices of the best-scoring rows of Q, each at least ``tol`` (rad or m, some joint) from those picked before.

    Parameters
    ----------
    Q : ndarray, shape (K, n)
        Postures.
    score : ndarray, shape (K,)
        Lower is better; the scan stops at the first non-finite score.
    count : int
        Most picks.
    period : ndarray, shape (n,)
        Each joint's period (2 pi for revolute, inf otherwise).
    tol : float, optional
        Least distance from every earlier pick, rad or m.

    Returns
    -------
    list of int
        Row indices, best first.
    """
    order = np.argsort(score)
    fin = np.isfinite(score[order])
    order = order[: fin.size if fin.all() else int(np.argmin(fin))]  # the scan stops at the first non-finite score
    if order.size == 0 or count <= 0:
        return []
    R = Q[order]
    # near[a, b]: rows a and b within tol at every joint (all pairs at once, then the greedy scan)
    near = np.all(angle_distance(R[:, None, :] - R[None, :, :], period) < tol, axis=2)
    picks: list[int] = []
    for a in range(len(order)):
        if len(picks) >= count:
            break
        if not any(near[a, b] for b in picks):
            picks.append(a)
    return [int(order[a]) for a in picks]


def distinct_optima(runs: list[StartResult], types) -> list[dict]:
    """The distinct local optima among converged starts, best first.

    Parameters
    ----------
    runs : list of StartResult
        Converged starts.
    types : sequence of str
        Each joint's type (revolute joints compare modulo 2 pi).

    Returns
    -------
    list of dict
        ``{"impulse", "q", "starts"}`` per optimum.
    """
    period = np.array([2 * math.pi if t == "revolute" else math.inf for t in types])
    groups: list[list[StartResult]] = []
    for r in sorted(runs, key=lambda r: r.objective):
        for gr in groups:
            if np.all(angle_distance(r.q - gr[0].q, period) <= DISTINCT_TOL):
                gr.append(r)
                break
        else:
            groups.append([r])
    return [{"impulse": g[0].impulse, "q": g[0].q.tolist(), "starts": len(g)} for g in groups]
