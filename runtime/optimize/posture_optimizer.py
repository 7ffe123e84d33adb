"""PostureOptimizer: maximise F_imp (eq. 19) over the posture of one model, multi-start IPOPT.

Feasible Halton starts (batched projection and screening descent, :mod:`impulsekit.optimize.problem`),
one IPOPT solve per start, the best converged answer with its active constraints, multipliers
and impulse sensitivities; a rigid-wall optimum near a singular posture is checked for an
unbounded F_imp. Many pinned points at once: :mod:`impulsekit.optimize.pinned_points`.
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np

from impulsekit.core.angles import wrap_to_pi
from impulsekit.core.errors import InputError
from impulsekit.model import SINGULAR_RATIO, Model
from impulsekit.optimize.bounds import active_side
from impulsekit.optimize.messages import count_summary, format_vector
from impulsekit.optimize.pinned_points import PinnedPoints
from impulsekit.optimize.problem import FixedInputs, Problem, ProblemInstance
from impulsekit.optimize.regions import Constraints, Region
from impulsekit.optimize.results import ActiveConstraint, OptimizationResult, PointsResult, StartResult
from impulsekit.optimize.settings import (
    DESCEND_STARTS,
    FEAS_TOL,
    IPOPT_OPTIONS,
    OK_STATUSES,
    SCREEN_TOL,
    SEED_POOL,
    SUSPECT_SINGULAR,
)
from impulsekit.optimize.starts import distinct_optima
from impulsekit.optimize.task import NLPStructure, NLPValues, resolve_task
from impulsekit.optimize.task_keys import immutable, json_copy, task_key

log = logging.getLogger(__name__)

TASK_CACHE = 64
"""solve: resolved tasks remembered per optimiser (the oldest is dropped beyond this)."""




class PostureOptimizer:
    """Maximise F_imp over the posture of one model (see the module docstring).

    The IPOPT problem is built at the first solve of each constraint structure and cached:
    solving again with another direction, speed, mass, region or bound values reuses it.

    Parameters
    ----------
    model : Model
        The loaded model.
    ipopt_options : dict, optional
        IPOPT options overriding :data:`impulsekit.optimize.settings.IPOPT_OPTIONS`.
    """

    def __init__(self, model: Model, ipopt_options: dict | None = None):
        self.model = model
        self.options = {**IPOPT_OPTIONS, **(ipopt_options or {})}
        self._nlps: dict[NLPStructure, Problem] = {}
        self.sing_mobility = 1.0 / (model.total_mass * SINGULAR_RATIO)
        self._spec_limits = np.array(model.joint_limits, dtype=float)
        self._tasks: dict[tuple, ProblemInstance] = {}
        self._last_task: tuple | None = None

    def nlp(self, st: NLPStructure) -> Problem:
        """The posture NLP for a constraint structure, built on first use.

        Parameters
        ----------
        st : NLPStructure
            The constraint structure (:func:`~impulsekit.optimize.task.resolve_task`).

        Returns
        -------
        Problem
            The problem (cached per structure).
        """
        if st not in self._nlps:
            t0 = time.perf_counter()
            self._nlps[st] = Problem(self.model, st, self.options)
            log.debug("%s: built the posture NLP for %s in %.3f s", self.model.name, st, time.perf_counter() - t0)
        return self._nlps[st]

    # -------------------------------------------------------------- one problem, multi-start
    def solve(
        self,
        constraints: Constraints | None = None,
        direction="x",
        speed: float = 0.6,
        workpiece_mass: float | str = "soft",
        restitution: float = 0.0,
        starts: int = 16,
        initial=None,
        skip: int = 0,
    ) -> OptimizationResult:
        """Maximise F_imp (eq. 19) under ``constraints`` from ``starts`` Halton seeds (and ``initial`` postures).

        Parameters
        ----------
        constraints : Constraints, optional
            Region of the contact point, joint bounds, tool axis, ... (default: joint limits only).
        direction : array_like or str, default "x"
            Contact direction n in the base frame: a vector (normalised here), ``"+x"``/``"-y"``/...,
            or ``"tool"``/``"-tool"``: n is the tool axis (``constraints.tool_axis``) at the posture.
        speed : float, default 0.6
            |v_I| along n, m/s.
        workpiece_mass : float or str, default "soft"
            M_c in kg, ``"soft"``, ``"hard"`` or ``"wall"`` (inf), eq. (13).
        restitution : float, default 0.0
            Coefficient of restitution e.
        starts : int, default 16
            Number of Halton seeds.
        initial : array_like, shape (K, n_joints), optional
            Postures tried first (warm starts), every joint, rad or m.
        skip : int, default 0
            Halton points to skip (a different deterministic seed set).

        Returns
        -------
        OptimizationResult
            The best converged answer (posture, impulse in N s, contact point in m), its active
            constraints, multipliers and sensitivities, and every start's outcome.

        Raises
        ------
        InputError
            A negative number of starts, no start at all, or malformed ``initial`` postures.

        Examples
        --------
        >>> import impulsekit as ik
        >>> from impulsekit.optimize.posture_optimizer import PostureOptimizer
        >>> from impulsekit.optimize.regions import Box, Constraints
        >>> m = ik.load("human_arm")
        >>> res = PostureOptimizer(m).solve(Constraints(region=Box((0.35, -0.4), (0.65, 0.4))), workpiece_mass="soft", starts=4)
        >>> res.success, res.q.shape
        (True, (3,))
        >>> abs(res.impulse - m.impulse(res.q, (1, 0), workpiece_mass="soft")) < 1e-6  # the optimum's own F_imp
        True
        >>> bool(0.35 - 1e-6 <= res.contact_point[0] <= 0.65 + 1e-6)  # inside the box
        True
        """
        t0 = time.perf_counter()
        task = self._task(constraints, direction, speed, workpiece_mass, restitution)
        v, nlp, p, lbg, ubg, fixed = task.values, task.nlp, task.p, task.lbg, task.ubg, task.fixed
        starts = int(starts)
        if starts < 0:
            raise InputError(f"starts: expected a non-negative number of starts, got {starts}")
        N = self.model.n_joints
        nw = 0
        if initial is not None:
            warm = np.atleast_2d(np.asarray(initial, dtype=float))
            if warm.size and (warm.shape[1] != N or not np.all(np.isfinite(warm))):
                raise InputError(f"initial: expected finite postures of every joint ({N}), got shape {warm.shape}")
            nw = len(warm) if warm.size else 0
        if starts + nw == 0:
            raise InputError("starts: expected at least one start")
        lo_f, hi_f = task.lo_f, task.hi_f
        # feasible seeds: of SEED_POOL times as many Halton points as starts, keep the first
        # ``starts`` that the projection takes onto the feasible set (in Halton order), then the
        # least violating ones if too few did
        pool = task.seeds(SEED_POOL * starts, int(skip)) if starts else np.zeros((0, N))
        cand = np.concatenate((np.clip(v.wrap(warm), v.limits[:, 0], v.limits[:, 1]), pool)) if nw else pool
        # the projection is per posture (a mapped function): project the warm starts and the first
        # ``starts`` Halton points, and the rest of the pool only when too few of those got there
        head = nw + min(starts, len(pool))
        if head == 1 and nw == 0:  # one Halton start: the pool's points projected one by one, the first that projects to IPOPT
            tried = []
            for k in range(len(pool)):
                x1, viol1 = task.project_one(pool[k])
                tried.append((viol1, k, x1))
                if viol1 <= SCREEN_TOL:
                    break
            else:  # none did: the least violating (the first of equals)
                viol1, k, x1 = min(tried, key=lambda t: t[:2])
            run = self._run(fixed, x1, 0, "seed", pool[k])
            return self._result(nlp, v, p, lbg, ubg, [run], time.perf_counter() - t0, task)
        Xp, viol = nlp.project(cand[:head], p, lo_f, hi_f, v.lbx, v.ubx)
        if max(viol[nw:].tolist(), default=0.0) <= SCREEN_TOL:  # every start projected: all kept, in order
            seeds, X0 = cand[:head], Xp
        else:
            if head < len(cand) and np.count_nonzero(viol[nw:] <= SCREEN_TOL) < starts:
                Xr, vr = nlp.project(cand[head:], p, lo_f, hi_f, v.lbx, v.ubx)
                Xp, viol = np.concatenate((Xp, Xr)), np.concatenate((viol, vr))
            vp = viol[nw:]
            near = vp <= SCREEN_TOL
            order = np.concatenate((np.flatnonzero(near), np.argsort(np.where(near, np.inf, vp), kind="stable")))
            take = nw + np.array(list(dict.fromkeys(order.tolist()))[:starts], dtype=int)
            pick = np.concatenate((np.arange(nw), take))
            seeds, X0 = cand[pick], Xp[pick]
        origins = ["warm"] * nw + ["seed"] * (len(X0) - nw)
        if DESCEND_STARTS and len(X0) > 1:  # pays for itself in IPOPT iterations when batched over several starts
            X0 = nlp.each(nlp.descent(), X0, p, lo_f, hi_f, v.lbx, v.ubx)[0]
        runs = [self._run(fixed, X0[i], i, origins[i], seeds[i]) for i in range(len(X0))]
        return self._result(nlp, v, p, lbg, ubg, runs, time.perf_counter() - t0, task)

    def _task(self, constraints, direction, speed, workpiece_mass, restitution) -> ProblemInstance:
        """The resolved task and everything of a solve that does not depend on the starts, remembered per task.

        The task's inputs are keyed by value (:func:`~impulsekit.optimize.task_keys.task_key`);
        inputs that cannot be keyed (e.g. limits given as an array) are resolved each time.
        """
        parts = (constraints, direction, speed, workpiece_mass, restitution)
        last = self._last_task
        if last is not None:  # the very objects of the last solve, all immutable
            a = last[0]
            if a[0] is constraints and a[1] is direction and a[2] is speed and a[3] is workpiece_mass and a[4] is restitution:
                return last[1]
        key = task_key(*parts)
        task = self._tasks.get(key) if key is not None else None
        if task is None:
            v = resolve_task(self.model, constraints, direction, speed, workpiece_mass, restitution)
            task = ProblemInstance(self.nlp(v.structure), v, self.model.all_joint_types)
            if key is not None:
                if len(self._tasks) >= TASK_CACHE:
                    self._tasks.pop(next(iter(self._tasks)))
                self._tasks[key] = task
        self._last_task = (parts, task) if key is not None and immutable(parts) else None
        return task

    def _run(self, fx: FixedInputs, x0, index: int, origin: str, q_seed, polish: bool = False) -> StartResult:
        """One IPOPT solve from ``x0``; success also needs the answer to satisfy every bound (``FEAS_TOL``).

        ``polish``: with the polishing solver (:attr:`Problem.polish_buffered`), for starts already screened.
        """
        solver = fx.nlp.polish_buffered if polish else fx.nlp.solve_buffered
        x0 = np.asarray(x0, dtype=float)
        t = time.perf_counter()
        q, f, g, lam_x, lam_g, _ = solver(x0, *fx.inputs, None, None)
        dt = time.perf_counter() - t
        st = solver.stats()
        f = float(f[0])
        viol = fx.violation(q, g)
        status = st["return_status"]
        ok = status in OK_STATUSES and viol <= FEAS_TOL and math.isfinite(f)
        den = f + fx.inv_mass
        imp = fx.c / den if den > 0 else math.inf
        return StartResult(index, origin, status, ok, imp, f, viol, int(st["iter_count"]), dt, np.array(q_seed, dtype=float),
                           fx.values.wrap_own(q) if fx.wraps else q, g, lam_x, lam_g, x0)

    def _result(self, nlp: Problem, v: NLPValues, p, lbg, ubg, runs: list[StartResult], seconds: float,
                prepared: ProblemInstance | None = None) -> OptimizationResult:
        model = self.model
        if len(runs) == 1:  # one start
            ok, iters = ([runs[0]] if runs[0].success else []), runs[0].iterations
        else:
            ok, iters = [r for r in runs if r.success], sum(r.iterations for r in runs)
        if ok:
            best = ok[0] if len(ok) == 1 else min(ok, key=lambda r: r.objective)
            c = (1 + v.restitution) * v.speed
            if v.inv_mass != 0.0 or best.objective * model.total_mass > SUSPECT_SINGULAR:  # not against a wall near a singular posture
                return self._answer(nlp, v, p, lbg, ubg, runs, ok, best, c, iters, seconds, prepared)
        task, cons = self._descriptions(v, prepared)
        if not ok:
            least = min(runs, key=lambda r: r.violation)
            stats = count_summary(r.status for r in runs)
            if all(r.violation > FEAS_TOL for r in runs):
                status = "infeasible"
                msg = (f"no posture of {model.name} satisfies the constraints ({cons['summary']}): IPOPT found none from any of "
                       f"{len(runs)} starts ({stats}); the least violation was {least.violation:.3g} at q = {format_vector(least.q)}")
            else:
                status = "failed"
                msg = f"IPOPT did not converge from any of {len(runs)} starts ({stats}); the problem may be badly posed"
            return OptimizationResult.failed(model=model.name, joints=model.joints, task_dim=model.task_dim, status=status, message=msg,
                                             starts=runs, iterations=iters, seconds=seconds, task=task, constraints=cons)
        mob, x, orient, n, fint, mint = self._post(nlp, best.q, p)
        den = mob + v.inv_mass
        singular = mob <= self.sing_mobility
        if v.inv_mass == 0.0 and not singular and mob * self.model.total_mass <= SUSPECT_SINGULAR and not v.structure.internal:
            # IPOPT slows down on the degenerate minimum mob = 0; settle whether a singular
            # posture is feasible by Gauss-Newton on [constraint violation; G^T n] = 0
            qs, vs = nlp.project(best.q[None, :], p, lbg[: nlp.n_feas], ubg[: nlp.n_feas], v.lbx, v.ubx, steps=30, kind="singular")
            ms = float(nlp.post_buffered(qs[0], p)[0][0])
            if vs[0] <= FEAS_TOL and ms <= self.sing_mobility:
                best = StartResult(best.index, best.origin, best.status, True, math.inf, ms, float(vs[0]), best.iterations, best.seconds,
                                   best.q0, qs[0], best.g, best.lam_x, best.lam_g, best.x0)
                mob, x, *_ = self._post(nlp, best.q, p)
                singular = True
        if singular and v.inv_mass == 0.0:
            status, success, imp = "unbounded", False, math.inf
            msg = (f"F_imp is unbounded: against a rigid wall (M_c = inf) the arm reaches a posture singular along n "
                   f"within the constraints (q = {format_vector(best.q)}, contact at {format_vector(x)} m), where its effective mass along n is infinite")
        else:
            status, success = "optimal", True
            imp = c / den  # singular with a workpiece: den = 1/M_c, the workpiece alone takes the blow
            msg = f"F_imp = {imp:.6g} N s at q = {format_vector(best.q)} (best of {len(ok)} converged starts out of {len(runs)})"
        meff = math.inf if singular else 1.0 / mob
        active = self._active(nlp, v, best.q, best.g, best.lam_x, best.lam_g, lbg, ubg, c, den)
        optima = distinct_optima(ok, model.all_joint_types)
        return OptimizationResult(model=model.name, joints=model.joints, status=status, success=success, message=msg, impulse=imp,
                                  q=best.q.copy(), contact_point=x, orientation=orient, direction=n, arm_effective_mass=meff, mobility=mob,
                                  internal_force=fint, internal_moment=mint, active_constraints=active, starts=runs, local_optima=optima,
                                  iterations=iters, seconds=seconds, task=task, constraints=cons)

    def _answer(self, nlp: Problem, v: NLPValues, p, lbg, ubg, runs: list[StartResult], ok: list[StartResult], best: StartResult,
                c: float, iters: int, seconds: float, prepared: ProblemInstance | None) -> OptimizationResult:
        """The optimal result of :meth:`_result` away from the rigid-wall singular case, its analysis deferred.

        The answer is the best start's own: its posture and IPOPT's objective n^T G I*^-1 G^T n
        there (the same expression :meth:`_post` evaluates). What only describes it (contact
        point, orientation, internal impulses, active constraints, local optima, message, task
        and constraints) is computed when first read (:meth:`OptimizationResult.deferred`).
        """
        model = self.model
        mob = best.objective
        den = mob + v.inv_mass
        singular = mob <= self.sing_mobility  # with a workpiece (den = 1/M_c): the workpiece alone takes the blow
        imp = c / den

        def fill() -> dict:
            _, x, orient, n, fint, mint = self._post(nlp, best.q, p)
            task, cons = self._descriptions(v, prepared)
            return {"message": f"F_imp = {imp:.6g} N s at q = {format_vector(best.q)} (best of {len(ok)} converged starts out of {len(runs)})",
                    "contact_point": x, "orientation": orient, "direction": n, "internal_force": fint, "internal_moment": mint,
                    "active_constraints": self._active(nlp, v, best.q, best.g, best.lam_x, best.lam_g, lbg, ubg, c, den),
                    "local_optima": distinct_optima(ok, model.all_joint_types), "task": task, "constraints": cons}

        return OptimizationResult.deferred(fill, model=model.name, joints=model.joints, status="optimal", success=True, impulse=imp,
                                           q=best.q.copy(), arm_effective_mass=math.inf if singular else 1.0 / mob, mobility=mob,
                                           starts=runs, iterations=iters, seconds=seconds)

    def _descriptions(self, v: NLPValues, prepared: ProblemInstance | None) -> tuple[dict, dict]:
        """The result's task and constraints descriptions; made once per task, each result gets its own copy."""
        if prepared is None:
            return self._task_dict(v), self._describe(v)
        if prepared.described is None:
            prepared.described = (self._task_dict(v), self._describe(v))
        return json_copy(prepared.described[0]), json_copy(prepared.described[1])

    @staticmethod
    def _task_dict(v: NLPValues) -> dict:
        return {"direction": "tool" if v.structure.tied else v.direction.tolist(), "speed": v.speed, "restitution": v.restitution,
                "workpiece_mass": math.inf if v.inv_mass == 0 else 1.0 / v.inv_mass}

    def _post(self, nlp: Problem, q: np.ndarray, p: np.ndarray) -> tuple:
        """At the answer: mobility (1/kg), contact point (m), orientation, direction n, |internal force| and |moment| per joint."""
        model = self.model
        mob, _, x, orient, n, fint, mint, _ = nlp.post_buffered(q, p)
        orient = wrap_to_pi(float(orient[0])) if model.planar else orient.reshape(3, 3, order="F")
        return float(mob[0]), x, orient, n, fint, mint

    def _active(self, nlp: Problem, v: NLPValues, q, g, lam_x, lam_g, lbg, ubg, c: float, den: float) -> list[ActiveConstraint]:
        model = self.model
        out: list[ActiveConstraint] = []
        scale = c / (den * den) if den > 0 else math.nan  # dF/d(bound) = c lam / den^2 (casadi: d f*/d bound = -lam)
        unit_j = ["rad" if t == "revolute" else "m" for t in model.all_joint_types]
        for i in range(model.n_joints):
            lo, hi, val = v.lbx[i], v.ubx[i], q[i]
            side = active_side(lo, hi, val)
            if side is None:
                continue
            b = lo if side != "upper" else hi
            sym = {"lower": ">=", "upper": "<=", "equality": "=="}[side]
            out.append(ActiveConstraint(f"{model.joints[i]} {sym} {b:.6g} {unit_j[i]}", "joint_limit", side, float(val), float(b), float(lam_x[i]),
                                        float(scale * lam_x[i])))
        for r, (kind, idx) in enumerate(nlp.row_kinds):
            lo, hi, val = lbg[r], ubg[r], g[r]
            side = active_side(lo, hi, val)
            if side is None:
                continue
            b = lo if side != "upper" else hi
            lam = float(lam_g[r])
            sens = scale * lam
            if kind == "closure":
                continue  # the loop closure holds at every posture: not a constraint a user set
            if kind == "region":
                sym = {"lower": ">=", "upper": "<=", "equality": "=="}[side]
                name, k2, val_r, b_r = f"{v.region_names[idx]} {sym} {b:.6g} m", "region", val, b
            elif kind == "tool":
                if v.structure.tool == "angle":
                    centre = float(v.tool_reference[0])
                    val_r, b_r = centre + val, centre + b
                    sym = {"lower": ">=", "upper": "<=", "equality": "=="}[side]
                    name = f"tool angle {sym} {b_r:.6g} rad"
                else:
                    val_r, b_r = math.degrees(math.acos(min(1.0, max(-1.0, val)))), math.degrees(math.acos(min(1.0, max(-1.0, b))))
                    name = f"tool axis within {b_r:.6g} deg of {v.tool_reference.tolist()}"
                    sens = -sens * math.sin(math.radians(b_r)) * math.pi / 180  # per degree of the cone's half angle
                k2 = "tool"
            else:
                j, what = v.structure.internal[idx]
                lim = math.sqrt(v.internal_limits[idx])
                val_r, b_r = lim * math.sqrt(max(val, 0.0)), lim
                name = f"|internal {what} at {model.joints[j]}| <= {lim:.6g} {'N s' if what == 'force' else 'N m s'}"
                k2 = f"internal_{what}"
                sens = sens * 2 / lim  # the row is |F|^2 / limit^2 <= 1: d row / d limit = -2 / limit at the bound
            out.append(ActiveConstraint(name, k2, side, float(val_r), float(b_r), lam, float(sens)))
        return out

    def _describe(self, v: NLPValues) -> dict:
        model = self.model
        parts = []
        spec = self._spec_limits
        lim = v.limits
        changed = [j for j in range(model.n_joints) if (lim[j, 0], lim[j, 1]) != (spec[j, 0], spec[j, 1])]
        parts.append("joint limits" + ("" if not changed else " (" + ", ".join(f"{model.joints[j]} {lim[j, 0]:g}..{lim[j, 1]:g}" for j in changed) + ")"))
        region = None if v.region is None else v.region.describe()
        if region is not None:
            parts.append(region)
        if v.structure.tool == "angle":
            parts.append(f"tool angle {v.tool_angle[0]:g}..{v.tool_angle[1]:g} rad")
        elif v.structure.tool == "cone":
            parts.append(f"tool axis within {math.degrees(math.acos(v.tool_lo)):g} deg of {v.tool_reference.tolist()}")
        for (j, what), lim2 in zip(v.structure.internal, v.internal_limits):
            parts.append(f"|internal {what} at {model.joints[j]}| <= {math.sqrt(lim2):g}")
        return {
            "summary": "; ".join(parts),
            "limits": [[float(a), float(b)] for a, b in v.limits],
            "region": region,
            "tool_angle": list(v.tool_angle) if v.tool_angle is not None else None,
            "internal": [{"joint": model.joints[j], "kind": what, "limit": math.sqrt(l2)} for (j, what), l2 in zip(v.structure.internal, v.internal_limits)],
        }


    # -------------------------------------------------------------- many pinned points
    def solve_points(
        self,
        targets,
        constraints: Constraints | None = None,
        direction="x",
        speed: float = 0.6,
        workpiece_mass: float | str = "soft",
        restitution: float = 0.0,
        screen: int = 24,
        trust_screen: bool = False,
        polish: int = 3,
        neighbours: bool = True,
    ) -> PointsResult:
        """The impulse-optimal posture with the contact pinned at each of many points.

        For every target, ``screen`` Halton seeds are projected onto the point and moved
        downhill along the feasible set in one batched call (:meth:`Problem.descent`). Then,
        in the order given (a map's points are neighbours in it), the answer at the nearest point
        already solved is carried over the same way, and IPOPT polishes the best candidate (and
        up to ``polish - 1`` distinct others, in other branches or basins, that screened within
        ``POLISH_MARGIN`` of it: near ties are settled by IPOPT, not by the screening). A backward pass carries every answer to the
        nearest later point too, and re-polishes where that is better: an optimum found at one
        point is not lost at its neighbours. The problem is built once.

        Parameters
        ----------
        targets : array_like, shape (K, task_dim)
            Contact points, base frame, m.
        constraints : Constraints, optional
            ``constraints.region`` must be None.
        direction : array_like or str, default "x"
            The contact direction n (see :func:`~impulsekit.optimize.task.resolve_task`).
        speed : float, default 0.6
            Contact speed, m/s.
        workpiece_mass : float or str, default "soft"
            M_c, kg, or ``"soft"``, ``"hard"``, ``"wall"``.
        restitution : float, default 0.0
            Coefficient of restitution e in [0, 1] (eq. 12).
        screen : int, default 24
            Halton seeds per point.
        trust_screen : bool, default False
            A point no candidate reaches is still tried by IPOPT from the least violating one,
            unless ``trust_screen`` (it is then reported unreachable at once).
        polish : int, default 3
            Candidates IPOPT polishes per point at most.
        neighbours : bool, default True
            Carry answers between neighbouring points (forward and backward passes).

        Returns
        -------
        PointsResult
            Per point: every joint, success, F_imp (N s), status and reason.

        Raises
        ------
        InputError
            If the constraints have a region or the targets are not finite points.

        Examples
        --------
        >>> import numpy as np
        >>> import impulsekit as ik
        >>> from impulsekit.optimize import PostureOptimizer
        >>> m = ik.load("human_arm")
        >>> pts = PostureOptimizer(m).solve_points(np.array([[0.45, -0.3], [0.55, -0.3]]))
        >>> pts.success.tolist(), pts.q.shape
        ([True, True], (2, 3))
        >>> bool(np.allclose(m.contact_position(pts.q), pts.targets, atol=1e-6))  # the contact on each point
        True
        """
        t0 = time.perf_counter()
        run = PinnedPoints(self, targets, constraints, direction, speed, workpiece_mass, restitution)
        run.screen(max(1, int(screen)))
        run.forward(polish, trust_screen, neighbours)
        if neighbours:
            run.backward()
        return run.result(t0)


def optimize(model: Model, *, region: Region | None = None, limits=None, tool_angle=None, tool_cone=None, tool_axis=None, internal=(),
             direction="x", speed: float = 0.6, workpiece_mass="soft", restitution: float = 0.0, starts: int = 16) -> OptimizationResult:
    """One-call posture optimisation (builds a :class:`PostureOptimizer`; keep one to re-solve fast).

    Parameters
    ----------
    model : Model
        The loaded model.
    region : Box or Polytope or Point, optional
        Where the contact may be, base frame, m.
    limits : array_like or dict, optional
        Joint limits overriding the spec's (see :func:`~impulsekit.optimize.task.resolve_limits`).
    tool_angle : (float, float), optional
        Planar: (lo, hi) bounds on the contact link's absolute angle, rad (see :class:`Constraints`).
    tool_cone : tuple, optional
        Spatial: (world axis (3,), max angle rad): the tool axis within that cone.
    tool_axis : array_like, optional
        The tool's axis in the contact link's frame (default its x axis).
    internal : sequence of InternalBound, default ()
        Bounds on internal impulses.
    direction : array_like or str, default "x"
        The contact direction n.
    speed : float, default 0.6
        Contact speed, m/s.
    workpiece_mass : float or str, default "soft"
        M_c, kg, or ``"soft"``, ``"hard"``, ``"wall"``.
    restitution : float, default 0.0
        Coefficient of restitution e in [0, 1] (eq. 12).
    starts : int, default 16
        Multistart seeds.

    Returns
    -------
    OptimizationResult
        The optimum and the local optima found.

    Examples
    --------
    The largest impulse with the contact pinned at a point of the paper's stroke:

    >>> import impulsekit as ik
    >>> from impulsekit.optimize import Point, optimize
    >>> m = ik.load("human_arm")
    >>> res = optimize(m, region=Point((0.5, -0.3)), workpiece_mass="soft", starts=4)
    >>> res.status, round(res.impulse, 4)
    ('optimal', 0.1942)
    >>> bool(abs(res.impulse - m.impulse(res.q, (1, 0), workpiece_mass="soft")) < 1e-9)  # F_imp at the optimum
    True
    """
    c = Constraints(limits=limits, region=region, tool_angle=tool_angle, tool_cone=tool_cone, tool_axis=tool_axis, internal=tuple(internal))
    return PostureOptimizer(model).solve(c, direction=direction, speed=speed, workpiece_mass=workpiece_mass, restitution=restitution, starts=starts)
