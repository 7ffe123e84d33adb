"""The posture problem of one model and one constraint structure, and one task's instance of it.

Three classes cross the modules of :mod:`impulsekit.optimize` (the posture optimiser, the
pinned points, the stroke optimiser), so they are public and documented here:

* :class:`Problem`: the casadi/IPOPT posture NLP of one model and one constraint
  *structure* (:class:`~impulsekit.optimize.task.NLPStructure`), built once and reused for
  every task of that structure. Built in SX from the loaded generated functions (exact
  derivatives for IPOPT): the objective n^T G I*^-1 G^T n (the denominator of eq. 19 without
  1/M_c), the feasibility rows (closure, region, tool, internal impulse), and, unrolled into
  casadi functions mapped over many postures, the Gauss-Newton projection onto the
  feasibility rows and the screening descent. The per-posture expressions are
  :func:`posture_expressions`, shared with the stroke NLP.
* :class:`ProblemInstance`: a :class:`Problem` with one task's *values* bound (the resolved
  :class:`~impulsekit.optimize.task.NLPValues`, the packed parameters, the bounds of the rows,
  the Halton seeds): what every solve of that task reuses.
* :class:`FixedInputs`: the solver inputs fixed for every start of one solve (parameters and
  bounds), with the bound scales the violation of each start's answer is measured against.

The names avoid the word *task*: it already means the user's contact task (direction, speed,
workpiece mass, restitution: :func:`~impulsekit.optimize.task.resolve_task` and the
``task`` of a result) and the module :mod:`~impulsekit.optimize.task`; a *problem* and its
*instance* are the optimisation's own words (the structure, and the structure with its data).
"""

from __future__ import annotations

import math
import os

import casadi as ca
import numpy as np

from impulsekit.core.angles import wrap_smooth
from impulsekit.core.buffers import BufferedFunction
from impulsekit.model import Model
from impulsekit.optimize.bounds import bound_scale
from impulsekit.optimize.settings import IPOPT_OPTIONS, POLISH_OPTIONS, PROJECTION_STEPS
from impulsekit.optimize.starts import seed_postures
from impulsekit.optimize.task import NLPStructure, NLPValues

_CSE = {"cse": True}
"""The unrolled projection and descent are built with common subexpressions merged (about 9 % fewer
instructions on the human arm; the same operations on the same values, so the same numbers)."""

THREADED_MAP = 1024
"""Mapped evaluations of at least this many postures (the screening of solve_points) run on every usable core."""


def _usable_cores() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _rotation(model: Model, orient):
    """Planar: the 2 x 2 rotation of the contact link from its angle; spatial: the 3 x 3 matrix itself."""
    if model.planar:
        th = orient[0, 0]
        return ca.vertcat(ca.horzcat(ca.cos(th), -ca.sin(th)), ca.horzcat(ca.sin(th), ca.cos(th)))
    return orient


class ParameterVector:
    """An NLP's parameter vector p, built block by block: each named block's symbol and its slice of p.

    Examples
    --------
    >>> pv = ParameterVector()
    >>> d, v = pv.add("direction", 2), pv.add("speed", 1)
    >>> pv.slices
    {'direction': slice(0, 2, None), 'speed': slice(2, 3, None)}
    """

    def __init__(self) -> None:
        self.symbols: list[ca.SX] = []
        self.slices: dict[str, slice] = {}
        self._size = 0

    def add(self, name: str, size: int) -> ca.SX:
        """A new block of ``size`` symbols named ``name``, appended to p.

        Parameters
        ----------
        name : str
            The block's name (its key in :attr:`slices`).
        size : int
            Its entries.

        Returns
        -------
        casadi.SX
            The block's symbols (a column).
        """
        s = ca.SX.sym(name, size)
        self.slices[name] = slice(self._size, self._size + size)
        self._size += size
        self.symbols.append(s)
        return s


class Problem:
    """The posture NLP for one model and one constraint structure, and its batched helpers.

    Built once per structure (:meth:`PostureOptimizer.nlp
    <impulsekit.optimize.posture_optimizer.PostureOptimizer.nlp>` caches it) and shared by
    every task of that structure: what changes between tasks is passed in ``p`` and the
    bounds, never rebuilt. The decision variables are every joint (a closed chain's closure is
    a constraint).

    Parameters ``p`` (in order): direction (m), speed, restitution, 1/M_c, region matrix A
    (k*m, column-major), tool reference (planar 1, spatial 3, if a tool bound), tool axis (m),
    squared internal-impulse limits (one per bound).
    Rows of ``g`` (in order): closure (closed chains), region (k), tool (1), internal (one per
    bound, |F_j|^2 / limit^2 <= 1: every row is then of order one).

    Parameters
    ----------
    model : Model
        The loaded model.
    st : NLPStructure
        The constraint structure (:func:`~impulsekit.optimize.task.resolve_task`).
    options : dict
        casadi ``nlpsol`` options of the IPOPT solver (see
        :data:`~impulsekit.optimize.settings.IPOPT_OPTIONS`).

    Attributes
    ----------
    model : Model
        The model.
    st : NLPStructure
        The structure.
    solver : casadi.Function
        The IPOPT ``nlpsol`` (x: every joint, p: the parameters above, f: n^T G I*^-1 G^T n, g: the rows).
    solve_buffered : BufferedFunction
        ``solver`` through its buffer: (x0, p, lbx, ubx, lbg, ubg, lam_x0, lam_g0) -> (x, f, g, lam_x, lam_g, lam_p).
    post : casadi.Function
        (q, p) -> mobility, impulse, contact point, orientation, direction, |internal force|
        and |moment| per joint, the rows g.
    post_buffered : BufferedFunction
        ``post`` through its buffer.
    screen : casadi.Function
        (q, p) -> mobility and the internal-impulse rows (the screening's objective and bounds).
    row_kinds : list of (str, int)
        Each row of g: ``("closure" | "region" | "tool" | "internal", index within its kind)``.
    n_feas : int
        The feasibility rows (closure, region, tool), first in g; the internal rows follow.
    n_g : int
        The rows of g.
    n_p : int
        The entries of p.
    p_slices : dict of str to slice
        Where each parameter is in p.
    closed : bool
        The model is a closed chain.
    """

    def __init__(self, model: Model, st: NLPStructure, options: dict):
        self.model, self.st = model, st
        N, m, k = model.n_joints, model.task_dim, st.region_rows  # every joint: a closed chain's closure is a constraint
        self.closed = bool(model.closed)
        q = ca.SX.sym("q", N)
        pv = ParameterVector()
        syms, self.p_slices, par = pv.symbols, pv.slices, pv.add

        n_par = par("direction", m)
        speed, e, inv = par("speed", 1), par("restitution", 1), par("workpiece_inverse_mass", 1)
        A = ca.reshape(par("region_matrix", k * m), k, m) if k else None
        tref = par("tool_reference", 1 if model.planar else 3) if st.tool else None
        taxis = par("tool_axis", m) if (st.tied or st.tool == "cone") else None
        lim2 = par("internal_limits", len(st.internal)) if st.internal else None
        P = ca.vertcat(*syms)
        ex = posture_expressions(model, st, q, n_par, speed, e, inv, tref, taxis, lim2)
        orient, n, imp, mob, x, Fi, Mi = ex["orient"], ex["n"], ex["impulse"], ex["mobility"], ex["x"], ex["force"], ex["moment"]
        feas, self.row_kinds = [], []
        if self.closed:
            feas.append(ex["closure"])
            self.row_kinds += [("closure", i) for i in range(ex["closure"].numel())]
        if k:
            feas.append(ca.mtimes(A, x))
            self.row_kinds += [("region", i) for i in range(k)]
        if st.tool:
            feas.append(ex["tool"])
            self.row_kinds.append(("tool", 0))
        self.n_feas = len(self.row_kinds)
        inner = ex["internal"]
        self.row_kinds += [("internal", i) for i in range(len(inner))]
        g = ca.vertcat(*feas, *inner) if (feas or inner) else ca.SX.zeros(0, 1)
        self.n_g = g.numel()
        self.solver = ca.nlpsol(f"{model.name}_impulse_posture", "ipopt", {"x": q, "p": P, "f": mob, "g": g}, options)
        self.solve_buffered = BufferedFunction(self.solver)  # (x0, p, lbx, ubx, lbg, ubg, lam_x0, lam_g0) -> (x, f, g, lam_x, lam_g, lam_p)
        self._nlp_def, self._options, self._polish = {"x": q, "p": P, "f": mob, "g": g}, dict(options), None
        self.n_p = P.numel()
        tool_out = orient if not model.planar else orient[0, 0]
        fnorm, mnorm = (ca.sqrt(ca.sum1(a * a)).T for a in (Fi, Mi))  # |internal force| and |moment| per joint
        self.post = ca.Function("post", [q, P], [mob, imp, x, tool_out, n, fnorm, mnorm, g], ["q", "p"],
                                ["mobility", "impulse", "contact", "orientation", "direction", "force_norm", "moment_norm", "g"])
        self.post_buffered = BufferedFunction(self.post)
        inner_v = ca.vertcat(*inner) if inner else ca.SX.zeros(0, 1)
        self.screen = ca.Function("screen", [q, P], [mob, inner_v])
        # Levenberg-Marquardt steps onto the feasibility rows (and, for the singularity check,
        # onto G^T n = 0 as well), clipped into the limits; unrolled into one function each
        gf = ca.vertcat(*feas) if feas else ca.SX.zeros(0, 1)
        lo, hi = ca.SX.sym("lo", self.n_feas), ca.SX.sym("hi", self.n_feas)
        lx, ux = ca.SX.sym("lbx", N), ca.SX.sym("ubx", N)
        viol = gf - ca.fmin(ca.fmax(gf, lo), hi)
        w = ca.mtimes(model.function("contact_jacobian")(q).T, n)  # G^T n: zero where the arm cannot move along n
        self._args = [q, P, lo, hi, lx, ux]
        self._mob, self._viol = mob, viol
        self._steps = {"project": _lm_step(q, viol, lx, ux), "singular": _lm_step(q, ca.vertcat(viol, w), lx, ux)}
        self._measures = {"project": ca.norm_inf(viol) if self.n_feas else ca.SX(0), "singular": ca.norm_inf(viol) if self.n_feas else ca.SX(0)}
        self._unrolled: dict[tuple[str, int], ca.Function] = {}
        self._maps: dict[tuple[str, int], ca.Function] = {}
        self._dms: dict[bytes, ca.DM] = {}
        self._buffered: dict[tuple[str, int], BufferedFunction] = {}

    @property
    def polish_buffered(self) -> BufferedFunction:
        """The same NLP with :data:`~impulsekit.optimize.settings.POLISH_OPTIONS`, buffered; built on first use.

        For starts that are already feasible and screened downhill (the polishes of
        :meth:`PostureOptimizer.solve_points`): IPOPT skips the barrier iterations a start far
        from an optimum needs. An option the caller set to other than its default is kept.
        """
        if self._polish is None:
            opts = dict(self._options)
            for k, val in POLISH_OPTIONS.items():
                if opts.get(k) == IPOPT_OPTIONS.get(k):  # not the caller's own choice
                    opts[k] = val
            self._polish = BufferedFunction(ca.nlpsol(f"{self.model.name}_impulse_posture_polish", "ipopt", self._nlp_def, opts))
        return self._polish

    def unrolled(self, kind: str, steps: int) -> ca.Function:
        """``steps`` Levenberg-Marquardt steps unrolled into one casadi function, built on first use.

        Parameters
        ----------
        kind : str
            ``"project"``: onto the feasibility rows; ``"singular"``: onto them and onto
            G^T n = 0 at once (a posture singular along n).
        steps : int
            The steps (none without feasibility rows, for ``"project"``).

        Returns
        -------
        casadi.Function
            (q, p, lo, hi, lbx, ubx) -> (the posture after the steps, clipped into [lbx, ubx];
            the infinity norm of its feasibility violation against [lo, hi]).
        """
        key = (kind, steps)
        if key not in self._unrolled:
            q, P, lo, hi, lx, ux = self._args
            step = ca.Function("step", self._args, [self._steps[kind]])
            meas = ca.Function("measure", self._args, [self._measures[kind]])
            qk = q
            for _ in range(steps if self.n_feas or kind == "singular" else 0):
                qk = step(qk, P, lo, hi, lx, ux)
            self._unrolled[key] = ca.Function(f"{kind}_{steps}", self._args, [qk, meas(qk, P, lo, hi, lx, ux)], _CSE)
        return self._unrolled[key]

    def held_projection(self, steps: int) -> ca.Function:
        """Gauss-Newton onto the feasibility rows moving only the joints where ``free`` is 1 (see solve_points).

        Parameters
        ----------
        steps : int
            The steps, unrolled.

        Returns
        -------
        casadi.Function
            (q, p, lo, hi, lbx, ubx, free) -> (the posture after the steps; its feasibility violation).
        """
        key = ("held", steps)
        if key not in self._unrolled:
            q, P, lo, hi, lx, ux = self._args
            free = ca.SX.sym("free", q.numel())
            step = ca.Function("held_step", [*self._args, free], [_lm_step(q, self._viol, lx, ux, free)])
            meas = ca.Function("measure", [q, P, lo, hi], [ca.norm_inf(self._viol) if self.n_feas else ca.SX(0)])
            qk = q
            for _ in range(steps if self.n_feas else 0):
                qk = step(qk, P, lo, hi, lx, ux, free)
            self._unrolled[key] = ca.Function(f"held_{steps}", [*self._args, free], [qk, meas(qk, P, lo, hi)], _CSE)
        return self._unrolled[key]

    def descent(self, iterations: int = 10, pulls: int = 2) -> ca.Function:
        """Batched screening descent: ``iterations`` trial steps along the feasible set.

        Each step moves the posture by t (a shrinking schedule, 0.4 rad down to a few mrad)
        along the objective's gradient projected onto the tangent of the feasibility rows,
        pulls it back onto them (``pulls`` Gauss-Newton steps, clipped into the limits), and keeps
        the move only if the objective fell without losing feasibility. Cheap and mapped over
        many candidates, it sorts screening seeds by the local optimum they lead to rather
        than by where they landed.

        Parameters
        ----------
        iterations : int, default 10
            Trial steps.
        pulls : int, default 2
            Gauss-Newton steps back onto the feasibility rows after each.

        Returns
        -------
        casadi.Function
            (q, p, lo, hi, lbx, ubx) -> (the posture reached; its feasibility violation).
        """
        key = ("descent", iterations * 100 + pulls)
        if key not in self._unrolled:
            q, P, lo, hi, lx, ux = self._args
            g = ca.gradient(self._mob, q)
            if self.n_feas:
                J = ca.jacobian(self._viol, q)
                g = g - ca.mtimes(J.T, ca.solve(ca.mtimes(J, J.T) + 1e-10 * ca.SX.eye(self.n_feas), ca.mtimes(J, g)))
            t = ca.SX.sym("t")
            d = g / (ca.norm_inf(g) + 1e-300)
            trial = ca.Function("trial", [q, P, lo, hi, lx, ux, t], [ca.fmin(ca.fmax(q - t * d, lx), ux)])
            pull = ca.Function("pull", self._args, [self._steps["project"]])
            meas = ca.Function("measure", [q, P, lo, hi], [self._mob, ca.norm_inf(self._viol) if self.n_feas else ca.SX(0)])
            qk = q
            f0, v0 = meas(qk, P, lo, hi)
            for i in range(iterations):
                qt = trial(qk, P, lo, hi, lx, ux, 0.4 * 0.6**i)
                for _ in range(pulls):
                    qt = pull(qt, P, lo, hi, lx, ux)
                ft, vt = meas(qt, P, lo, hi)
                ok = ca.logic_and(ft < f0, vt <= ca.fmax(v0, 1e-11))
                qk = ca.if_else(ok, qt, qk)
                f0 = ca.if_else(ok, ft, f0)
                v0 = ca.if_else(ok, vt, v0)
            self._unrolled[key] = ca.Function(f"descent_{iterations}", self._args, [qk, v0], _CSE)
        return self._unrolled[key]

    def continuation(self) -> ca.Function:
        """One posture carried to new bounds: projection, then the screening descent; with its objective and internal rows.

        Returns
        -------
        casadi.Function
            (q, p, lo, hi, lbx, ubx) -> (the posture reached, its feasibility violation, its
            mobility, its internal-impulse rows).
        """
        key = ("continuation", 0)
        if key not in self._unrolled:
            q, P, lo, hi, lx, ux = self._args
            q1, _ = self.unrolled("project", PROJECTION_STEPS)(q, P, lo, hi, lx, ux)
            q2, v2 = self.descent()(q1, P, lo, hi, lx, ux)
            f2, inner = self.screen(q2, P)
            self._unrolled[key] = ca.Function("continuation", self._args, [q2, v2, f2, inner], _CSE)
        return self._unrolled[key]

    def dm(self, a: np.ndarray) -> ca.DM:
        """``ca.DM(a)``, remembered: re-solving with the same parameters or bounds skips the conversion.

        Parameters
        ----------
        a : ndarray
            The values (remembered by their bytes).

        Returns
        -------
        casadi.DM
            The matrix.
        """
        key = a.tobytes()
        d = self._dms.get(key)
        if d is None:
            if len(self._dms) > 256:
                self._dms.clear()
            d = self._dms[key] = ca.DM(a)
        return d

    def mapped(self, f: ca.Function, count: int) -> ca.Function:
        """``f`` mapped over ``count`` postures; over the usable cores (casadi's "thread" map) from :data:`THREADED_MAP` on.

        Every posture is evaluated by the same code either way: the results do not depend on the threads.

        Parameters
        ----------
        f : casadi.Function
            A function of one posture (remembered by its name).
        count : int
            The postures.

        Returns
        -------
        casadi.Function
            ``f`` over ``count`` postures side by side (casadi's ``map``).
        """
        key = (f.name(), count)
        if key not in self._maps:
            cores = _usable_cores()
            self._maps[key] = f.map(count, "thread", cores) if count >= THREADED_MAP and cores > 1 else f.map(count)
        return self._maps[key]

    def pack(self, v: NLPValues) -> np.ndarray:
        """The parameters p of a task (in the order of the class docstring).

        Parameters
        ----------
        v : NLPValues
            The task, of this problem's structure.

        Returns
        -------
        ndarray, shape (n_p,)
            p.
        """
        p = np.zeros(self.n_p)
        sl = self.p_slices
        p[sl["direction"]] = v.direction
        p[sl["speed"]] = v.speed
        p[sl["restitution"]] = v.restitution
        p[sl["workpiece_inverse_mass"]] = v.inv_mass
        if "region_matrix" in sl:
            p[sl["region_matrix"]] = v.A.ravel(order="F")
        if "tool_reference" in sl:
            p[sl["tool_reference"]] = v.tool_reference
        if "tool_axis" in sl:
            p[sl["tool_axis"]] = v.tool_axis
        if "internal_limits" in sl:
            p[sl["internal_limits"]] = v.internal_limits
        return p

    def bounds_g(self, v: NLPValues) -> tuple[np.ndarray, np.ndarray]:
        """The bounds of the rows g of a task: closure 0, the region's and tool's bounds, internal rows at most 1.

        Parameters
        ----------
        v : NLPValues
            The task, of this problem's structure.

        Returns
        -------
        tuple of (ndarray, ndarray), each shape (n_g,)
            lbg and ubg.
        """
        lo, hi = [], []
        if self.closed:
            nc = sum(1 for kind, _ in self.row_kinds if kind == "closure")
            lo += [0.0] * nc
            hi += [0.0] * nc
        lo += list(v.region_lo)
        hi += list(v.region_hi)
        if self.st.tool:
            lo.append(v.tool_lo)
            hi.append(v.tool_hi)
        lo += [-np.inf] * len(v.internal_limits)
        hi += [1.0] * len(v.internal_limits)
        return np.asarray(lo, float), np.asarray(hi, float)

    def project(self, Q0: np.ndarray, p: np.ndarray, lo: np.ndarray, hi: np.ndarray, lbx, ubx, steps: int = PROJECTION_STEPS,
                kind: str = "project", descend: bool = False):
        """Q0 (K, N) -> (projected (K, N), feasibility violation (K,)); lo/hi (n_feas,) or (K, n_feas).

        ``descend``: then run the screening descent from the projected postures (cheaper IPOPT solves after).

        Parameters
        ----------
        Q0 : ndarray, shape (K, N)
            The postures, every joint, rad or m.
        p : ndarray, shape (n_p,)
            The parameters (:meth:`pack`).
        lo, hi : ndarray, shape (n_feas,) or (K, n_feas)
            Bounds of the feasibility rows, shared or one row per posture.
        lbx, ubx : ndarray, shape (N,)
            Joint limits.
        steps : int, default PROJECTION_STEPS
            Gauss-Newton steps (:meth:`unrolled`).
        kind : str, default "project"
            ``"project"`` or ``"singular"`` (:meth:`unrolled`).
        descend : bool, default False
            Project, then descend (:meth:`continuation`; ``steps`` and ``kind`` are then not used).

        Returns
        -------
        tuple of (ndarray, shape (K, N), ndarray, shape (K,))
            The postures reached and their feasibility violations.
        """
        f = self.continuation() if descend else self.unrolled(kind, steps)
        Q, v = self.each(f, Q0, p, lo, hi, lbx, ubx)[:2]
        return Q, v

    def each(self, f: ca.Function, Q0: np.ndarray, p, lo, hi, lbx, ubx) -> list[np.ndarray]:
        """``f(q, p, lo, hi, lbx, ubx)`` (one of the unrolled functions) at every posture of Q0 (K, N), in one call.

        Mapped over the K postures and evaluated through a cached buffer (:class:`~impulsekit.core.buffers.BufferedFunction`).
        ``lo``/``hi`` (n_feas,) are shared or (K, n_feas) one row per posture. Returns the first
        output as (K, N) and the others as flat arrays, posture by posture.

        Parameters
        ----------
        f : casadi.Function
            One of this problem's unrolled functions, (q, p, lo, hi, lbx, ubx) -> ...
        Q0 : ndarray, shape (K, N)
            The postures.
        p : ndarray or casadi.DM, shape (n_p,)
            The parameters, shared.
        lo, hi : ndarray, shape (n_feas,) or (K, n_feas)
            Bounds of the feasibility rows, shared or one row per posture.
        lbx, ubx : ndarray or casadi.DM, shape (N,)
            Joint limits, shared.

        Returns
        -------
        list of ndarray
            The first output, shape (K, N), then the others, flat.
        """
        K = Q0.shape[0]
        key = (f, K)  # casadi Functions hash by identity: the very function of this problem
        fb = self._buffered.get(key)
        if fb is None:
            if len(self._buffered) > 64:
                self._buffered.clear()
            fb = self._buffered[key] = BufferedFunction(self.mapped(f, K) if K > 1 else f)
        if K == 1 and ca.DM not in (type(p), type(lo), type(hi), type(lbx), type(ubx)):  # one posture: every input as it is (read-only ones stay in the buffer)
            out = fb(Q0, p, lo, hi, lbx, ubx)
            out[0] = out[0].reshape(1, -1)
            return out

        def shared(a):  # one value for every posture
            a = np.array(a.elements()) if isinstance(a, ca.DM) else np.asarray(a, dtype=float).ravel()
            return a if K == 1 else np.tile(a, K)

        def rows(a):  # (n,): shared, or (K, n): one row per posture
            return np.asarray(a, dtype=float).ravel() if np.ndim(a) == 2 else shared(a)

        out = fb(np.asarray(Q0, dtype=float).ravel(), shared(p), rows(lo), rows(hi), shared(lbx), shared(ubx))
        return [out[0].reshape(K, -1), *out[1:]]


def posture_expressions(model: Model, st: NLPStructure, q, n_par, speed, e, inv, tref, taxis, lim2) -> dict:
    """The per-posture expressions of both NLPs (this posture problem and the stroke's), from the generated functions called on SX.

    Parameters
    ----------
    model : Model
        The loaded model.
    st : NLPStructure
        The constraint structure (tool bound, tied direction, internal bounds).
    q : casadi.SX, shape (N, 1)
        Every joint.
    n_par : casadi.SX, shape (m, 1)
        The direction parameter (not used when the direction is tied to the tool).
    speed, e, inv : casadi.SX
        Contact speed, restitution and the workpiece's inverse mass 1/M_c.
    tref : casadi.SX or None
        The tool reference (planar: the angle interval's centre; spatial: the cone's axis), if a tool bound.
    taxis : casadi.SX or None
        The tool axis in the contact link's frame, if tied or a cone bound.
    lim2 : casadi.SX or None
        Squared internal-impulse limits, one per bound, if any.

    Returns
    -------
    dict
        ``orient``, ``n``, ``impulse``, ``mobility``, ``x`` (contact point), ``closure`` (closed
        chains), ``tool`` (with a tool bound), ``force`` and ``moment`` (internal impulses per
        joint, NaN without the ``internal_impulse`` function) and ``internal`` (the list of
        rows |F_j|^2 / limit^2).
    """
    m = model.task_dim
    orient = model.function("contact_orientation")(q)
    R = _rotation(model, orient)
    n = ca.mtimes(R, taxis) if st.tied else n_par
    imp, mob = model.function("impulse")(q, n, speed, e, inv)
    out = {"orient": orient, "n": n, "impulse": imp, "mobility": mob, "x": model.function("contact_position")(q)}
    if model.closed:
        h = model.function("closure")(q)
        out["closure"] = h[0] if isinstance(h, (list, tuple)) else h
    if st.tool == "angle":
        d = orient[0, 0] - tref
        out["tool"] = wrap_smooth(d, ca.atan2, ca.sin, ca.cos)  # the angle from the interval's centre, wrapped to (-pi, pi]
    elif st.tool == "cone":
        out["tool"] = ca.dot(ca.mtimes(R, taxis), tref)
    if "internal_impulse" in model.function_names:
        Fi, Mi = model.function("internal_impulse")(q, n, speed * n, ca.SX.zeros(m), e, inv)[:2]  # a closed chain's 3rd: closure impulses
    else:  # closed chains: no internal impulses derived (bounds on them are refused in resolve_task)
        Fi, Mi = ca.SX.nan(m, model.n_joints), ca.SX.nan(1 if model.planar else 3, model.n_joints)
    out["force"], out["moment"] = Fi, Mi
    # |F_j|^2 / limit^2 <= 1: smooth, and of order one whatever the limit
    out["internal"] = [ca.sumsqr(Fi[:, j] if kind == "force" else Mi[:, j]) / lim2[i] for i, (j, kind) in enumerate(st.internal)]
    return out


# Not impulsekit.core.newton: this step is a node of a casadi graph, unrolled with the projection and
# the screening descent and mapped over thousands of postures in one call (no Python per step).
def _lm_step(q: ca.SX, r: ca.SX, lx: ca.SX, ux: ca.SX, free: ca.SX | None = None) -> ca.SX:
    """q - J^T (J J^T + mu I)^-1 r for the residual r(q), at most 0.5 rad (or m) long, clipped into [lx, ux].

    ``free`` (0/1 per joint): only those columns of J move. A joint already at a limit that the
    step would push through is dropped from the step and the step recomputed, so that the
    projection converges onto a feasible set touching the limits instead of stalling beside it.
    """
    if r.numel() == 0:
        return ca.fmin(ca.fmax(q, lx), ux)
    J0 = ca.jacobian(r, q)
    eye = 1e-10 * ca.SX.eye(r.numel())

    def step(mask):
        J = ca.mtimes(J0, ca.diag(mask))
        return ca.mtimes(J.T, ca.solve(ca.mtimes(J, J.T) + eye, r))

    mask = ca.SX.ones(q.numel()) if free is None else free
    d = step(mask)
    at_lo = ca.logic_and(q <= lx + 1e-12, d > 0)  # q - d would go below the lower limit
    at_hi = ca.logic_and(q >= ux - 1e-12, d < 0)
    mask = mask * (1 - ca.logic_or(at_lo, at_hi))
    d = step(mask)
    scale = ca.fmin(1.0, 0.5 / (ca.norm_inf(d) + 1e-300))
    return ca.fmin(ca.fmax(q - scale * d, lx), ux)



class FixedInputs:
    """The solver inputs fixed for every start of one solve: parameters and bounds.

    Also the bounds of x and g stacked once, with their scales, so that the violation of each
    start's answer (:meth:`violation`) is a handful of numpy operations on one vector. A
    :class:`ProblemInstance` holds the one of its task's own bounds (``fixed``); the pinned
    points build one per point (the region rows' bounds differ).

    Parameters
    ----------
    nlp : Problem
        The problem.
    v : NLPValues
        The resolved task (joint bounds, speed, restitution, workpiece mass).
    p : array_like, shape (n_p,)
        The parameters (:meth:`Problem.pack`).
    lbg, ubg : ndarray, shape (n_g,)
        The bounds of the rows.

    Attributes
    ----------
    inputs : tuple of ndarray
        The solver's p, lbx, ubx, lbg, ubg, in that order.
    c : float
        (1 + e) |v|: the impulse is ``c / (objective + 1/M_c)``.
    inv_mass : float
        1/M_c, 1/kg.
    wraps : bool
        Some joint's answers are wrapped back into its range (a full-turn revolute joint).
    """

    def __init__(self, nlp: Problem, v: NLPValues, p, lbg, ubg):
        self.nlp, self.values = nlp, v
        self.lbx, self.ubx, self.lbg, self.ubg = v.lbx, v.ubx, lbg, ubg
        self.p = np.asarray(p, dtype=float)
        self.inputs = (self.p, v.lbx, v.ubx, lbg, ubg)  # the solver's p, lbx, ubx, lbg, ubg
        self.c = (1 + v.restitution) * v.speed
        self.inv_mass = v.inv_mass
        self.sx, self.sg = bound_scale(v.lbx, v.ubx), bound_scale(lbg, ubg)
        self._lb, self._ub = np.concatenate((v.lbx, lbg)), np.concatenate((v.ubx, ubg))
        self._s = np.concatenate((self.sx, self.sg))
        self._bounds_lo, self._bounds_hi, self._scales = self._lb.tolist(), self._ub.tolist(), self._s.tolist()
        self.wraps = v.continuous is not None and bool(v.continuous.any())

    def violation(self, q: np.ndarray, g: np.ndarray) -> float:
        """:func:`bound_violation` of ``(q, g)`` against this solve's bounds (the same number, computed at once).

        Parameters
        ----------
        q : ndarray, shape (N,)
            The posture, rad or m.
        g : ndarray, shape (n_g,)
            The constraint rows at ``q``.

        Returns
        -------
        float
            Largest bound violation relative to max(1, |bound|); inf if anything is not finite.
        """
        z = q.tolist()
        z += g.tolist()
        if not all(map(math.isfinite, z)):
            return math.inf
        worst = 0.0
        for zi, lo, hi, s in zip(z, self._bounds_lo, self._bounds_hi, self._scales):  # a handful of floats
            if zi < lo:
                worst = max(worst, (lo - zi) / s)
            elif zi > hi:
                worst = max(worst, (zi - hi) / s)
        return worst


class ProblemInstance:
    """A :class:`Problem` with one task's values bound: what a solve needs besides its starts.

    The resolved values, the parameters, the bounds of the rows and the Halton seeds, made once
    per task (:class:`~impulsekit.optimize.posture_optimizer.PostureOptimizer` remembers them)
    and read-only: every solve of the task shares them.

    Parameters
    ----------
    nlp : Problem
        The problem of the task's structure.
    v : NLPValues
        The resolved task.
    joint_types : list of str
        "revolute" or "prismatic" per joint (for the Halton seeds).

    Attributes
    ----------
    nlp : Problem
        The problem.
    values : NLPValues
        The task.
    p : ndarray, shape (n_p,)
        The parameters.
    lbg, ubg : ndarray, shape (n_g,)
        The bounds of the rows.
    lo_f, hi_f : ndarray, shape (n_feas,)
        The bounds of the feasibility rows (the projection's).
    fixed : FixedInputs
        The solver inputs of every start.
    described : tuple of (dict, dict) or None
        The result's task and constraints descriptions, made by the optimiser on first use.
    """

    def __init__(self, nlp: Problem, v: NLPValues, joint_types):
        self.nlp, self.values = nlp, v
        self.p = nlp.pack(v)
        self.lbg, self.ubg = nlp.bounds_g(v)
        self.lo_f, self.hi_f = self.lbg[: nlp.n_feas].copy(), self.ubg[: nlp.n_feas].copy()  # own arrays: held in the projection's buffer
        self.fixed = FixedInputs(nlp, v, self.p, self.lbg, self.ubg)
        self._types = list(joint_types)
        self._seeds: dict[tuple[int, int], np.ndarray] = {}
        self._project1: BufferedFunction | None = None
        self.described: tuple[dict, dict] | None = None  # the result's task and constraints description (PostureOptimizer)
        for a in (self.p, self.lbg, self.ubg, self.lo_f, self.hi_f, v.lbx, v.ubx, v.limits):
            a.flags.writeable = False  # shared by every solve of the task

    def seeds(self, count: int, skip: int) -> np.ndarray:
        """:func:`seed_postures` inside the task's limits, remembered (read-only).

        Parameters
        ----------
        count : int
            Postures wanted.
        skip : int
            Halton points skipped first.

        Returns
        -------
        ndarray, shape (count, N)
            The postures, rad or m.
        """
        key = (count, skip)
        s = self._seeds.get(key)
        if s is None:
            if len(self._seeds) >= 64:
                self._seeds.clear()
            lim = self.values.limits
            s = self._seeds[key] = seed_postures(lim[:, 0], lim[:, 1], count, skip, self._types)
            s.flags.writeable = False
        return s


    def project_one(self, seed: np.ndarray) -> tuple[np.ndarray, float]:
        """One posture projected onto the task's feasible set (:meth:`Problem.project`, the same function and steps).

        Through a buffer of the task's own, every other input already in place: a solve of one
        start pays for the projection's arithmetic alone.

        Parameters
        ----------
        seed : ndarray, shape (N,)
            The posture, rad or m.

        Returns
        -------
        tuple of (ndarray, shape (N,), float)
            The projected posture and its feasibility violation.
        """
        fb = self._project1
        if fb is None:
            fb = self._project1 = BufferedFunction(self.nlp.unrolled("project", PROJECTION_STEPS))
        v = self.values
        x, viol = fb(seed, self.p, self.lo_f, self.hi_f, v.lbx, v.ubx)
        return x, float(viol[0])

