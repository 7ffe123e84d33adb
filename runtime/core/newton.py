"""One batched damped Newton / Levenberg-Marquardt solver for K independent problems r_k(x_k) = 0.

Used for closed-chain assembly (derive-time reference search and runtime assembly) and for
the inverse kinematics of the posture policies. Each problem has its own damping, step
control and convergence; problems that converge (or fail) leave the batch, so the
callables are evaluated only for the problems still running. Numpy only: the residual and
Jacobian come from callables (casadi functions mapped over the batch, or anything else).

Step for problem k with damping lambda_k >= 0 (Levenberg-Marquardt form):
``(J^T J + lambda I) d = J^T r``; with ``lambda = 0`` and a square J, the Newton step
``J d = r``. The step is scaled to at most ``max_step`` (infinity norm), clipped into
``[lower, upper]``; with ``adaptive`` damping a step is accepted only if it lowers |r|
(lambda divided by ``decrease``), else rejected (lambda multiplied by ``increase``).
A problem whose step is not finite (a singular undamped Jacobian) stops, not converged.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass
class NewtonResult:
    """The outcome of :func:`solve` for a batch of K problems of n unknowns.

    Parameters
    ----------
    x : ndarray, shape (K, n)
        The last iterate.
    residual : ndarray, shape (K,)
        2-norm of the residual at ``x``.
    converged : ndarray of bool, shape (K,)
        ``residual < tol``.
    iterations : ndarray of int, shape (K,)
        Steps taken (accepted or rejected).
    damping : ndarray, shape (K,)
        The damping lambda at the end.
    """

    x: np.ndarray  # (K, n) the last iterate
    residual: np.ndarray  # (K,) 2-norm of the residual at x
    converged: np.ndarray  # (K,) bool: residual < tol
    iterations: np.ndarray  # (K,) steps taken (accepted or rejected)
    damping: np.ndarray  # (K,) the damping at the end


def solve(
    residual: Callable,
    jacobian: Callable | None,
    x0,
    *,
    tol: float = 1e-10,
    max_iterations: int = 50,
    damping=0.0,
    adaptive: bool = False,
    increase: float = 4.0,
    decrease: float = 3.0,
    min_damping: float = 1e-12,
    max_step: float | None = None,
    lower=None,
    upper=None,
) -> NewtonResult:
    """Solve K problems ``r(x_k) = 0`` by damped Newton / Levenberg-Marquardt steps.

    Parameters
    ----------
    residual : callable
        ``residual(x, index)`` with x (k, n) and ``index`` (k,) the problems' positions in the
        batch, returning r (k, m); if ``jacobian`` is None it returns ``(r, J)``.
    jacobian : callable or None
        ``jacobian(x, index)`` returning J (k, m, n), or None (see ``residual``).
    x0 : array_like, shape (K, n)
        Starting points.
    tol : float, optional
        A problem has converged once ``|r|_2 < tol``.
    max_iterations : int, optional
        Most steps per problem.
    damping : float or array_like, shape (K,), optional
        Initial lambda, a number or one per problem.
    adaptive : bool, optional
        Levenberg-Marquardt acceptance (see the module docstring); else every step is taken.
    increase : float, optional
        Factor lambda is multiplied by when an adaptive step is rejected.
    decrease : float, optional
        Divisor of lambda when an adaptive step is accepted.
    min_damping : float, optional
        The smallest lambda an accepted adaptive step leaves.
    max_step : float or None, optional
        Largest step (infinity norm), or None.
    lower, upper : array_like, shape (n,) or (K, n), optional
        Bounds to clip each iterate into.

    Returns
    -------
    NewtonResult
        The last iterate, residual norm, convergence flag, step count and damping of each problem.

    Raises
    ------
    ValueError
        ``x0`` is not two-dimensional.
    """
    x = np.array(x0, dtype=float, copy=True)
    if x.ndim != 2:
        raise ValueError(f"x0: expected (K, n) starting points, got shape {x.shape}")
    K, n = x.shape
    lam = np.broadcast_to(np.asarray(damping, dtype=float), (K,)).copy()
    lo = None if lower is None else np.broadcast_to(np.asarray(lower, dtype=float), (K, n))
    hi = None if upper is None else np.broadcast_to(np.asarray(upper, dtype=float), (K, n))
    iters = np.zeros(K, dtype=int)
    norm = np.full(K, np.inf)
    act = np.arange(K)
    for it in range(max_iterations + 1):
        r, J = _evaluate(residual, jacobian, x[act], act, need_jacobian=it < max_iterations)
        norm[act] = np.linalg.norm(r, axis=1)
        keep = ~(norm[act] < tol) & np.isfinite(norm[act])
        act = act[keep]
        if it == max_iterations or act.size == 0:
            break
        r, J = r[keep], np.asarray(J, dtype=float).reshape(len(keep), r.shape[1], n)[keep]
        d = _step(J, r, lam[act])
        ok = np.all(np.isfinite(d), axis=1)  # a singular undamped Jacobian stops its problem
        act, d, r = act[ok], d[ok], r[ok]
        if act.size == 0:  # every problem stopped: nothing is left to evaluate
            break
        if max_step is not None:
            d = d * np.minimum(1.0, max_step / (np.max(np.abs(d), axis=1, initial=0.0) + 1e-300))[:, None]
        cand = x[act] - d
        if lo is not None:
            cand = np.maximum(cand, lo[act])
        if hi is not None:
            cand = np.minimum(cand, hi[act])
        iters[act] += 1
        if adaptive:
            rc, _ = _evaluate(residual, jacobian, cand, act, need_jacobian=False)
            take = np.linalg.norm(rc, axis=1) < norm[act]
            x[act[take]] = cand[take]
            lam[act[take]] = np.maximum(lam[act[take]] / decrease, min_damping)
            lam[act[~take]] *= increase
        else:
            x[act] = cand
    return NewtonResult(x, norm, norm < tol, iters, lam)


def _evaluate(residual, jacobian, x, index, need_jacobian=True):
    if jacobian is None:
        r, J = residual(x, index)
    else:
        r = residual(x, index)
        J = jacobian(x, index) if need_jacobian else None
    return np.asarray(r, dtype=float).reshape(len(index), -1), J


def _step(J: np.ndarray, r: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """Per problem: the Newton step (square J, no damping) or the damped least-squares step."""
    k, m, n = J.shape
    d = np.full((k, n), np.nan)
    newton = (lam == 0) & (m == n)
    if newton.any():
        d[newton] = _solve(J[newton], r[newton])
    lm = ~newton
    if lm.any():
        Jt = np.swapaxes(J[lm], 1, 2)
        A = Jt @ J[lm] + lam[lm, None, None] * np.eye(n)
        d[lm] = _solve(A, (Jt @ r[lm][:, :, None])[:, :, 0])
    return d


def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Batched ``A x = b``; a singular system gives NaN for its problem only."""
    try:
        return np.linalg.solve(A, b[:, :, None])[:, :, 0]
    except np.linalg.LinAlgError:
        out = np.full(b.shape, np.nan)
        for i in range(len(A)):
            try:
                out[i] = np.linalg.solve(A[i], b[i])
            except np.linalg.LinAlgError:
                pass
        return out
