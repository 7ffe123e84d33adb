"""A posture problem resolved against a model: its NLP structure and the numbers of one solve.

:func:`resolve_task` validates a task (direction, speed, workpiece mass, restitution) and its
:class:`~impulsekit.optimize.regions.Constraints`; what changes the expression graph is the
:class:`NLPStructure` (a cache key), the rest are the :class:`NLPValues` (parameters and bounds).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from impulsekit import inputs as valid
from impulsekit.core.angles import TWO_PI, wrap_into_range
from impulsekit.core.errors import InputError
from impulsekit.model import Model, workpiece_inverse_mass
from impulsekit.optimize.regions import Box, Constraints, InternalBound, Point, Polytope, Region, float_tuple


def joint_index(model: Model, name, what: str = "joint") -> int:
    """Index of a joint given as an index, its qualified name ``chain/joint`` or its short name.

    Parameters
    ----------
    model : Model
        The loaded model.
    name : int or str
        The joint.
    what : str, default "joint"
        The field named in the error.

    Returns
    -------
    int
        The index into ``model.joints``.

    Raises
    ------
    InputError
        If the index is out of range, or the name is unknown or ambiguous.
    """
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
    """The (N, 2) limits of every joint (a closed chain's dependent ones too): the spec's, with ``limits`` applied.

    Parameters
    ----------
    model : Model
        The loaded model.
    limits : array_like, shape (N, 2), or dict, optional
        Every joint's (lo, hi), or some joints' by name or index; None keeps the spec's.

    Returns
    -------
    ndarray, shape (N, 2)
        The limits, rad or m.

    Raises
    ------
    InputError
        A wrong shape, an unknown joint, or lo > hi.
    """
    out = np.array(model.joint_limits, dtype=float)
    if limits is None:
        return out
    if isinstance(limits, Mapping):
        for name, pair in limits.items():
            j = joint_index(model, name, "limits")
            out[j] = float_tuple(pair, f"limits of {model.joints[j]}", 2, allow_inf=True)
    else:
        a = np.asarray(limits, dtype=float)
        if a.shape != (model.n_joints, 2):
            raise InputError(f"limits: expected {model.n_joints} (lo, hi) pairs ({', '.join(model.joints)}), got shape {a.shape}")
        out = a.copy()
    for j, (lo, hi) in enumerate(out):
        if np.isnan(lo) or np.isnan(hi) or lo > hi:
            raise InputError(f"limits of {model.joints[j]}: expected lo <= hi, got {lo:g} and {hi:g}")
    return out



@dataclass(frozen=True)
class NLPStructure:
    """What a posture NLP's expression graph depends on; everything else is a parameter or a bound.

    Two tasks of one structure share one compiled NLP (:class:`~impulsekit.optimize.problem.Problem`).

    Parameters
    ----------
    region_rows : int
        Rows of the region's constraint matrix A (0: the contact point is free).
    tool : str or None
        The tool-orientation bound: None, ``"angle"`` (planar) or ``"cone"`` (spatial).
    tied : bool
        Whether the impact direction is the tool axis carried by the posture, ``R(q) tool_axis``.
    internal : tuple of (int, str)
        The bounded internal impulses: (joint index, ``"force"`` or ``"moment"``) each.
    """

    region_rows: int
    tool: str | None  # None, "angle" (planar) or "cone" (spatial)
    tied: bool  # direction = R(q) tool_axis
    internal: tuple[tuple[int, str], ...]  # (joint, "force" | "moment")


@dataclass
class NLPValues:
    """The numbers of one solve of a posture NLP of a given structure: bounds, parameters, the task.

    Built by :func:`resolve_task`; the solvers read it, never change it.

    Parameters
    ----------
    structure : NLPStructure
        What the expression graph depends on.
    lbx, ubx : ndarray, shape (n,)
        The NLP's bounds on the independent joints, rad or m.
    A : ndarray, shape (k, m)
        The region's constraint matrix (``region_lo <= A x <= region_hi`` for the contact point x).
    region_lo, region_hi : ndarray, shape (k,)
        The region's bounds, m.
    region_names : list of str
        A name per region row, for the active constraints of a result.
    tool_reference : ndarray
        Planar: the tool angle's centre, shape (1,), rad; spatial: the world axis, shape (3,).
    tool_lo, tool_hi : float
        The tool bound: an angle range about the reference (planar) or a cone's cosine (spatial).
    tool_axis : ndarray, shape (m,)
        The tool axis in the contact link's frame, unit.
    internal_limits : ndarray
        The squared limits of the bounded internal impulses, one per ``structure.internal`` entry.
    direction : ndarray, shape (m,)
        The impact direction n, unit (unused when ``structure.tied``).
    speed : float
        The contact speed |v_I|, m/s.
    restitution : float
        The coefficient of restitution e.
    inv_mass : float
        1 / M_c, the workpiece's inverse effective mass, 1/kg (0: a rigid wall).
    region : Region or None, optional
        The region as given.
    tool_angle : tuple of float or None, optional
        The planar tool range as given, rad.
    limits : ndarray, shape (n, 2), optional
        The joint limits as given (``lbx``/``ubx`` are the NLP's bounds).
    continuous : ndarray of bool, shape (n,), optional
        The revolute joints whose range covers a full turn (wrapped by :meth:`wrap`).
    """

    structure: NLPStructure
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
    _wrap_plan: list | None = field(default=None, init=False, repr=False, compare=False)  # wrap(): (joint, start, hi) per full-turn joint

    def wrap(self, q: np.ndarray) -> np.ndarray:
        """Postures with every full-turn joint brought into its stated range.

        One posture (1-D) is wrapped in plain floats (numpy's per-call overhead on small arrays is
        a visible part of a small NLP's solve, ``bench/reports/nlp.md``); the arithmetic is
        :func:`~impulsekit.core.angles.wrap_into_range`'s, floor-mod by 2 pi then capped, so
        both paths give the same bits.

        Parameters
        ----------
        q : array_like, shape (n,) or (K, n)
            Postures, rad or m.

        Returns
        -------
        ndarray
            A wrapped copy, the same shape.
        """
        q = np.array(q, dtype=float)
        if self.continuous is None or not self.continuous.any():
            return q
        if q.ndim == 1:
            return self.wrap_own(q)
        lo, hi = self.limits[self.continuous, 0], self.limits[self.continuous, 1]
        q[..., self.continuous] = wrap_into_range(q[..., self.continuous], lo, hi)
        return q


    def wrap_own(self, q: np.ndarray) -> np.ndarray:
        """:meth:`wrap` of one posture in place.

        Parameters
        ----------
        q : ndarray, shape (n,)
            A float array of the caller's own, rad or m.

        Returns
        -------
        ndarray
            ``q``, wrapped.
        """
        plan = self._wrap_plan
        if plan is None:
            idx = np.flatnonzero(self.continuous) if self.continuous is not None else np.zeros(0, dtype=int)
            lo = self.limits[idx, 0]
            start = np.where(np.isfinite(lo), lo, -math.pi)
            plan = self._wrap_plan = list(zip(idx.tolist(), start.tolist(), self.limits[idx, 1].tolist(), strict=True))
        for i, s0, h in plan:
            q[i] = min(s0 + (float(q[i]) - s0) % TWO_PI, h)
        return q


def unit_vector(v, m: int, name: str) -> np.ndarray:
    """``v`` normalised to unit length, checked (:func:`~impulsekit.optimize.regions.float_tuple`): a direction or an axis.

    Parameters
    ----------
    v : array_like, shape (m,)
        The vector, any non-zero length.
    m : int
        The number of coordinates required.
    name : str
        What it is, for the message (e.g. ``"direction"``).

    Returns
    -------
    ndarray, shape (m,)
        ``v / |v|``.

    Raises
    ------
    InputError
        If ``v`` is not ``m`` finite numbers or is (nearly) zero.
    """
    a = np.asarray(float_tuple(v, name, m))
    nrm = np.linalg.norm(a)
    if nrm < 1e-12:
        raise InputError(f"{name}: expected a non-zero vector, got {a.tolist()}")
    return a / nrm


def resolve_task(model: Model, constraints: Constraints | None, direction="x", speed: float = 0.6, workpiece_mass="soft",
            restitution: float = 0.0) -> NLPValues:
    """Validate a task and its constraints against ``model``; every problem is an :class:`InputError`.

    Parameters
    ----------
    model : Model
        The loaded model.
    constraints : Constraints or None
        Limits, region, tool angle or cone, internal bounds.
    direction : array_like or str, default "x"
        The contact direction n.
    speed : float, default 0.6
        Contact speed, m/s, non-negative.
    workpiece_mass : float or str, default "soft"
        M_c, kg, or ``"soft"``, ``"hard"``, ``"wall"``.
    restitution : float, default 0.0
        Coefficient of restitution e in [0, 1] (eq. 12).

    Returns
    -------
    NLPValues
        The problem's structure and numbers (bounds, region rows, direction, ...). A revolute
        joint whose range covers a full turn is left unbounded (marked continuous).

    Raises
    ------
    InputError
        Any invalid part of the task.
    """
    c = constraints or Constraints()
    m = model.task_dim
    lim = resolve_limits(model, c.limits)
    axis = np.eye(m)[0] if c.tool_axis is None else unit_vector(c.tool_axis, m, "tool axis")
    n, axis, tied = _direction(direction, axis, m)
    speed = valid.contact_speed(speed)  # the model's own rules: the optimum is of a speed the model evaluates
    e = valid.restitution(restitution)
    inv = workpiece_inverse_mass(workpiece_mass)
    if c.region is not None:
        if not isinstance(c.region, (Box, Polytope, Point)):
            raise InputError(f"region: expected a Box, Polytope or Point, got {type(c.region).__name__}")
        A, rlo, rhi = c.region.rows(m)
        names = c.region.names(m)
    else:
        A, rlo, rhi, names = np.zeros((0, m)), np.zeros(0), np.zeros(0), []
    tool, ref, tlo, thi = _tool_bounds(model, c)
    internal, ilim = _internal_bounds(model, c)
    st = NLPStructure(len(rlo), tool, tied, tuple(internal))
    # a revolute joint whose range covers a full turn has no limit at all (its two ends are one
    # angle): IPOPT gets it unbounded, so that it can cross the ends, and answers are wrapped back
    cont = np.array([t == "revolute" for t in model.all_joint_types]) & (lim[:, 1] - lim[:, 0] >= 2 * math.pi - 1e-9)
    lbx = np.where(cont, -np.inf, lim[:, 0])
    ubx = np.where(cont, np.inf, lim[:, 1])
    return NLPValues(st, lbx, ubx, A, rlo, rhi, names, ref, tlo, thi, axis, np.array(ilim), n, speed, e, inv,
                   region=c.region, tool_angle=c.tool_angle, limits=lim, continuous=cont)


def _direction(direction, axis: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray, bool]:
    """The contact direction n, the tool axis (flipped for ``-tool``) and whether n is tied to the tool."""
    if not isinstance(direction, str):
        return unit_vector(direction, m, "direction"), axis, False
    key = direction.strip().lower()
    if key in ("tool", "+tool", "-tool"):
        if key == "-tool":
            axis = -axis
        return axis, axis, True
    if key in ("x", "+x", "-x", "y", "+y", "-y", "z", "+z", "-z"):
        k = "xyz".index(key[-1])
        if k >= m:
            raise InputError(f"direction: {key} for a {m}-D contact")
        return np.eye(m)[k] * (-1.0 if key.startswith("-") else 1.0), axis, False
    raise InputError(f"direction: expected a vector, +x/-x/..., or tool/-tool (along the tool axis), got {direction!r}")


def _tool_bounds(model: Model, c: Constraints) -> tuple[str | None, np.ndarray, float, float]:
    """(kind, reference, lo, hi) of the tool row: planar angle about the interval's centre, or a spatial cone."""
    tool, ref, tlo, thi = None, np.zeros(0), 0.0, 0.0
    if c.tool_angle is not None:
        if not model.planar:
            raise InputError("tool angle: bounds on the contact link's angle are for planar models (use tool_cone)")
        lo, hi = float_tuple(c.tool_angle, "tool angle", 2)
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
        tool, ref, tlo, thi = "cone", unit_vector(w, 3, "tool cone axis"), math.cos(ang), 1.0
    return tool, ref, tlo, thi


def _internal_bounds(model: Model, c: Constraints) -> tuple[list[tuple[int, str]], list[float]]:
    """The (joint, "force" | "moment") rows of the internal-impulse bounds and their squared limits."""
    internal, ilim = [], []
    if c.internal and "internal_impulse" not in model.function_names:
        raise InputError(f"internal impulse bounds: {model.name} has no internal_impulse function (a closed chain derived before it existed: derive it again)")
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
    return internal, ilim
