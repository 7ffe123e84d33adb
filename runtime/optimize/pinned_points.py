"""The impulse-optimal posture with the contact pinned at each of many points (impulse maps).

Batched screening from Halton seeds (projection onto the point, then the screening descent),
answers carried between neighbouring points (forward, then backward), IPOPT polishing per
point. Called through :meth:`impulsekit.optimize.posture_optimizer.PostureOptimizer.solve_points`.
"""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np

from impulsekit.core.errors import InputError
from impulsekit.optimize.problem import FixedInputs
from impulsekit.optimize.regions import Constraints, Point
from impulsekit.optimize.results import PointsResult
from impulsekit.optimize.settings import NEIGHBOUR_RADIUS, NEIGHBOUR_WINDOW, POLISH_MARGIN, PROJECTION_STEPS, SCREEN_TOL
from impulsekit.optimize.starts import distinct_picks, seed_postures
from impulsekit.optimize.task import resolve_task


class PinnedPoints:
    """One :meth:`PostureOptimizer.solve_points` call: the shared problem and the per-point state.

    Parameters
    ----------
    opt : PostureOptimizer
        The optimiser.
    targets : array_like, shape (K, task_dim)
        The contact points, base frame, m.
    constraints : Constraints or None
        Without a region (the targets pin the contact).
    direction : array_like or str
        The contact direction n (see :func:`~impulsekit.optimize.task.resolve_task`).
    speed : float
        Contact speed, m/s.
    workpiece_mass : float or str
        M_c, kg, or ``"soft"``, ``"hard"``, ``"wall"``.
    restitution : float
        Coefficient of restitution e in [0, 1].

    Raises
    ------
    InputError
        If the constraints have a region, or the targets are not finite points of task_dim coordinates.
    """

    def __init__(self, opt, targets, constraints: Constraints | None, direction, speed, workpiece_mass, restitution):
        self.opt, self.model = opt, opt.model
        c = constraints or Constraints()
        if c.region is not None:
            raise InputError("solve_points: the targets pin the contact; give constraints without a region")
        T = np.atleast_2d(np.asarray(targets, dtype=float))
        m = self.model.task_dim
        if T.shape[1] != m or not np.all(np.isfinite(T)):
            raise InputError(f"targets: expected finite points with {m} coordinates, got shape {np.shape(targets)}")
        self.T, self.K = T, T.shape[0]
        v = self.v = resolve_task(self.model, c.replace(region=Point(T[0])), direction, speed, workpiece_mass, restitution)
        self.nlp = opt.nlp(v.structure)
        self.p = self.nlp.pack(v)
        self.lbg0, self.ubg0 = self.nlp.bounds_g(v)
        self.nf = self.nlp.n_feas
        self.rows = [i for i, (kind, _) in enumerate(self.nlp.row_kinds) if kind == "region"]
        K = self.K
        self.out_q = np.full((K, self.model.n_joints), np.nan)
        self.out_f = np.full(K, np.inf)
        self.iters = np.zeros(K, dtype=int)
        self.last_status = [""] * K
        self.last_viol = np.full(K, np.inf)
        self.screened_out = np.zeros(K, dtype=bool)
        self.follow = self.nlp.continuation()
        self.lbx_dm, self.ubx_dm, self.p_dm = ca.DM(v.lbx), ca.DM(v.ubx), ca.DM(self.p)

    def screen(self, S: int) -> None:
        """Project ``S`` Halton seeds onto every point and move them downhill, all in one batched call.

        Parameters
        ----------
        S : int
            Screening seeds per point.
        """
        v, nlp, K = self.v, self.nlp, self.K
        self.S = S
        seeds = seed_postures(v.limits[:, 0], v.limits[:, 1], S, 0, self.model.all_joint_types)
        Q0 = np.repeat(seeds, K, axis=0)  # seed-major
        lo = np.tile(self.lbg0[: self.nf], (K * S, 1))
        hi = np.tile(self.ubg0[: self.nf], (K * S, 1))
        TT = np.tile(self.T, (S, 1))
        lo[:, self.rows] = TT
        hi[:, self.rows] = TT
        DLo, DHi = ca.DM(lo.T), ca.DM(hi.T)
        Qh, _ = nlp.mapped(nlp.unrolled("project", 2 * PROJECTION_STEPS), K * S)(ca.DM(Q0.T), self.p, DLo, DHi, v.lbx, v.ubx)
        Qd, viol = nlp.mapped(nlp.descent(), K * S)(Qh, self.p, DLo, DHi, v.lbx, v.ubx)
        Q, viol = np.asarray(Qd.full()).T, np.asarray(viol.full()).ravel()
        mob, inner = nlp.mapped(nlp.screen, K * S)(ca.DM(Q.T), self.p)
        mob = np.asarray(mob.full()).ravel()
        inner = np.asarray(inner.full()).T.reshape(K * S, -1)
        # candidates are ranked if nearly feasible (IPOPT finishes them) ...
        near = viol <= SCREEN_TOL
        if len(v.internal_limits):
            near &= np.all(inner <= 1.0 + SCREEN_TOL, axis=1)
        self.score = np.where(near, mob, np.inf).reshape(S, K)
        # ... and may stand as an answer only if feasible
        exact = (viol <= 1e-9) & (np.all(inner <= 1.0 + 1e-9, axis=1) if len(v.internal_limits) else True)
        self.exact = exact.reshape(S, K)
        self.least = viol.reshape(S, K)
        self.qs = Q.reshape(S, K, -1)
        self.period = np.where(v.continuous | np.array([t == "revolute" for t in self.model.all_joint_types]), 2 * math.pi, np.inf)

    def bounds(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The constraint bounds with the contact pinned at point k.

        Parameters
        ----------
        k : int
            The point's index.

        Returns
        -------
        lbg, ubg : ndarray
            Lower and upper bounds of the constraint rows.
        """
        lbg, ubg = self.lbg0.copy(), self.ubg0.copy()
        lbg[self.rows] = self.T[k]
        ubg[self.rows] = self.T[k]
        return lbg, ubg

    def neighbour_candidate(self, k: int, j: int):
        """The answer at point j carried to point k (projected, then moved downhill).

        Parameters
        ----------
        k : int
            The point to solve.
        j : int
            The solved point.

        Returns
        -------
        (ndarray, float) or None
            (q, objective), or None when the carried posture is not feasible.
        """
        lbg, ubg = self.bounds(k)
        Q, vn, fn, inner_n = self.nlp.each(self.follow, self.out_q[j][None, :], self.p, lbg[: self.nf], ubg[: self.nf], self.v.lbx, self.v.ubx)
        if vn[0] > 1e-9 or (inner_n.size and inner_n.max() > 1.0 + 1e-9):
            return None
        return Q[0], float(fn[0])

    def polish_at(self, k: int, cands) -> None:
        """IPOPT from each candidate; keep the best answer at point k.

        Never worse than a feasible candidate.

        Parameters
        ----------
        k : int
            The point's index.
        cands : list of (ndarray, float)
            (q, screened objective or inf) per candidate.
        """
        lbg, ubg = self.bounds(k)
        fx = FixedInputs(self.nlp, self.v, self.p, lbg, ubg)
        for q0, f0 in cands:
            run = self.opt._run(fx, q0, 0, "seed", q0, polish=True)
            self.iters[k] += run.iterations
            self.last_status[k], self.last_viol[k] = run.status, run.violation
            if run.success and run.objective < self.out_f[k]:
                self.out_q[k], self.out_f[k] = run.q, run.objective
            if np.isfinite(f0) and f0 < self.out_f[k]:
                self.out_q[k], self.out_f[k] = q0, f0  # never worse than a feasible candidate

    def nearest(self, k: int, idx: np.ndarray) -> int | None:
        """The nearest solved point to point k among ``idx``, within ``NEIGHBOUR_RADIUS``.

        Parameters
        ----------
        k : int
            The point's index.
        idx : ndarray of int
            Candidate indices.

        Returns
        -------
        int or None
            The index, or None when none is solved and near.
        """
        idx = idx[np.isfinite(self.out_f[idx])]
        if idx.size == 0:
            return None
        d = np.sum((self.T[idx] - self.T[k]) ** 2, axis=1)
        i = int(np.argmin(d))
        return int(idx[i]) if d[i] <= NEIGHBOUR_RADIUS**2 else None

    def forward(self, polish: int, trust_screen: bool, neighbours: bool) -> None:
        """In the order given: the screened candidates, and the nearest point solved before.

        Parameters
        ----------
        polish : int
            Candidates IPOPT polishes per point at most.
        trust_screen : bool
            Report a point no screened candidate reaches unreachable at once (else IPOPT tries it
            from the least violating seed).
        neighbours : bool
            Also carry the answer at the nearest point solved before.
        """
        for k in range(self.K):
            col = self.score[:, k]
            picks = distinct_picks(self.qs[:, k], col, polish, self.period) if np.isfinite(col).any() else []
            # a further basin is polished only if it screened close to the best (a near tie between branches)
            picks = [i for i in picks if col[i] <= col[picks[0]] + POLISH_MARGIN * abs(col[picks[0]]) + 1e-12]
            cands = [(self.qs[i, k], col[i] if self.exact[i, k] else math.inf) for i in picks]
            j = self.nearest(k, np.arange(max(0, k - NEIGHBOUR_WINDOW), k)) if neighbours else None
            nb = self.neighbour_candidate(k, j) if j is not None else None
            if nb is not None and (not cands or nb[1] < np.nanmin(col) - 1e-12):
                cands = [nb] + cands[: max(0, polish - 1)]
            if not cands:
                if trust_screen:
                    self.screened_out[k] = True
                    continue
                cands = [(self.qs[int(np.argmin(self.least[:, k])), k], math.inf)]
            self.polish_at(k, cands)

    def backward(self) -> None:
        """The nearest point after, where the forward pass could not look; re-polished where better."""
        out_f = self.out_f
        for k in range(self.K - 1, -1, -1):
            if self.screened_out[k]:
                continue
            j = self.nearest(k, np.arange(k + 1, min(self.K, k + 1 + NEIGHBOUR_WINDOW)))
            nb = self.neighbour_candidate(k, j) if j is not None else None
            if nb is not None and nb[1] < out_f[k] - 1e-12 * max(1.0, abs(out_f[k])):
                self.polish_at(k, [nb])

    def result(self, t0: float) -> PointsResult:
        """The answers as a result.

        Parameters
        ----------
        t0 : float
            ``time.perf_counter()`` at the start of the call.

        Returns
        -------
        PointsResult
            Per point: every joint, success, F_imp (N s), IPOPT status, reason, iterations; and the seconds.
        """
        v, K, sing = self.v, self.K, self.opt.sing_mobility
        imp = np.full(K, np.nan)
        ok = np.zeros(K, dtype=bool)
        status, reason = [], []
        cimp = (1 + v.restitution) * v.speed
        for k in range(K):
            f = self.out_f[k]
            status.append(self.last_status[k] or ("not_screened" if self.screened_out[k] else ""))
            if np.isfinite(f):
                self.out_q[k] = v.wrap(self.out_q[k])
                ok[k] = True
                imp[k] = math.inf if (f <= sing and v.inv_mass == 0) else (cimp / v.inv_mass if f <= sing else cimp / (f + v.inv_mass))
                reason.append("")
            elif self.screened_out[k]:
                reason.append(f"none of {self.S} screening seeds reaches this point within the constraints")
            else:
                reason.append(f"no posture within the constraints reaches this point (IPOPT: {self.last_status[k]}; "
                              f"least violation {self.last_viol[k]:.3g})")
        return PointsResult(self.T, self.out_q, ok, imp, status, reason, self.iters, time.perf_counter() - t0)
