"""Impulse-optimal arm design: maximise the mean impulse over task points over the parameters and the postures together.

For a parametric model (:mod:`impulsekit.parameters`) and K task points x_k, each with its own
posture phi_k (every joint), the NLP is::

    max_{p, phi_1..phi_K}  (1/K) sum_k F_imp(phi_k, p)                        (eq. 19)
    s.t.  x(phi_k, p) = x_k,   h(phi_k, p) = 0 (closed chains),
          joint limits on phi_k,   p within its bounds,
          |tau_j(phi_k, p)| <= effort_j   (the torque holding the posture against gravity and
                                           the cutting load F_c along -n: cutting_dynamics
                                           at rest; joints with a finite effort limit),
          budgets b_i(p) <= B_i (or >=): expressions over the parameters and total_mass,
          every link the parameters shape physically valid (positive mass, non-negative
          principal moments, the triangle inequality: the spec's checks, made at the defaults,
          kept over the design: ParameterSymbols.validity_rows).

solved by IPOPT with exact first and second derivatives (casadi through the generated functions'
input ``p``), from several starts: the defaults and Halton points of the parameter box, each with
the postures the existing optimiser (:func:`impulsekit.optimize.optimize`) finds at the defaults.
The best converged start is the answer; its active inequality constraints are reported with their
multipliers as the rate d(mean F)/d(bound) of the objective per unit of that bound.

A stroke (the mean over a line) or a workspace region is given as its sample points: the objective
is the mean over exactly those points, each with its own posture.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from impulsekit.core.errors import InfeasibleError, InputError
from impulsekit.core.halton import halton
from impulsekit.design.posture import Impact, call, impulse_sx
from impulsekit.design.quantities import Budget, ParameterSymbols, require_parameters
from impulsekit.model import Model

SOLVER = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-10, "ipopt.acceptable_tol": 1e-8,
          "ipopt.max_iter": 500, "ipopt.bound_relax_factor": 0.0}
"""IPOPT settings of the design NLP (exact Hessian, casadi's default; bounds not relaxed, so the parameters reported and
written back lie within theirs)."""

ACTIVE_TOL = 1e-6
"""An inequality within this (relative to its bound's scale) of its bound, with a non-zero multiplier, is active."""


@dataclass(frozen=True)
class ActiveBound:
    """One active constraint of a design optimum.

    Parameters
    ----------
    name : str
        What it bounds: ``parameter upper``, ``budget upper + fore <= 0.59``,
        ``effort arm/wrist at point 3``, ``limit arm/elbow at point 0``.
    value : float
        The constrained quantity at the optimum.
    bound : float
        The bound it sits on.
    multiplier : float
        d(mean F)/d(bound), N s per unit of the bound: what relaxing it by one unit would buy.
    """

    name: str
    value: float
    bound: float
    multiplier: float


@dataclass
class DesignResult:
    """A design optimum.

    Parameters
    ----------
    model : str
        The model's name.
    names : tuple of str
        The base parameters.
    params : ndarray
        Their optimal values.
    units : tuple of str
        Their units.
    objective : float
        The mean impulse over the task points, N s.
    impulses : ndarray, shape (K,)
        F_imp at each point, N s.
    postures : ndarray, shape (K, n_joints)
        Every joint at each point.
    points : ndarray, shape (K, m)
        The task points, m.
    active : list of ActiveBound
        The active inequality constraints and bounds.
    budgets : list of (str, float)
        Each budget's text and its value at the optimum.
    total_mass : float
        kg at the optimum.
    starts : int
        Starts tried.
    converged : int
        Starts that converged.
    seconds : float
        Wall time of the solve.
    start_objectives : list of float
        Each start's mean impulse (NaN where it failed).
    """

    model: str
    names: tuple[str, ...]
    params: np.ndarray
    units: tuple[str, ...]
    objective: float
    impulses: np.ndarray
    postures: np.ndarray
    points: np.ndarray
    active: list[ActiveBound]
    budgets: list[tuple[str, float]]
    total_mass: float
    starts: int
    converged: int
    seconds: float
    start_objectives: list[float] = field(default_factory=list)

    @property
    def param_dict(self) -> dict[str, float]:
        """The optimal parameters by name."""
        return {n: float(v) for n, v in zip(self.names, self.params)}

    def to_dict(self, joints: tuple[str, ...]) -> dict:
        """JSON-ready values (units in the key names).

        Parameters
        ----------
        joints : tuple of str
            Every joint's name (each posture is given by name).

        Returns
        -------
        dict
            The result.
        """
        return {
            "model": self.model,
            "parameters": [{"name": n, "value": float(v), "unit": u} for n, v, u in zip(self.names, self.params, self.units)],
            "mean_impulse_Ns": self.objective,
            "total_mass_kg": self.total_mass,
            "budgets": [{"budget": t, "value": v} for t, v in self.budgets],
            "points": [{"point_m": [float(c) for c in x], "impulse_Ns": float(f), "joints": dict(zip(joints, (float(v) for v in q)))}
                       for x, f, q in zip(self.points, self.impulses, self.postures)],
            "active": [{"name": a.name, "value": a.value, "bound": a.bound, "multiplier_Ns_per_unit": a.multiplier} for a in self.active],
            "starts": self.starts, "converged": self.converged, "seconds": self.seconds,
        }  # fmt: skip


class DesignProblem:
    """The design NLP of one model, task points, task and budgets (see the module docstring); build once, solve from several starts.

    Parameters
    ----------
    model : Model
        A parametric model.
    points : array_like, shape (K, m)
        The task points, base frame, m.
    task : Impact
        The contact task (direction, speed, restitution, workpiece, cutting load).
    budgets : sequence of str or Budget, optional
        ``"EXPR <= VALUE"`` / ``">="`` over the parameters and ``total_mass``.
    efforts : bool, optional
        Bound the holding torque at each point by the joints' effort limits (default True).
    fixed : dict of str to float, optional
        Parameters held at a value (not optimised).
    bounds : dict of str to (float, float), optional
        Tighter bounds of some parameters than the spec's (within them).

    Raises
    ------
    ModelNotParametricError
        The model has no parameters.
    InputError
        Points of the wrong shape, a bad budget, or an unknown fixed parameter.
    """

    def __init__(self, model: Model, points, task: Impact, budgets=(), efforts: bool = True, fixed: dict | None = None,
                 bounds: dict | None = None):
        require_parameters(model)
        self.model, self.task = model, task
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != model.task_dim or not len(pts) or not np.all(np.isfinite(pts)):
            raise InputError(f"{model.name}: points: expected K >= 1 finite points of {model.task_dim} coordinates, got shape {pts.shape}")
        self.points = pts
        K, N, t = len(pts), model.n_joints, model.parameters
        self.n_p = len(t)
        sym = ParameterSymbols(model)
        p = sym.p
        self.budgets = [b if isinstance(b, Budget) else Budget.parse(b) for b in budgets]
        qs = [ca.SX.sym(f"q{k}", N) for k in range(K)]
        imps, rows, kinds = [], [], []  # kinds: (name, lower, upper, scale)
        efforts_all = np.array(model.manifest.get("efforts") or [math.inf] * N, dtype=float)
        eff = efforts_all[model.independent_index] if efforts else np.full(model.n, math.inf)
        zero = ca.DM.zeros(model.n)
        for k, q in enumerate(qs):
            F, _ = impulse_sx(model, q, p, task)
            imps.append(F)
            x = call(model, "contact_position", q, p)["contact_position"]
            rows.append(x - pts[k])
            kinds += [(f"point {k} coordinate {c}", 0.0, 0.0, 1.0) for c in range(model.task_dim)]
            if model.closed:
                h = call(model, "closure", q, p)["residual"]
                rows.append(h)
                kinds += [(f"closure row {i} at point {k}", 0.0, 0.0, 1.0) for i in range(h.numel())]
            lim = [j for j in range(model.n) if math.isfinite(eff[j])]
            if lim:
                tau = call(model, "cutting_dynamics", q, p, qd=zero, qdd=zero, direction=ca.DM(task.direction),
                           cutting_force=task.cutting_force)["tau"]
                rows.append(ca.vertcat(*[tau[j] for j in lim]))
                kinds += [(f"effort {model.independent[j]} at point {k}", -eff[j], eff[j], eff[j]) for j in lim]
        # the spec's physical checks hold at the defaults; over the design they are constraints
        for what, e in sym.validity_rows():
            rows.append(e)
            kinds.append((f"validity: {what}", 0.0, math.inf, 1.0))
        self.mass_expr = sym.total_mass()
        for b in self.budgets:
            rows.append(sym.expression(b.expression))
            kinds.append((f"budget {b.text}", -math.inf if b.upper else b.value, b.value if b.upper else math.inf, max(1.0, abs(b.value))))
        self.kinds = kinds
        mean = sum(imps, ca.SX(0)) / K
        X = ca.vertcat(p, *qs)
        g = ca.vertcat(*rows)
        self.solver = ca.nlpsol(f"{model.name}_design", "ipopt", {"x": X, "f": -mean, "g": g}, SOLVER)
        self.evaluate = ca.Function("design_values", [X], [mean, ca.vertcat(*imps), g, self.mass_expr], ["x"],
                                    ["mean", "impulses", "g", "total_mass"])
        self.budget_values = ca.Function("budgets", [p], [ca.vertcat(*[sym.expression(b.expression) for b in self.budgets])
                                                          if self.budgets else ca.SX.zeros(0, 1)])
        lo = np.array(t.lower, float)
        hi = np.array(t.upper, float)
        for name, (a, b) in (bounds or {}).items():
            if name not in t.names:
                raise InputError(f"{model.name}: bounds: unknown parameter {name!r}; the model's are {', '.join(t.names)}")
            k = t.names.index(name)
            if not (lo[k] <= float(a) < float(b) <= hi[k]):
                raise InputError(f"{model.name}: bounds: {name}: expected lower < upper within the spec's [{lo[k]:g}, {hi[k]:g}], got [{a}, {b}]")
            lo[k], hi[k] = float(a), float(b)
        for name, v in (fixed or {}).items():
            if name not in t.names:
                raise InputError(f"{model.name}: fixed: unknown parameter {name!r}; the model's are {', '.join(t.names)}")
            lo[t.names.index(name)] = hi[t.names.index(name)] = float(v)
        self.p_lower, self.p_upper = lo, hi
        self.lbx = np.concatenate([lo] + [model.joint_limits[:, 0]] * K)
        self.ubx = np.concatenate([hi] + [model.joint_limits[:, 1]] * K)
        self.lbg = np.array([k[1] for k in kinds], float)
        self.ubg = np.array([k[2] for k in kinds], float)

    def posture_starts(self, params: np.ndarray, starts: int = 8) -> np.ndarray:
        """Every point's impulse-optimal posture at ``params`` by the existing optimiser.

        Parameters
        ----------
        params : ndarray
            The parameters.
        starts : int, optional
            The optimiser's seeds per point.

        Returns
        -------
        ndarray, shape (K, n_joints)
            Every joint at each point.

        Raises
        ------
        InfeasibleError
            A point is out of reach at ``params``.
        """
        from impulsekit.model import load
        from impulsekit.optimize.posture_optimizer import PostureOptimizer
        from impulsekit.optimize.regions import Constraints, Point

        m = load(self.model.path, params=dict(zip(self.model.parameters.names, params)))
        opt = PostureOptimizer(m)
        t = self.task
        mass = (1.0 / t.inverse_mass) if t.inverse_mass > 0 else "wall"
        out = []
        for x in self.points:
            r = opt.solve(Constraints(region=Point(tuple(x))), direction=t.direction, speed=t.speed, workpiece_mass=mass,
                          restitution=t.restitution, starts=starts)
            if not r.success:
                raise InfeasibleError(f"{self.model.name}: no posture reaches the task point {list(x)} at the start's parameters "
                                      f"({r.message})")
            q = np.asarray(r.q, float)
            out.append(q if len(q) == m.n_joints else np.asarray(m.assemble(q).joints, float).reshape(-1))
        return np.array(out)

    def parameter_starts(self, count: int) -> np.ndarray:
        """The defaults (clipped into the bounds) and ``count - 1`` Halton points of the parameter box.

        Parameters
        ----------
        count : int
            Starts.

        Returns
        -------
        ndarray, shape (count, n_p)
            One start per row.
        """
        d = np.clip(np.array(self.model.parameters.defaults), self.p_lower, self.p_upper)
        if count <= 1:
            return d[None]
        lo, hi = self.p_lower, self.p_upper
        box = np.where(np.isfinite(hi - lo), hi - lo, 0.0)
        u = halton(count - 1, self.n_p)
        return np.vstack([d, np.where(np.isfinite(lo), lo, d) + u * box])

    def solve(self, starts: int = 6, postures: np.ndarray | None = None) -> DesignResult:
        """Solve from the defaults and Halton points of the parameter box; the best converged start.

        Parameters
        ----------
        starts : int, optional
            Parameter starts (the first is the defaults).
        postures : ndarray, shape (K, n_joints), optional
            Starting postures of every point (default: the existing optimiser's at the defaults).

        Returns
        -------
        DesignResult
            The optimum.

        Raises
        ------
        InfeasibleError
            No start converged to a point satisfying the constraints.
        """
        t0 = time.perf_counter()
        if starts < 1:
            raise InputError(f"{self.model.name}: starts: expected at least 1, got {starts}")
        Q0 = self.posture_starts(np.array(self.model.parameters.defaults)) if postures is None else np.asarray(postures, float)
        best, objectives, ok = None, [], 0
        for p0 in self.parameter_starts(starts):
            r = self.solver(x0=np.concatenate([p0, Q0.ravel()]), lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg)
            st = self.solver.stats()
            good = st["success"] or st["return_status"] in ("Solved_To_Acceptable_Level",)
            f = -float(r["f"]) if good else math.nan
            objectives.append(f)
            if good:
                ok += 1
                if best is None or f > best[0]:
                    best = (f, {k: np.asarray(v, float).ravel() for k, v in r.items()})
        if best is None:
            raise InfeasibleError(f"{self.model.name}: the design problem: no start of {starts} converged (the task points may be out of "
                                  "reach for every parameter within the bounds and budgets)")
        return self._result(best[1], starts, ok, time.perf_counter() - t0, objectives)

    def _result(self, r: dict, starts: int, ok: int, seconds: float, objectives: list[float]) -> DesignResult:
        x, lam_g, lam_x = r["x"], r["lam_g"], r["lam_x"]
        mean, imps, g, mass = (np.asarray(v, float).ravel() for v in self.evaluate(x))
        K, N, t = len(self.points), self.model.n_joints, self.model.parameters
        p = x[: self.n_p]
        active = []
        for i, (name, lo, hi, scale) in enumerate(self.kinds):
            if lo == hi:
                continue  # equality rows (task points, closures) hold at every optimum
            for b in (lo, hi):
                if math.isfinite(b) and abs(g[i] - b) <= ACTIVE_TOL * max(1.0, abs(scale)) and abs(lam_g[i]) > 1e-9:
                    active.append(ActiveBound(name, float(g[i]), float(b), float(lam_g[i])))
        names = [f"parameter {n}" for n in t.names] + [f"limit {j} at point {k}" for k in range(K) for j in self.model.joints]
        for i in range(len(x)):
            for b in (self.lbx[i], self.ubx[i]):
                if math.isfinite(b) and abs(x[i] - b) <= ACTIVE_TOL * max(1.0, abs(b)) and abs(lam_x[i]) > 1e-9 and self.lbx[i] != self.ubx[i]:
                    active.append(ActiveBound(names[i], float(x[i]), float(b), float(lam_x[i])))
        bvals = np.asarray(self.budget_values(p), float).ravel()
        return DesignResult(self.model.name, t.names, p.copy(), t.units, float(mean[0]), imps, x[self.n_p:].reshape(K, N), self.points,
                            active, [(b.text, float(v)) for b, v in zip(self.budgets, bvals)], float(mass[0]), starts, ok, seconds,
                            objectives)


def design(model: Model, points, direction="x", speed: float = 0.6, workpiece_mass="soft", restitution: float = 0.0,
           cutting_force: float = 0.0, budgets=(), efforts: bool = True, starts: int = 6, bounds: dict | None = None) -> DesignResult:
    """Maximise the mean impulse over ``points`` over the parameters and the postures (:class:`DesignProblem`).

    Parameters
    ----------
    model : Model
        A parametric model.
    points : array_like, shape (K, m)
        The task points, m.
    direction : array_like or str, optional
        The contact normal n (``"x"``, ``"-y"``, or components; default +x).
    speed : float, optional
        Contact speed, m/s (default 0.6).
    workpiece_mass : float or str, optional
        M_c, kg, or ``"soft"``, ``"hard"``, ``"wall"`` (default soft).
    restitution : float, optional
        Coefficient of restitution e in [0, 1] (default 0).
    cutting_force : float, optional
        N, the workpiece's push back along -n in the effort constraints.
    budgets : sequence of str, optional
        ``"EXPR <= VALUE"`` or ``">="`` over the parameters and ``total_mass``.
    efforts : bool, optional
        Bound the holding torques by the joints' effort limits.
    starts : int, optional
        Parameter starts.
    bounds : dict of str to (float, float), optional
        Tighter parameter bounds than the spec's.

    Returns
    -------
    DesignResult
        The optimum.

    Examples
    --------
    A two-link planar arm whose upper-arm length is a parameter, derived (sympy, once) and loaded:

    >>> import tempfile, tomllib
    >>> from pathlib import Path
    >>> import impulsekit as ik
    >>> from impulsekit.modeling.derive import derive
    >>> from impulsekit.modeling.spec import parse_spec
    >>> spec = parse_spec(tomllib.loads('''
    ... name = "two_link"
    ... planar = true
    ... gravity = [0, -9.81, 0]
    ... parameters = { upper = { value = 0.33, bounds = [0.2, 0.45], unit = "m" } }
    ... [[chain]]
    ... name = "arm"
    ... [[chain.link]]
    ... name = "upper_arm"
    ... joint = { name = "shoulder", type = "revolute", axis = [0, 0, 1], limits = [-3.1416, 3.1416], effort = 68.6 }
    ... mass = "2.1 * upper / 0.33"
    ... com = ["upper / 2", 0, 0]
    ... inertia = [0.02]
    ... [[chain.link]]
    ... name = "forearm"
    ... joint = { name = "elbow", type = "revolute", axis = [0, 0, 1], xyz = ["upper", 0, 0], limits = [0.0, 2.79], effort = 70.0 }
    ... mass = 1.3
    ... com = [0.13, 0, 0]
    ... inertia = [0.008]
    ... [contact]
    ... chain = "arm"
    ... link = "forearm"
    ... xyz = [0.26, 0, 0]
    ... '''))
    >>> tmp = tempfile.TemporaryDirectory()
    >>> m = ik.load(derive(spec, Path(tmp.name) / "two_link"))
    >>> from impulsekit.design import design
    >>> res = design(m, [[0.4, -0.2], [0.45, -0.1]], starts=2)
    >>> res.names, bool(0.2 <= res.params[0] <= 0.45)
    (('upper',), True)
    >>> bool(abs(res.objective - res.impulses.mean()) < 1e-9)  # the mean F_imp over the task points
    True
    >>> best = ik.load(m.path, params=res.param_dict)  # the arm at the optimal length
    >>> bool(abs(best.impulse(res.postures, (1, 0)).mean() - res.objective) < 1e-6)  # re-evaluated there
    True
    >>> tmp.cleanup()
    """
    task = Impact.of(model, direction, speed, workpiece_mass, restitution, cutting_force)
    return DesignProblem(model, points, task, budgets, efforts, bounds=bounds).solve(starts)
