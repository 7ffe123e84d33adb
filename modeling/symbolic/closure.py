"""Closed chains: validation of the closure and the reduction to the independent joint set.

The closure h(phi) = 0 with A = dh/dphi = [A_a A_p] (independent and dependent columns,
A_p square) gives, DESIGN.md section 3 (Freeman-Tesar transfer):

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
from dataclasses import dataclass

import casadi as ca
import numpy as np

from impulsekit.core import newton
from impulsekit.core.errors import Problem, SpecError
from impulsekit.core.halton import halton
from impulsekit.modeling.spec import ArmSpec

ASSEMBLY_TOL = 1e-10
RANK_TOL = 1e-8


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


def assemble_any(
    spec: ArmSpec, residual: ca.Function, jacobian: ca.Function, columns: list[int] | None = None, seeds: int = 64, iterations: int = 60
) -> np.ndarray | None:
    """A well-placed assembled posture within the joint limits, or None.

    Damped Gauss-Newton (Levenberg-Marquardt) from Halton seeds; of the postures that close
    the loops, the one whose closure Jacobian (its ``columns``, the dependent joints if known)
    is best conditioned and that stays farthest from the joint limits: the reference from
    which the runtime assembles, so it should sit well inside the working mode.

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
    start = lo + (hi - lo) * (0.1 + 0.8 * halton(seeds, len(lo)))
    res = newton.solve(lambda X, _: np.array([np.asarray(residual(x)).ravel() for x in X]),
                       lambda X, _: np.array([np.asarray(jacobian(x)) for x in X]),
                       start, tol=ASSEMBLY_TOL, max_iterations=iterations, damping=1e-3, adaptive=True, lower=lo, upper=hi)
    best, best_score = None, -math.inf
    for phi in res.x[res.converged]:  # in Halton order: the first of equal scores wins
        A = np.asarray(jacobian(phi))
        sv = np.linalg.svd(A[:, columns] if columns else A, compute_uv=False)
        margin = float(np.min(np.minimum(phi - lo, hi - phi) / (hi - lo)))
        score = (sv[-1] / sv[0] if sv[0] > 0 else 0.0) * min(margin, 0.1)
        if score > best_score:
            best, best_score = phi, score
    return best


def suggest_independent(A: np.ndarray, names: list[str], mobility: int, first: list[int] | None = None) -> list[int]:
    """Independent columns whose complement is best conditioned: greedy pivoting on the columns of A.

    The columns ``first`` (mimic joints) are pivoted first, so they are dependent whenever
    they can be.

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
    R = A.copy()
    queue = list(first or [])
    for _ in range(min(k, A.shape[1] - mobility)):
        norms = np.linalg.norm(R, axis=0)
        norms[chosen] = -1
        while queue and norms[queue[0]] < RANK_TOL:
            queue.pop(0)
        j = queue.pop(0) if queue else int(np.argmax(norms))
        if norms[j] < RANK_TOL:
            break
        chosen.append(j)
        v = R[:, j] / norms[j]
        R = R - np.outer(v, v @ R)
    dependent = sorted(chosen)
    return [j for j in range(A.shape[1]) if j not in dependent]


def validate_closure(spec: ArmSpec, residual: ca.Function, jacobian: ca.Function) -> ClosureInfo:
    """Assemble, find the mobility, check (or choose) the independent set.

    Parameters
    ----------
    spec : ArmSpec
        The spec with closures (its ``independent`` set, if given, is checked).
    residual : casadi.Function
        h(phi).
    jacobian : casadi.Function
        A(phi).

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
    A = np.asarray(jacobian(phi0))
    sv = np.linalg.svd(A, compute_uv=False)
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
    Ap = A[:, dependent]
    svp = np.linalg.svd(Ap, compute_uv=False)
    cond = float(svp[0] / svp[-1]) if svp[-1] > 0 else math.inf
    if not math.isfinite(cond) or cond > 1 / RANK_TOL:
        good = suggest_independent(A, names, mobility, first=mimic)
        raise SpecError([Problem(src, "independent", "joints whose complement A_p is regular (they must be able to drive the mechanism)",
                                 f"{', '.join(names[j] for j in independent)}: A_p is singular for the dependent joints "
                                 f"{', '.join(names[j] for j in dependent)}; a valid set is {', '.join(names[j] for j in good)}")])
    return ClosureInfo(phi0, rank, rows, independent, dependent, cond)
