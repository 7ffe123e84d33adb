"""What the optimisers return: ActiveConstraint, StartResult, OptimizationResult, PointsResult, StrokeResult.

Each result carries its status and a message; ``raise_for_status`` turns a result without an
answer into the matching :class:`~impulsekit.core.errors.OptimizationError`.
"""

from __future__ import annotations

import csv
import functools
import math
import reprlib
import threading
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from impulsekit.core.errors import InfeasibleError, OptimizationError, UnboundedImpulseError
from impulsekit.optimize.messages import renamed_active


@dataclass
class ActiveConstraint:
    """A constraint at its bound at the answer.

    ``multiplier`` is IPOPT's (casadi sign convention: > 0 at an upper bound, < 0 at a lower
    one) for the objective n^T G I*^-1 G^T n (1/kg); ``impulse_sensitivity`` is dF_imp / d bound,
    the impulse gained per unit the bound is moved (N s per rad, m, N s ... of the bound).

    Parameters
    ----------
    name : str
        The constraint's name (e.g. ``"contact x"``, a joint's limit).
    kind : str
        Its kind (region, joint limit, tool angle, internal impulse, ...).
    side : str
        ``"lower"`` or ``"upper"``.
    value : float
        The constrained quantity at the answer (its own unit).
    bound : float
        The bound it is at.
    multiplier : float
        IPOPT's multiplier (casadi sign convention).
    impulse_sensitivity : float
        dF_imp / d bound, N s per unit of the bound.
    """

    name: str
    kind: str  # joint_limit, region, tool, internal_force, internal_moment, closure, stroke_height, posture_change
    side: str  # lower, upper, equality
    value: float
    bound: float
    multiplier: float
    impulse_sensitivity: float

    def to_dict(self) -> dict:
        """The result as plain JSON data (arrays as lists).

        Returns
        -------
        dict
            Every field, JSON-ready.
        """
        return dict(self.__dict__)


@dataclass
class StartResult:
    """One IPOPT solve of a multi-start.

    Parameters
    ----------
    index : int
        The start's number.
    origin : str
        ``"warm"`` (an initial posture) or ``"seed"`` (a Halton point).
    status : str
        IPOPT's return status.
    success : bool
        IPOPT converged to a feasible point.
    impulse : float
        F_imp at the start's answer, N s.
    objective : float
        The NLP objective at the answer.
    violation : float
        Largest constraint violation.
    iterations : int
        IPOPT iterations.
    seconds : float
        Wall time, s.
    q0 : ndarray, shape (n_joints,)
        The starting posture, rad or m.
    q : ndarray, shape (n_joints,)
        The answer, rad or m.
    g : ndarray, optional
        Constraint values at the answer.
    lam_x : ndarray, optional
        Multipliers of the variable bounds.
    lam_g : ndarray, optional
        Multipliers of the constraints.
    x0 : ndarray, shape (n_joints,), optional
        The posture IPOPT started from: ``q0`` projected onto the constraints (and moved downhill
        when several starts are batched), rad or m.
    """

    index: int
    origin: str  # "seed" (Halton) or "warm" (given initial posture)
    status: str  # IPOPT's return status
    success: bool
    impulse: float
    objective: float  # n^T G I*^-1 G^T n at the end, 1/kg
    violation: float
    iterations: int
    seconds: float
    q0: np.ndarray
    q: np.ndarray
    g: np.ndarray = field(default=None, repr=False)  # type: ignore[assignment]
    lam_x: np.ndarray = field(default=None, repr=False)  # type: ignore[assignment]
    lam_g: np.ndarray = field(default=None, repr=False)  # type: ignore[assignment]
    x0: np.ndarray = field(default=None, repr=False)  # type: ignore[assignment]

    def to_dict(self) -> dict:
        """The result as plain JSON data (arrays as lists).

        Returns
        -------
        dict
            Every field, JSON-ready.
        """
        return {"start": self.index, "origin": self.origin, "status": self.status, "success": self.success,
                "impulse": self.impulse if self.success else None, "violation": self.violation, "iterations": self.iterations,
                "seconds": self.seconds, "q0": self.q0.tolist(), "q": self.q.tolist()}


class OptimizationResult:
    """The answer of :meth:`PostureOptimizer.solve`.

    ``status``: "optimal", "infeasible" (no start found a posture satisfying the
    constraints), "unbounded" (rigid wall, a posture singular along n is feasible: F_imp has
    no finite maximum; ``q`` is that posture, ``impulse`` inf) or "failed" (IPOPT converged
    from no start). ``success`` only for "optimal"; otherwise ``message`` says why and
    ``impulse`` is not an answer (NaN, or inf when unbounded).

    Built by keyword, every field given (this constructor), or through one of two named
    constructors: :meth:`failed` (no posture: NaN fields, no active constraint) and
    :meth:`deferred` (an optimal answer whose analysis, the :attr:`DEFERRED` fields: contact
    point, orientation, internal impulses, active constraints, local optima, message, task and
    constraints, is computed the first time one of them is read: a batch that only compares
    impulses does not pay for it). The deferred fields are :func:`functools.cached_property`
    attributes: given to the constructor, they are plain attributes from the start. The values
    are the same either way.

    Parameters
    ----------
    model : str
        The model's name.
    joints : tuple of str
        Names of the posture's joints.
    status : str
        See above.
    success : bool
        There is an answer.
    message : str
        What happened, in a sentence.
    impulse : float
        F_imp at the answer, N s.
    q : ndarray, shape (n,)
        The answer, rad or m; NaN when there is none.
    contact_point : ndarray, shape (m,)
        The contact point in the base frame, m.
    orientation : float or ndarray
        Planar: the contact link's angle (rad, wrapped); spatial: its rotation, (3, 3).
    direction : ndarray, shape (m,)
        The unit n the impulse is along (the tool axis when tied).
    arm_effective_mass : float
        The arm's effective mass along n, kg.
    mobility : float
        n^T G I*^-1 G^T n, 1/kg.
    internal_force : ndarray, shape (n_joints,)
        |internal force impulse| per joint, N s.
    internal_moment : ndarray, shape (n_joints,)
        |internal moment impulse| per joint, N m s.
    active_constraints : list of ActiveConstraint
        The constraints at their bounds (``active`` is its deprecated old name).
    starts : list of StartResult
        Every start's outcome.
    local_optima : list of dict
        The distinct local optima found.
    iterations : int
        IPOPT iterations over all starts.
    seconds : float
        Wall time, s.
    task : dict
        Direction, speed, mass, restitution as solved.
    constraints : dict
        The constraints as solved.
    """

    model: str
    joints: tuple[str, ...]
    status: str
    success: bool
    impulse: float  # F_imp, N s
    q: np.ndarray  # (n,), NaN when there is no answer
    arm_effective_mass: float  # kg
    mobility: float  # n^T G I*^-1 G^T n, 1/kg
    starts: list[StartResult]
    iterations: int
    seconds: float

    FIELDS = ("model", "joints", "status", "success", "message", "impulse", "q", "contact_point", "orientation", "direction",
              "arm_effective_mass", "mobility", "internal_force", "internal_moment", "active_constraints", "starts", "local_optima", "iterations",
              "seconds", "task", "constraints")
    """Every field, in order (the constructor's keywords; ``repr`` and ``==`` go through them)."""

    DEFERRED = ("message", "contact_point", "orientation", "direction", "internal_force", "internal_moment", "active_constraints", "local_optima",
                "task", "constraints")
    """The fields a :meth:`PostureOptimizer.solve` answer computes when one of them is first read (:meth:`deferred`)."""

    def __init__(self, *, model: str, joints: tuple[str, ...], status: str, success: bool, message: str, impulse: float, q: np.ndarray,
                 contact_point: np.ndarray, orientation, direction: np.ndarray, arm_effective_mass: float, mobility: float,
                 internal_force: np.ndarray, internal_moment: np.ndarray, active_constraints: list[ActiveConstraint], starts: list[StartResult],
                 local_optima: list[dict], iterations: int, seconds: float, task: dict, constraints: dict):
        self._answer(model, joints, status, success, impulse, q, arm_effective_mass, mobility, starts, iterations, seconds)
        # the deferred fields given: instance attributes, in front of their cached properties
        self.message, self.contact_point, self.orientation, self.direction = message, contact_point, orientation, direction
        self.internal_force, self.internal_moment, self.active_constraints = internal_force, internal_moment, active_constraints
        self.local_optima, self.task, self.constraints = local_optima, task, constraints

    def _answer(self, model, joints, status, success, impulse, q, arm_effective_mass, mobility, starts, iterations, seconds) -> None:
        """Set the fields that are never deferred."""
        self.model, self.joints, self.status, self.success = model, joints, status, success
        self.impulse, self.q, self.arm_effective_mass, self.mobility = impulse, q, arm_effective_mass, mobility
        self.starts, self.iterations, self.seconds = starts, iterations, seconds

    @classmethod
    def failed(cls, *, model: str, joints: tuple[str, ...], task_dim: int, status: str, message: str, starts: list[StartResult],
               iterations: int, seconds: float, task: dict, constraints: dict) -> OptimizationResult:
        """A result without a posture: ``status`` "infeasible" or "failed", every number NaN.

        ``q``, ``contact_point``, ``direction``, ``internal_force`` and ``internal_moment`` are
        NaN arrays (each its own), ``impulse``, ``mobility`` and ``arm_effective_mass`` NaN,
        ``orientation`` None, no active constraint and no local optimum;
        :meth:`raise_for_status` raises the status's :class:`OptimizationError`.

        Parameters
        ----------
        model : str
            The model's name.
        joints : tuple of str
            Names of the posture's joints.
        task_dim : int
            The contact point's coordinates (2 planar, 3 spatial).
        status : str
            ``"infeasible"`` or ``"failed"``.
        message : str
            Why there is no answer, in a sentence.
        starts : list of StartResult
            Every start's outcome.
        iterations : int
            IPOPT iterations over all starts.
        seconds : float
            Wall time, s.
        task : dict
            Direction, speed, mass, restitution as solved.
        constraints : dict
            The constraints as solved.

        Returns
        -------
        OptimizationResult
            The result, ``success`` False.

        Raises
        ------
        ValueError
            If ``status`` is not "infeasible" or "failed".
        """
        if status not in ("infeasible", "failed"):
            raise ValueError(f"OptimizationResult.failed: expected status 'infeasible' or 'failed', got {status!r}")
        nanq = np.full(len(joints), np.nan)
        return cls(model=model, joints=joints, status=status, success=False, message=message, impulse=math.nan, q=nanq,
                   contact_point=np.full(task_dim, np.nan), orientation=None, direction=np.full(task_dim, np.nan),
                   arm_effective_mass=math.nan, mobility=math.nan, internal_force=nanq.copy(), internal_moment=nanq.copy(),
                   active_constraints=[], starts=starts, local_optima=[], iterations=iterations, seconds=seconds, task=task, constraints=constraints)

    @classmethod
    def deferred(cls, fill: Callable[[], dict], *, model: str, joints: tuple[str, ...], status: str, success: bool, impulse: float,
                 q: np.ndarray, arm_effective_mass: float, mobility: float, starts: list[StartResult], iterations: int,
                 seconds: float) -> OptimizationResult:
        """A result whose :attr:`DEFERRED` fields are computed by ``fill()`` the first time any of them is read.

        The answer (status, impulse, posture, mobility, starts, ...) is given at once; the analysis
        around it (contact point, orientation, internal impulses, active constraints with their
        multipliers and sensitivities, local optima, message, task and constraint descriptions) is
        not needed by a batch that only compares impulses, and costs as much as a tenth of a small
        NLP's solve. Reading any deferred field fills in all of them, once (also across threads);
        comparing, copying, pickling or printing the result does too.

        Parameters
        ----------
        fill : callable
            Returns every :attr:`DEFERRED` field by name; called at most once.
        model : str
            The model's name.
        joints : tuple of str
            Names of the posture's joints.
        status : str
            The status.
        success : bool
            There is an answer.
        impulse : float
            F_imp at the answer, N s.
        q : ndarray, shape (n,)
            The answer, rad or m.
        arm_effective_mass : float
            The arm's effective mass along n, kg.
        mobility : float
            n^T G I*^-1 G^T n, 1/kg.
        starts : list of StartResult
            Every start's outcome.
        iterations : int
            IPOPT iterations over all starts.
        seconds : float
            Wall time, s.

        Returns
        -------
        OptimizationResult
            The result.
        """
        self = cls.__new__(cls)
        self._answer(model, joints, status, success, impulse, q, arm_effective_mass, mobility, starts, iterations, seconds)
        self._fill = fill
        return self

    def _fill_in(self) -> dict:
        """Every deferred field into the instance (``fill()`` called once, under a lock); returns the instance's fields."""
        d = self.__dict__
        if "_fill" in d:
            with _FILL_LOCK:
                fill = d.get("_fill")
                if fill is not None:  # not filled in by another thread meanwhile
                    d.update(fill())
                    del d["_fill"]
        return d

    # The deferred fields: each read from the instance once filled in (cached_property), computed together on the first read.
    @functools.cached_property
    def message(self) -> str:
        """What happened, in a sentence (deferred)."""
        return self._fill_in()["message"]

    @functools.cached_property
    def contact_point(self) -> np.ndarray:
        """The contact point in the base frame, m, shape (m,) (deferred)."""
        return self._fill_in()["contact_point"]

    @functools.cached_property
    def orientation(self):
        """Planar: the contact link's angle (rad, wrapped); spatial: its rotation, (3, 3) (deferred)."""
        return self._fill_in()["orientation"]

    @functools.cached_property
    def direction(self) -> np.ndarray:
        """The unit n the impulse is along (the tool axis when tied), shape (m,) (deferred)."""
        return self._fill_in()["direction"]

    @functools.cached_property
    def internal_force(self) -> np.ndarray:
        """|internal force impulse| per joint, N s (deferred)."""
        return self._fill_in()["internal_force"]

    @functools.cached_property
    def internal_moment(self) -> np.ndarray:
        """|internal moment impulse| per joint, N m s (deferred)."""
        return self._fill_in()["internal_moment"]

    @functools.cached_property
    def active_constraints(self) -> list[ActiveConstraint]:
        """The constraints at their bounds (deferred)."""
        return self._fill_in()["active_constraints"]

    @property
    def active(self) -> list:
        """Deprecated: the old name of :attr:`active_constraints` (DeprecationWarning)."""
        return renamed_active(self)

    @functools.cached_property
    def local_optima(self) -> list[dict]:
        """The distinct local optima found (deferred)."""
        return self._fill_in()["local_optima"]

    @functools.cached_property
    def task(self) -> dict:
        """Direction, speed, mass, restitution as solved (deferred)."""
        return self._fill_in()["task"]

    @functools.cached_property
    def constraints(self) -> dict:
        """The constraints as solved (deferred)."""
        return self._fill_in()["constraints"]

    @reprlib.recursive_repr()
    def __repr__(self) -> str:  # every field, in order (as a dataclass's)
        return f"{type(self).__qualname__}(" + ", ".join(f"{name}={getattr(self, name)!r}" for name in self.FIELDS) + ")"

    def __eq__(self, other):  # every field, in order (as a dataclass's)
        if other.__class__ is not self.__class__:
            return NotImplemented
        return tuple(getattr(self, n) for n in self.FIELDS) == tuple(getattr(other, n) for n in self.FIELDS)

    __hash__ = None  # type: ignore[assignment]  (mutable, compared by value)

    def __getstate__(self) -> dict:  # pickle and copy: every field, never the filler (it holds the solver)
        return dict(self._fill_in())

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)

    @property
    def best_start(self) -> StartResult | None:
        """The start that gave the answer (None without one)."""
        ok = [s for s in self.starts if s.success]
        return min(ok, key=lambda s: s.objective) if ok else None

    def raise_for_status(self) -> OptimizationResult:
        """This result, or the matching :class:`OptimizationError` subclass when it has no answer.

        Returns
        -------
        OptimizationResult
            ``self`` when it has an answer.

        Raises
        ------
        OptimizationError
            ``InfeasibleError``, ``UnboundedError`` or the failure's subclass.
        """
        if self.success:
            return self
        cls = {"infeasible": InfeasibleError, "unbounded": UnboundedImpulseError}.get(self.status, OptimizationError)
        raise cls(self.message, self)

    def to_dict(self) -> dict:
        """The result as plain JSON data (arrays as lists).

        Returns
        -------
        dict
            Every field, JSON-ready.
        """
        has_q = bool(np.all(np.isfinite(self.q)))
        planar = not isinstance(self.orientation, np.ndarray)
        return {
            "model": self.model,
            "status": self.status,
            "success": self.success,
            "message": self.message,
            "impulse": self.impulse if (self.success or self.status == "unbounded") else None,
            "joints": dict(zip(self.joints, self.q.tolist())) if has_q else None,
            "contact_point": self.contact_point.tolist() if has_q else None,
            "tool_angle" if planar else "tool_rotation": (self.orientation if planar else self.orientation.tolist()) if has_q else None,
            "direction": self.direction.tolist() if has_q else None,
            "arm_effective_mass": self.arm_effective_mass if has_q else None,
            "internal_impulse": ({j: {"force": float(f), "moment": float(mo)} for j, f, mo in zip(self.joints, self.internal_force, self.internal_moment)}
                                 if has_q and np.all(np.isfinite(self.internal_force)) else None),
            "active_constraints": [a.to_dict() for a in self.active_constraints],
            "iterations": self.iterations,
            "seconds": self.seconds,
            "starts": len(self.starts),
            "successful_starts": sum(s.success for s in self.starts),
            "local_optima": self.local_optima,
            "task": self.task,
            "constraints": self.constraints,
        }

    def to_csv(self, path) -> None:
        """One row per start: status, impulse, iterations, time, initial and final posture; the answer flagged.

        Parameters
        ----------
        path : str or os.PathLike
            The CSV file to write.
        """
        best = self.best_start
        with open(path, "w", newline="") as fh:
            fh.write(f"# posture optimisation of {self.model}: status {self.status}; {self.message}\n")
            w = csv.writer(fh)
            n = len(self.joints)
            w.writerow(["start", "origin", "status", "success", "best", "impulse_Ns", "violation", "iterations", "seconds"]
                       + [f"q0_{j}" for j in self.joints] + [f"q_{j}" for j in self.joints])
            for s in self.starts:
                w.writerow([s.index, s.origin, s.status, int(s.success), int(s is best), repr(s.impulse) if s.success else "",
                            f"{s.violation:.3g}", s.iterations, f"{s.seconds:.6f}"] + [repr(float(v)) for v in s.q0[:n]] + [repr(float(v)) for v in s.q[:n]])



_FILL_LOCK = threading.Lock()
"""OptimizationResult: one thread fills a deferred result in; another reading it meanwhile waits."""


@dataclass
class PointsResult:
    """Impulse-optimal postures at pinned contact points (:meth:`PostureOptimizer.solve_points`).

    Parameters
    ----------
    targets : ndarray, shape (K, m)
        The pinned contact points in the base frame, m.
    q : ndarray, shape (K, n_joints)
        The posture at each, rad or m (NaN without an answer).
    success : ndarray of bool, shape (K,)
        There is an answer.
    impulse : ndarray, shape (K,)
        F_imp, N s.
    status : list of str
        Per point status.
    reason : list of str
        Why a point has no answer (empty otherwise).
    iterations : ndarray, shape (K,)
        IPOPT iterations per point.
    seconds : float
        Wall time, s.
    """

    targets: np.ndarray  # (K, m)
    q: np.ndarray  # (K, n), NaN where unreachable
    success: np.ndarray  # (K,)
    impulse: np.ndarray  # (K,), N s
    status: list[str]
    reason: list[str]  # "" where reached
    iterations: np.ndarray
    seconds: float


@dataclass
class StrokeResult:
    """The answer of :meth:`StrokeOptimizer.solve`: the best stroke height and a posture per point.

    The stroke points are ``origin + s_k axis + height normal`` (planar default: ``(s_k, height)``);
    ``impulse[k]`` is F_imp at point k along ``direction``. ``status`` as for
    :class:`OptimizationResult`; ``value`` is the objective: the mean or the minimum F_imp, N s.

    Parameters
    ----------
    model : str
        The model's name.
    joints : tuple of str
        Names of the posture's joints.
    status : str
        As for :class:`OptimizationResult`.
    success : bool
        There is an answer.
    message : str
        What happened, in a sentence.
    objective : str
        ``"mean"`` or ``"min"`` impulse along the stroke.
    value : float
        The objective at the answer, N s.
    height : float
        The best stroke height, m along ``normal``.
    s : ndarray, shape (K,)
        The points' coordinates along the stroke axis, m.
    points : ndarray, shape (K, m)
        The stroke points in the base frame, m.
    q : ndarray, shape (K, n_joints)
        The posture at each point, rad or m.
    impulse : ndarray, shape (K,)
        F_imp at each point, N s.
    direction : ndarray, shape (m,)
        The unit saw direction.
    posture_change : ndarray, shape (K - 1,)
        Joint-space distance between neighbouring postures.
    active_constraints : list of ActiveConstraint
        The constraints at their bounds (``active`` is its deprecated old name).
    starts : list of dict
        Every start's outcome.
    iterations : int
        IPOPT iterations.
    seconds : float
        Wall time, s.
    task : dict
        The task as solved.
    constraints : dict
        The constraints as solved.
    """

    model: str
    joints: tuple[str, ...]
    status: str
    success: bool
    message: str
    objective: str  # "mean" or "min"
    value: float
    height: float
    s: np.ndarray  # (K,) positions along the stroke axis, m
    points: np.ndarray  # (K, m)
    q: np.ndarray  # (K, n)
    impulse: np.ndarray  # (K,)
    direction: np.ndarray  # (K, m): n at each point (the tool axis when tied)
    posture_change: np.ndarray  # (K-1, n): q[k+1] - q[k], full-turn joints wrapped
    active_constraints: list[ActiveConstraint]
    starts: list[dict]
    iterations: int
    seconds: float
    task: dict
    constraints: dict

    @property
    def active(self) -> list:
        """Deprecated: the old name of :attr:`active_constraints` (DeprecationWarning)."""
        return renamed_active(self)

    @property
    def mean(self) -> float:
        """Mean F_imp over the stroke points, N s."""
        return float(np.mean(self.impulse)) if self.success else math.nan

    @property
    def minimum(self) -> float:
        """Smallest F_imp over the stroke points, N s."""
        return float(np.min(self.impulse)) if self.success else math.nan

    def raise_for_status(self) -> StrokeResult:
        """This result, or the matching :class:`OptimizationError` subclass when it has no answer.

        Returns
        -------
        StrokeResult
            ``self`` when it has an answer.

        Raises
        ------
        OptimizationError
            ``InfeasibleError``, ``UnboundedError`` or the failure's subclass.
        """
        if self.success:
            return self
        cls = {"infeasible": InfeasibleError, "unbounded": UnboundedImpulseError}.get(self.status, OptimizationError)
        raise cls(self.message, self)

    def to_dict(self) -> dict:
        """The result as plain JSON data (arrays as lists).

        Returns
        -------
        dict
            Every field, JSON-ready.
        """
        ok = self.success
        return {
            "model": self.model, "status": self.status, "success": ok, "message": self.message, "objective": self.objective,
            "impulse": self.value if ok else None, "mean_impulse": self.mean if ok else None, "min_impulse": self.minimum if ok else None,
            "height": self.height if ok else None,
            "points": [{"s": float(sk), "contact_point": pt.tolist(), "impulse": float(f), "joints": dict(zip(self.joints, qk.tolist()))}
                       for sk, pt, f, qk in zip(self.s, self.points, self.impulse, self.q)] if ok else None,
            "max_posture_change": dict(zip(self.joints, np.max(np.abs(self.posture_change), axis=0).tolist())) if ok and len(self.posture_change) else None,
            "active_constraints": [a.to_dict() for a in self.active_constraints],
            "iterations": self.iterations, "seconds": self.seconds, "starts": self.starts, "task": self.task, "constraints": self.constraints,
        }

    def to_csv(self, path) -> None:
        """One row per stroke point: position, contact point, impulse, posture.

        Parameters
        ----------
        path : str or os.PathLike
            The CSV file to write.
        """
        with open(path, "w", newline="") as fh:
            fh.write(f"# stroke optimisation of {self.model} ({self.objective} impulse): status {self.status}; {self.message}\n")
            w = csv.writer(fh)
            m = self.points.shape[1]
            w.writerow(["k", "s_m"] + [f"{'xyz'[i]}_m" for i in range(m)] + ["impulse_Ns"] + [f"q_{j}" for j in self.joints])
            if self.success:
                for k, (sk, pt, f, qk) in enumerate(zip(self.s, self.points, self.impulse, self.q)):
                    w.writerow([k, repr(float(sk))] + [repr(float(v)) for v in pt] + [repr(float(f))] + [repr(float(v)) for v in qk])
