"""StrokeOptimizer: the best height and postures for a whole sawing stroke (the paper's optimal sawing region).

The contact runs through K points on a line; the height and a posture per point are the
variables of one IPOPT problem (:class:`_StrokeNLP`), maximising the mean or the minimum F_imp
(eq. 19) along it, with optional bounds on the posture change between neighbouring points.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from impulsekit.core.angles import wrap_to_pi
from impulsekit.core.buffers import dm_to_array
from impulsekit.core.errors import InputError
from impulsekit.core.halton import halton
from impulsekit.model import Model
from impulsekit.optimize.bounds import active_side, bound_scale, bound_violation
from impulsekit.optimize.messages import count_summary, format_vector
from impulsekit.optimize.posture_optimizer import PostureOptimizer
from impulsekit.optimize.problem import ParameterVector, posture_expressions
from impulsekit.optimize.regions import Constraints, Point, float_tuple
from impulsekit.optimize.results import ActiveConstraint, StrokeResult
from impulsekit.optimize.settings import FEAS_TOL, IPOPT_OPTIONS, OK_STATUSES, PROJECTION_STEPS
from impulsekit.optimize.starts import seed_postures
from impulsekit.optimize.task import NLPStructure, NLPValues, resolve_task, unit_vector
from impulsekit.planes import stroke_axes

log = logging.getLogger(__name__)


class _StrokeNLP:
    """Variables z = [height, q_1 .. q_K (, s)]; rows per point (closure, contact on the line, tool,
    internal), then the posture changes q_{k+1} - q_k, then (objective "min") den_k - s <= 0."""

    def __init__(self, model: Model, st: NLPStructure, K: int, objective: str, steps: bool, options: dict):
        self.model, self.st, self.K, self.objective = model, st, K, objective
        N, m = model.n_joints, model.task_dim
        h = ca.SX.sym("height")
        Q = ca.SX.sym("q", N, K)
        pv = ParameterVector()
        syms, self.p_slices, par = pv.symbols, pv.slices, pv.add

        n_par = par("direction", m)
        speed, e, inv = par("speed", 1), par("restitution", 1), par("workpiece_inverse_mass", 1)
        sk = par("stroke_positions", K)
        origin, axis, normal = par("origin", m), par("axis", m), par("normal", m)
        tref = par("tool_reference", 1 if model.planar else 3) if st.tool else None
        taxis = par("tool_axis", m) if (st.tied or st.tool == "cone") else None
        lim2 = par("internal_limits", len(st.internal)) if st.internal else None
        P = ca.vertcat(*syms)
        rows, self.row_kinds, dens, imps, ns = [], [], [], [], []
        for k in range(K):
            ex = posture_expressions(model, st, Q[:, k], n_par, speed, e, inv, tref, taxis, lim2)
            if "closure" in ex:
                rows.append(ex["closure"])
                self.row_kinds += [("closure", k, i) for i in range(ex["closure"].numel())]
            rows.append(ex["x"] - (origin + sk[k] * axis + h * normal))
            self.row_kinds += [("point", k, i) for i in range(m)]
            if st.tool:
                rows.append(ex["tool"])
                self.row_kinds.append(("tool", k, 0))
            for i, r in enumerate(ex["internal"]):
                rows.append(r)
                self.row_kinds.append(("internal", k, i))
            dens.append(ex["mobility"] + inv)
            imps.append(ex["impulse"])
            ns.append(ex["n"])
        if steps:
            for k in range(K - 1):
                rows.append(Q[:, k + 1] - Q[:, k])
                self.row_kinds += [("step", k, j) for j in range(N)]
        den = ca.vertcat(*dens)
        zs = [h, ca.vec(Q)]
        if objective == "mean":
            # mean F_imp / ((1+e)|v|) = mean of 1/den: the reduced masses of arm and chip, kg
            f = -ca.sum1(1.0 / den) / K
        else:
            s = ca.SX.sym("s")
            zs.append(s)
            f = s  # min F_imp = (1+e)|v| / max den: minimise the largest denominator
            rows.append(den - s)
            self.row_kinds += [("epigraph", k, 0) for k in range(K)]
        z = ca.vertcat(*zs)
        g = ca.vertcat(*rows)
        self.n_z, self.n_g, self.n_p = z.numel(), g.numel(), P.numel()
        self.solver = ca.nlpsol(f"{model.name}_stroke", "ipopt", {"x": z, "p": P, "f": f, "g": g}, options)
        self.post = ca.Function("stroke_post", [z, P], [den, ca.vertcat(*imps), ca.horzcat(*ns), g])

    def pack(self, v: NLPValues, s: np.ndarray, origin, axis, normal) -> np.ndarray:
        p = np.zeros(self.n_p)
        sl = self.p_slices
        p[sl["direction"]] = v.direction
        p[sl["speed"]] = v.speed
        p[sl["restitution"]] = v.restitution
        p[sl["workpiece_inverse_mass"]] = v.inv_mass
        p[sl["stroke_positions"]] = s
        p[sl["origin"]], p[sl["axis"]], p[sl["normal"]] = origin, axis, normal
        if "tool_reference" in sl:
            p[sl["tool_reference"]] = v.tool_reference
        if "tool_axis" in sl:
            p[sl["tool_axis"]] = v.tool_axis
        if "internal_limits" in sl:
            p[sl["internal_limits"]] = v.internal_limits
        return p


class StrokeOptimizer:
    """The best height and postures for a whole sawing stroke (the paper's optimal sawing region).

    The contact runs through K points on a line, ``origin + s_k axis + height normal``; the
    height (within bounds) and a posture per point are the variables. The objective is the mean
    or the minimum F_imp over the points; the posture change between neighbouring points can be
    bounded per joint (``max_step``, rad or m), which keeps the stroke a smooth motion instead of
    a set of unrelated optima: by default (``"auto"``, :data:`AUTO_STEP`) every revolute joint's,
    so that the postures cannot jump from one branch to another between neighbouring points. Built once per (K, objective, constraint structure); IPOPT from
    ``starts`` deterministic seeds (a Halton height and posture each, carried along the line by
    Gauss-Newton projection point after point).

    Parameters
    ----------
    model : Model
        The loaded model.
    ipopt_options : dict, optional
        IPOPT options overriding the defaults.
    """

    def __init__(self, model: Model, ipopt_options: dict | None = None):
        self.model = model
        self.options = {**IPOPT_OPTIONS, **(ipopt_options or {})}
        self.posture = PostureOptimizer(model, ipopt_options)
        self._nlps: dict[tuple, _StrokeNLP] = {}

    def solve(
        self,
        s=(0.35, 0.65),
        points: int = 31,
        height=(-0.4, 0.4),
        constraints: Constraints | None = None,
        direction=None,
        speed: float = 0.6,
        workpiece_mass: float | str = "soft",
        restitution: float = 0.0,
        objective: str = "mean",
        max_step="auto",
        starts: int = 8,
        origin=None,
        axis=None,
        normal=None,
    ) -> StrokeResult:
        """Optimise a stroke.

        Parameters
        ----------
        s : (float, float) or array_like, shape (K,), default (0.35, 0.65)
            (s0, s1) with ``points`` points evenly between, or the K positions themselves, m along
            ``axis`` from ``origin``.
        points : int, default 31
            Points on the line when ``s`` is (s0, s1).
        height : (float, float), default (-0.4, 0.4)
            (lo, hi) bounds on the height, m (lo == hi: a given height).
        constraints : Constraints, optional
            Without a region (the stroke points fix the contact).
        direction : array_like or str, optional
            Contact direction (default: along the stroke, from the first point to the last), a
            vector, or "tool"/"-tool".
        speed : float, default 0.6
            Contact speed, m/s.
        workpiece_mass : float or str, default "soft"
            M_c, kg, or ``"soft"``, ``"hard"``, ``"wall"``.
        restitution : float, default 0.0
            Coefficient of restitution e in [0, 1] (eq. 12).
        objective : {"mean", "min"}, default "mean"
            Mean or minimum F_imp over the points.
        max_step : "auto" or float or array_like or None, default "auto"
            Bound on |q_{k+1} - q_k| per joint (a number for every joint, or one per joint), rad or m;
            ``"auto"``: :data:`AUTO_STEP` on the revolute joints; None: unbounded (the postures may
            then jump between neighbouring points: an xArm7 stroke swung 4.15 rad between two).
        starts : int, default 8
            Deterministic seeds.
        origin : array_like, shape (task_dim,), optional
            The line's origin, m; default the base origin.
        axis : array_like, shape (task_dim,), optional
            The stroke's direction (default the saw ``direction`` made orthogonal to the height
            axis, or +x made orthogonal to it when ``direction`` is None or "tool"); see
            :func:`impulsekit.planes.stroke_axes`. Normalised.
        normal : array_like, shape (task_dim,), optional
            The height axis, the direction the height is measured along (default up, -gravity: +y
            for the paper's planar arms, +z for a spatial arm with gravity -z). Normalised.

        Returns
        -------
        StrokeResult
            The height, postures per point, F_imp per point (N s) and the objective's value.

        Raises
        ------
        InputError
            If the constraints have a region, the objective is unknown, or the line is invalid.

        Examples
        --------
        A five-point stroke from x = 0.35 to 0.65 m, its height free in [-0.4, 0.4] m:

        >>> import numpy as np
        >>> import impulsekit as ik
        >>> from impulsekit.optimize import StrokeOptimizer
        >>> m = ik.load("human_arm")
        >>> res = StrokeOptimizer(m).solve(points=5, starts=2)
        >>> res.status, res.q.shape, round(res.height, 3)
        ('optimal', (5, 3), -0.161)
        >>> bool(np.allclose(m.contact_position(res.q), res.points, atol=1e-6))  # every posture on its point
        True
        """
        t0 = time.perf_counter()
        model = self.model
        m, N = model.task_dim, model.n_joints
        c = constraints or Constraints()
        if c.region is not None:
            raise InputError("stroke: the stroke points fix the contact; give constraints without a region")
        if objective not in ("mean", "min"):
            raise InputError(f"objective: expected mean or min, got {objective!r}")
        line = _Line.parse(s, points, height, origin, *stroke_axes(model, direction, axis, normal), m)
        if direction is None:
            direction = line.axis * (1.0 if line.s[-1] > line.s[0] else -1.0)
        v = resolve_task(model, c, direction, speed, workpiece_mass, restitution)
        steps = _max_step(max_step, N, model, abs(line.s[1] - line.s[0]) if line.s.size > 1 else 0.0)
        K = line.s.size
        key = (v.structure, K, objective, steps is not None)
        if key not in self._nlps:
            t1 = time.perf_counter()
            self._nlps[key] = _StrokeNLP(model, v.structure, K, objective, steps is not None, self.options)
            log.debug("%s: built the stroke NLP (%d points) in %.3f s", model.name, K, time.perf_counter() - t1)
        nlp = self._nlps[key]
        p = nlp.pack(v, line.s, line.origin, line.axis, line.normal)
        bounds = _bounds(nlp, v, K, line, objective, steps)
        S = max(1, int(starts))
        H, chain = self._starts(v, c, line, S, direction, speed, workpiece_mass, restitution)
        runs, best = self._run_starts(nlp, p, bounds, H, chain, objective, (1 + v.restitution) * v.speed)
        return self._result(nlp, v, p, line, steps, bounds, objective, runs, best, time.perf_counter() - t0)

    def _starts(self, v: NLPValues, c: Constraints, line: _Line, S: int, direction, speed, workpiece_mass, restitution):
        """A Halton height and posture per start, projected onto the first point, then carried along the
        line (each point's projection starts from the previous point's): heights (S,), postures (S, K, N)."""
        model = self.model
        m, N, K = model.task_dim, model.n_joints, line.s.size
        hs = halton(S, N + 1)
        H = line.lo + (line.hi - line.lo) * (0.05 + 0.9 * hs[:, 0]) if line.hi > line.lo else np.full(S, line.lo)
        lim = v.limits
        Q = seed_postures(lim[:, 0], lim[:, 1], S, 0, model.all_joint_types)
        vp = resolve_task(model, c.replace(region=Point(np.zeros(m))), direction, speed, workpiece_mass, restitution)
        pnlp = self.posture.nlp(vp.structure)
        pp = pnlp.pack(vp)
        plo, phi = pnlp.bounds_g(vp)
        rows = [i for i, (kind, _) in enumerate(pnlp.row_kinds) if kind == "region"]
        chain = np.zeros((S, K, N))
        for k in range(K):
            tgt = line.origin[None, :] + line.s[k] * line.axis[None, :] + H[:, None] * line.normal[None, :]
            lo = np.tile(plo[: pnlp.n_feas], (S, 1))
            hi = np.tile(phi[: pnlp.n_feas], (S, 1))
            lo[:, rows], hi[:, rows] = tgt, tgt
            Q, _ = pnlp.project(Q, pp, lo, hi, v.lbx, v.ubx, steps=PROJECTION_STEPS if k else 3 * PROJECTION_STEPS)
            chain[:, k] = Q
        return H, chain

    @staticmethod
    def _run_starts(nlp: _StrokeNLP, p, bounds, H, chain, objective: str, cimp: float):
        """One IPOPT solve per start: (summaries, (value, z, solver output, g) of the best or None)."""
        lbz, ubz, lbg, ubg = bounds
        runs, best = [], None
        args = {"p": ca.DM(p), "lbx": ca.DM(lbz), "ubx": ca.DM(ubz), "lbg": ca.DM(lbg), "ubg": ca.DM(ubg)}
        sx, sg = bound_scale(lbz, ubz), bound_scale(lbg, ubg)
        for i in range(len(H)):
            z0 = np.r_[H[i], chain[i].ravel()]
            if objective == "min":
                z0 = np.r_[z0, float(np.max(np.asarray(nlp.post(np.r_[z0, 0.0], p)[0].full())))]
            t = time.perf_counter()
            r = nlp.solver.call({"x0": ca.DM(z0), **args})
            dt = time.perf_counter() - t
            st = nlp.solver.stats()
            z, g = dm_to_array(r["x"]), dm_to_array(r["g"])
            viol = bound_violation(z, lbz, ubz, g, lbg, ubg, sx, sg)
            ok = st["return_status"] in OK_STATUSES and viol <= FEAS_TOL
            den = np.asarray(nlp.post(z, p)[0].full()).ravel()
            val = (cimp * float(np.mean(1.0 / den)) if objective == "mean" else cimp / float(np.max(den))) if ok else math.nan
            runs.append({"start": i, "status": st["return_status"], "success": bool(ok), "impulse": val if ok else None, "height0": float(H[i]),
                         "height": float(z[0]), "violation": viol, "iterations": int(st["iter_count"]), "seconds": dt})
            if ok and (best is None or val > best[0]):
                best = (val, z, r, g)
        return runs, best

    def _result(self, nlp: _StrokeNLP, v: NLPValues, p, line: _Line, steps, bounds, objective: str, runs: list[dict], best, seconds: float) -> StrokeResult:
        model = self.model
        m, N, sv, S = model.task_dim, model.n_joints, line.s, len(runs)
        K = sv.size
        cimp = (1 + v.restitution) * v.speed
        iters = sum(r["iterations"] for r in runs)
        task = {"direction": "tool" if v.structure.tied else v.direction.tolist(), "speed": v.speed, "restitution": v.restitution,
                "workpiece_mass": math.inf if v.inv_mass == 0 else 1.0 / v.inv_mass}
        cons = self.posture._describe(v)
        cons.update({"height": [line.lo, line.hi], "max_step": None if steps is None else steps.tolist(), "stroke": sv.tolist(),
                     "origin": line.origin.tolist(), "axis": line.axis.tolist(), "normal": line.normal.tolist()})
        if best is None:
            least = min(runs, key=lambda r: r["violation"])
            if all(r["violation"] > FEAS_TOL for r in runs):
                status = "infeasible"
                msg = (f"no stroke of {model.name} through {K} points from s = {sv[0]:g} to {sv[-1]:g} m at a height in [{line.lo:g}, {line.hi:g}] m "
                       f"satisfies the constraints ({cons['summary']}{'' if steps is None else f'; posture change <= {steps.tolist()}'}): "
                       f"IPOPT found none from any of {S} starts ({count_summary(r['status'] for r in runs)}); least violation {least['violation']:.3g}")
            else:
                status = "failed"
                msg = f"IPOPT did not converge from any of {S} starts ({count_summary(r['status'] for r in runs)})"
            return StrokeResult(model.name, model.joints, status, False, msg, objective, math.nan, math.nan, sv, np.full((K, m), np.nan),
                                np.full((K, N), np.nan), np.full(K, np.nan), np.full((K, m), np.nan), np.full((K - 1, N), np.nan), [], runs, iters,
                                seconds, task, cons)
        val, z, r, g = best
        h = float(z[0])
        Qr = z[1 : 1 + N * K].reshape(K, N)
        den, imps, ns, _ = nlp.post(z, p)
        den = np.asarray(den.full()).ravel()
        ns = np.asarray(ns.full()).T
        mob = den - v.inv_mass
        sing = mob <= self.posture.sing_mobility
        imp = np.where(sing, math.inf if v.inv_mass == 0 else cimp / max(v.inv_mass, 1e-300), cimp / den)
        pts = line.origin[None, :] + sv[:, None] * line.axis[None, :] + h * line.normal[None, :]
        change = np.diff(Qr, axis=0)
        cont = v.continuous
        change[:, cont] = wrap_to_pi(change[:, cont])
        if v.inv_mass == 0 and np.any(sing):
            status, success = "unbounded", False
            msg = (f"F_imp is unbounded: against a rigid wall the stroke passes a posture singular along n "
                   f"(point {int(np.argmax(sing))}, q = {format_vector(Qr[int(np.argmax(sing))])})")
            val = math.inf
        else:
            status, success = "optimal", True
            msg = (f"{objective} F_imp = {val:.6g} N s at height {h:.6g} m over {K} points "
                   f"(best of {sum(r['success'] for r in runs)} converged starts out of {S})")
        lbz, ubz, lbg, ubg = bounds
        lam_x, lam_g = dm_to_array(r["lam_x"]), dm_to_array(r["lam_g"])
        active = self._active(nlp, v, z, g, lbz, ubz, lbg, ubg, lam_x, lam_g, cimp, objective, val, K)
        return StrokeResult(model.name, model.joints, status, success, msg, objective, val, h, sv, pts, v.wrap(Qr), imp, ns, change, active,
                            runs, iters, seconds, task, cons)

    def _active(self, nlp, v, z, g, lbz, ubz, lbg, ubg, lam_x, lam_g, cimp, objective, val, K) -> list[ActiveConstraint]:
        """Active bounds; ``impulse_sensitivity`` is d(objective value)/d(bound), N s per unit."""
        model = self.model
        N = model.n_joints
        # d value / d f: mean -> value = -cimp f; min -> value = cimp / f
        dv_df = -cimp if objective == "mean" else -(val * val) / cimp
        out = []

        sd = active_side(lbz[0], ubz[0], z[0])
        if sd and sd != "equality":
            b = lbz[0] if sd == "lower" else ubz[0]
            out.append(ActiveConstraint(f"stroke height {'>=' if sd == 'lower' else '<='} {b:.6g} m", "stroke_height", sd, float(z[0]), float(b),
                                        float(lam_x[0]), float(-dv_df * lam_x[0])))
        for k in range(K):
            for j in range(N):
                i = 1 + k * N + j
                sd = active_side(lbz[i], ubz[i], z[i])
                if sd and sd != "equality":
                    b = lbz[i] if sd == "lower" else ubz[i]
                    out.append(ActiveConstraint(f"{model.joints[j]} {'>=' if sd == 'lower' else '<='} {b:.6g} at point {k}", "joint_limit", sd,
                                                float(z[i]), float(b), float(lam_x[i]), float(-dv_df * lam_x[i])))
        for r, (kind, k, i) in enumerate(nlp.row_kinds):
            if kind in ("closure", "point", "epigraph"):
                continue
            sd = active_side(lbg[r], ubg[r], g[r])
            if not sd or sd == "equality":
                continue
            b = lbg[r] if sd == "lower" else ubg[r]
            sens = -dv_df * lam_g[r]
            if kind == "step":
                name, k2, val_r, b_r = f"posture change of {model.joints[i]} from point {k} to {k + 1} {'>=' if sd == 'lower' else '<='} {b:.6g}", \
                    "posture_change", g[r], b
            elif kind == "tool":
                name, k2, val_r, b_r = f"tool at point {k} at its bound", "tool", g[r], b
            else:
                j, what = v.structure.internal[i]
                lim = math.sqrt(v.internal_limits[i])
                name, k2, val_r, b_r = f"|internal {what} at {model.joints[j]}| <= {lim:.6g} at point {k}", f"internal_{what}", lim * math.sqrt(max(g[r], 0)), lim
                sens = sens * 2 / lim
            out.append(ActiveConstraint(name, k2, sd, float(val_r), float(b_r), float(lam_g[r]), float(sens)))
        return out


@dataclass(frozen=True)
class _Line:
    """The stroke's line: positions s (K,) along ``axis`` from ``origin``, the height measured along
    ``normal`` within [lo, hi], m."""

    s: np.ndarray
    origin: np.ndarray
    axis: np.ndarray
    normal: np.ndarray
    lo: float
    hi: float

    @classmethod
    def parse(cls, s, points, height, origin, axis, normal, m: int) -> _Line:
        sv = np.asarray(s, dtype=float).reshape(-1)
        if sv.size == 2 and points is not None:
            if not int(points) >= 2:
                raise InputError(f"points: expected at least 2 stroke points, got {points}")
            if not (np.all(np.isfinite(sv)) and sv[0] != sv[1]):
                raise InputError(f"stroke: expected two different finite ends, got {sv.tolist()}")
            sv = np.linspace(sv[0], sv[1], int(points))
        if sv.size < 2 or not np.all(np.isfinite(sv)):
            raise InputError(f"stroke: expected at least 2 finite stroke positions, got {sv.tolist()}")
        o = np.zeros(m) if origin is None else np.asarray(float_tuple(origin, "origin", m))
        ax, nm = unit_vector(axis, m, "axis"), unit_vector(normal, m, "normal")
        hlo, hhi = float_tuple(height, "height", 2)
        if not hlo <= hhi:
            raise InputError(f"height: expected lo <= hi, got {hlo:g} and {hhi:g}")
        return cls(sv, o, ax, nm, hlo, hhi)


AUTO_STEP = (math.pi / 4, 10.0)
"""``max_step="auto"``: a revolute joint turns at most max(pi/4 rad, 10 rad/m x the point spacing)
between neighbouring points (a turn of pi/4 moves a point 0.1 m from its axis by 8 cm, several
spacings; a continuous stroke stays well within it, a jump to another branch of the inverse
kinematics, a flipped elbow or a yaw turned by pi, does not). Prismatic joints are left free."""


def _max_step(max_step, N: int, model: Model | None = None, spacing: float = 0.0) -> np.ndarray | None:
    """The bound on |q_{k+1} - q_k| per joint, or None."""
    if max_step is None:
        return None
    if isinstance(max_step, str):
        if max_step != "auto":
            raise InputError(f"max_step: expected 'auto', None or positive bounds, got {max_step!r}")
        step = max(AUTO_STEP[0], AUTO_STEP[1] * spacing)
        steps = np.array([step if t in ("revolute", "continuous") else np.inf for t in model.all_joint_types])
        return steps if np.isfinite(steps).any() else None
    steps = np.broadcast_to(np.asarray(max_step, dtype=float), (N,)) if np.ndim(max_step) == 0 else np.asarray(max_step, dtype=float)
    if steps.shape != (N,) or np.any(np.isnan(steps)) or np.any(steps <= 0):
        raise InputError(f"max_step: expected a positive bound for every joint ({N}), got {np.asarray(max_step).tolist()}")
    return steps


def _bounds(nlp: _StrokeNLP, v: NLPValues, K: int, line: _Line, objective: str, steps):
    """(lbz, ubz, lbg, ubg) of the stroke NLP."""
    lbz = np.r_[line.lo, np.tile(v.lbx, K)]
    ubz = np.r_[line.hi, np.tile(v.ubx, K)]
    if objective == "min":
        lbz, ubz = np.r_[lbz, 0.0], np.r_[ubz, np.inf]
    lbg, ubg = [], []
    for kind, _k, i in nlp.row_kinds:
        if kind in ("closure", "point"):
            lbg.append(0.0)
            ubg.append(0.0)
        elif kind == "tool":
            lbg.append(v.tool_lo)
            ubg.append(v.tool_hi)
        elif kind == "internal":
            lbg.append(-np.inf)
            ubg.append(1.0)
        elif kind == "step":
            lbg.append(-steps[i])
            ubg.append(steps[i])
        else:  # epigraph
            lbg.append(-np.inf)
            ubg.append(0.0)
    return lbz, ubz, np.asarray(lbg), np.asarray(ubg)
