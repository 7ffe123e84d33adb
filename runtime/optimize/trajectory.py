"""The forward sawing stroke as an optimal control problem under joint position, velocity and torque limits.

The contact runs along the saw line ``origin + x axis + h normal`` from x0 to x1 (height h free
within bounds, or fixed). K knots sit at evenly spaced x_k; at each the joints J_k (every joint
of a closed chain, the closure as equality rows), the independent velocities q'_k, accelerations
q''_k and torques T_k are decision variables, with the time steps dt_k between knots. Between
knots q'' is linear in time, so q is a C2 cubic spline and the transcription is exact:

    q'_{k+1} = q'_k + dt_k (q''_k + q''_{k+1}) / 2,
    q_{k+1}  = q_k + dt_k q'_k + dt_k^2 (2 q''_k + q''_{k+1}) / 6,

and at every knot T_k = I* q''_k + q'_k^T P* q'_k + gravity + G^T (F_c n) (the generated
functions, :func:`impulsekit.optimize.torque.torque_expression`), |T_k| <= effort,
|q'_k| <= velocity limit, joint limits, the contact on the line, moving forward (v_k >= 0).

Between knots (issue 26 item 2) the constraints hold along the spline too: the velocity q' of a
segment is a quadratic in time and q a cubic, so their inner Bernstein coefficients
q'_k + dt_k q''_k / 2 and q_k + dt_k q'_k / 3, q_{k+1} - dt_k q'_{k+1} / 3 within the limits bound
them over the whole segment; at :data:`COLLOCATE` interior instants of each segment the joints
there (variables; a closed chain closed) carry the contact within :data:`TUBE` of the line, moving
forward, the torques within the limits (shrunk by :data:`MARGIN`) and a closed chain's dependent
velocities within theirs. The spline itself is unchanged (the CSV's and the C controller's
interpolation). Equality rows at the interior instants, or the contact's velocity tied to the line
at the knots, leave a C2 cubic too few degrees of freedom (1 per joint and segment): a 40-knot
stroke with two joints at their speed limits has none left and IPOPT finds it infeasible; the
tube keeps them. :mod:`impulsekit.optimize.trajectory_check` measures the result densely.

Chips are the paper's profile model: one every d_saw along the stroke (every d_saw / v in time,
eq. 9), F_imp = (1+e) v / (n^T G I*^-1 G^T n + 1/M_c) per chip (eq. 19) at the contact speed
there; knot values are weighted by the trapezoid rule over the chips between knots. Objectives:
``total`` F_imp over the chips, ``min`` the smallest chip impulse, ``power`` the mean power the
chips take, sum of (1-e) F_imp v / 2 over the chips divided by the stroke time, W.

The joints are free between knots, so each segment's chord travelled at the knots' mean speed,
dt_k (v_k + v_{k+1}) / 2, must be the knot spacing within :data:`SEGMENT_BAND` (else a long segment
could loop away and back). A closed chain's dependent joints are passive (the independent joints
carry the torques, T_a = G^T (M phi'' + c + g)); their velocities G_p q' stay within their limits.

Built once per (K, objective, cutting-force model, rest): one knot's rows and one segment's rows
are SX functions mapped over the knots in MX, so casadi derives each once; the line, height
bounds, material and limits are parameters or bounds, so a re-solve rebuilds nothing. Start: the
previous answer of the same problem, primal and dual (IPOPT's warm_start_init_point), when there
is one; else (or if that fails) the constant-speed stroke of the posture policy
(:mod:`impulsekit.optimize.constant_speed`) near its largest feasible speed, from which the
knots-only problem is solved first and its answer (the interior joints from its spline, their
multipliers 0) starts the collocated one as a warm re-solve (from the constant-speed stroke
directly it takes 100+ iterations and may end at a worse optimum). Limits too tight to
hold or move the arm give ``status="infeasible"``.
"""

from __future__ import annotations

import logging
import math
import time

import casadi as ca
import numpy as np

from impulsekit.core.errors import InputError
from impulsekit.model import Model, workpiece_inverse_mass
from impulsekit.optimize.constant_speed import best_constant_speed, constant_speed_stroke, trapezoid_weights
from impulsekit.optimize.settings import IPOPT_OPTIONS, OK_STATUSES
from impulsekit.optimize.torque import D_SAW, ActuatorLimits, cutting_force_expression, torque_expression
from impulsekit.optimize.trajectory_check import check_result, spline
from impulsekit.optimize.trajectory_result import TrajectoryResult, active_limits
from impulsekit.planes import stroke_axes

log = logging.getLogger(__name__)

INFEASIBLE_STATUSES = ("Infeasible_Problem_Detected",)
"""IPOPT statuses reported as status "infeasible"; any other failure is "failed" (did not converge), with its violation."""
SMOOTHING = 1e-7
"""Weight of the mean squared change of q'' between knots ((rad/s^2)^2) added to the objective."""

OBJECTIVES = ("total", "min", "power")
DT_MIN = 1e-5
"""Smallest time step between knots, s: a stroke that reaches it has no speed bound (status "unbounded")."""
SEGMENT_BAND = 0.5
"""dt_k (v_k + v_{k+1}) / 2 may differ from the knot spacing by this fraction of it (no loops between knots)."""
COLLOCATE = 2
"""Interior instants per segment where the path, torque and dependent-velocity rows hold too (0: the knots only)."""
TUBE = 5e-7
"""With ``collocate``: the contact at interior instants stays within this of the line, m (the dense check's tolerance is 1e-6)."""
MARGIN = 1e-7
"""With ``collocate``: interior torques stay within (1 - MARGIN) times their limits."""
WARM_OPTIONS = {"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-6, "ipopt.warm_start_bound_push": 1e-6,
                "ipopt.warm_start_mult_bound_push": 1e-6, "ipopt.warm_start_slack_bound_push": 1e-6}
"""IPOPT options of a re-solve from the previous answer's primal and dual values."""


class _OCP:
    """z = [h, dt (K-1), (J_k, q'_k, q''_k, T_k) for k < K (, t for "min") (, every joint at each interior instant)]; p = [x (K), origin, axis, normal, e, 1/M_c].

    One knot's rows and one segment's spline rows are SX functions of their own; the problem maps
    them over the knots in MX, so casadi derives each once (not K times) and the build stays short.
    """

    def __init__(self, model: Model, K: int, objective: str, cutting_force, rest: bool, d_saw: float, options: dict, collocate: int = 0):
        N, n, m = model.n_joints, model.n, model.task_dim
        nx = N + 3 * n
        knot, seg, self.kinds_knot = knot_functions(model, cutting_force, d_saw)
        h, dt = ca.MX.sym("height"), ca.MX.sym("dt", K - 1)
        XX = ca.MX.sym("knots", nx, K)
        xs, o, ax, nm = ca.MX.sym("x", K), ca.MX.sym("origin", m), ca.MX.sym("axis", m), ca.MX.sym("normal", m)
        e, inv = ca.MX.sym("restitution"), ca.MX.sym("workpiece_inverse_mass")
        rows_k, F, V = knot.map(K)(XX, xs.T, h, o, ax, nm, e, inv)
        rows_s = seg.map(K - 1)(XX[:, :K - 1], XX[:, 1:], dt.T)
        F, V = F.T, V.T
        kinds = [(kind, k) for k in range(K) for kind in self.kinds_knot] + [("spline", k) for k in range(K - 1) for _ in range(2 * n)]
        # the joints are free between knots: a long segment could loop away and back; its chord
        # travelled at the knots' mean speed must be the distance between them, within SEGMENT_BAND
        ds = xs[1:] - xs[:K - 1]
        rows = [ca.vec(rows_k), ca.vec(rows_s), dt * (V[:K - 1] + V[1:]) / 2 / ds - 1]
        kinds += [("segment", k) for k in range(K - 1)]
        w = ca.DM(trapezoid_weights(K))
        zs = [h, dt, ca.vec(XX)]
        if objective == "total":
            f = -ca.dot(w, F)  # mean F_imp per chip; the total is n_chips times it
        elif objective == "power":
            f = -ca.dot(w, (1 - e) * F * V / 2) * (xs[K - 1] - xs[0]) / (d_saw * ca.sum1(dt))
        else:
            t = ca.MX.sym("t")
            zs.append(t)
            f = -t
            inner = list(range(1, K - 1) if rest else range(K))  # a stroke from rest has no impulse at its ends
            rows.append(t - F[inner])
            kinds += [("epigraph", k) for k in inner]
        # knot positions alone leave q'' free to alternate between knots (a chatter the objective
        # does not see); a small penalty on its changes picks the smooth stroke among near-equal ones
        self.collocate = collocate
        if collocate:  # the rows at interior instants of every segment, last; their joints YY (every joint) are variables
            YY = ca.MX.sym("interior", N * collocate, K - 1)
            inner_f, self.kinds_inner = _interior_function(model, cutting_force, d_saw, collocate)
            rows.append(ca.vec(inner_f.map(K - 1)(XX[:, :K - 1], XX[:, 1:], dt.T, YY, h, o, ax, nm, e, inv)))
            zs.append(ca.vec(YY))
        A = XX[N + n:N + 2 * n, :]
        f = f + SMOOTHING * ca.sumsqr(A[:, 1:] - A[:, :K - 1]) / (K - 1)
        self.K, self.N, self.n, self.objective, self.rest, self.kinds = K, N, n, objective, rest, kinds
        z, g, P = ca.vertcat(*zs), ca.vertcat(*rows), ca.vertcat(xs, o, ax, nm, e, inv)
        self.n_z, self.n_g = z.numel(), g.numel()
        nlp = {"x": z, "p": P, "f": f, "g": g}
        self.solver = ca.nlpsol(f"{model.name}_trajectory", "ipopt", nlp, options)
        self._nlp, self._options, self._name = nlp, options, model.name
        self._warm_solver = None
        self.post = ca.Function("trajectory_post", [z, P], [F, V, f])
        self.last = None  # the previous answer (z, lam_x, lam_g), for a warm re-solve

    def warm_solver(self):
        """The same problem, started from a previous answer's primal and dual values (built on first use)."""
        if self._warm_solver is None:
            self._warm_solver = ca.nlpsol(f"{self._name}_trajectory_warm", "ipopt", self._nlp, {**self._options, **WARM_OPTIONS})
        return self._warm_solver

    def unpack(self, z: np.ndarray) -> dict:
        K, N, n = self.K, self.N, self.n
        body = z[K:K + K * (N + 3 * n)].reshape(K, N + 3 * n)
        return {"height": float(z[0]), "dt": z[1:K], "joints": body[:, :N], "qd": body[:, N:N + n], "qdd": body[:, N + n:N + 2 * n],
                "tau": body[:, N + 2 * n:]}

    def bounds(self, model: Model, lim: ActuatorLimits, hlo: float, hhi: float):
        K, n = self.K, self.n
        lo_k = np.r_[model.joint_limits[:, 0], -lim.velocity, np.full(n, -np.inf), lim.effort_lower]
        hi_k = np.r_[model.joint_limits[:, 1], lim.velocity, np.full(n, np.inf), lim.effort]
        lbz = np.r_[hlo, np.full(K - 1, DT_MIN), np.tile(lo_k, K)]
        ubz = np.r_[hhi, np.full(K - 1, np.inf), np.tile(hi_k, K)]
        if self.rest:
            N = self.N
            for k in (0, K - 1):
                base = K + k * (N + 3 * n) + N
                lbz[base:base + n] = ubz[base:base + n] = 0.0
        if self.objective == "min":
            lbz, ubz = np.r_[lbz, -np.inf], np.r_[ubz, np.inf]
        if self.collocate:
            P, N = self.collocate, self.N
            lbz, ubz = np.r_[lbz, np.tile(model.joint_limits[:, 0], P * (K - 1))], np.r_[ubz, np.tile(model.joint_limits[:, 1], P * (K - 1))]
        lbg = np.array([0.0 if kind != "epigraph" else -np.inf for kind, _ in self.kinds])
        ubg = np.array([0.0 if kind not in ("forward",) else np.inf for kind, _ in self.kinds])
        seg = np.array([kind == "segment" for kind, _ in self.kinds])
        lbg[seg], ubg[seg] = -SEGMENT_BAND, SEGMENT_BAND
        dep = np.array([kind == "joint_velocity" for kind, _ in self.kinds])
        if dep.any():
            vd = np.tile(lim.dependent_velocity, self.K)
            lbg[dep], ubg[dep] = -vd, vd
        if self.collocate:
            lo_i, hi_i = [], []
            for kind, j in self.kinds_inner:
                if kind == "interior_line":
                    b = (-TUBE, TUBE)
                elif kind == "interior_forward":
                    b = (0.0, np.inf)
                elif kind == "interior_velocity":
                    b = (-lim.velocity[j], lim.velocity[j])
                elif kind == "interior_dependent_velocity":
                    b = (-lim.dependent_velocity[j], lim.dependent_velocity[j])
                elif kind == "interior_position":
                    b = tuple(model.joint_limits[j])
                elif kind == "interior_torque":
                    b = (lim.effort_lower[j] * (1 - MARGIN), lim.effort[j] * (1 - MARGIN))
                else:  # the interior joints on the spline, the closure
                    b = (0.0, 0.0)
                lo_i.append(b[0])
                hi_i.append(b[1])
            lbg, ubg = np.r_[lbg, np.tile(lo_i, K - 1)], np.r_[ubg, np.tile(hi_i, K - 1)]
        return lbz, ubz, lbg, ubg


class TrajectoryOptimizer:
    """The impulse-optimal forward stroke of a model under its joint limits (see the module docstring).

    Parameters
    ----------
    model : Model
        The loaded model.
    ipopt_options : dict, optional
        IPOPT options overriding the defaults.
    collocate : int, default COLLOCATE
        Interior instants per segment where the constraints are imposed too (0: the knots only,
        the transcription before issue 26 item 2; the Bernstein bounds come with any value > 0).
    """

    def __init__(self, model: Model, ipopt_options: dict | None = None, collocate: int = COLLOCATE):
        if isinstance(collocate, bool) or not isinstance(collocate, (int, np.integer)) or collocate < 0:
            raise InputError(f"collocate: expected a whole number >= 0 of interior instants per segment, got {collocate!r}")
        self.model = model
        self.collocate = int(collocate)
        self.options = {**IPOPT_OPTIONS, "ipopt.max_iter": 1000, "ipopt.mu_init": 1e-1, **(ipopt_options or {})}
        self._ocps: dict[tuple, _OCP] = {}

    def ocp(self, knots: int, objective: str, cutting_force, rest: bool, d_saw: float, collocate: int | None = None) -> _OCP:
        """The problem for this structure, built on first use.

        Parameters
        ----------
        knots : int
            K, the knots.
        objective : str
            "total", "min" or "power".
        cutting_force : float or "chips" or None
            The cutting-force model.
        rest : bool
            Start and end at rest.
        d_saw : float
            Tooth pitch, m.
        collocate : int, optional
            Interior instants per segment (default the optimiser's ``collocate``; 0: knots only).

        Returns
        -------
        _OCP
            The problem (cached per structure).
        """
        collocate = self.collocate if collocate is None else int(collocate)
        key = (knots, objective, cutting_force if isinstance(cutting_force, str) or cutting_force is None else float(cutting_force), rest, d_saw,
               collocate)
        if key not in self._ocps:
            t0 = time.perf_counter()
            self._ocps[key] = _OCP(self.model, knots, objective, cutting_force, rest, d_saw, self.options, collocate)
            log.debug("%s: built the %d-knot stroke OCP in %.3f s", self.model.name, knots, time.perf_counter() - t0)
        return self._ocps[key]

    def solve(self, x=(0.35, 0.65), height=-0.3, knots: int = 40, objective: str = "total", effort=None, velocity=None,
              cutting_force=None, workpiece_mass="soft", restitution: float = 0.0, rest: bool = False, policy=None,
              origin=None, axis=None, normal=None, d_saw: float = D_SAW, compare: bool = True, heights: int = 9,
              warm_start: bool = True) -> TrajectoryResult:
        """Optimise the stroke.

        Parameters
        ----------
        x : (float, float), default (0.35, 0.65)
            (x0, x1), m: the stroke's ends along ``axis`` from ``origin``.
        height : float or (float, float), default -0.3
            A height, or (lo, hi) bounds on it, m, along ``normal``.
        knots : int, default 40
            K >= 3 knots, evenly spaced along the line.
        objective : {"total", "min", "power"}, default "total"
            "total" or "min" F_imp over the chips, or "power" (mean power into the chips).
        effort, velocity : float or array_like or str, optional
            Limits (see :meth:`ActuatorLimits.from_model`); default the spec's.
        cutting_force : float or "chips", optional
            None, a force in N, or "chips" (F_imp v / d_saw), the workpiece's push back.
        workpiece_mass : float or str, default "soft"
            M_c, kg, or ``"soft"``, ``"hard"``, ``"wall"``.
        restitution : float, default 0.0
            Coefficient of restitution e in [0, 1] (eq. 12).
        rest : bool, default False
            Start and end the stroke at rest (else the end velocities are free).
        policy : Policy or str, optional
            The posture policy of the warm start and of the constant-speed comparison.
        origin : array_like, optional
            The line's origin, m; default the base origin.
        axis : array_like, optional
            The line's direction; default +x made orthogonal to the height axis
            (:func:`impulsekit.planes.stroke_axes`, as for every stroke).
        normal : array_like, optional
            The height axis; default up, -gravity (+y for the paper's arms, +z for gravity along -z).
        d_saw : float, default D_SAW
            Tooth pitch, m (one chip every d_saw).
        compare : bool, default True
            Also find the best constant-speed stroke (policy postures) within the same limits,
            searching ``heights`` heights over the height bounds (one height when fixed).
        heights : int, default 9
            Heights searched by the comparison.
        warm_start : bool, default True
            Start from the previous answer of the same problem (same knots, objective,
            cutting-force model and rest), primal and dual (IPOPT's warm_start_init_point), when
            there is one; a warm start that fails is retried from the constant-speed stroke.

        Returns
        -------
        TrajectoryResult
            Time (K,), joints (K, N), velocities, accelerations, torques (K, n), contact speed and
            F_imp per knot, F_imp per chip, active limits, the comparison; status "infeasible" when
            no stroke satisfies the limits.

        Raises
        ------
        InputError
            If the objective or another input is invalid.

        Examples
        --------
        The forward stroke at height -0.3 m under the spec's torque and speed limits, 8 knots:

        >>> import numpy as np
        >>> import impulsekit as ik
        >>> from impulsekit.optimize import ActuatorLimits, TrajectoryOptimizer
        >>> m = ik.load("human_arm")
        >>> res = TrajectoryOptimizer(m).solve(knots=8, height=-0.3, compare=False)
        >>> res.status, res.joints.shape
        ('optimal', (8, 3))
        >>> bool(np.all(np.abs(res.tau) <= ActuatorLimits.from_model(m).effort + 1e-6))  # within the effort limits
        True
        >>> bool(np.allclose(m.contact_position(res.joints)[:, 1], -0.3, atol=1e-6))  # on the saw line
        True
        """
        t0 = time.perf_counter()
        model = self.model
        if objective not in OBJECTIVES:
            raise InputError(f"objective: expected one of {', '.join(OBJECTIVES)}, got {objective!r}")
        if not (isinstance(knots, int) and knots >= 3):
            raise InputError(f"knots: expected a whole number >= 3, got {knots!r}")
        lim = ActuatorLimits.from_model(model, effort, velocity)
        if not lim.bounded:
            raise InputError(f"{model.name}: no finite effort or velocity limit: the stroke's speed, and F_imp, are unbounded "
                             "(give --torque-limits or --velocity-limits)")
        line = _line(model, x, height, origin, axis, normal)
        xk = np.linspace(line["x0"], line["x1"], knots)
        sk = np.abs(xk - line["x0"])  # along the oriented axis
        ocp = self.ocp(knots, objective, cutting_force, rest, d_saw)
        p = np.r_[sk, line["origin"], line["axis"], line["normal"], float(restitution), workpiece_inverse_mass(workpiece_mass)]
        lbz, ubz, lbg, ubg = ocp.bounds(model, lim, line["lo"], line["hi"])
        kw = {"policy": policy, "origin": line["o_user"], "axis": line["ax_user"], "normal": line["nm_user"], "cutting_force": cutting_force,
              "workpiece_mass": workpiece_mass, "restitution": restitution, "d_saw": d_saw}
        hs = np.linspace(line["lo"], line["hi"], heights) if line["hi"] > line["lo"] else np.array([line["lo"]])
        base = best_constant_speed(model, xk, hs, lim, objective, **kw) if compare else None
        bounds = {"p": p, "lbx": lbz, "ubx": ubz, "lbg": lbg, "ubg": ubg}
        r, stats = None, None
        if warm_start and ocp.last is not None:
            solver = ocp.warm_solver()
            r = solver(x0=ocp.last[0], lam_x0=ocp.last[1], lam_g0=ocp.last[2], **bounds)
            stats = solver.stats()
            if stats["return_status"] not in OK_STATUSES:
                log.debug("%s: the warm re-solve ended %s; solving from the constant-speed stroke", model.name, stats["return_status"])
                r = None
        if r is None:
            z0 = self._warm(ocp, model, xk, lim, line, base, kw)
            first = None
            if ocp.collocate:  # the knots-only stroke first: the interior rows start within a few um of holding
                first = self._knots_first(ocp, z0, bounds, knots, objective, cutting_force, rest, d_saw, lim, line)
            if first is not None and isinstance(first[0], str):  # more rows cannot make it feasible: its answer is the result
                _, r, stats, ocp = first
                lbz, ubz, lbg, ubg = ocp.bounds(model, lim, line["lo"], line["hi"])
                first = None
            elif first is not None:  # from its primal and dual answer (the interior rows' multipliers 0)
                solver = ocp.warm_solver()
                r = solver(x0=first[0], lam_x0=first[1], lam_g0=first[2], **bounds)
                stats = {**solver.stats(), "iter_count": solver.stats()["iter_count"] + first[3]}  # both stages' iterations
                if stats["return_status"] not in OK_STATUSES:
                    r = None
            if r is None:
                r = ocp.solver(x0=z0, **bounds)
                stats = ocp.solver.stats()
        z, g = np.asarray(r["x"]).ravel(), np.asarray(r["g"]).ravel()
        F, V, fval = (np.asarray(a).ravel() for a in ocp.post(z, p))
        sol = ocp.unpack(z)
        n_chips = int(math.floor(line["length"] / d_saw + 1e-9)) + 1
        viol = float(np.max(np.r_[0.0, lbg - g, g - ubg, lbz - z, z - ubz]))
        if stats["return_status"] in OK_STATUSES and viol <= 1e-6:
            status = "optimal"
        else:
            # IPOPT's restoration phase failing proves nothing (it can fail at a point 1e-10 from feasible):
            # only its converged infeasibility (a stationary point of the violation) is reported as infeasible
            status = "infeasible" if stats["return_status"] in INFEASIBLE_STATUSES else "failed"
        if status == "optimal" and np.any(sol["dt"] <= DT_MIN * (1 + 1e-6)):
            status = "unbounded"
        ocp.last = (z, np.asarray(r["lam_x"]).ravel(), np.asarray(r["lam_g"]).ravel()) if status == "optimal" else ocp.last
        active = active_limits(model, lim, sol, line["lo"], line["hi"], DT_MIN) if status == "optimal" else []
        comparison = None if base is None else base.summary(n_chips)
        res = TrajectoryResult.build(model, status, stats, viol, objective, sol, xk, sk, line, F, V, n_chips, d_saw, lim, active,
                                     comparison, restitution, workpiece_mass, cutting_force, rest, time.perf_counter() - t0)
        if res.success:  # the knots hold their constraints; what happens between them is measured, not assumed
            res.between_knots = check_result(model, res).to_dict()
        return res

    def _knots_first(self, ocp: _OCP, z0, bounds: dict, knots, objective, cutting_force, rest, d_saw, lim, line):
        """The start of a collocated solve: the knots-only problem solved from ``z0``, its spline's joints at the interior instants.

        Returns (z, lam_x, lam_g) of the collocated problem and the iterations taken; None when the knots-only solve fails
        otherwise; ("infeasible", its answer, its stats, the knots-only problem) when IPOPT found it
        infeasible (the collocated problem has the same rows and more).
        """
        model, K, N, P = self.model, ocp.K, ocp.N, ocp.collocate
        plain = self.ocp(knots, objective, cutting_force, rest, d_saw, collocate=0)
        lbz, ubz, lbg, ubg = plain.bounds(model, lim, line["lo"], line["hi"])
        n_y = N * P * (K - 1)
        r = plain.solver(x0=z0[:-n_y], p=bounds["p"], lbx=lbz, ubx=ubz, lbg=lbg, ubg=ubg)
        stats = plain.solver.stats()
        if stats["return_status"] in INFEASIBLE_STATUSES:
            return "infeasible", r, stats, plain
        if stats["return_status"] not in OK_STATUSES:
            return None
        z = np.asarray(r["x"]).ravel()
        sol = plain.unpack(z)
        t = np.r_[0.0, np.cumsum(sol["dt"])]
        ia = model.independent_index
        qa, _, _ = spline(t, sol["joints"][:, ia], sol["qd"], sol["qdd"], np.arange(1, P + 1) / (P + 1))
        if model.closed:
            Y = np.vstack([model.assemble(qa[k * P:(k + 1) * P], guess=sol["joints"][k]).joints for k in range(K - 1)])
        else:
            Y = qa
        Y = np.where(np.isfinite(Y), Y, z0[-n_y:].reshape(-1, N))
        lam_x, lam_g = np.asarray(r["lam_x"]).ravel(), np.asarray(r["lam_g"]).ravel()
        return np.r_[z, Y.ravel()], np.r_[lam_x, np.zeros(n_y)], np.r_[lam_g, np.zeros(ocp.n_g - plain.n_g)], int(stats["iter_count"])

    def _warm(self, ocp: _OCP, model: Model, xk, lim: ActuatorLimits, line: dict, base, kw) -> np.ndarray:
        """The constant-speed stroke of the posture policy at a feasible speed (or a slow one), as z0."""
        h = base.height if base is not None else float(np.clip(0.5 * (line["lo"] + line["hi"]), line["lo"], line["hi"]))
        s = base if base is not None else constant_speed_stroke(model, xk, h, 1.0, lim, **kw)
        v = s.max_speed if s.reachable and s.max_speed > 0 else 0.05
        v = min(v, 1.0) * 0.95
        s = s.at_speed(v)
        K = xk.size
        Jq, qd, qdd, tau = s.q, s.qd, s.qdd, s.tau
        if not s.reachable:  # knots the policy cannot reach take the nearest reachable one's posture
            ok = np.all(np.isfinite(Jq), axis=1)
            if not ok.any():
                Jq, qd, qdd, tau = (np.tile(np.where(np.isfinite(lo_hi := model.joint_limits.mean(axis=1)), lo_hi, 0.0), (K, 1)),
                                    np.zeros((K, model.n)), np.zeros((K, model.n)), np.zeros((K, model.n)))
            else:
                idx = np.flatnonzero(ok)
                near = idx[np.argmin(np.abs(np.arange(K)[:, None] - idx[None, :]), axis=1)]
                Jq, qd, qdd, tau = Jq[near], np.nan_to_num(qd[near]), np.nan_to_num(qdd[near]), np.nan_to_num(tau[near])
        if ocp.rest:
            qd = qd.copy()
            qd[0] = qd[-1] = 0.0
        dt = np.full(K - 1, line["length"] / (K - 1) / v)
        z0 = np.r_[h, dt, np.hstack([Jq, qd, qdd, np.clip(tau, lim.effort_lower, lim.effort)]).ravel()]
        if ocp.objective == "min":
            z0 = np.r_[z0, float(np.nanmin(s.impulse)) if s.reachable else 0.0]
        if ocp.collocate:  # interior joints: straight between the knots
            P = ocp.collocate
            tau = np.arange(1, P + 1) / (P + 1)
            Y = Jq[:-1, None, :] * (1 - tau)[None, :, None] + Jq[1:, None, :] * tau[None, :, None]
            z0 = np.r_[z0, Y.ravel()]
        return z0


def _cross_axes(ax, nm, m: int) -> list:
    """The directions across the line: the normal, and in 3-D the binormal axis x normal."""
    return [nm] if m == 2 else [nm, ca.cross(ax, nm)]


def _interior_function(model: Model, cutting_force, d_saw: float, points: int):
    """One segment's rows at ``points`` interior instants (the experiment switch ``collocate``), and their (kind, joint) list.

    At each instant tau (fractions (i + 1) / (points + 1)) the spline's q, q', q'' of the segment; Y, every
    joint there, equals the spline's independent joints (and closes a closed chain); the contact
    within TUBE of the line, moving forward; torques within the limits shrunk by MARGIN; dependent
    joints' velocities within theirs. The independent joints' velocity, a quadratic in time, stays
    within its limit through the middle Bernstein coefficient q'_0 + dt q''_0 / 2 (with the knots
    bounded, the whole segment is).
    """
    N, n, m = model.n_joints, model.n, model.task_dim
    pin = model.posture_input
    X, X1, dt = ca.SX.sym("knot", N + 3 * n), ca.SX.sym("next", N + 3 * n), ca.SX.sym("dt")
    Y = ca.SX.sym("interior", N * points)
    h, o, ax, nm = ca.SX.sym("height"), ca.SX.sym("origin", m), ca.SX.sym("axis", m), ca.SX.sym("normal", m)
    e, inv = ca.SX.sym("restitution"), ca.SX.sym("workpiece_inverse_mass")
    ia = model.independent_index
    dep = [i for i in range(N) if i not in ia]
    q0 = ca.vertcat(*[X[i] for i in ia])
    qd0, a0, qd1, a1 = X[N:N + n], X[N + n:N + 2 * n], X1[N:N + n], X1[N + n:N + 2 * n]
    q1 = ca.vertcat(*[X1[i] for i in ia])
    rows, kinds = [qd0 + dt * a0 / 2], [("interior_velocity", j) for j in range(n)]
    rows += [q0 + dt * qd0 / 3, q1 - dt * qd1 / 3]  # the cubic's inner Bernstein coefficients: with the knots in range, the segment is
    kinds += [("interior_position", j) for j in ia] * 2
    for i in range(points):
        tau = (i + 1) / (points + 1)
        s = tau * dt
        acc = a0 + (a1 - a0) * tau
        vel = qd0 + a0 * s + (a1 - a0) * tau * s / 2
        pos = q0 + qd0 * s + a0 * s**2 / 2 + (a1 - a0) * tau * s**2 / 6
        J = Y[i * N:(i + 1) * N]
        rows.append(ca.vertcat(*[J[k] for k in ia]) - pos)
        kinds += [("interior_joint", None)] * n
        if model.closed:
            r = model.function("closure")(joints=J)["residual"]
            rows.append(r)
            kinds += [("closure", None)] * r.numel()
        x = model.function("contact_position")(**{pin: J})["contact_position"] - (o + h * nm)
        cv = model.function("contact_jacobian")(**{pin: J})["contact_jacobian"] @ vel
        for c in _cross_axes(ax, nm, m):
            rows.append(ca.dot(x, c))
            kinds.append(("interior_line", None))
        v = ca.dot(cv, ax)
        rows.append(v)
        kinds.append(("interior_forward", None))
        imp = model.function("impulse")(**{pin: J, "direction": ax, "speed": v, "restitution": e, "workpiece_inverse_mass": inv})["impulse"]
        rows.append(torque_expression(model, J, vel, acc, ax, cutting_force_expression(cutting_force, imp, v, d_saw)))
        kinds += [("interior_torque", j) for j in range(n)]
        if dep:
            rows.append(model.function("joint_kic")(joints=J)["joint_jacobian"][dep, :] @ vel)
            kinds += [("interior_dependent_velocity", j) for j in range(len(dep))]
    fun = ca.Function("trajectory_interior", [X, X1, dt, Y, h, o, ax, nm, e, inv], [ca.vertcat(*rows)])
    return fun, kinds


def knot_functions(model: Model, cutting_force, d_saw: float):
    """One knot's rows (closure, line, dynamics, forward), F_imp and speed; one segment's spline rows.

    Parameters
    ----------
    model : Model
        The loaded model.
    cutting_force : float or "chips" or None
        The workpiece's push back in the torques (:mod:`impulsekit.optimize.torque`).
    d_saw : float
        Tooth pitch, m.

    Returns
    -------
    knot : casadi.Function
        One knot's constraint rows, impulse and speed.
    seg : casadi.Function
        One segment's spline rows.
    kinds : list of str
        What each of the knot's rows is.
    """
    N, n, m = model.n_joints, model.n, model.task_dim
    pin = model.posture_input
    X = ca.SX.sym("knot", N + 3 * n)
    s, h, o, ax, nm = ca.SX.sym("x"), ca.SX.sym("height"), ca.SX.sym("origin", m), ca.SX.sym("axis", m), ca.SX.sym("normal", m)
    e, inv = ca.SX.sym("restitution"), ca.SX.sym("workpiece_inverse_mass")
    J, qd, qdd, tau = X[:N], X[N:N + n], X[N + n:N + 2 * n], X[N + 2 * n:]
    d = ax  # the saw moves along the line (axis oriented from x0 to x1)
    rows, kinds = [], []
    if model.closed:
        r = model.function("closure")(joints=J)["residual"]
        rows.append(r)
        kinds += ["closure"] * r.numel()
    rows.append(model.function("contact_position")(**{pin: J})["contact_position"] - (o + s * ax + h * nm))
    kinds += ["line"] * m
    v = ca.dot(model.function("contact_jacobian")(**{pin: J})["contact_jacobian"] @ qd, d)
    imp = model.function("impulse")(**{pin: J, "direction": d, "speed": v, "restitution": e, "workpiece_inverse_mass": inv})["impulse"]
    force = cutting_force_expression(cutting_force, imp, v, d_saw)
    rows.append(tau - torque_expression(model, J, qd, qdd, d, force))
    kinds += ["dynamics"] * n
    rows.append(v)
    kinds.append("forward")
    if model.closed:  # the dependent joints follow the closure: their velocities G_p q' stay within their limits
        dep = [i for i in range(N) if i not in model.independent_index]
        rows.append(model.function("joint_kic")(joints=J)["joint_jacobian"][dep, :] @ qd)
        kinds += ["joint_velocity"] * len(dep)
    knot = ca.Function("trajectory_knot", [X, s, h, o, ax, nm, e, inv], [ca.vertcat(*rows), imp, v])
    X1, dt = ca.SX.sym("next", N + 3 * n), ca.SX.sym("dt")
    ia = model.independent_index
    qa0, qa1 = ca.vertcat(*[X[i] for i in ia]), ca.vertcat(*[X1[i] for i in ia])
    qd1, a0, a1 = X1[N:N + n], qdd, X1[N + n:N + 2 * n]
    seg = ca.Function("trajectory_segment", [X, X1, dt],
                      [ca.vertcat(qd1 - qd - dt * (a0 + a1) / 2, qa1 - qa0 - dt * qd - dt ** 2 * (2 * a0 + a1) / 6)])
    return knot, seg, kinds


def _line(model: Model, x, height, origin, axis, normal) -> dict:
    """The saw line: ends, unit axis (from x0 to x1) and normal, height bounds, length."""
    m = model.task_dim
    xv = np.asarray(x, dtype=float).reshape(-1)
    if xv.size != 2 or not np.all(np.isfinite(xv)) or xv[0] == xv[1]:
        raise InputError(f"line: expected two different finite ends X0,X1 in m, got {np.asarray(x).tolist()}")
    hv = np.asarray(height, dtype=float).reshape(-1)
    if hv.size == 1:
        hv = np.r_[hv, hv]
    if hv.size != 2 or not np.all(np.isfinite(hv)) or hv[0] > hv[1]:
        raise InputError(f"height: expected a height or LO,HI with LO <= HI, in m, got {np.asarray(height).tolist()}")
    o = np.zeros(m) if origin is None else np.asarray(origin, dtype=float).reshape(-1)
    if axis is None or normal is None:  # the defaults of every stroke (impulsekit.planes.stroke_axes): height along up, -gravity
        ax, nm = stroke_axes(model, None, axis, normal)
    else:
        ax, nm = np.asarray(axis, dtype=float).reshape(-1), np.asarray(normal, dtype=float).reshape(-1)
    for name, vec in (("origin", o), ("axis", ax), ("normal", nm)):
        if vec.size != m or not np.all(np.isfinite(vec)):
            raise InputError(f"{name}: expected {m} finite components, got {vec.tolist()}")
    if np.linalg.norm(ax) < 1e-12 or np.linalg.norm(nm) < 1e-12 or abs(np.dot(ax, nm)) > 1e-9 * np.linalg.norm(ax) * np.linalg.norm(nm):
        raise InputError(f"axis, normal: expected two non-zero perpendicular vectors, got {ax.tolist()} and {nm.tolist()}")
    ax, nm = ax / np.linalg.norm(ax), nm / np.linalg.norm(nm)
    sign = 1.0 if xv[1] > xv[0] else -1.0
    return {"x0": float(xv[0]), "x1": float(xv[1]), "length": float(abs(xv[1] - xv[0])), "lo": float(hv[0]), "hi": float(hv[1]),
            "origin": o + xv[0] * ax, "axis": sign * ax, "normal": nm, "o_user": o, "ax_user": ax, "nm_user": nm}
