"""Closed chains: validation of the closure and the reduction to the independent joint set.

The closure h(phi) = 0 with A = dh/dphi = [A_a A_p] (independent and dependent columns,
A_p square) gives, docs/math.md (Freeman-Tesar transfer):

* ``G_a^p = -A_p^-1 A_a``; ``G_a^phi`` stacks the identity (independent rows) and G_a^p;
* ``A_p H^p_{:kl} = -sum_rs (d^2 h / dphi_r dphi_s) G_rk G_sl``; ``H_aa^phi`` stacks 0 and H^p;
* ``I*_aa = G^T I*_phiphi G``; ``P*_aaa = G^T o P*_phiphiphi o (G, G) + G^T I*_phiphi H_aa^phi``;
* ``G_a^{v_I} = G_phi^{v_I} G_a^phi`` and its second-order KIC likewise.

These are built in casadi SX from the translated full-coordinate quantities, so the A_p
solves stay inside the graph (no symbolic inverse that would swell for a spatial loop).
Validation is numerical: the closure must assemble somewhere within the joint limits, its
Jacobian's rank there fixes the mobility, and the chosen dependent columns must be regular.
Mimic joints are rows of the same closure (linear ones); by default they are dependent.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import mpmath
import numpy as np

from impulsekit.core import portable
from impulsekit.core.errors import Problem, SpecError
from impulsekit.core.halton import halton
from impulsekit.modeling.spec import ArmSpec
from impulsekit.modeling.symbolic.exact import DIGITS as EXACT_DIGITS

ASSEMBLY_TOL = 1e-10
RANK_TOL = 1e-8
# What the manifest records, rounded so that every machine writes the same digits (docs/design.md):
REFERENCE_DECIMALS = 12  # the reference posture, rad or m: 1e-12 (its dependent joints solved to 30 digits first)
CONDITION_DIGITS = 10  # the condition number of A_p there, significant digits


@dataclass
class ClosureInfo:
    """What validation found: an assembled posture, the rank, the independent set used.

    Parameters
    ----------
    reference : ndarray, shape (N,)
        An assembled posture, all joints, rad or m.
    rank : int
        The rank of the closure Jacobian A there.
    rows : int
        The number of closure rows.
    independent : list of int
        Indices of the independent joints (the mobility N - rank of them).
    dependent : list of int
        Indices of the other joints.
    condition : float
        The condition number of A_p at the reference.
    """

    reference: np.ndarray  # an assembled posture, all joints
    rank: int
    rows: int
    independent: list[int]
    dependent: list[int]
    condition: float  # of A_p at the reference


def reduce_sx(A, Hc, inertia, power, gravity, Gx, Hx, ia: list[int], ip: list[int]) -> dict[str, ca.SX]:
    """The reduced quantities in SX (shapes: A k x N, Hc k x N^2, power N x N^2, Hx m x N^2).

    The formulas of the module docstring (Freeman-Tesar transfer), with the A_p solves in the
    casadi graph.

    Parameters
    ----------
    A : casadi.SX, shape (k, N)
        The closure Jacobian dh/dphi.
    Hc : casadi.SX, shape (k, N*N)
        The closure's second derivatives, row i column r*N + s = d A_ir / d phi_s.
    inertia : casadi.SX, shape (N, N)
        I*_phiphi over every joint.
    power : casadi.SX, shape (N, N*N)
        P*_phiphiphi flattened, (j, k*N + l) = P*_jkl.
    gravity : casadi.SX, shape (N, 1)
        The gravity load over every joint.
    Gx : casadi.SX, shape (m, N)
        The contact KIC G_phi^{v_I}.
    Hx : casadi.SX, shape (m, N*N)
        The contact's second-order KIC, flattened.
    ia : list of int
        The independent joints' indices.
    ip : list of int
        The dependent joints' indices (A_p square).

    Returns
    -------
    dict of str to casadi.SX
        ``G`` (N x na: G_a^phi), ``Hphi`` (N x na^2: H_aa^phi), ``inertia`` (na x na: I*_aa),
        ``inertia_power`` (na x na^2: P*_aaa), ``gravity`` (na), ``jacobian`` (m x na:
        G_a^{v_I}) and ``hessian`` (m x na^2), column b*na + c for pairs.
    """
    N = A.shape[1]
    na = len(ia)
    Aa = A[:, ia]
    Ap = A[:, ip]
    Gp = -ca.solve(Ap, Aa)  # G_a^p
    G = ca.SX(N, na)
    for r, j in enumerate(ia):
        G[j, r] = 1
    for r, j in enumerate(ip):
        G[j, :] = Gp[r, :]
    k = A.shape[0]
    # right-hand sides of A_p H^p_{:bc} = -sum_rs Hc_i[r, s] G_rb G_sc, one column per (b, c)
    B = ca.SX(k, na * na)
    for i in range(k):
        Hi = ca.reshape(Hc[i, :], N, N).T  # Hi[r, s] = d A_ir / d phi_s
        Q = G.T @ Hi @ G
        B[i, :] = -ca.reshape(Q.T, 1, na * na)
    Hp = ca.solve(Ap, B)  # k x na^2, column b*na + c
    Hphi = ca.SX(N, na * na)
    for r, j in enumerate(ip):
        Hphi[j, :] = Hp[r, :]
    Iaa = G.T @ inertia @ G
    # P*_aaa: (a, b*na + c)
    Paaa = ca.SX(na, na * na)
    IH = inertia @ Hphi  # N x na^2
    GtIH = G.T @ IH
    for j in range(N):
        Pj = ca.reshape(power[j, :], N, N).T  # Pj[k, l] = P*_jkl
        Qj = ca.reshape((G.T @ Pj @ G).T, 1, na * na)  # (b, c) -> column b*na + c
        Paaa += G[j, :].T @ Qj
    Paaa += GtIH
    ga = G.T @ gravity
    Gxa = Gx @ G
    m = Gx.shape[0]
    Hxa = ca.SX(m, na * na)
    for r in range(m):
        Hr = ca.reshape(Hx[r, :], N, N).T
        Hxa[r, :] = ca.reshape((G.T @ Hr @ G).T, 1, na * na)
    Hxa += Gx @ Hphi
    return {"G": G, "Hphi": Hphi, "inertia": Iaa, "inertia_power": Paaa, "gravity": ga, "jacobian": Gxa, "hessian": Hxa}


def _lm(residual: ca.Function, jacobian: ca.Function, x0: list[float], lo: list[float], hi: list[float], tol: float,
        iterations: int) -> tuple[list[float], bool]:
    """One damped Gauss-Newton (Levenberg-Marquardt) solve in plain floats (:mod:`~impulsekit.core.portable`).

    The rule of :func:`impulsekit.core.newton.solve` with ``damping=1e-3, adaptive=True``
    (lambda / 3 on an accepted step, floor 1e-12; x 4 on a rejected one; iterates clipped
    into the limits), with the step ``J^T (J J^T + lambda I)^-1 r`` (the same step as
    ``(J^T J + lambda I)^-1 J^T r``) solved in a fixed order.
    """
    def res(x):
        return [float(v) for v in np.asarray(residual(x)).ravel()]

    x, lam = list(x0), 1e-3
    r = res(x)
    nr = portable.norm(r)
    for _ in range(iterations):
        if nr < tol or not math.isfinite(nr):
            break
        J = np.asarray(jacobian(x), dtype=float)
        k, n = J.shape
        if k <= n:
            gram = portable.matmul(J, J.T) + lam * np.eye(k)
            d = portable.matmul(J.T, portable.solve(gram, r))
        else:
            gram = portable.matmul(J.T, J) + lam * np.eye(n)
            d = portable.solve(gram, portable.matmul(J.T, r))
        if not all(math.isfinite(v) for v in d):
            break
        cand = [min(max(xi - di, l), h) for xi, di, l, h in zip(x, d, lo, hi, strict=True)]
        rc = res(cand)
        nc = portable.norm(rc)
        if nc < nr:
            x, r, nr, lam = cand, rc, nc, max(lam / 3.0, 1e-12)
        else:
            lam *= 4.0
    return x, nr < tol


def assemble_any(
    spec: ArmSpec, residual: ca.Function, jacobian: ca.Function, columns: list[int] | None = None, seeds: int = 64, iterations: int = 60
) -> np.ndarray | None:
    """A well-placed assembled posture within the joint limits, or None.

    Damped Gauss-Newton (Levenberg-Marquardt) from Halton seeds; of the postures that close
    the loops, the one whose closure Jacobian (its ``columns``, the dependent joints if known)
    is best conditioned and that stays farthest from the joint limits: the reference from
    which the runtime assembles, so it should sit well inside the working mode. Every step is
    computed in plain floats in a fixed order (no BLAS), so every CPU finds the same posture.

    Parameters
    ----------
    spec : ArmSpec
        The spec (its joint limits; ``+-pi`` for unlimited joints).
    residual : casadi.Function
        h(phi), shape (k,).
    jacobian : casadi.Function
        A(phi), shape (k, N).
    columns : list of int, optional
        The columns of A whose conditioning is scored (default: all).
    seeds : int, optional
        Halton starting points (10 % to 90 % of each joint range).
    iterations : int, optional
        Most Newton steps per seed.

    Returns
    -------
    ndarray, shape (N,) or None
        The posture, rad or m; None when no seed closes the loops.
    """
    lim = np.array(spec.limits, dtype=float)
    lo = np.where(np.isfinite(lim[:, 0]), lim[:, 0], -math.pi)
    hi = np.where(np.isfinite(lim[:, 1]), lim[:, 1], math.pi)
    start = lo + (hi - lo) * (0.1 + 0.8 * halton(seeds, len(lo)))  # elementwise: correctly rounded everywhere
    lo_, hi_ = lo.tolist(), hi.tolist()
    best, best_score = None, -math.inf
    for x0 in start.tolist():  # in Halton order: the first of equal scores wins
        phi, ok = _lm(residual, jacobian, x0, lo_, hi_, ASSEMBLY_TOL, iterations)
        if not ok:
            continue
        A = np.asarray(jacobian(phi), dtype=float)
        sv = portable.singular_values(A[:, columns] if columns else A)
        margin = min(min(p - l, h - p) / (h - l) for p, l, h in zip(phi, lo_, hi_, strict=True))
        score = (sv[-1] / sv[0] if sv[0] > 0 else 0.0) * min(margin, 0.1)
        if score > best_score:
            best, best_score = np.array(phi), score
    return best


def suggest_independent(A: np.ndarray, names: list[str], mobility: int, first: list[int] | None = None) -> list[int]:
    """Independent columns whose complement is best conditioned: greedy pivoting on the columns of A.

    The columns ``first`` (mimic joints) are pivoted first, so they are dependent whenever
    they can be. Computed in a fixed order (:mod:`~impulsekit.core.portable`): the same choice
    on every CPU.

    Parameters
    ----------
    A : ndarray, shape (k, N)
        The closure Jacobian at an assembled posture.
    names : list of str
        The joints' names (N).
    mobility : int
        The number of independent joints wanted.
    first : list of int, optional
        Columns to make dependent before any other (each if it is still independent of those
        chosen).

    Returns
    -------
    list of int
        The independent joints' indices, ascending.
    """
    k = A.shape[0]
    chosen: list[int] = []
    R = np.array(A, dtype=float)
    queue = list(first or [])
    for _ in range(min(k, A.shape[1] - mobility)):
        norms = np.array([portable.norm(R[:, j]) for j in range(R.shape[1])])
        norms[chosen] = -1
        while queue and norms[queue[0]] < RANK_TOL:
            queue.pop(0)
        j = queue.pop(0) if queue else int(np.argmax(norms))
        if norms[j] < RANK_TOL:
            break
        chosen.append(j)
        v = R[:, j] / norms[j]
        R = R - np.outer(v, portable.matmul(v, R))  # elementwise products and differences: correctly rounded
    dependent = sorted(chosen)
    return [j for j in range(A.shape[1]) if j not in dependent]


def _rounded(phi) -> np.ndarray:
    return np.array([portable.round_decimals(v, REFERENCE_DECIMALS) for v in phi])


def polish_dependent(phi: np.ndarray, dependent: list[int], exact: Callable | None, residual: ca.Function, jacobian: ca.Function,
                     ) -> np.ndarray | None:
    """The dependent joints solved from the others by Newton, then the posture rounded (:data:`REFERENCE_DECIMALS`).

    With ``exact`` (:func:`~impulsekit.modeling.symbolic.exact.closure_mpmath`) the solve runs
    in mpmath at :data:`~impulsekit.modeling.symbolic.exact.DIGITS` digits, so the rounded
    digits are the closure's own, whatever the machine; without it, in plain floats
    (:mod:`~impulsekit.core.portable`) from the casadi functions.

    Parameters
    ----------
    phi : ndarray, shape (N,)
        A posture within 1e-10 of closing (its independent joints are kept).
    dependent : list of int
        The dependent joints (A_p square and regular).
    exact : callable or None
        ``exact(phi) -> (h, A)`` in mpmath.
    residual, jacobian : casadi.Function
        h(phi) and A(phi), for the float solve.

    Returns
    -------
    ndarray, shape (N,) or None
        The rounded posture; None when Newton does not converge.
    """
    if exact is not None:
        with mpmath.workdps(EXACT_DIGITS):
            x = [mpmath.mpf(float(v)) for v in phi]
            tol = mpmath.mpf(10) ** (-(EXACT_DIGITS - 5))
            for _ in range(40):
                h, A = exact(x)
                if mpmath.mnorm(h, 1) < tol:
                    return _rounded([float(v) for v in x])
                d = mpmath.lu_solve(mpmath.matrix([[A[i, j] for j in dependent] for i in range(A.rows)]), h)
                for r, j in enumerate(dependent):
                    x[j] -= d[r]
            return None
    x = [float(v) for v in phi]
    for _ in range(40):
        h = np.asarray(residual(x), dtype=float).ravel()
        if portable.norm(h) < 1e-14:
            break
        d = portable.solve(np.asarray(jacobian(x), dtype=float)[:, dependent], h)
        if not all(math.isfinite(v) for v in d):
            return None
        for r, j in enumerate(dependent):
            x[j] -= float(d[r])
    # float Newton may stall a little above 1e-14 (rounding); a posture that does not close to the
    # assembly tolerance is not a reference
    if not portable.norm(np.asarray(residual(x), dtype=float).ravel()) < ASSEMBLY_TOL:
        return None
    return _rounded(x)


def validate_closure(spec: ArmSpec, residual: ca.Function, jacobian: ca.Function, exact: Callable | None = None) -> ClosureInfo:
    """Assemble, find the mobility, check (or choose) the independent set.

    The reference posture and the condition number are the same on every machine: the search
    runs in a fixed floating-point order (:func:`assemble_any`), the posture is rounded to
    :data:`REFERENCE_DECIMALS` decimals, the rank and the independent set are taken at that
    rounded posture, its dependent joints are solved again from the rounded independent ones
    (:func:`polish_dependent`, in mpmath with ``exact``) and rounded, and the condition number
    at the result is rounded to :data:`CONDITION_DIGITS` significant digits.

    Parameters
    ----------
    spec : ArmSpec
        The spec with closures (its ``independent`` set, if given, is checked).
    residual : casadi.Function
        h(phi).
    jacobian : casadi.Function
        A(phi).
    exact : callable, optional
        ``exact(phi) -> (h, A)`` in mpmath (:func:`~impulsekit.modeling.symbolic.exact.closure_mpmath`),
        for the reference's dependent joints to 30 digits before rounding; without it they are
        solved in floats.

    Returns
    -------
    ClosureInfo
        The reference posture, rank, rows, independent and dependent joints and the condition
        of A_p.

    Raises
    ------
    SpecError
        The closures do not assemble within the joint limits, over-constrain the mechanism, the
        given independent set has the wrong size, or its A_p is singular (a valid set is named).
    """
    src = spec.source or "<spec>"
    names = list(spec.joints)
    N = len(names)
    rows = int(residual.size_out(0)[0])
    given = [names.index(j) for j in spec.independent] if spec.independent else []
    mimic = [names.index(j) for j, _ in spec.mimics]
    phi0 = assemble_any(spec, residual, jacobian, columns=[j for j in range(N) if j not in given] if given else None)
    if phi0 is None:
        if not spec.closures:  # mimic joints alone: q_m = k q_j + offset leaves q_m's limits for every q_j in range
            raise SpecError([Problem(src, "mimic", "mimic joints that stay within their limits for some posture of the joints they follow",
                                     f"none found from 64 seeds: {', '.join(j for j, _ in spec.mimics)}")])
        what = "closures" if not mimic else "closures and mimic joints"
        raise SpecError([Problem(src, "closure", f"{what} that assemble within the joint limits",
                                 f"no posture closing the loops found from 64 seeds (rows: {rows})")])
    phi0 = _rounded(phi0)  # what is recorded is rounded; every later step uses the rounded value
    A = np.asarray(jacobian(phi0), dtype=float)
    sv = portable.singular_values(A)
    rank = int(np.sum(sv > RANK_TOL * max(1.0, sv[0] if sv.size else 1.0)))
    mobility = N - rank
    gruebler = N - rows
    problems = []
    if rank < rows:
        problems.append(Problem(src, "closure", f"independent closure equations ({rows} rows, as many as their rank)",
                                f"rank {rank}: the loops over-constrain the mechanism (Gruebler count {gruebler}, mobility {mobility})"))
    independent = [names.index(j) for j in spec.independent] if spec.independent else []
    if spec.independent and len(independent) != mobility:
        problems.append(Problem(src, "independent", f"{mobility} joints (the mobility: {N} joints - rank {rank} of the closure Jacobian "
                                f"at an assembled posture; Gruebler count {gruebler})", f"{len(independent)}: {', '.join(spec.independent)}"))
    if problems:
        raise SpecError(problems)
    if not independent:
        independent = suggest_independent(A, names, mobility, first=mimic)
    dependent = [j for j in range(N) if j not in independent]
    cond = _condition(A[:, dependent])
    if not math.isfinite(cond) or cond > 1 / RANK_TOL:
        good = suggest_independent(A, names, mobility, first=mimic)
        raise SpecError([Problem(src, "independent", "joints whose complement A_p is regular (they must be able to drive the mechanism)",
                                 f"{', '.join(names[j] for j in independent)}: A_p is singular for the dependent joints "
                                 f"{', '.join(names[j] for j in dependent)}; a valid set is {', '.join(names[j] for j in good)}")])
    reference = polish_dependent(phi0, dependent, exact, residual, jacobian)
    if reference is None:  # A_p is regular 1e-10 away: Newton converges unless the closure is ill-posed there
        raise SpecError([Problem(src, "closure", "closures whose dependent joints solve by Newton from the assembled posture",
                                 f"Newton on {', '.join(names[j] for j in dependent)} did not converge (condition {cond:.3g})")])
    cond = portable.round_significant(_condition(np.asarray(jacobian(reference), dtype=float)[:, dependent]), CONDITION_DIGITS)
    return ClosureInfo(reference, rank, rows, independent, dependent, cond)


def _condition(Ap: np.ndarray) -> float:
    svp = portable.singular_values(Ap)
    return float(svp[0] / svp[-1]) if svp.size and svp[-1] > 0 else math.inf
