"""Small helpers shared by the optimisers: start postures, task keys, bound violation, distinct
optima and message formatting (the inputs of one solve: :mod:`impulsekit.optimize.problem`)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import casadi as ca
import numpy as np

from impulsekit.core.angles import angle_distance
from impulsekit.core.halton import halton
from impulsekit.optimize.results import StartResult
from impulsekit.optimize.settings import ACTIVE_TOL, DISTINCT_TOL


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


def json_copy(d):
    """A copy of JSON-like data (dicts, lists, scalars) that shares nothing mutable with ``d``.

    Parameters
    ----------
    d : object
        Dicts, lists and scalars, nested.

    Returns
    -------
    object
        The copy.
    """
    if isinstance(d, dict):
        return {k: json_copy(x) for k, x in d.items()}
    if isinstance(d, list):
        return [json_copy(x) for x in d]
    return d


_KEY_ATOMS = (str, bool, int, float, np.floating, np.integer, type(None))


def task_key(*parts) -> tuple | None:
    """A hashable key of a task's inputs by value (constraints, direction, speed, ...), or None if some part cannot be keyed.

    Numbers, strings, None, tuples and lists of them, numpy arrays (by shape and values),
    mappings (by their items) and the frozen dataclasses of :mod:`impulsekit.optimize.regions`
    (by type and every field) are keyed; anything else (an object the key cannot see into)
    gives None: the task is then resolved every time.

    Parameters
    ----------
    *parts : object
        The inputs of :func:`~impulsekit.optimize.task.resolve_task` after the model.

    Returns
    -------
    tuple or None
        Equal for equal inputs.
    """
    try:
        return tuple(_key(x) for x in parts)
    except _Unkeyable:
        return None


def immutable(x) -> bool:
    """Whether ``x`` cannot change after the fact: numbers, strings, None, and tuples and region dataclasses of them.

    Parameters
    ----------
    x : object
        A task input (see :func:`task_key`).

    Returns
    -------
    bool
        True if ``x`` and everything in it is immutable (lists, arrays, mappings and other objects are not).
    """
    if isinstance(x, _KEY_ATOMS):
        return True
    if type(x) is tuple:
        return all(immutable(y) for y in x)
    if dataclasses.is_dataclass(x) and not isinstance(x, type) and type(x).__module__ == _REGIONS and type(x).__dataclass_params__.frozen:
        return all(immutable(getattr(x, f.name)) for f in dataclasses.fields(x))
    return False


class _Unkeyable(Exception):
    pass


def _key(x):
    if isinstance(x, _KEY_ATOMS):
        return (type(x).__name__, x)
    if isinstance(x, (tuple, list)):
        return ("seq", tuple(_key(y) for y in x))
    if isinstance(x, np.ndarray):
        if x.dtype.kind not in "biuf":
            raise _Unkeyable
        return ("nd", x.shape, x.tobytes(), x.dtype.str)
    if isinstance(x, Mapping):
        return ("map", tuple((_key(k), _key(v)) for k, v in x.items()))
    if dataclasses.is_dataclass(x) and not isinstance(x, type) and type(x).__module__ == _REGIONS and type(x).__dataclass_params__.frozen:
        return (type(x).__name__, tuple(_key(getattr(x, f.name)) for f in dataclasses.fields(x)))
    raise _Unkeyable


_REGIONS = "impulsekit.optimize.regions"


def dm_to_array(d: ca.DM) -> np.ndarray:
    """A dense casadi column as a flat numpy array (``elements()`` is several times faster than ``full()``).

    Parameters
    ----------
    d : casadi.DM
        A dense column.

    Returns
    -------
    ndarray, shape (n,)
        Its entries.
    """
    return np.array(d.elements(), dtype=float)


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


def format_vector(v) -> str:
    """``[a, b, ...]`` with 4 significant digits each, for messages.

    Parameters
    ----------
    v : array_like
        Numbers.

    Returns
    -------
    str
        The text.
    """
    return "[" + ", ".join(f"{x:.4g}" for x in np.asarray(v, float).ravel()) + "]"


def count_summary(items) -> str:
    """``"a x3, b x1"``: each distinct item with its count, the most frequent first (IPOPT statuses in messages).

    Parameters
    ----------
    items : iterable of str
        The items.

    Returns
    -------
    str
        The summary.
    """
    d: dict[str, int] = {}
    for s in items:
        d[s] = d.get(s, 0) + 1
    return ", ".join(f"{k} x{v}" for k, v in sorted(d.items(), key=lambda kv: -kv[1]))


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
