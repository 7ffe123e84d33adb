"""Where the contact may be and what else bounds a posture: Box, Polytope, Point, InternalBound, Constraints.

Plain frozen data, validated on construction (every problem an :class:`InputError`); the
NLP reads them through :func:`impulsekit.optimize.task.resolve_task`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from impulsekit.core.errors import InputError


def float_tuple(v, name: str, size: int | None = None, allow_inf: bool = False) -> tuple[float, ...]:
    """``v`` as a flat tuple of floats, checked: the coordinates of a corner, a point, an axis, a pair of bounds.

    Shared by the regions here and by the task and stroke inputs
    (:mod:`~impulsekit.optimize.task`, :mod:`~impulsekit.optimize.stroke`), so that every
    vector a user gives is refused with the same words.

    Parameters
    ----------
    v : array_like
        The numbers (any shape; flattened).
    name : str
        What they are, for the message (e.g. ``"box lower corner"``).
    size : int, optional
        The number of entries required (any number if None).
    allow_inf : bool, default False
        Accept infinite entries (NaN is refused either way).

    Returns
    -------
    tuple of float
        The entries.

    Raises
    ------
    InputError
        If ``v`` is not numbers, has another number of entries than ``size``, or holds NaN
        (or an infinity, unless ``allow_inf``).
    """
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
    """Axis-aligned box for the contact point, m: ``lower <= x <= upper`` (infinite sides allowed).

    Parameters
    ----------
    lower, upper : tuple of float
        Corners in the base frame, m; the first ``len(lower)`` coordinates are bounded.
    """

    lower: tuple[float, ...]
    upper: tuple[float, ...]

    def __post_init__(self):
        lo = float_tuple(self.lower, "box lower corner", allow_inf=True)
        hi = float_tuple(self.upper, "box upper corner", len(lo), allow_inf=True)
        for k, (a, b) in enumerate(zip(lo, hi)):
            if not a < b:
                raise InputError(f"box: expected min < max along axis {'xyz'[k] if k < 3 else k}, got {a:g} and {b:g}")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)

    @property
    def dim(self) -> int:
        """The number of coordinates the region constrains."""
        return len(self.lower)

    def rows(self, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The region as linear rows on the contact point x: ``lo <= C x <= hi``.

        Parameters
        ----------
        m : int
            The contact point's dimension (2 or 3).

        Returns
        -------
        C : ndarray, shape (k, m)
            Row matrix.
        lo, hi : ndarray, shape (k,)
            Bounds, m (infinite where open).

        Raises
        ------
        InputError
            The region's dimension does not fit ``m``.
        """
        lo = np.full(m, -np.inf)
        hi = np.full(m, np.inf)
        if self.dim > m:
            raise InputError(f"box: {self.dim} coordinates for a {m}-D contact point")
        lo[: self.dim], hi[: self.dim] = self.lower, self.upper
        return np.eye(m), lo, hi

    def names(self, m: int) -> list[str]:
        """Names of the region's rows, for reports of active constraints.

        Parameters
        ----------
        m : int
            The contact point's dimension.

        Returns
        -------
        list of str
            One name per row of :meth:`rows`.
        """
        return [f"contact {'xyz'[k]}" for k in range(m)]

    def bounds_2d(self) -> tuple[float, float, float, float]:
        """The region's bounding box in the plane (for figures).

        Returns
        -------
        tuple of float
            (xmin, xmax, ymin, ymax), m.
        """
        return self.lower[0], self.upper[0], self.lower[1], self.upper[1]

    def describe(self) -> str:
        """A one-line description for reports.

        Returns
        -------
        str
            The region with its numbers in m.
        """
        return "box " + " x ".join(f"[{a:g}, {b:g}]" for a, b in zip(self.lower, self.upper)) + " m"


@dataclass(frozen=True)
class Polytope:
    """Convex region ``A x <= b`` for the contact point (x in m, base frame), one row per facet.

    Parameters
    ----------
    A : tuple of tuple of float
        Facet normals, shape (k, m).
    b : tuple of float
        Facet offsets, m, shape (k,).
    vertices : tuple of tuple of float, optional
        The polygon's vertices when built from them (for figures), m.
    """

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
        """A convex polygon (planar contact) from its vertices, in either winding order.

        Parameters
        ----------
        vertices : array_like, shape (k, 2)
            The vertices in the base frame, m.

        Returns
        -------
        Polytope
            The polygon as ``A x <= b``.
        """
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
        """The number of coordinates the region constrains."""
        return len(self.A[0])

    def rows(self, m: int):
        """The region as linear rows on the contact point x: ``lo <= C x <= hi``.

        Parameters
        ----------
        m : int
            The contact point's dimension (2 or 3).

        Returns
        -------
        C : ndarray, shape (k, m)
            Row matrix.
        lo, hi : ndarray, shape (k,)
            Bounds, m (infinite where open).

        Raises
        ------
        InputError
            The region's dimension does not fit ``m``.
        """
        if self.dim != m:
            raise InputError(f"polytope: rows of {self.dim} coordinates for a {m}-D contact point")
        return np.asarray(self.A), np.full(len(self.b), -np.inf), np.asarray(self.b)

    def names(self, m: int) -> list[str]:
        """Names of the region's rows, for reports of active constraints.

        Parameters
        ----------
        m : int
            The contact point's dimension.

        Returns
        -------
        list of str
            One name per row of :meth:`rows`.
        """
        return [f"region facet {k} ({' '.join(f'{a:+.3g}' for a in row)}) . x" for k, row in enumerate(self.A)]

    def bounds_2d(self) -> tuple[float, float, float, float]:
        """The region's bounding box in the plane (for figures); needs the vertices.

        Returns
        -------
        tuple of float
            (xmin, xmax, ymin, ymax), m.
        """
        if self.vertices is None:
            raise InputError("polytope: the bounding box of an A x <= b region is not known (give vertices)")
        V = np.asarray(self.vertices)
        return float(V[:, 0].min()), float(V[:, 0].max()), float(V[:, 1].min()), float(V[:, 1].max())

    def contains(self, x: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """Whether points lie in the polytope.

        Parameters
        ----------
        x : array_like, shape (m,) or (K, m)
            Points in the base frame, m.
        tol : float, default 0.0
            Slack on every facet, m.

        Returns
        -------
        ndarray of bool, shape (K,)
            True inside.
        """
        return np.all(np.atleast_2d(x) @ np.asarray(self.A).T <= np.asarray(self.b) + tol, axis=1)

    def describe(self) -> str:
        """A one-line description for reports.

        Returns
        -------
        str
            The region with its numbers in m.
        """
        if self.vertices is not None:
            return "polygon " + ", ".join(f"({x:g}, {y:g})" for x, y in self.vertices) + " m"
        return f"polytope of {len(self.b)} facets"


@dataclass(frozen=True)
class Point:
    """The contact pinned at a point, m.

    Parameters
    ----------
    point : tuple of float
        The point in the base frame, m.
    """

    point: tuple[float, ...]

    def __post_init__(self):
        object.__setattr__(self, "point", float_tuple(self.point, "point"))

    @property
    def dim(self) -> int:
        """The number of coordinates the region constrains."""
        return len(self.point)

    def rows(self, m: int):
        """The region as linear rows on the contact point x: ``lo <= C x <= hi``.

        Parameters
        ----------
        m : int
            The contact point's dimension (2 or 3).

        Returns
        -------
        C : ndarray, shape (k, m)
            Row matrix.
        lo, hi : ndarray, shape (k,)
            Bounds, m (infinite where open).

        Raises
        ------
        InputError
            The region's dimension does not fit ``m``.
        """
        if self.dim != m:
            raise InputError(f"point: expected {m} coordinates, got {self.dim}")
        p = np.asarray(self.point)
        return np.eye(m), p, p

    def names(self, m: int) -> list[str]:
        """Names of the region's rows, for reports of active constraints.

        Parameters
        ----------
        m : int
            The contact point's dimension.

        Returns
        -------
        list of str
            One name per row of :meth:`rows`.
        """
        return [f"contact {'xyz'[k]}" for k in range(m)]

    def describe(self) -> str:
        """A one-line description for reports.

        Returns
        -------
        str
            The region with its numbers in m.
        """
        return "point (" + ", ".join(f"{v:g}" for v in self.point) + ") m"


Region = Box | Polytope | Point


@dataclass(frozen=True)
class InternalBound:
    """Bound on the internal impulse a joint carries (the reaction on the links outboard of it).

    ``force``: on |internal force impulse|, N s; ``moment``: on |internal moment impulse|
    about the carried link's origin, N m s (planar revolute joints carry none: their moment
    is the actuator's).

    Parameters
    ----------
    joint : str or int
        The joint, by name or index.
    force : float, optional
        Bound on |internal force impulse|, N s.
    moment : float, optional
        Bound on |internal moment impulse|, N m s.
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

    Parameters
    ----------
    limits : array_like or dict, optional
        Joint limits overriding the spec's: an (n, 2) array (rad or m), or a mapping joint name
        -> (lo, hi) for some joints. ``lo == hi`` fixes a joint.
    region : Box, Polytope or Point, optional
        Where the contact point may be.
    tool_angle : tuple of float, optional
        Planar: (lo, hi) bounds on the contact link's absolute angle, rad, taken modulo 2 pi
        (``hi - lo < 2 pi``; ``lo == hi`` fixes the tool angle).
    tool_cone : tuple, optional
        Spatial: (world axis (3,), max angle rad): the tool axis within that cone.
    tool_axis : tuple of float, optional
        The tool's axis in the contact link's frame (default its x axis): the blade direction
        for ``direction="tool"`` and the axis of ``tool_cone``.
    internal : tuple of InternalBound, default ()
        Bounds on internal impulses.
    """

    limits: object = None
    region: Region | None = None
    tool_angle: tuple[float, float] | None = None
    tool_cone: tuple[tuple[float, ...], float] | None = None
    tool_axis: tuple[float, ...] | None = None
    internal: tuple[InternalBound, ...] = ()

    def replace(self, **kw) -> Constraints:
        """A copy with some fields replaced.

        Parameters
        ----------
        **kw : object
            New values by field name.

        Returns
        -------
        Constraints
            The copy (validated again).
        """
        d = {k: getattr(self, k) for k in ("limits", "region", "tool_angle", "tool_cone", "tool_axis", "internal")}
        d.update(kw)
        return Constraints(**d)

