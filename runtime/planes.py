"""Planes, stroke lines and the "up" direction of a model's workspace (spatial arms as planar ones).

A workspace map of a spatial arm is drawn over a plane; a sawing stroke runs along a line
and its height is measured along an axis. This module fixes what those words mean, once:

* **up** is ``-gravity`` (normalised) from the model's spec; without gravity, +y for a
  planar model and +z for a spatial one.
* A :class:`Plane` is a point and two orthonormal in-plane axes ``u``, ``v`` with
  ``u x v = normal``. Named planes: ``xy`` (u = +x, v = +y), ``xz`` (u = +x, v = +z),
  ``yz`` (u = +y, v = +z). A plane given by its normal n: ``v`` is up projected into the
  plane (so that the map's vertical axis is height) and ``u = v x n``; when up is along n
  (a horizontal plane), ``u`` is +x projected into the plane (+y if n is along x) and
  ``v = n x u``. In-plane coordinates are metres from the plane's point.
* A stroke's **height axis** defaults to up; its **stroke axis** to the saw direction made
  orthogonal to the height axis (or +x made orthogonal, when the saw direction is along up).

Nothing here evaluates a model: plain numpy on vectors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from impulsekit.core.errors import InputError

NAMED = {"xy": ((1, 0, 0), (0, 1, 0)), "xz": ((1, 0, 0), (0, 0, 1)), "yz": ((0, 1, 0), (0, 0, 1))}
_PARALLEL = 1e-9


def _unit(v, what: str, dim: int | None = None) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if dim is not None and a.size != dim:
        raise InputError(f"{what}: expected {dim} components, got {a.size}")
    n = float(np.linalg.norm(a)) if np.all(np.isfinite(a)) else math.nan
    if not (n > 0 and math.isfinite(n)):
        raise InputError(f"{what}: expected a finite non-zero vector, got {a.tolist()}")
    return a / n


def up_direction(model) -> np.ndarray:
    """The unit "up" vector of a model's task space: -gravity, or +y (planar) / +z (spatial).

    Parameters
    ----------
    model : Model
        The loaded model.

    Returns
    -------
    ndarray, shape (task_dim,)
        Unit vector in the base frame.
    """
    m = model.task_dim
    g = np.asarray(model.spec.get("gravity") or [0.0, 0.0, 0.0], dtype=float)[:m]
    if np.all(np.isfinite(g)) and np.linalg.norm(g) > 0:
        return -g / np.linalg.norm(g) + 0.0  # + 0.0: no negative zeros in what is printed
    return np.eye(m)[1 if m == 2 else 2]


def _orthogonal(a: np.ndarray, n: np.ndarray) -> np.ndarray | None:
    """``a`` with its component along unit ``n`` removed, normalised; None when ``a`` is along ``n``."""
    r = a - (a @ n) * n
    nr = float(np.linalg.norm(r))
    return r / nr if nr > _PARALLEL * max(1.0, float(np.linalg.norm(a))) else None


@dataclass(frozen=True)
class Plane:
    """A plane of a spatial workspace: ``point + u_coord * u + v_coord * v``.

    Parameters
    ----------
    name : str
        A label (``"xy"``, or the normal and point).
    point : ndarray, shape (3,)
        A point of the plane in the base frame, m.
    u, v : ndarray, shape (3,)
        Orthonormal in-plane axes, ``u x v = normal``.
    """

    name: str
    point: np.ndarray
    u: np.ndarray
    v: np.ndarray

    @property
    def normal(self) -> np.ndarray:
        """The unit normal u x v, shape (3,)."""
        return np.cross(self.u, self.v)

    def points(self, uc, vc) -> np.ndarray:
        """Contact points of in-plane coordinates.

        Parameters
        ----------
        uc, vc : array_like
            In-plane coordinates, m, of the same shape.

        Returns
        -------
        ndarray, shape (..., 3)
            Points in the base frame, m.
        """
        uc, vc = np.broadcast_arrays(np.asarray(uc, float), np.asarray(vc, float))
        return self.point + uc[..., None] * self.u + vc[..., None] * self.v

    def describe(self) -> str:
        """A one-line description for titles and logs.

        Returns
        -------
        str
            The plane's name, point and axes.
        """
        f = lambda a: "[" + ", ".join(f"{x:.4g}" for x in a) + "]"  # noqa: E731
        return f"plane {self.name} through {f(self.point)} m: u along {f(self.u)}, v along {f(self.v)}"

    def to_dict(self) -> dict:
        """The plane as plain JSON data.

        Returns
        -------
        dict
            ``name``, ``point_m`` (m), ``u``, ``v`` and ``normal`` as lists.
        """
        return {"name": self.name, "point_m": self.point.tolist(), "u": self.u.tolist(), "v": self.v.tolist(), "normal": self.normal.tolist()}


def plane(normal, point=(0.0, 0.0, 0.0), up=(0.0, 0.0, 1.0), name: str | None = None) -> Plane:
    """The plane through ``point`` with unit ``normal``; in-plane axes from ``up`` (see the module).

    Parameters
    ----------
    normal : array_like, shape (3,)
        The normal (normalised here).
    point : array_like, shape (3,), default (0, 0, 0)
        A point of the plane in the base frame, m.
    up : array_like, shape (3,), default (0, 0, 1)
        The model's up direction; v is up projected into the plane.
    name : str, optional
        A label (default from the normal and point).

    Returns
    -------
    Plane
        The plane.
    """
    n = _unit(normal, "plane normal", 3)
    p = np.asarray(point, dtype=float).reshape(-1)
    if p.size != 3 or not np.all(np.isfinite(p)):
        raise InputError(f"plane point: expected 3 finite coordinates in m, got {p.tolist()}")
    upv = _unit(up, "up", 3)
    v = _orthogonal(upv, n)
    if v is not None:
        u = np.cross(v, n)
    else:
        u = _orthogonal(np.array([1.0, 0.0, 0.0]), n)
        if u is None:
            u = _orthogonal(np.array([0.0, 1.0, 0.0]), n)
        v = np.cross(n, u)
    label = name or ("normal [" + ", ".join(f"{x:.4g}" for x in n) + "]")
    return Plane(label, p, u, v)


def parse_plane(text: str, up=(0.0, 0.0, 1.0), what: str = "--plane") -> Plane:
    """Parse a plane: ``xy``, ``xz``, ``yz`` (through the origin), ``NAME:PX,PY,PZ`` or ``NX,NY,NZ:PX,PY,PZ``.

    Parameters
    ----------
    text : str
        The plane's text.
    up : array_like, shape (3,), default (0, 0, 1)
        The model's up direction (see :func:`plane`).
    what : str, default "--plane"
        The option or field named in error messages.

    Returns
    -------
    Plane
        The plane.

    Raises
    ------
    InputError
        Text that is not a plane.
    """
    head, _, tail = str(text).strip().partition(":")
    try:
        point = [float(t) for t in tail.split(",")] if tail else [0.0, 0.0, 0.0]
    except ValueError:
        raise InputError(f"{what}: expected the point as PX,PY,PZ in m after ':', got {tail!r}") from None
    if len(point) != 3:
        raise InputError(f"{what}: expected the point as PX,PY,PZ (3 numbers), got {tail!r}")
    key = head.strip().lower()
    if key in NAMED:
        u, v = (np.asarray(a, float) for a in NAMED[key])
        p = np.asarray(point, float)
        if not np.all(np.isfinite(p)):
            raise InputError(f"{what}: expected a finite point, got {tail!r}")
        return Plane(key, p, u, v)
    try:
        normal = [float(t) for t in head.split(",")]
    except ValueError:
        raise InputError(f"{what}: expected xy, xz, yz or NX,NY,NZ:PX,PY,PZ, got {text!r}") from None
    if len(normal) != 3:
        raise InputError(f"{what}: expected the normal as NX,NY,NZ (3 numbers), got {head!r}")
    return plane(normal, point, up)


def stroke_axes(model, direction=None, axis=None, height_axis=None) -> tuple[np.ndarray, np.ndarray]:
    """The (stroke axis, height axis) of a sawing stroke, unit and orthogonal.

    ``height_axis`` defaults to :func:`up_direction`; ``axis`` to the saw ``direction`` made
    orthogonal to it (when ``direction`` is a vector not along the height axis), else +x made
    orthogonal to it (+y if the height axis is along x). A given ``axis`` must not be along the
    height axis; its component along the height axis is removed.

    Parameters
    ----------
    model : Model
        The loaded model.
    direction : array_like, shape (task_dim,), optional
        The saw direction in the base frame.
    axis : array_like, shape (task_dim,), optional
        The stroke axis.
    height_axis : array_like, shape (task_dim,), optional
        The height axis.

    Returns
    -------
    axis : ndarray, shape (task_dim,)
        Unit stroke axis in the base frame.
    height_axis : ndarray, shape (task_dim,)
        Unit height axis in the base frame.
    """
    m = model.task_dim
    h = up_direction(model) if height_axis is None else _unit(height_axis, "height axis", m)
    if axis is not None:
        a = _orthogonal(_unit(axis, "stroke axis", m), h)
        if a is None:
            raise InputError(f"stroke axis: expected a direction not along the height axis {h.tolist()}, got {np.asarray(axis).tolist()}")
        return a, h
    a = None
    if direction is not None and not isinstance(direction, str):
        a = _orthogonal(_unit(direction, "direction", m), h)
    for cand in np.eye(m):
        if a is None:
            a = _orthogonal(cand, h)
    return a, h


@dataclass(frozen=True)
class StrokeLine:
    """A straight sawing stroke: the points ``origin + s axis + height height_axis``, s from x0 to x1.

    The one line object every stroke-taking command (``profile``, ``stroke``, ``trajectory``)
    builds from its ``--x``, ``--origin``, ``--axis`` and ``--height-axis``, with the defaults
    of :func:`stroke_axes`, and prints (:meth:`describe`) and writes (:meth:`to_dict`) as used.

    Parameters
    ----------
    x0, x1 : float
        The stroke's ends along ``axis`` from ``origin``, m (x0 != x1; the saw moves towards x1).
    origin : ndarray, shape (task_dim,)
        The point at s = 0 and height 0, base frame, m.
    axis : ndarray, shape (task_dim,)
        Unit stroke axis, base frame.
    height_axis : ndarray, shape (task_dim,)
        Unit height axis, orthogonal to ``axis``.
    """

    x0: float
    x1: float
    origin: np.ndarray
    axis: np.ndarray
    height_axis: np.ndarray

    def point(self, s, height) -> np.ndarray:
        """Points of the line at positions ``s`` and a height.

        Parameters
        ----------
        s : array_like, shape (K,) or scalar
            Positions along ``axis`` from ``origin``, m.
        height : float
            The height along ``height_axis``, m.

        Returns
        -------
        ndarray, shape (K, task_dim) or (task_dim,)
            Points in the base frame, m.
        """
        s = np.asarray(s, dtype=float)
        return self.origin + s[..., None] * self.axis + float(height) * self.height_axis

    def describe(self) -> str:
        """The line as every command prints it.

        Returns
        -------
        str
            ``stroke line: origin [..] m + s [..] + height [..], s from X0 to X1 m``.
        """
        f = lambda a: "[" + ", ".join(f"{x:.4g}" for x in a) + "]"  # noqa: E731
        return (f"stroke line: origin {f(self.origin)} m + s {f(self.axis)} + height {f(self.height_axis)}, "
                f"s from {self.x0:g} to {self.x1:g} m")

    def to_dict(self) -> dict:
        """The line as every command's JSON writes it.

        Returns
        -------
        dict
            ``s_m`` ([x0, x1], the ends along the axis), ``origin_m``, ``axis`` and ``height_axis`` as lists.
        """
        return {"s_m": [self.x0, self.x1], "origin_m": self.origin.tolist(), "axis": self.axis.tolist(),
                "height_axis": self.height_axis.tolist()}


def stroke_line(model, x=(0.35, 0.65), origin=None, axis=None, height_axis=None, direction=None) -> StrokeLine:
    """The stroke line of a model, its axes defaulted by :func:`stroke_axes`.

    Parameters
    ----------
    model : Model
        The loaded model.
    x : (float, float), default (0.35, 0.65)
        The ends along the axis from the origin, m; different.
    origin : array_like, shape (task_dim,), optional
        The point at s = 0 and height 0, m; default the base origin.
    axis, height_axis : array_like, shape (task_dim,), optional
        As for :func:`stroke_axes`.
    direction : array_like, shape (task_dim,), optional
        The saw direction (the axis's default when given).

    Returns
    -------
    StrokeLine
        The line.

    Raises
    ------
    InputError
        Ends that are not two different finite numbers, an origin of the wrong size, or axes as
        :func:`stroke_axes` refuses them.
    """
    m = model.task_dim
    xv = np.asarray(x, dtype=float).reshape(-1)
    if xv.size != 2 or not np.all(np.isfinite(xv)) or xv[0] == xv[1]:
        raise InputError(f"stroke: expected two different finite ends X0,X1 in m, got {np.asarray(x).tolist()}")
    o = np.zeros(m) if origin is None else np.asarray(origin, dtype=float).reshape(-1)
    if o.size != m or not np.all(np.isfinite(o)):
        raise InputError(f"origin: expected {m} finite coordinates in m, got {o.tolist()}")
    a, h = stroke_axes(model, direction, axis, height_axis)
    return StrokeLine(float(xv[0]), float(xv[1]), o + 0.0, a + 0.0, h + 0.0)  # + 0.0: no negative zeros printed


def intervals(x, mask, tol: float = 1e-9) -> list[list[float]]:
    """The runs of consecutive True values of ``mask`` over a sorted grid, as [lo, hi] pairs.

    A gap of one grid point splits a run: ``x = 0.35..0.65`` where the mask is True except at
    0.5 gives ``[[0.35, 0.49], [0.51, 0.65]]`` (step 0.01). Values are rounded to 12 digits.

    Parameters
    ----------
    x : array_like, shape (K,)
        Sorted grid, m.
    mask : array_like of bool, shape (K,)
        The condition at each grid point.
    tol : float, default 1e-9
        Tolerance on the grid step, m.

    Returns
    -------
    list of list of float
        ``[lo, hi]`` pairs, m.
    """
    xs = np.asarray(x, dtype=float).reshape(-1)
    ms = np.asarray(mask, dtype=bool).reshape(-1)
    if xs.shape != ms.shape:
        raise InputError(f"intervals: expected x and mask of one length, got {xs.size} and {ms.size}")
    if xs.size > 1 and np.any(np.diff(xs) <= tol):
        raise InputError("intervals: expected an increasing grid x")
    out, start = [], None
    for k, on in enumerate(ms):
        if on and start is None:
            start = k
        if start is not None and (not on or k == ms.size - 1):
            end = k if on else k - 1
            out.append([round(float(xs[start]), 12), round(float(xs[end]), 12)])
            start = None
    return out
