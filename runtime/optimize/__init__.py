"""Constrained posture optimisation: the posture that maximises the external impulse.

For a given contact direction n, speed |v|, workpiece effective mass M_c and restitution e,
find the joints q that maximise F_imp (eq. 19) subject to any combination of

* joint limits (the spec's, or overridden),
* the contact point inside a region: a :class:`Box`, a convex :class:`Polytope` ``A x <= b``
  (e.g. a polygon from its vertices) or pinned at a :class:`Point`,
* tool orientation bounds (planar: the contact link's absolute angle; spatial: a cone
  about a world axis),
* the contact direction tied to the tool axis (the saw moves along its blade:
  ``direction="tool"``),
* bounds on the internal impulse carried by chosen joints (the impulsive joint reactions
  of the generated ``internal_impulse`` function, DESIGN.md section 3), so that a wrist or a
  gearbox survives the blow.

The NLP is built once per constraint *structure* in casadi SX by calling the loaded
generated functions symbolically, so IPOPT gets exact first and second derivatives; the
task (direction, speed, mass, restitution) and the constraint *values* (limits, region
bounds, tool bounds, internal bounds) are parameters or bounds, so re-solving with new
values does not rebuild anything.

The objective handed to IPOPT is the denominator of eq. (19) without the constant 1/M_c,
the arm's inverse effective mass along n, ``n^T G I*^-1 G^T n``: the numerator
``(1+e)|v|`` does not depend on the posture, so minimising the denominator maximises F_imp,
and it stays bounded and smooth where F_imp against a rigid wall grows without bound (a
posture singular along n). Such an optimum is reported as ``status="unbounded"``.

Global answers come from multi-start: a deterministic Halton set over the joint ranges,
pulled onto the feasible set by a batched Gauss-Newton projection (closure, region and tool
rows, clipped into the limits; the first ``starts`` points that reach it are kept), moved
downhill along it by a cheap batched descent, then one IPOPT solve per start. Every result
carries its status, success, objective, posture, contact point, active constraints with
multipliers and impulse sensitivities, iterations and time. A problem without a feasible
posture gives ``status="infeasible"`` and a message, never a number.

A closed chain's decision variables are all its joints, with the loop closure as equality
constraints; postures in results are every joint (``model.joints``). A revolute joint whose
range covers a full turn is unbounded for IPOPT (its ends are one angle) and answers are
wrapped back into its range.

:meth:`PostureOptimizer.solve_points` pins the contact at many points at once (the
``impulse_optimal`` posture policy of :mod:`impulsekit.posture`, impulse maps): batched
screening, answers carried between neighbouring points, IPOPT polishing per point.

:class:`StrokeOptimizer` optimises a whole sawing stroke: the height of a line through a set
of stroke points and the posture at each, maximising the mean or the minimum impulse along
it, with limits on the posture change between neighbouring points.
"""

from __future__ import annotations

import csv
import logging
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from impulsekit.core.errors import ImpulsekitError, InfeasibleError, InputError, OptimizationError, UnboundedImpulseError  # noqa: F401  (re-exported)
from impulsekit.core.halton import halton
from impulsekit.model import SINGULAR_RATIO, Model, workpiece_inverse_mass

log = logging.getLogger(__name__)

OK_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
FEAS_TOL = 1e-7
"""Constraint violation accepted at an answer (m, rad, or the constraint's own unit), relative to max(1, |bound|)."""
ACTIVE_TOL = 1e-6
"""A constraint within this distance of its bound (relative to max(1, |bound|)) is reported as active."""
DISTINCT_TOL = 1e-3
"""Two local optima whose postures differ by less than this (rad or m, every joint) are the same."""
PROJECTION_STEPS = 12
SEED_POOL = 4
"""solve: Halton points projected per start wanted; the first feasible ones are the starts."""
DESCEND_STARTS = True
"""solve: move the projected starts downhill (the batched screening descent) before IPOPT."""
SCREEN_TOL = 1e-6
"""solve_points: screened candidates within this violation are ranked and polished."""
POLISH_MARGIN = 0.25
"""solve_points: other basins screened within this fraction of the best objective are polished too."""
NEIGHBOUR_RADIUS = 0.1
"""solve_points: an answer is carried to points at most this far away (m) as a further candidate."""
NEIGHBOUR_WINDOW = 256
"""solve_points: how many targets before (forward pass) and after (backward pass) are searched for the nearest."""
SUSPECT_SINGULAR = 1e-4
"""Against a rigid wall, an optimum whose effective mass exceeds 1/SUSPECT_SINGULAR times the arm's
mass is checked for a feasible singular posture nearby (F_imp unbounded)."""

IPOPT_OPTIONS = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    "ipopt.tol": 1e-9,
    "ipopt.max_iter": 200,
    # the starts are projected onto the feasible set: start the barrier low and keep the
    # start close to where it was put
    "ipopt.mu_init": 1e-2,
    "ipopt.bound_push": 1e-4,
    "ipopt.bound_frac": 1e-4,
    "ipopt.constr_viol_tol": 1e-9,
    "calc_lam_p": False,
    # a trial point at a (parallel) singularity evaluates to NaN; IPOPT backs off by itself,
    # and casadi must not print about it (library code logs, the command line prints)
    "show_eval_warnings": False,
}


# ----------------------------------------------------------------------------- errors


# ----------------------------------------------------------------------------- regions


def _vector(v, name: str, size: int | None = None, allow_inf: bool = False) -> tuple[float, ...]:
    try:
        a = np.asarray(v, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected numbers, got {v!r}") from None
    if size is not None and a.size != size:
        raise InputError(f"{name}: expected {size} numbers, got {a.size}")
    if np.any(np.isnan(a)) or (not allow_inf and not np.all(np.isfinite(a))):
        raise InputError(f"{name}: expected {'numbers' if allow_inf else 'finite numbers'}, got {a.tolist()}")
    return tuple(float(x) for x in a)


@dataclass(frozen=True)
class Box:
    """Axis-aligned box for the contact point, m: ``lower <= x <= upper`` (infinite sides allowed)."""

    lower: tuple[float, ...]
    upper: tuple[float, ...]

    def __post_init__(self):
        lo = _vector(self.lower, "box lower corner", allow_inf=True)
        hi = _vector(self.upper, "box upper corner", len(lo), allow_inf=True)
        for k, (a, b) in enumerate(zip(lo, hi)):
            if not a < b:
                raise InputError(f"box: expected min < max along axis {'xyz'[k] if k < 3 else k}, got {a:g} and {b:g}")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)

    @property
    def dim(self) -> int:
        return len(self.lower)

    def rows(self, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        lo = np.full(m, -np.inf)
        hi = np.full(m, np.inf)
        if self.dim > m:
            raise InputError(f"box: {self.dim} coordinates for a {m}-D contact point")
        lo[: self.dim], hi[: self.dim] = self.lower, self.upper
        return np.eye(m), lo, hi

    def names(self, m: int) -> list[str]:
        return [f"contact {'xyz'[k]}" for k in range(m)]

    def bounds_2d(self) -> tuple[float, float, float, float]:
        return self.lower[0], self.upper[0], self.lower[1], self.upper[1]

    def describe(self) -> str:
        return "box " + " x ".join(f"[{a:g}, {b:g}]" for a, b in zip(self.lower, self.upper)) + " m"


@dataclass(frozen=True)
class Polytope:
    """Convex region ``A x <= b`` for the contact point (x in m), one row per facet."""

    A: tuple[tuple[float, ...], ...]
    b: tuple[float, ...]
    vertices: tuple[tuple[float, ...], ...] | None = field(default=None, compare=False)

    def __post_init__(self):
        A = np.atleast_2d(np.asarray(self.A, dtype=float))
        b = np.asarray(self.b, dtype=float).reshape(-1)
        if A.ndim != 2 or A.shape[0] != b.size or A.shape[0] == 0:
            raise InputError(f"polytope: expected A (k x m) and b (k) with k >= 1, got shapes {A.shape} and {b.shape}")
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(b))):
            raise InputError("polytope: expected finite A and b")
        norms = np.linalg.norm(A, axis=1)
        if np.any(norms < 1e-12):
            raise InputError(f"polytope: row {int(np.argmin(norms))} of A is zero")
        # unit facet normals: b is then a distance in m and the tolerances mean the same on every row
        object.__setattr__(self, "A", tuple(tuple(float(v) for v in r) for r in A / norms[:, None]))
        object.__setattr__(self, "b", tuple(float(v) for v in b / norms))

    @classmethod
    def from_vertices(cls, vertices) -> Polytope:
        """A convex polygon (planar contact) from its vertices, in either winding order."""
        V = np.asarray(vertices, dtype=float)
        if V.ndim != 2 or V.shape[1] != 2 or V.shape[0] < 3 or not np.all(np.isfinite(V)):
            raise InputError(f"polygon: expected at least 3 finite (x, y) vertices, got shape {V.shape}")
        edges = np.roll(V, -1, axis=0) - V
        cross = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
        if np.any(np.abs(cross) < 1e-12) or not (np.all(cross > 0) or np.all(cross < 0)):
            raise InputError("polygon: expected the vertices of a convex polygon in order, without repeated or collinear vertices")
        if cross[0] < 0:
            V = V[::-1]
            edges = np.roll(V, -1, axis=0) - V
        A = np.c_[edges[:, 1], -edges[:, 0]]  # outward normals of a counter-clockwise polygon
        b = np.einsum("ij,ij->i", A, V)
        return cls(tuple(map(tuple, A)), tuple(b), vertices=tuple(map(tuple, np.asarray(vertices, float))))

    @property
    def dim(self) -> int:
        return len(self.A[0])

    def rows(self, m: int):
        if self.dim != m:
            raise InputError(f"polytope: rows of {self.dim} coordinates for a {m}-D contact point")
        return np.asarray(self.A), np.full(len(self.b), -np.inf), np.asarray(self.b)

    def names(self, m: int) -> list[str]:
        return [f"region facet {k} ({' '.join(f'{a:+.3g}' for a in row)}) . x" for k, row in enumerate(self.A)]

    def bounds_2d(self) -> tuple[float, float, float, float]:
        if self.vertices is None:
            raise InputError("polytope: the bounding box of an A x <= b region is not known (give vertices)")
        V = np.asarray(self.vertices)
        return float(V[:, 0].min()), float(V[:, 0].max()), float(V[:, 1].min()), float(V[:, 1].max())

    def contains(self, x: np.ndarray, tol: float = 0.0) -> np.ndarray:
        return np.all(np.atleast_2d(x) @ np.asarray(self.A).T <= np.asarray(self.b) + tol, axis=1)

    def describe(self) -> str:
        if self.vertices is not None:
            return "polygon " + ", ".join(f"({x:g}, {y:g})" for x, y in self.vertices) + " m"
        return f"polytope of {len(self.b)} facets"


@dataclass(frozen=True)
class Point:
    """The contact pinned at a point, m."""

    point: tuple[float, ...]

    def __post_init__(self):
        object.__setattr__(self, "point", _vector(self.point, "point"))

    @property
    def dim(self) -> int:
        return len(self.point)

    def rows(self, m: int):
        if self.dim != m:
            raise InputError(f"point: expected {m} coordinates, got {self.dim}")
        p = np.asarray(self.point)
        return np.eye(m), p, p

    def names(self, m: int) -> list[str]:
        return [f"contact {'xyz'[k]}" for k in range(m)]

    def describe(self) -> str:
        return "point (" + ", ".join(f"{v:g}" for v in self.point) + ") m"


Region = Box | Polytope | Point


@dataclass(frozen=True)
class InternalBound:
    """Bound on the internal impulse a joint carries (the reaction on the links outboard of it).

    ``force``: on |internal force impulse|, N s; ``moment``: on |internal moment impulse|
    about the carried link's origin, N m s (planar revolute joints carry none: their moment
    is the actuator's).
    """

    joint: str | int
    force: float | None = None
    moment: float | None = None

    def __post_init__(self):
        if self.force is None and self.moment is None:
            raise InputError(f"internal impulse bound at {self.joint}: expected a force and/or a moment limit")
        for what, v in (("force", self.force), ("moment", self.moment)):
            if v is not None and not (math.isfinite(v) and v > 0):
                raise InputError(f"internal impulse bound at {self.joint}: expected a positive finite {what} limit, got {v}")


@dataclass(frozen=True)
class Constraints:
    """The constraints of a posture optimisation, each optional (see the module docstring).

    Attributes
    ----------
    limits : joint limits overriding the spec's: an (n, 2) array (rad or m), or a mapping
        joint name -> (lo, hi) for some joints. ``lo == hi`` fixes a joint.
    region : where the contact point may be (:class:`Box`, :class:`Polytope`, :class:`Point`).
    tool_angle : planar: (lo, hi) bounds on the contact link's absolute angle, rad, taken
        modulo 2 pi (``hi - lo < 2 pi``; ``lo == hi`` fixes the tool angle).
    tool_cone : spatial: (world axis (3,), max angle rad): the tool axis within that cone.
    tool_axis : the tool's axis in the contact link's frame (default its x axis): the blade
        direction for ``direction="tool"`` and the axis of ``tool_cone``.
    internal : bounds on internal impulses (:class:`InternalBound`).
    """

    limits: object = None
    region: Region | None = None
    tool_angle: tuple[float, float] | None = None
    tool_cone: tuple[tuple[float, ...], float] | None = None
    tool_axis: tuple[float, ...] | None = None
    internal: tuple[InternalBound, ...] = ()

    def replace(self, **kw) -> Constraints:
        d = {k: getattr(self, k) for k in ("limits", "region", "tool_angle", "tool_cone", "tool_axis", "internal")}
        d.update(kw)
        return Constraints(**d)


def joint_index(model: Model, name, what: str = "joint") -> int:
    """Index of a joint given as an index, its qualified name ``chain/joint`` or its short name."""
    if isinstance(name, (int, np.integer)) and not isinstance(name, bool):
        if 0 <= int(name) < model.n_joints:
            return int(name)
        raise InputError(f"{what}: expected a joint index 0..{model.n_joints - 1}, got {name}")
    s = str(name).strip()
    hits = [i for i, j in enumerate(model.joints) if s in (j, j.split("/", 1)[-1])]
    if len(hits) == 1:
        return hits[0]
    if len(hits) > 1:
        raise InputError(f"{what}: {s!r} is ambiguous in {model.name}; give the qualified name ({', '.join(model.joints[i] for i in hits)})")
    raise InputError(f"{what}: expected a joint of {model.name} ({', '.join(model.joints)}), got {s!r}")


def resolve_limits(model: Model, limits) -> np.ndarray:
    """The (N, 2) limits of every joint (a closed chain's dependent ones too): the spec's, with ``limits`` applied."""
    out = np.array(model.joint_limits, dtype=float)
    if limits is None:
        return out
    if isinstance(limits, Mapping):
        for name, pair in limits.items():
            j = joint_index(model, name, "limits")
            out[j] = _vector(pair, f"limits of {model.joints[j]}", 2, allow_inf=True)
    else:
        a = np.asarray(limits, dtype=float)
        if a.shape != (model.n_joints, 2):
            raise InputError(f"limits: expected {model.n_joints} (lo, hi) pairs ({', '.join(model.joints)}), got shape {a.shape}")
        out = a.copy()
    for j, (lo, hi) in enumerate(out):
        if np.isnan(lo) or np.isnan(hi) or lo > hi:
            raise InputError(f"limits of {model.joints[j]}: expected lo <= hi, got {lo:g} and {hi:g}")
    return out


# ----------------------------------------------------------------------------- the NLP


@dataclass(frozen=True)
class _Structure:
    """What the NLP's expression graph depends on; everything else is a parameter or a bound."""

    region_rows: int
    tool: str | None  # None, "angle" (planar) or "cone" (spatial)
    tied: bool  # direction = R(q) tool_axis
    internal: tuple[tuple[int, str], ...]  # (joint, "force" | "moment")


@dataclass
class _Values:
    """Numbers for one solve of an NLP of a given structure."""

    structure: _Structure
    lbx: np.ndarray
    ubx: np.ndarray
    A: np.ndarray  # (k, m)
    region_lo: np.ndarray
    region_hi: np.ndarray
    region_names: list[str]
    tool_reference: np.ndarray  # planar: centre angle (1,); spatial: world axis (3,)
    tool_lo: float
    tool_hi: float
    tool_axis: np.ndarray  # (m,), unit
    internal_limits: np.ndarray  # squared limits, one per structure.internal entry
    direction: np.ndarray  # (m,), unit (unused when tied)
    speed: float
    restitution: float
    inv_mass: float
    region: Region | None = None
    tool_angle: tuple[float, float] | None = None
    limits: np.ndarray | None = None  # (n, 2) as given (lbx/ubx are the NLP's bounds)
    continuous: np.ndarray | None = None  # (n,) revolute joints whose range covers a full turn

    def wrap(self, q: np.ndarray) -> np.ndarray:
        """Postures with every full-turn joint brought into its stated range."""
        q = np.array(q, dtype=float)
        if self.continuous is not None and self.continuous.any():
            lo, hi = self.limits[self.continuous, 0], self.limits[self.continuous, 1]
            q[..., self.continuous] = np.minimum(lo + np.mod(q[..., self.continuous] - lo, 2 * math.pi), hi)
        return q


def _unit(v, m: int, name: str) -> np.ndarray:
    a = np.asarray(_vector(v, name, m))
    nrm = np.linalg.norm(a)
    if nrm < 1e-12:
        raise InputError(f"{name}: expected a non-zero vector, got {a.tolist()}")
    return a / nrm


def resolve(model: Model, constraints: Constraints | None, direction="x", speed: float = 0.6, workpiece_mass="soft",
            restitution: float = 0.0) -> _Values:
    """Validate a task and its constraints against ``model``; every problem is an :class:`InputError`."""
    c = constraints or Constraints()
    m = model.task_dim
    lim = resolve_limits(model, c.limits)
    # the task
    tied = False
    axis = np.eye(m)[0] if c.tool_axis is None else _unit(c.tool_axis, m, "tool axis")
    if isinstance(direction, str):
        key = direction.strip().lower()
        if key in ("tool", "+tool", "-tool"):
            tied = True
            if key == "-tool":
                axis = -axis
            n = axis
        elif key in ("x", "+x", "-x", "y", "+y", "-y", "z", "+z", "-z"):
            k = "xyz".index(key[-1])
            if k >= m:
                raise InputError(f"direction: {key} for a {m}-D contact")
            n = np.eye(m)[k] * (-1.0 if key.startswith("-") else 1.0)
        else:
            raise InputError(f"direction: expected a vector, +x/-x/..., or tool/-tool (along the tool axis), got {direction!r}")
    else:
        n = _unit(direction, m, "direction")
    speed = float(speed)
    if not (math.isfinite(speed) and speed >= 0):
        raise InputError(f"speed: expected a non-negative finite speed in m/s, got {speed}")
    e = float(restitution)
    if not 0.0 <= e <= 1.0:
        raise InputError(f"restitution: expected a coefficient in [0, 1], got {e}")
    inv = workpiece_inverse_mass(workpiece_mass)
    # region
    if c.region is not None:
        if not isinstance(c.region, (Box, Polytope, Point)):
            raise InputError(f"region: expected a Box, Polytope or Point, got {type(c.region).__name__}")
        A, rlo, rhi = c.region.rows(m)
        names = c.region.names(m)
    else:
        A, rlo, rhi, names = np.zeros((0, m)), np.zeros(0), np.zeros(0), []
    # tool orientation
    tool, ref, tlo, thi = None, np.zeros(0), 0.0, 0.0
    if c.tool_angle is not None:
        if not model.planar:
            raise InputError("tool angle: bounds on the contact link's angle are for planar models (use tool_cone)")
        lo, hi = _vector(c.tool_angle, "tool angle", 2)
        if not (lo <= hi and hi - lo < 2 * math.pi):
            raise InputError(f"tool angle: expected lo <= hi and hi - lo < 2 pi, got {lo:g} and {hi:g}")
        tool, ref, tlo, thi = "angle", np.array([0.5 * (lo + hi)]), -0.5 * (hi - lo), 0.5 * (hi - lo)
    if c.tool_cone is not None:
        if model.planar:
            raise InputError("tool cone: for spatial models (planar models take tool angle bounds)")
        if tool is not None:
            raise InputError("tool: give tool angle bounds or a tool cone, not both")
        w, ang = c.tool_cone
        ang = float(ang)
        if not 0 <= ang <= math.pi:
            raise InputError(f"tool cone: expected a half angle in [0, pi], got {ang}")
        tool, ref, tlo, thi = "cone", _unit(w, 3, "tool cone axis"), math.cos(ang), 1.0
    # internal impulse bounds
    internal, ilim = [], []
    if c.internal and "internal_impulse" not in model.function_names:
        raise InputError(f"internal impulse bounds: {model.name} has no internal_impulse function (not derived for closed chains yet)")
    for b in c.internal:
        if not isinstance(b, InternalBound):
            raise InputError(f"internal: expected InternalBound entries, got {b!r}")
        j = joint_index(model, b.joint, "internal impulse bound")
        for kind, v in (("force", b.force), ("moment", b.moment)):
            if v is not None:
                if (j, kind) in internal:
                    raise InputError(f"internal impulse bound: two {kind} bounds at {model.joints[j]}")
                internal.append((j, kind))
                ilim.append(float(v) ** 2)
    st = _Structure(len(rlo), tool, tied, tuple(internal))
    # a revolute joint whose range covers a full turn has no limit at all (its two ends are one
    # angle): IPOPT gets it unbounded, so that it can cross the ends, and answers are wrapped back
    cont = np.array([t == "revolute" for t in model.all_joint_types]) & (lim[:, 1] - lim[:, 0] >= 2 * math.pi - 1e-9)
    lbx = np.where(cont, -np.inf, lim[:, 0])
    ubx = np.where(cont, np.inf, lim[:, 1])
    return _Values(st, lbx, ubx, A, rlo, rhi, names, ref, tlo, thi, axis, np.array(ilim), n, speed, e, inv,
                   region=c.region, tool_angle=c.tool_angle, limits=lim, continuous=cont)


def _rotation(model: Model, orient):
    """Planar: the 2 x 2 rotation of the contact link from its angle; spatial: the 3 x 3 matrix itself."""
    if model.planar:
        th = orient[0, 0]
        return ca.vertcat(ca.horzcat(ca.cos(th), -ca.sin(th)), ca.horzcat(ca.sin(th), ca.cos(th)))
    return orient


class _PostureNLP:
    """The IPOPT problem for one model and one constraint structure, and its helpers.

    Parameters ``p`` (in order): direction (m), speed, restitution, 1/M_c, region matrix A
    (k*m, column-major), tool reference (planar 1, spatial 3, if a tool bound), tool axis (m),
    squared internal-impulse limits (one per bound).
    Rows of ``g`` (in order): closure (closed chains), region (k), tool (1), internal (one per
    bound, |F_j|^2 / limit^2 <= 1: every row is then of order one).
    """

    def __init__(self, model: Model, st: _Structure, options: dict):
        self.model, self.st = model, st
        N, m, k = model.n_joints, model.task_dim, st.region_rows  # every joint: a closed chain's closure is a constraint
        self.closed = bool(model.closed)
        q = ca.SX.sym("q", N)
        syms, self.p_slices = [], {}

        def par(name: str, size: int) -> ca.SX:
            s = ca.SX.sym(name, size)
            start = sum(v.numel() for v in syms)
            self.p_slices[name] = slice(start, start + size)
            syms.append(s)
            return s

        n_par = par("direction", m)
        speed, e, inv = par("speed", 1), par("restitution", 1), par("workpiece_inverse_mass", 1)
        A = ca.reshape(par("region_matrix", k * m), k, m) if k else None
        tref = par("tool_reference", 1 if model.planar else 3) if st.tool else None
        taxis = par("tool_axis", m) if (st.tied or st.tool == "cone") else None
        lim2 = par("internal_limits", len(st.internal)) if st.internal else None
        P = ca.vertcat(*syms)
        ex = _expressions(model, st, q, n_par, speed, e, inv, tref, taxis, lim2)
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
        self.n_p = P.numel()
        tool_out = orient if not model.planar else orient[0, 0]
        self.post = ca.Function("post", [q, P], [mob, imp, x, tool_out, n, Fi, Mi, g], ["q", "p"],
                                ["mobility", "impulse", "contact", "orientation", "direction", "force", "moment", "g"])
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

    def unrolled(self, kind: str, steps: int) -> ca.Function:
        key = (kind, steps)
        if key not in self._unrolled:
            q, P, lo, hi, lx, ux = self._args
            step = ca.Function("step", self._args, [self._steps[kind]])
            meas = ca.Function("measure", self._args, [self._measures[kind]])
            qk = q
            for _ in range(steps if self.n_feas or kind == "singular" else 0):
                qk = step(qk, P, lo, hi, lx, ux)
            self._unrolled[key] = ca.Function(f"{kind}_{steps}", self._args, [qk, meas(qk, P, lo, hi, lx, ux)])
        return self._unrolled[key]

    def held_projection(self, steps: int) -> ca.Function:
        """Gauss-Newton onto the feasibility rows moving only the joints where ``free`` is 1 (see solve_points)."""
        key = ("held", steps)
        if key not in self._unrolled:
            q, P, lo, hi, lx, ux = self._args
            free = ca.SX.sym("free", q.numel())
            step = ca.Function("held_step", [*self._args, free], [_lm_step(q, self._viol, lx, ux, free)])
            meas = ca.Function("measure", [q, P, lo, hi], [ca.norm_inf(self._viol) if self.n_feas else ca.SX(0)])
            qk = q
            for _ in range(steps if self.n_feas else 0):
                qk = step(qk, P, lo, hi, lx, ux, free)
            self._unrolled[key] = ca.Function(f"held_{steps}", [*self._args, free], [qk, meas(qk, P, lo, hi)])
        return self._unrolled[key]

    def descent(self, iterations: int = 10, pulls: int = 2) -> ca.Function:
        """Batched screening descent: ``iterations`` trial steps along the feasible set.

        Each step moves the posture by t (a shrinking schedule, 0.4 rad down to a few mrad)
        along the objective's gradient projected onto the tangent of the feasibility rows,
        pulls it back onto them (``pulls`` Gauss-Newton steps, clipped into the limits), and keeps
        the move only if the objective fell without losing feasibility. Cheap and mapped over
        many candidates, it sorts screening seeds by the local optimum they lead to rather
        than by where they landed.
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
            self._unrolled[key] = ca.Function(f"descent_{iterations}", self._args, [qk, v0])
        return self._unrolled[key]

    def continuation(self) -> ca.Function:
        """One posture carried to new bounds: projection, then the screening descent; with its objective and internal rows."""
        key = ("continuation", 0)
        if key not in self._unrolled:
            q, P, lo, hi, lx, ux = self._args
            q1, _ = self.unrolled("project", PROJECTION_STEPS)(q, P, lo, hi, lx, ux)
            q2, v2 = self.descent()(q1, P, lo, hi, lx, ux)
            f2, inner = self.screen(q2, P)
            self._unrolled[key] = ca.Function("continuation", self._args, [q2, v2, f2, inner])
        return self._unrolled[key]

    def dm(self, a: np.ndarray) -> ca.DM:
        """``ca.DM(a)``, remembered: re-solving with the same parameters or bounds skips the conversion (~15 us each)."""
        key = a.tobytes()
        d = self._dms.get(key)
        if d is None:
            if len(self._dms) > 256:
                self._dms.clear()
            d = self._dms[key] = ca.DM(a)
        return d

    def mapped(self, f: ca.Function, count: int) -> ca.Function:
        key = (f.name(), count)
        if key not in self._maps:
            self._maps[key] = f.map(count)
        return self._maps[key]

    def pack(self, v: _Values) -> np.ndarray:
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

    def bounds_g(self, v: _Values) -> tuple[np.ndarray, np.ndarray]:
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
        """
        K = Q0.shape[0]
        f = self.continuation() if descend else self.unrolled(kind, steps)
        if K > 1:
            f = self.mapped(f, K)
        lo_ = ca.DM(np.asarray(lo, float).T) if np.ndim(lo) == 2 else self.dm(np.asarray(lo, float))
        hi_ = ca.DM(np.asarray(hi, float).T) if np.ndim(hi) == 2 else self.dm(np.asarray(hi, float))
        Q, v = f(ca.DM(Q0.T), p, lo_, hi_, lbx, ubx)[:2]
        if K == 1:
            return np.array(Q.elements())[None, :], np.array(v.elements())
        return np.asarray(Q.full()).T, np.asarray(v.full()).ravel()


def _expressions(model: Model, st: _Structure, q, n_par, speed, e, inv, tref, taxis, lim2) -> dict:
    """The per-posture expressions of both NLPs, from the generated functions called on SX."""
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
        out["tool"] = ca.atan2(ca.sin(d), ca.cos(d))  # the angle from the interval's centre, wrapped to (-pi, pi]
    elif st.tool == "cone":
        out["tool"] = ca.dot(ca.mtimes(R, taxis), tref)
    if "internal_impulse" in model.function_names:
        Fi, Mi = model.function("internal_impulse")(q, n, speed * n, ca.SX.zeros(m), e, inv)
    else:  # closed chains: no internal impulses derived (bounds on them are refused in resolve)
        Fi, Mi = ca.SX.nan(m, model.n_joints), ca.SX.nan(1 if model.planar else 3, model.n_joints)
    out["force"], out["moment"] = Fi, Mi
    # |F_j|^2 / limit^2 <= 1: smooth, and of order one whatever the limit
    out["internal"] = [ca.sumsqr(Fi[:, j] if kind == "force" else Mi[:, j]) / lim2[i] for i, (j, kind) in enumerate(st.internal)]
    return out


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


def seed_postures(lbx: np.ndarray, ubx: np.ndarray, count: int, skip: int = 0, joint_types=None) -> np.ndarray:
    """``count`` deterministic low-discrepancy postures inside the limits (infinite ranges: +-pi rad, +-1 m)."""
    types = joint_types or ["revolute"] * len(lbx)
    span = np.array([math.pi if t == "revolute" else 1.0 for t in types])
    lo = np.where(np.isfinite(lbx), lbx, np.minimum(-span, ubx - 2 * span))
    hi = np.where(np.isfinite(ubx), ubx, np.maximum(span, lo + 2 * span))
    return lo + (hi - lo) * (0.02 + 0.96 * halton(count, len(lbx), skip))


# ----------------------------------------------------------------------------- results


@dataclass
class ActiveConstraint:
    """A constraint at its bound at the answer.

    ``multiplier`` is IPOPT's (casadi sign convention: > 0 at an upper bound, < 0 at a lower
    one) for the objective n^T G I*^-1 G^T n (1/kg); ``impulse_sensitivity`` is dF_imp / d bound,
    the impulse gained per unit the bound is moved (N s per rad, m, N s ... of the bound).
    """

    name: str
    kind: str  # joint_limit, region, tool, internal_force, internal_moment, closure, stroke_height, posture_change
    side: str  # lower, upper, equality
    value: float
    bound: float
    multiplier: float
    impulse_sensitivity: float

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class StartResult:
    """One IPOPT solve of a multi-start."""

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

    def to_dict(self) -> dict:
        return {"start": self.index, "origin": self.origin, "status": self.status, "success": self.success,
                "impulse": self.impulse if self.success else None, "violation": self.violation, "iterations": self.iterations,
                "seconds": self.seconds, "q0": self.q0.tolist(), "q": self.q.tolist()}


@dataclass
class OptimizationResult:
    """The answer of :meth:`PostureOptimizer.solve`.

    ``status``: "optimal", "infeasible" (no start found a posture satisfying the
    constraints), "unbounded" (rigid wall, a posture singular along n is feasible: F_imp has
    no finite maximum; ``q`` is that posture, ``impulse`` inf) or "failed" (IPOPT converged
    from no start). ``success`` only for "optimal"; otherwise ``message`` says why and
    ``impulse`` is not an answer (NaN, or inf when unbounded).
    """

    model: str
    joints: tuple[str, ...]
    status: str
    success: bool
    message: str
    impulse: float  # F_imp, N s
    q: np.ndarray  # (n,), NaN when there is no answer
    contact_point: np.ndarray  # (m,), m
    orientation: object  # planar: contact link angle (rad, wrapped); spatial: (3, 3)
    direction: np.ndarray  # the unit n the impulse is along (the tool axis when tied)
    arm_effective_mass: float  # kg
    mobility: float  # n^T G I*^-1 G^T n, 1/kg
    internal_force: np.ndarray  # |internal force impulse| per joint, N s
    internal_moment: np.ndarray  # |internal moment impulse| per joint, N m s
    active: list[ActiveConstraint]
    starts: list[StartResult]
    local_optima: list[dict]
    iterations: int
    seconds: float
    task: dict
    constraints: dict

    @property
    def best_start(self) -> StartResult | None:
        ok = [s for s in self.starts if s.success]
        return min(ok, key=lambda s: s.objective) if ok else None

    def raise_for_status(self) -> OptimizationResult:
        """This result, or the matching :class:`OptimizationError` subclass when it has no answer."""
        if self.success:
            return self
        cls = {"infeasible": InfeasibleError, "unbounded": UnboundedImpulseError}.get(self.status, OptimizationError)
        raise cls(self.message, self)

    def to_dict(self) -> dict:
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
            "active_constraints": [a.to_dict() for a in self.active],
            "iterations": self.iterations,
            "seconds": self.seconds,
            "starts": len(self.starts),
            "successful_starts": sum(s.success for s in self.starts),
            "local_optima": self.local_optima,
            "task": self.task,
            "constraints": self.constraints,
        }

    def to_csv(self, path) -> None:
        """One row per start: status, impulse, iterations, time, initial and final posture; the answer flagged."""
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


# ----------------------------------------------------------------------------- the optimiser


class PostureOptimizer:
    """Maximise F_imp over the posture of one model (see the module docstring).

    The IPOPT problem is built at the first solve of each constraint structure and cached:
    solving again with another direction, speed, mass, region or bound values reuses it.

    >>> opt = PostureOptimizer(ik.load("human_arm"))                       # doctest: +SKIP
    >>> res = opt.solve(Constraints(region=Box((0.35, -0.4), (0.65, 0.4))), workpiece_mass="soft")  # doctest: +SKIP
    >>> res.impulse, res.q, res.status                                           # doctest: +SKIP
    """

    def __init__(self, model: Model, ipopt_options: dict | None = None):
        self.model = model
        self.options = {**IPOPT_OPTIONS, **(ipopt_options or {})}
        self._nlps: dict[_Structure, _PostureNLP] = {}
        self.sing_mobility = 1.0 / (model.total_mass * SINGULAR_RATIO)

    def nlp(self, st: _Structure) -> _PostureNLP:
        if st not in self._nlps:
            t0 = time.perf_counter()
            self._nlps[st] = _PostureNLP(self.model, st, self.options)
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
        """Maximise F_imp under ``constraints`` from ``starts`` Halton seeds (and ``initial`` postures).

        Parameters
        ----------
        direction : contact direction n, a vector (normalised here), "+x"/"-y"/..., or
            "tool"/"-tool": n is the tool axis (``constraints.tool_axis``) at the posture.
        speed : |v_I| along n, m/s. workpiece_mass : M_c in kg, "soft", "hard" or "wall" (inf).
        starts : number of Halton seeds; ``initial`` (K, n) postures are tried first (warm starts).
        skip : Halton points to skip (a different deterministic seed set).
        """
        t0 = time.perf_counter()
        v = resolve(self.model, constraints, direction, speed, workpiece_mass, restitution)
        nlp = self.nlp(v.structure)
        p = nlp.pack(v)
        lbg, ubg = nlp.bounds_g(v)
        starts = int(starts)
        if starts < 0:
            raise InputError(f"starts: expected a non-negative number of starts, got {starts}")
        N = self.model.n_joints
        warm = np.zeros((0, N)) if initial is None else np.atleast_2d(np.asarray(initial, dtype=float))
        if warm.size and (warm.shape[1] != N or not np.all(np.isfinite(warm))):
            raise InputError(f"initial: expected finite postures of every joint ({N}), got shape {warm.shape}")
        if starts + warm.shape[0] == 0:
            raise InputError("starts: expected at least one start")
        fixed = _Fixed(nlp, v, p, lbg, ubg)
        a = fixed.args
        lo_f, hi_f = lbg[: nlp.n_feas], ubg[: nlp.n_feas]
        # feasible seeds: project SEED_POOL times as many Halton points as starts (and the warm
        # starts) in one batched call; keep the first ``starts`` Halton points that reached the
        # feasible set (in Halton order), then the least violating ones if too few did
        warm = np.clip(v.wrap(warm), v.limits[:, 0], v.limits[:, 1])
        nw = len(warm)
        pool = seed_postures(v.limits[:, 0], v.limits[:, 1], SEED_POOL * starts, skip, self.model.all_joint_types) if starts else warm[:0]
        cand = np.vstack([warm, pool])
        Xp, viol = nlp.project(cand, a["p"], lo_f, hi_f, a["lbx"], a["ubx"])
        vp = viol[nw:]
        order = np.r_[np.flatnonzero(vp <= SCREEN_TOL), np.argsort(np.where(vp <= SCREEN_TOL, np.inf, vp), kind="stable")]
        take = nw + np.array(list(dict.fromkeys(order.tolist()))[:starts], dtype=int)
        pick = np.r_[np.arange(nw), take]
        seeds, X0 = cand[pick], Xp[pick]
        origins = ["warm"] * nw + ["seed"] * (len(pick) - nw)
        if DESCEND_STARTS and len(X0) > 1:  # pays for itself in IPOPT iterations when batched over several starts
            f = nlp.mapped(nlp.descent(), len(X0))
            Xd, _ = f(ca.DM(X0.T), a["p"], nlp.dm(lo_f), nlp.dm(hi_f), a["lbx"], a["ubx"])
            X0 = np.asarray(Xd.full()).T
        runs = [self._run(fixed, X0[i], i, origins[i], seeds[i]) for i in range(len(X0))]
        return self._result(nlp, v, p, lbg, ubg, runs, time.perf_counter() - t0)

    def _run(self, fx: _Fixed, x0, index: int, origin: str, q_seed) -> StartResult:
        """One IPOPT solve from ``x0``; success also needs the answer to satisfy every bound (``FEAS_TOL``)."""
        solver = fx.nlp.solver
        t = time.perf_counter()
        r = solver.call({"x0": ca.DM(x0), **fx.args})
        dt = time.perf_counter() - t
        st = solver.stats()
        q = _vec(r["x"])
        g = _vec(r["g"])
        f = float(r["f"])
        viol = _violation(q, fx.lbx, fx.ubx, g, fx.lbg, fx.ubg, fx.sx, fx.sg)
        status = st["return_status"]
        ok = status in OK_STATUSES and viol <= FEAS_TOL and math.isfinite(f)
        den = f + fx.inv_mass
        imp = fx.c / den if den > 0 else math.inf
        return StartResult(index, origin, status, ok, imp, f, viol, int(st["iter_count"]), dt, np.asarray(q_seed, float), fx.values.wrap(q),
                           g, _vec(r["lam_x"]), _vec(r["lam_g"]))

    def _result(self, nlp: _PostureNLP, v: _Values, p, lbg, ubg, runs: list[StartResult], seconds: float) -> OptimizationResult:
        model = self.model
        ok = [r for r in runs if r.success]
        iters = sum(r.iterations for r in runs)
        task = {"direction": "tool" if v.structure.tied else v.direction.tolist(), "speed": v.speed, "restitution": v.restitution,
                "workpiece_mass": math.inf if v.inv_mass == 0 else 1.0 / v.inv_mass}
        cons = self._describe(v)
        nanq = np.full(model.n_joints, np.nan)
        if not ok:
            least = min(runs, key=lambda r: r.violation)
            stats = _count(r.status for r in runs)
            if all(r.violation > FEAS_TOL for r in runs):
                status = "infeasible"
                msg = (f"no posture of {model.name} satisfies the constraints ({cons['summary']}): IPOPT found none from any of "
                       f"{len(runs)} starts ({stats}); the least violation was {least.violation:.3g} at q = {_fmt(least.q)}")
            else:
                status = "failed"
                msg = f"IPOPT did not converge from any of {len(runs)} starts ({stats}); the problem may be badly posed"
            return OptimizationResult(model.name, model.joints, status, False, msg, math.nan, nanq, np.full(model.task_dim, np.nan), None,
                                      np.full(model.task_dim, np.nan), math.nan, math.nan, nanq.copy(), nanq.copy(),
                                      [], runs, [], iters, seconds, task, cons)
        best = min(ok, key=lambda r: r.objective)
        post = nlp.post(best.q, nlp.dm(p))
        mob = float(post[0])
        x = _vec(post[2])
        orient = post[3]
        orient = _wrap(float(orient)) if model.planar else np.asarray(orient.full())
        n = _vec(post[4])
        fint = np.linalg.norm(np.asarray(post[5].full()), axis=0)
        mint = np.linalg.norm(np.asarray(post[6].full()), axis=0)
        c = (1 + v.restitution) * v.speed
        den = mob + v.inv_mass
        singular = mob <= self.sing_mobility
        if v.inv_mass == 0.0 and not singular and mob * self.model.total_mass <= SUSPECT_SINGULAR and not v.structure.internal:
            # IPOPT slows down on the degenerate minimum mob = 0; settle whether a singular
            # posture is feasible by Gauss-Newton on [constraint violation; G^T n] = 0
            qs, vs = nlp.project(best.q[None, :], p, lbg[: nlp.n_feas], ubg[: nlp.n_feas], v.lbx, v.ubx, steps=30, kind="singular")
            ms = float(nlp.post(qs[0], p)[0])
            if vs[0] <= FEAS_TOL and ms <= self.sing_mobility:
                best = StartResult(best.index, best.origin, best.status, True, math.inf, ms, float(vs[0]), best.iterations, best.seconds,
                                   best.q0, qs[0], best.g, best.lam_x, best.lam_g)
                post = nlp.post(best.q, nlp.dm(p))
                mob, singular = ms, True
                x = _vec(post[2])
        if singular and v.inv_mass == 0.0:
            status, success, imp = "unbounded", False, math.inf
            msg = (f"F_imp is unbounded: against a rigid wall (M_c = inf) the arm reaches a posture singular along n "
                   f"within the constraints (q = {_fmt(best.q)}, contact at {_fmt(x)} m), where its effective mass along n is infinite")
        else:
            status, success = "optimal", True
            imp = c / den  # singular with a workpiece: den = 1/M_c, the workpiece alone takes the blow
            msg = f"F_imp = {imp:.6g} N s at q = {_fmt(best.q)} (best of {len(ok)} converged starts out of {len(runs)})"
        meff = math.inf if singular else 1.0 / mob
        active = self._active(nlp, v, best.q, best.g, best.lam_x, best.lam_g, lbg, ubg, c, den)
        optima = _distinct(ok, model.all_joint_types)
        return OptimizationResult(model.name, model.joints, status, success, msg, imp, best.q.copy(), x, orient, n, meff, mob, fint, mint,
                                  active, runs, optima, iters, seconds, task, cons)

    def _active(self, nlp: _PostureNLP, v: _Values, q, g, lam_x, lam_g, lbg, ubg, c: float, den: float) -> list[ActiveConstraint]:
        model = self.model
        out: list[ActiveConstraint] = []
        scale = c / (den * den) if den > 0 else math.nan  # dF/d(bound) = c lam / den^2 (casadi: d f*/d bound = -lam)
        unit_j = ["rad" if t == "revolute" else "m" for t in model.all_joint_types]
        for i in range(model.n_joints):
            lo, hi, val = v.lbx[i], v.ubx[i], q[i]
            if lo == hi:
                side = "equality"
            elif math.isfinite(lo) and abs(val - lo) <= ACTIVE_TOL * max(1.0, abs(lo)):
                side = "lower"
            elif math.isfinite(hi) and abs(val - hi) <= ACTIVE_TOL * max(1.0, abs(hi)):
                side = "upper"
            else:
                continue
            b = lo if side != "upper" else hi
            sym = {"lower": ">=", "upper": "<=", "equality": "=="}[side]
            out.append(ActiveConstraint(f"{model.joints[i]} {sym} {b:.6g} {unit_j[i]}", "joint_limit", side, float(val), float(b), float(lam_x[i]),
                                        float(scale * lam_x[i])))
        for r, (kind, idx) in enumerate(nlp.row_kinds):
            lo, hi, val = lbg[r], ubg[r], g[r]
            if lo == hi:
                side = "equality"
            elif math.isfinite(lo) and abs(val - lo) <= ACTIVE_TOL * max(1.0, abs(lo)):
                side = "lower"
            elif math.isfinite(hi) and abs(val - hi) <= ACTIVE_TOL * max(1.0, abs(hi)):
                side = "upper"
            else:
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

    def _describe(self, v: _Values) -> dict:
        model = self.model
        parts = []
        spec = np.array(model.joint_limits)
        lim = v.limits
        changed = [j for j in range(model.n_joints) if (lim[j, 0], lim[j, 1]) != (spec[j, 0], spec[j, 1])]
        parts.append("joint limits" + ("" if not changed else " (" + ", ".join(f"{model.joints[j]} {lim[j, 0]:g}..{lim[j, 1]:g}" for j in changed) + ")"))
        if v.region is not None:
            parts.append(v.region.describe())
        if v.structure.tool == "angle":
            parts.append(f"tool angle {v.tool_angle[0]:g}..{v.tool_angle[1]:g} rad")
        elif v.structure.tool == "cone":
            parts.append(f"tool axis within {math.degrees(math.acos(v.tool_lo)):g} deg of {v.tool_reference.tolist()}")
        for (j, what), lim2 in zip(v.structure.internal, v.internal_limits):
            parts.append(f"|internal {what} at {model.joints[j]}| <= {math.sqrt(lim2):g}")
        return {
            "summary": "; ".join(parts),
            "limits": [[float(a), float(b)] for a, b in v.limits],
            "region": None if v.region is None else v.region.describe(),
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
        downhill along the feasible set in one batched call (:meth:`_PostureNLP.descent`). Then,
        in the order given (a map's points are neighbours in it), the answer at the nearest point
        already solved is carried over the same way, and IPOPT polishes the best candidate (and
        up to ``polish - 1`` distinct others, in other branches or basins, that screened within
        ``POLISH_MARGIN`` of it: near ties are settled by IPOPT, not by the screening). A backward pass carries every answer to the
        nearest later point too, and re-polishes where that is better: an optimum found at one
        point is not lost at its neighbours. The problem is built once; ``constraints.region``
        must be None. A point no candidate reaches is still tried by IPOPT from the least
        violating one, unless ``trust_screen`` (it is then reported unreachable at once).
        """
        t0 = time.perf_counter()
        c = constraints or Constraints()
        if c.region is not None:
            raise InputError("solve_points: the targets pin the contact; give constraints without a region")
        T = np.atleast_2d(np.asarray(targets, dtype=float))
        m = self.model.task_dim
        if T.shape[1] != m or not np.all(np.isfinite(T)):
            raise InputError(f"targets: expected finite points with {m} coordinates, got shape {np.shape(targets)}")
        K = T.shape[0]
        v = resolve(self.model, c.replace(region=Point(T[0])), direction, speed, workpiece_mass, restitution)
        nlp = self.nlp(v.structure)
        p = nlp.pack(v)
        lbg0, ubg0 = nlp.bounds_g(v)
        nf = nlp.n_feas
        rows = [i for i, (kind, _) in enumerate(nlp.row_kinds) if kind == "region"]
        S = max(1, int(screen))
        seeds = seed_postures(v.limits[:, 0], v.limits[:, 1], S, 0, self.model.all_joint_types)
        Q0 = np.repeat(seeds, K, axis=0)  # seed-major
        lo = np.tile(lbg0[:nf], (K * S, 1))
        hi = np.tile(ubg0[:nf], (K * S, 1))
        TT = np.tile(T, (S, 1))
        lo[:, rows] = TT
        hi[:, rows] = TT
        DLo, DHi = ca.DM(lo.T), ca.DM(hi.T)
        Qh, _ = nlp.mapped(nlp.unrolled("project", 2 * PROJECTION_STEPS), K * S)(ca.DM(Q0.T), p, DLo, DHi, v.lbx, v.ubx)
        dfun = nlp.mapped(nlp.descent(), K * S)
        Qd, viol = dfun(Qh, p, DLo, DHi, v.lbx, v.ubx)
        Q, viol = np.asarray(Qd.full()).T, np.asarray(viol.full()).ravel()
        mob, inner = nlp.mapped(nlp.screen, K * S)(ca.DM(Q.T), p)
        mob = np.asarray(mob.full()).ravel()
        inner = np.asarray(inner.full()).T.reshape(K * S, -1)
        # candidates are ranked if nearly feasible (IPOPT finishes them) ...
        near = viol <= SCREEN_TOL
        if len(v.internal_limits):
            near &= np.all(inner <= 1.0 + SCREEN_TOL, axis=1)
        score = np.where(near, mob, np.inf).reshape(S, K)
        # ... and may stand as an answer only if feasible
        exact = (viol <= 1e-9) & (np.all(inner <= 1.0 + 1e-9, axis=1) if len(v.internal_limits) else True)
        exact = exact.reshape(S, K)
        least = viol.reshape(S, K)
        qs = Q.reshape(S, K, -1)
        out_q = np.full((K, self.model.n_joints), np.nan)
        imp = np.full(K, np.nan)
        ok = np.zeros(K, dtype=bool)
        status, reason, iters = [], [], np.zeros(K, dtype=int)
        cimp = (1 + v.restitution) * v.speed
        period = np.where(v.continuous | np.array([t == "revolute" for t in self.model.all_joint_types]), 2 * math.pi, np.inf)
        out_f = np.full(K, np.inf)
        last_status = [""] * K
        last_viol = np.full(K, np.inf)
        follow = nlp.continuation()
        lbx_dm, ubx_dm, p_dm = ca.DM(v.lbx), ca.DM(v.ubx), ca.DM(p)

        def bounds(k):
            lbg, ubg = lbg0.copy(), ubg0.copy()
            lbg[rows] = T[k]
            ubg[rows] = T[k]
            return lbg, ubg

        def neighbour_candidate(k, j):
            """The answer at point j carried to point k (projected, then moved downhill): (q, objective) or None."""
            lbg, ubg = bounds(k)
            qn, vn, fn, inner_n = follow(ca.DM(out_q[j]), p_dm, ca.DM(lbg[:nf]), ca.DM(ubg[:nf]), lbx_dm, ubx_dm)
            if float(vn) > 1e-9 or (inner_n.numel() and float(ca.mmax(inner_n)) > 1.0 + 1e-9):
                return None
            return _vec(qn), float(fn)

        def polish_at(k, cands):
            """IPOPT from each candidate (q, screened objective or inf); keep the best answer at point k."""
            lbg, ubg = bounds(k)
            fx = _Fixed(nlp, v, p, lbg, ubg)
            for q0, f0 in cands:
                run = self._run(fx, q0, 0, "seed", q0)
                iters[k] += run.iterations
                last_status[k], last_viol[k] = run.status, run.violation
                if run.success and run.objective < out_f[k]:
                    out_q[k], out_f[k] = run.q, run.objective
                if np.isfinite(f0) and f0 < out_f[k]:
                    out_q[k], out_f[k] = q0, f0  # never worse than a feasible candidate

        def nearest(k, idx):
            idx = idx[np.isfinite(out_f[idx])]
            if idx.size == 0:
                return None
            d = np.sum((T[idx] - T[k]) ** 2, axis=1)
            i = int(np.argmin(d))
            return int(idx[i]) if d[i] <= NEIGHBOUR_RADIUS**2 else None

        screened_out = np.zeros(K, dtype=bool)
        for k in range(K):  # forward: screened candidates, and the nearest point solved before
            col = score[:, k]
            feasible = np.isfinite(col)
            picks = _distinct_picks(qs[:, k], col, polish, period) if feasible.any() else []
            # a further basin is polished only if it screened close to the best (a near tie between branches)
            picks = [i for i in picks if col[i] <= col[picks[0]] + POLISH_MARGIN * abs(col[picks[0]]) + 1e-12]
            cands = [(qs[i, k], col[i] if exact[i, k] else math.inf) for i in picks]
            j = nearest(k, np.arange(max(0, k - NEIGHBOUR_WINDOW), k)) if neighbours else None
            nb = neighbour_candidate(k, j) if j is not None else None
            if nb is not None and (not cands or nb[1] < np.nanmin(col) - 1e-12):
                cands = [nb] + cands[: max(0, polish - 1)]
            if not cands:
                if trust_screen:
                    screened_out[k] = True
                    continue
                cands = [(qs[int(np.argmin(least[:, k])), k], math.inf)]
            polish_at(k, cands)
        if neighbours:
            for k in range(K - 1, -1, -1):  # backward: the nearest point after, where the forward pass could not look
                if screened_out[k]:
                    continue
                j = nearest(k, np.arange(k + 1, min(K, k + 1 + NEIGHBOUR_WINDOW)))
                nb = neighbour_candidate(k, j) if j is not None else None
                if nb is not None and nb[1] < out_f[k] - 1e-12 * max(1.0, abs(out_f[k])):
                    polish_at(k, [nb])
        for k in range(K):
            f = out_f[k]
            status.append(last_status[k] or ("not_screened" if screened_out[k] else ""))
            if np.isfinite(f):
                out_q[k] = v.wrap(out_q[k])
                ok[k] = True
                imp[k] = math.inf if (f <= self.sing_mobility and v.inv_mass == 0) else (cimp / v.inv_mass if f <= self.sing_mobility else cimp / (f + v.inv_mass))
                reason.append("")
            elif screened_out[k]:
                reason.append(f"none of {S} screening seeds reaches this point within the constraints")
            else:
                reason.append(f"no posture within the constraints reaches this point (IPOPT: {last_status[k]}; least violation {last_viol[k]:.3g})")
        return PointsResult(T, out_q, ok, imp, status, reason, iters, time.perf_counter() - t0)


@dataclass
class PointsResult:
    """Impulse-optimal postures at pinned contact points (:meth:`PostureOptimizer.solve_points`)."""

    targets: np.ndarray  # (K, m)
    q: np.ndarray  # (K, n), NaN where unreachable
    success: np.ndarray  # (K,)
    impulse: np.ndarray  # (K,), N s
    status: list[str]
    reason: list[str]  # "" where reached
    iterations: np.ndarray
    seconds: float


class _Fixed:
    """The solver inputs shared by every start of one solve, converted to casadi once."""

    def __init__(self, nlp: _PostureNLP, v: _Values, p, lbg, ubg):
        self.nlp, self.values = nlp, v
        self.lbx, self.ubx, self.lbg, self.ubg = v.lbx, v.ubx, lbg, ubg
        dm = nlp.dm
        self.args = {"p": dm(p), "lbx": dm(v.lbx), "ubx": dm(v.ubx), "lbg": dm(lbg), "ubg": dm(ubg)}
        self.c = (1 + v.restitution) * v.speed
        self.inv_mass = v.inv_mass
        self.sx, self.sg = _scale(v.lbx, v.ubx), _scale(lbg, ubg)


def _vec(d: ca.DM) -> np.ndarray:
    """A dense casadi column as a flat numpy array (``elements()`` is several times faster than ``full()``)."""
    return np.array(d.elements(), dtype=float)


def _scale(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.maximum(1.0, np.maximum(np.where(np.isfinite(lo), np.abs(lo), 0.0), np.where(np.isfinite(hi), np.abs(hi), 0.0)))


def _distinct_picks(Q: np.ndarray, score: np.ndarray, count: int, period: np.ndarray, tol: float = 0.5) -> list[int]:
    """Indices of the best-scoring rows of Q, each at least ``tol`` (rad or m, some joint) from those picked before."""
    picks: list[int] = []
    for i in np.argsort(score):
        if not np.isfinite(score[i]) or len(picks) >= count:
            break
        far = True
        for j in picks:
            d = np.abs(Q[i] - Q[j])
            d = np.where(np.isfinite(period), np.minimum(np.mod(d, period), period - np.mod(d, period)), d)
            if np.all(d < tol):
                far = False
                break
        if far:
            picks.append(int(i))
    return picks


def _violation(q, lbx, ubx, g, lbg, ubg, sx=None, sg=None) -> float:
    """Largest bound violation of x and g, each relative to max(1, |bound|); inf if anything is not finite."""
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(g))):
        return math.inf
    sx = _scale(lbx, ubx) if sx is None else sx
    v = float(np.max(np.maximum(lbx - q, q - ubx) / sx, initial=0.0))
    if g.size:
        sg = _scale(lbg, ubg) if sg is None else sg
        v = max(v, float(np.max(np.maximum(lbg - g, g - ubg) / sg, initial=0.0)))
    return max(v, 0.0)


def _wrap(a: float) -> float:
    return float((a + math.pi) % (2 * math.pi) - math.pi)


def _fmt(v) -> str:
    return "[" + ", ".join(f"{x:.4g}" for x in np.asarray(v, float).ravel()) + "]"


def _count(items) -> str:
    d: dict[str, int] = {}
    for s in items:
        d[s] = d.get(s, 0) + 1
    return ", ".join(f"{k} x{v}" for k, v in sorted(d.items(), key=lambda kv: -kv[1]))


def _distinct(runs: list[StartResult], types) -> list[dict]:
    """The distinct local optima among converged starts, best first."""
    period = np.array([2 * math.pi if t == "revolute" else math.inf for t in types])
    groups: list[list[StartResult]] = []
    for r in sorted(runs, key=lambda r: r.objective):
        for gr in groups:
            d = np.abs(r.q - gr[0].q)
            d = np.where(np.isfinite(period), np.minimum(d, np.abs(period - np.mod(d, period))), d)
            if np.all(d <= DISTINCT_TOL):
                gr.append(r)
                break
        else:
            groups.append([r])
    return [{"impulse": g[0].impulse, "q": g[0].q.tolist(), "starts": len(g)} for g in groups]


def optimize(model: Model, *, region: Region | None = None, limits=None, tool_angle=None, tool_cone=None, tool_axis=None, internal=(),
             direction="x", speed: float = 0.6, workpiece_mass="soft", restitution: float = 0.0, starts: int = 16) -> OptimizationResult:
    """One-call posture optimisation (builds a :class:`PostureOptimizer`; keep one to re-solve fast)."""
    c = Constraints(limits=limits, region=region, tool_angle=tool_angle, tool_cone=tool_cone, tool_axis=tool_axis, internal=tuple(internal))
    return PostureOptimizer(model).solve(c, direction=direction, speed=speed, workpiece_mass=workpiece_mass, restitution=restitution, starts=starts)


# ----------------------------------------------------------------------------- the posture policy


class ImpulseOptimalPostures:
    """The ``impulse_optimal`` posture policy of :mod:`impulsekit.posture`: for each contact point,
    the posture maximising F_imp along the policy's direction with the contact pinned.

    The policy's other terms become constraints: fixed joints are limits with lo == hi, branch
    conditions halve a joint's range, a tool angle is an equality on the contact link's angle.
    Without internal-impulse bounds the maximiser does not depend on the speed, the restitution
    or the workpiece mass (they only scale F_imp, eq. 19), so one posture per point serves every
    material. The last batch of targets is remembered: a map evaluated for two materials with
    the same solver solves once.
    """

    def __init__(self, model: Model, policy, screen: int = 24):
        self.model = model
        self.policy = policy
        lim = np.array(model.joint_limits, dtype=float)  # policy terms index every joint
        self.empty: str | None = None
        for j, val in policy.fixed:
            lim[j] = (val, val)
        for j, sgn in policy.branch:
            lo, hi = lim[j]
            lim[j] = (max(lo, 0.0), hi) if sgn > 0 else (lo, min(hi, 0.0))
            if lim[j, 0] > lim[j, 1]:
                self.empty = f"the branch condition on {model.joints[j]} leaves no range within its limits"
        tool = None if policy.tool_angle is None else (policy.tool_angle, policy.tool_angle)
        self.constraints = Constraints(limits=lim if self.empty is None else None, tool_angle=tool)
        self.direction = tuple(policy.optimize)
        self.screen = screen
        self.optimizer = PostureOptimizer(model)
        self._last: tuple[bytes, object] | None = None

    def solve(self, targets):
        from impulsekit.posture import IKResult

        T = np.atleast_2d(np.asarray(targets, dtype=float))
        key = T.tobytes()
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        if self.empty is not None:
            nan = np.full((len(T), self.model.n_joints), np.nan)
            res = IKResult(nan[:, self.model.independent_index], np.zeros(len(T), dtype=bool), [self.empty] * len(T), joints=nan)
        else:
            pr = self.optimizer.solve_points(T, self.constraints, direction=self.direction, workpiece_mass="soft", screen=self.screen)
            log.info("%s: impulse-optimal postures at %d points in %.2f s (%d IPOPT iterations)", self.model.name, len(T), pr.seconds,
                     int(pr.iterations.sum()))
            res = IKResult(pr.q[:, self.model.independent_index], pr.success.copy(), pr.reason, joints=pr.q)
        self._last = (key, res)
        return res


# ----------------------------------------------------------------------------- sawing strokes


@dataclass
class StrokeResult:
    """The answer of :meth:`StrokeOptimizer.solve`: the best stroke height and a posture per point.

    The stroke points are ``origin + s_k axis + height normal`` (planar default: ``(s_k, height)``);
    ``impulse[k]`` is F_imp at point k along ``direction``. ``status`` as for
    :class:`OptimizationResult`; ``value`` is the objective: the mean or the minimum F_imp, N s.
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
    active: list[ActiveConstraint]
    starts: list[dict]
    iterations: int
    seconds: float
    task: dict
    constraints: dict

    @property
    def mean(self) -> float:
        return float(np.mean(self.impulse)) if self.success else math.nan

    @property
    def minimum(self) -> float:
        return float(np.min(self.impulse)) if self.success else math.nan

    def raise_for_status(self) -> StrokeResult:
        if self.success:
            return self
        cls = {"infeasible": InfeasibleError, "unbounded": UnboundedImpulseError}.get(self.status, OptimizationError)
        raise cls(self.message, self)

    def to_dict(self) -> dict:
        ok = self.success
        return {
            "model": self.model, "status": self.status, "success": ok, "message": self.message, "objective": self.objective,
            "impulse": self.value if ok else None, "mean_impulse": self.mean if ok else None, "min_impulse": self.minimum if ok else None,
            "height": self.height if ok else None,
            "points": [{"s": float(sk), "contact_point": pt.tolist(), "impulse": float(f), "joints": dict(zip(self.joints, qk.tolist()))}
                       for sk, pt, f, qk in zip(self.s, self.points, self.impulse, self.q)] if ok else None,
            "max_posture_change": dict(zip(self.joints, np.max(np.abs(self.posture_change), axis=0).tolist())) if ok and len(self.posture_change) else None,
            "active_constraints": [a.to_dict() for a in self.active],
            "iterations": self.iterations, "seconds": self.seconds, "starts": self.starts, "task": self.task, "constraints": self.constraints,
        }

    def to_csv(self, path) -> None:
        """One row per stroke point: position, contact point, impulse, posture."""
        with open(path, "w", newline="") as fh:
            fh.write(f"# stroke optimisation of {self.model} ({self.objective} impulse): status {self.status}; {self.message}\n")
            w = csv.writer(fh)
            m = self.points.shape[1]
            w.writerow(["k", "s_m"] + [f"{'xyz'[i]}_m" for i in range(m)] + ["impulse_Ns"] + [f"q_{j}" for j in self.joints])
            if self.success:
                for k, (sk, pt, f, qk) in enumerate(zip(self.s, self.points, self.impulse, self.q)):
                    w.writerow([k, repr(float(sk))] + [repr(float(v)) for v in pt] + [repr(float(f))] + [repr(float(v)) for v in qk])


class _StrokeNLP:
    """Variables z = [height, q_1 .. q_K (, s)]; rows per point (closure, contact on the line, tool,
    internal), then the posture changes q_{k+1} - q_k, then (objective "min") den_k - s <= 0."""

    def __init__(self, model: Model, st: _Structure, K: int, objective: str, steps: bool, options: dict):
        self.model, self.st, self.K, self.objective = model, st, K, objective
        N, m = model.n_joints, model.task_dim
        h = ca.SX.sym("height")
        Q = ca.SX.sym("q", N, K)
        syms, self.p_slices = [], {}

        def par(name: str, size: int) -> ca.SX:
            s = ca.SX.sym(name, size)
            start = sum(v.numel() for v in syms)
            self.p_slices[name] = slice(start, start + size)
            syms.append(s)
            return s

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
            ex = _expressions(model, st, Q[:, k], n_par, speed, e, inv, tref, taxis, lim2)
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

    def pack(self, v: _Values, s: np.ndarray, origin, axis, normal) -> np.ndarray:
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
    a set of unrelated optima. Built once per (K, objective, constraint structure); IPOPT from
    ``starts`` deterministic seeds (a Halton height and posture each, carried along the line by
    Gauss-Newton projection point after point).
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
        max_step=None,
        starts: int = 8,
        origin=None,
        axis=None,
        normal=None,
    ) -> StrokeResult:
        """Optimise a stroke.

        Parameters
        ----------
        s : (s0, s1) with ``points`` points evenly between, or the K positions themselves, m
            along ``axis`` (default x) from ``origin`` (default 0); ``normal`` (default y) is
            the direction the height is measured along.
        height : (lo, hi) bounds on the height, m (lo == hi: a given height).
        direction : contact direction (default: along the stroke, from the first point to the
            last), a vector, or "tool"/"-tool".
        objective : "mean" or "min" F_imp over the points.
        max_step : bound on |q_{k+1} - q_k| per joint (a number for every joint, or one per joint), rad or m.
        """
        t0 = time.perf_counter()
        model = self.model
        m, N = model.task_dim, model.n_joints
        c = constraints or Constraints()
        if c.region is not None:
            raise InputError("stroke: the stroke points fix the contact; give constraints without a region")
        if objective not in ("mean", "min"):
            raise InputError(f"objective: expected mean or min, got {objective!r}")
        sv = np.asarray(s, dtype=float).reshape(-1)
        if sv.size == 2 and points is not None:
            if not int(points) >= 2:
                raise InputError(f"points: expected at least 2 stroke points, got {points}")
            if not (np.all(np.isfinite(sv)) and sv[0] != sv[1]):
                raise InputError(f"stroke: expected two different finite ends, got {sv.tolist()}")
            sv = np.linspace(sv[0], sv[1], int(points))
        if sv.size < 2 or not np.all(np.isfinite(sv)):
            raise InputError(f"stroke: expected at least 2 finite stroke positions, got {sv.tolist()}")
        K = sv.size
        o = np.zeros(m) if origin is None else np.asarray(_vector(origin, "origin", m))
        ax = np.eye(m)[0] if axis is None else _unit(axis, m, "axis")
        nm = np.eye(m)[1] if normal is None else _unit(normal, m, "normal")
        hlo, hhi = _vector(height, "height", 2)
        if not hlo <= hhi:
            raise InputError(f"height: expected lo <= hi, got {hlo:g} and {hhi:g}")
        if direction is None:
            direction = ax * (1.0 if sv[-1] > sv[0] else -1.0)
        v = resolve(model, c, direction, speed, workpiece_mass, restitution)
        steps = None
        if max_step is not None:
            steps = np.broadcast_to(np.asarray(max_step, dtype=float), (N,)) if np.ndim(max_step) == 0 else np.asarray(max_step, dtype=float)
            if steps.shape != (N,) or np.any(np.isnan(steps)) or np.any(steps <= 0):
                raise InputError(f"max_step: expected a positive bound for every joint ({N}), got {np.asarray(max_step).tolist()}")
        key = (v.structure, K, objective, steps is not None)
        if key not in self._nlps:
            t1 = time.perf_counter()
            self._nlps[key] = _StrokeNLP(model, v.structure, K, objective, steps is not None, self.options)
            log.debug("%s: built the stroke NLP (%d points) in %.3f s", model.name, K, time.perf_counter() - t1)
        nlp = self._nlps[key]
        p = nlp.pack(v, sv, o, ax, nm)
        # bounds
        lbz = np.r_[hlo, np.tile(v.lbx, K)]
        ubz = np.r_[hhi, np.tile(v.ubx, K)]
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
        lbg, ubg = np.asarray(lbg), np.asarray(ubg)
        # starts: a Halton height and posture each, projected onto the first point, then
        # carried along the line (each point's projection starts from the previous point's)
        S = max(1, int(starts))
        hs = halton(S, N + 1)
        H = hlo + (hhi - hlo) * (0.05 + 0.9 * hs[:, 0]) if hhi > hlo else np.full(S, hlo)
        lim = v.limits
        Q = seed_postures(lim[:, 0], lim[:, 1], S, 0, model.all_joint_types)
        vp = resolve(model, c.replace(region=Point(np.zeros(m))), direction, speed, workpiece_mass, restitution)
        pnlp = self.posture.nlp(vp.structure)
        pp = pnlp.pack(vp)
        plo, phi = pnlp.bounds_g(vp)
        rows = [i for i, (kind, _) in enumerate(pnlp.row_kinds) if kind == "region"]
        chain = np.zeros((S, K, N))
        for k in range(K):
            tgt = o[None, :] + sv[k] * ax[None, :] + H[:, None] * nm[None, :]
            lo = np.tile(plo[: pnlp.n_feas], (S, 1))
            hi = np.tile(phi[: pnlp.n_feas], (S, 1))
            lo[:, rows], hi[:, rows] = tgt, tgt
            Q, _ = pnlp.project(Q, pp, lo, hi, v.lbx, v.ubx, steps=PROJECTION_STEPS if k else 3 * PROJECTION_STEPS)
            chain[:, k] = Q
        cimp = (1 + v.restitution) * v.speed
        runs, best = [], None
        args = {"p": ca.DM(p), "lbx": ca.DM(lbz), "ubx": ca.DM(ubz), "lbg": ca.DM(lbg), "ubg": ca.DM(ubg)}
        sx, sg = _scale(lbz, ubz), _scale(lbg, ubg)
        for i in range(S):
            z0 = np.r_[H[i], chain[i].ravel()]
            if objective == "min":
                z0 = np.r_[z0, float(np.max(np.asarray(nlp.post(np.r_[z0, 0.0], p)[0].full())))]
            t = time.perf_counter()
            r = nlp.solver.call({"x0": ca.DM(z0), **args})
            dt = time.perf_counter() - t
            st = nlp.solver.stats()
            z, g = _vec(r["x"]), _vec(r["g"])
            viol = _violation(z, lbz, ubz, g, lbg, ubg, sx, sg)
            ok = st["return_status"] in OK_STATUSES and viol <= FEAS_TOL
            den = np.asarray(nlp.post(z, p)[0].full()).ravel()
            val = (cimp * float(np.mean(1.0 / den)) if objective == "mean" else cimp / float(np.max(den))) if ok else math.nan
            runs.append({"start": i, "status": st["return_status"], "success": bool(ok), "impulse": val if ok else None, "height0": float(H[i]),
                         "height": float(z[0]), "violation": viol, "iterations": int(st["iter_count"]), "seconds": dt})
            if ok and (best is None or val > best[0]):
                best = (val, z, r, g)
        iters = sum(r["iterations"] for r in runs)
        task = {"direction": "tool" if v.structure.tied else v.direction.tolist(), "speed": v.speed, "restitution": v.restitution,
                "workpiece_mass": math.inf if v.inv_mass == 0 else 1.0 / v.inv_mass}
        cons = self.posture._describe(v)
        cons.update({"height": [hlo, hhi], "max_step": None if steps is None else steps.tolist(), "stroke": sv.tolist(),
                     "origin": o.tolist(), "axis": ax.tolist(), "normal": nm.tolist()})
        nanK = np.full(K, np.nan)
        if best is None:
            least = min(runs, key=lambda r: r["violation"])
            if all(r["violation"] > FEAS_TOL for r in runs):
                status = "infeasible"
                msg = (f"no stroke of {model.name} through {K} points from s = {sv[0]:g} to {sv[-1]:g} m at a height in [{hlo:g}, {hhi:g}] m "
                       f"satisfies the constraints ({cons['summary']}{'' if steps is None else f'; posture change <= {steps.tolist()}'}): "
                       f"IPOPT found none from any of {S} starts ({_count(r['status'] for r in runs)}); least violation {least['violation']:.3g}")
            else:
                status = "failed"
                msg = f"IPOPT did not converge from any of {S} starts ({_count(r['status'] for r in runs)})"
            return StrokeResult(model.name, model.joints, status, False, msg, objective, math.nan, math.nan, sv, np.full((K, m), np.nan),
                                np.full((K, N), np.nan), nanK, np.full((K, m), np.nan), np.full((K - 1, N), np.nan), [], runs, iters,
                                time.perf_counter() - t0, task, cons)
        val, z, r, g = best
        h = float(z[0])
        Qr = z[1 : 1 + N * K].reshape(K, N)
        den, imps, ns, _ = nlp.post(z, p)
        den = np.asarray(den.full()).ravel()
        ns = np.asarray(ns.full()).T
        mob = den - v.inv_mass
        sing = mob <= self.posture.sing_mobility
        imp = np.where(sing, math.inf if v.inv_mass == 0 else cimp / max(v.inv_mass, 1e-300), cimp / den)
        pts = o[None, :] + sv[:, None] * ax[None, :] + h * nm[None, :]
        change = np.diff(Qr, axis=0)
        cont = v.continuous
        change[:, cont] = (change[:, cont] + math.pi) % (2 * math.pi) - math.pi
        if v.inv_mass == 0 and np.any(sing):
            status, success = "unbounded", False
            msg = (f"F_imp is unbounded: against a rigid wall the stroke passes a posture singular along n "
                   f"(point {int(np.argmax(sing))}, q = {_fmt(Qr[int(np.argmax(sing))])})")
            val = math.inf
        else:
            status, success = "optimal", True
            msg = (f"{objective} F_imp = {val:.6g} N s at height {h:.6g} m over {K} points "
                   f"(best of {sum(r['success'] for r in runs)} converged starts out of {S})")
        lam_x, lam_g = _vec(r["lam_x"]), _vec(r["lam_g"])
        active = self._active(nlp, v, z, g, lbz, ubz, lbg, ubg, lam_x, lam_g, cimp, objective, val, K)
        return StrokeResult(model.name, model.joints, status, success, msg, objective, val, h, sv, pts, v.wrap(Qr), imp, ns, change, active,
                            runs, iters, time.perf_counter() - t0, task, cons)

    def _active(self, nlp, v, z, g, lbz, ubz, lbg, ubg, lam_x, lam_g, cimp, objective, val, K) -> list[ActiveConstraint]:
        """Active bounds; ``impulse_sensitivity`` is d(objective value)/d(bound), N s per unit."""
        model = self.model
        N = model.n_joints
        # d value / d f: mean -> value = -cimp f; min -> value = cimp / f
        dv_df = -cimp if objective == "mean" else -(val * val) / cimp
        out = []

        def side_of(val_, lo, hi):
            if lo == hi:
                return "equality"
            if math.isfinite(lo) and abs(val_ - lo) <= ACTIVE_TOL * max(1.0, abs(lo)):
                return "lower"
            if math.isfinite(hi) and abs(val_ - hi) <= ACTIVE_TOL * max(1.0, abs(hi)):
                return "upper"
            return None

        sd = side_of(z[0], lbz[0], ubz[0])
        if sd and sd != "equality":
            b = lbz[0] if sd == "lower" else ubz[0]
            out.append(ActiveConstraint(f"stroke height {'>=' if sd == 'lower' else '<='} {b:.6g} m", "stroke_height", sd, float(z[0]), float(b),
                                        float(lam_x[0]), float(-dv_df * lam_x[0])))
        for k in range(K):
            for j in range(N):
                i = 1 + k * N + j
                sd = side_of(z[i], lbz[i], ubz[i])
                if sd and sd != "equality":
                    b = lbz[i] if sd == "lower" else ubz[i]
                    out.append(ActiveConstraint(f"{model.joints[j]} {'>=' if sd == 'lower' else '<='} {b:.6g} at point {k}", "joint_limit", sd,
                                                float(z[i]), float(b), float(lam_x[i]), float(-dv_df * lam_x[i])))
        for r, (kind, k, i) in enumerate(nlp.row_kinds):
            if kind in ("closure", "point", "epigraph"):
                continue
            sd = side_of(g[r], lbg[r], ubg[r])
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
