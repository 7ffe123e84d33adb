"""Triangle meshes for the 3-D view, in plain numpy: capsules, arrows, radial surfaces, map tiles.

Every builder returns ``(vertices, faces)``: vertices (V, 3) float in metres in the model's
base frame, faces (F, 3) int indices into them (drawn double-sided). Nothing
here knows about the browser library; :mod:`impulsekit.viewer.scene` hands these to it.
"""

from __future__ import annotations

import math

import numpy as np


def _frame(axis: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) whose third column is the unit ``axis``."""
    z = axis / np.linalg.norm(axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.c_[x, np.cross(z, x), z]


def _lat_long_faces(rows: int, cols: int) -> np.ndarray:
    """Faces of a (rows, cols) vertex grid that wraps around in the column direction."""
    r, c = np.meshgrid(np.arange(rows - 1), np.arange(cols), indexing="ij")
    a = r * cols + c
    b = r * cols + (c + 1) % cols
    return np.concatenate([np.stack([a, a + cols, b], -1).reshape(-1, 3), np.stack([b, a + cols, b + cols], -1).reshape(-1, 3)])


def capsule(p0, p1, radius: float, segments: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """A capsule (a cylinder with hemispherical ends) of ``radius`` m from point ``p0`` to ``p1``.

    Parameters
    ----------
    p0, p1 : array_like, shape (3,)
        The centres of the two end caps, m, base frame (a zero-length capsule is a sphere).
    radius : float
        The radius, m.
    segments : int, optional
        Vertices around the axis; each hemisphere spans ``segments // 2`` latitude steps.

    Returns
    -------
    vertices : ndarray, shape (V, 3)
        Vertices, m, base frame.
    faces : ndarray of int, shape (F, 3)
        Indices into ``vertices`` (a latitude-longitude grid).
    """
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    d = p1 - p0
    length = float(np.linalg.norm(d))
    R = _frame(d if length > 1e-12 else np.array([0.0, 0.0, 1.0]))
    half = segments // 2
    # rows from the pole at p0 (theta = pi) to the pole at p1 (theta = 0); the equator twice,
    # once at p0 and once moved out to p1, so that the rows between them are the cylinder
    lower = np.linspace(math.pi, math.pi / 2, half + 1)
    theta = np.r_[lower, lower - math.pi / 2]
    shift = np.r_[np.zeros(half + 1), np.full(half + 1, length)]
    phi = np.linspace(0.0, 2 * math.pi, segments, endpoint=False)
    T, P = np.meshgrid(theta, phi, indexing="ij")
    local = radius * np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], -1)
    local[..., 2] += shift[:, None]
    V = p0 + local.reshape(-1, 3) @ R.T
    return V, _lat_long_faces(len(theta), segments)


def arrow(origin, direction, length: float, radius: float, segments: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """An arrow from ``origin`` along ``direction`` of total ``length`` m: a shaft and a cone.

    The cone is ``min(0.3 * length, 6 * radius)`` long and 2.4 ``radius`` wide at its base.

    Parameters
    ----------
    origin : array_like, shape (3,)
        The tail, m, base frame.
    direction : array_like, shape (3,)
        The direction (any non-zero length; normalised).
    length : float
        The total length, shaft and cone, m.
    radius : float
        The shaft's radius, m.
    segments : int, optional
        Vertices around the axis.

    Returns
    -------
    vertices : ndarray, shape (V, 3)
        ``3 * segments + 2`` vertices, m, base frame.
    faces : ndarray of int, shape (F, 3)
        Indices into ``vertices``: shaft, cone shoulder, cone and bottom cap.
    """
    o = np.asarray(origin, float)
    d = np.asarray(direction, float)
    R = _frame(d)
    phi = np.linspace(0.0, 2 * math.pi, segments, endpoint=False)
    ring = np.c_[np.cos(phi), np.sin(phi), np.zeros(segments)]
    head = min(0.3 * length, 6 * radius)
    shaft = length - head
    rings = [radius * ring, radius * ring + [0, 0, shaft], 2.4 * radius * ring + [0, 0, shaft]]
    tip = np.array([[0.0, 0.0, length]])
    base = np.array([[0.0, 0.0, 0.0]])
    V = np.concatenate(rings + [tip, base])
    faces = []
    for k in range(2):  # shaft side, then the cone's shoulder
        for i in range(segments):
            j = (i + 1) % segments
            a, b, c, e = k * segments + i, k * segments + j, (k + 1) * segments + i, (k + 1) * segments + j
            faces += [[a, b, e], [a, e, c]]
    t, s0 = 3 * segments, 3 * segments + 1
    for i in range(segments):
        j = (i + 1) % segments
        faces.append([2 * segments + i, 2 * segments + j, t])  # cone
        faces.append([s0, j, i])  # bottom cap
    return o + V @ R.T, np.array(faces, dtype=np.int64)


def sphere_grid(n: int = 32) -> np.ndarray:
    """Unit directions on a latitude-longitude grid, poles along z.

    Parameters
    ----------
    n : int, optional
        Rows (polar angle 0 to pi, both poles included); there are ``2 n`` columns (azimuth,
        0 to 2 pi, the end excluded).

    Returns
    -------
    ndarray, shape (n, 2n, 3)
        The unit directions, base frame.
    """
    th = np.linspace(0.0, math.pi, n)
    ph = np.linspace(0.0, 2 * math.pi, 2 * n, endpoint=False)
    T, P = np.meshgrid(th, ph, indexing="ij")
    return np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], axis=-1)


def radial_surface(center, directions: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The closed surface ``center + r(n) n`` over a latitude-longitude grid of unit directions.

    Parameters
    ----------
    center : array_like, shape (3,)
        The centre, m, base frame.
    directions : ndarray, shape (rows, cols, 3)
        Unit directions n on a latitude-longitude grid (e.g. :func:`sphere_grid`).
    radii : ndarray, shape (rows, cols)
        r(n), m; finite (the caller clips unbounded radii).

    Returns
    -------
    vertices : ndarray, shape (V, 3)
        ``rows * cols`` vertices, m, base frame.
    faces : ndarray of int, shape (F, 3)
        Indices into ``vertices`` (the grid wraps around in the column direction).
    """
    rows, cols = directions.shape[:2]
    V = np.asarray(center, float) + (directions * radii[..., None]).reshape(-1, 3)
    return V, _lat_long_faces(rows, cols)


def radial_fan(center, angles: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A planar model's polar curve ``center + r(theta) (cos theta, sin theta, 0)`` as a filled fan.

    Parameters
    ----------
    center : array_like, shape (3,)
        The centre, m, base frame.
    angles : ndarray, shape (K,)
        theta, rad, sorted.
    radii : ndarray, shape (K,)
        r(theta), m.

    Returns
    -------
    vertices : ndarray, shape (V, 3)
        ``K + 1`` vertices, m, base frame; vertex 0 is the centre.
    faces : ndarray of int, shape (F, 3)
        ``K`` triangles, each from the centre to two neighbouring curve points (the last closes the fan).
    """
    c = np.asarray(center, float)
    ring = c + np.c_[np.cos(angles) * radii, np.sin(angles) * radii, np.zeros(len(angles))]
    V = np.concatenate([c[None, :], ring])
    k = np.arange(len(angles))
    return V, np.c_[np.zeros_like(k), 1 + k, 1 + (k + 1) % len(angles)]


def tiles(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One quad per cell from the cells' corners.

    Parameters
    ----------
    corners : ndarray, shape (N, 4, 3)
        The corners of each cell, m, base frame, in order (u-, v-), (u+, v-), (u+, v+), (u-, v+).

    Returns
    -------
    vertices : ndarray, shape (V, 3)
        ``4 N`` vertices: cell k's are 4k .. 4k + 3 (for per-cell colours).
    faces : ndarray of int, shape (F, 3)
        ``2 N`` triangles, two per cell.
    """
    N = len(corners)
    base = 4 * np.arange(N)[:, None]
    faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]])
    return corners.reshape(-1, 3), faces


def polyline_segments(points: np.ndarray) -> np.ndarray:
    """Consecutive points as line segments.

    Parameters
    ----------
    points : array_like, shape (K, 3)
        The polyline's points, m.

    Returns
    -------
    ndarray, shape (K - 1, 2, 3)
        Segment k runs from ``points[k]`` to ``points[k + 1]``.
    """
    P = np.asarray(points, float)
    return np.stack([P[:-1], P[1:]], axis=1)


def tile_instances(corners: np.ndarray, tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The cells of a regular grid as one tile and where each copy of it goes.

    A map's cells are equal parallelograms (a grid over a plane, or over z-slices), so they are
    drawn as instances of one two-triangle tile: one mesh whatever the number of cells, and
    the renderer shades each copy's two sides alike (a tile seen from behind is lit as from
    the front, never culled or dark).

    Parameters
    ----------
    corners : ndarray, shape (N, 4, 3)
        The corners of each cell, m, base frame, in order (u-, v-), (u+, v-), (u+, v+), (u-, v+).
    tol : float, optional
        How far, m, a cell's corners may be from the first cell's shape.

    Returns
    -------
    tile : ndarray, shape (4, 3)
        The first cell's corners about its centre, m.
    faces : ndarray of int, shape (2, 3)
        Its two triangles.
    centers : ndarray, shape (N, 3)
        The centre of each cell, m.

    Raises
    ------
    ValueError
        The cells are not all the same shape (not a regular grid).
    """
    corners = np.asarray(corners, float)
    centers = corners.mean(axis=1)
    rel = corners - centers[:, None, :]
    if len(rel) and not np.allclose(rel, rel[:1], rtol=0.0, atol=tol):
        raise ValueError("tile_instances: the cells differ in shape (not a regular grid)")
    return rel[0], np.array([[0, 1, 2], [0, 2, 3]]), centers

