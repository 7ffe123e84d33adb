"""Angle wrapping: one place that brings revolute joint angles (rad) into a range.

A revolute joint's angle is defined modulo 2 pi, so a posture found by Newton or IPOPT is
brought back into a canonical representative: ``[-pi, pi)``, a stated joint range
``[lo, lo + 2 pi)`` (full-turn joints), the representative inside a joint's limits, or the
shortest distance between two angles. Numpy only; :func:`wrap_smooth` takes the backend's
``atan2``, ``sin`` and ``cos`` so that a residual inside a casadi (or sympy) graph is wrapped
the same way and stays differentiable.
"""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2 * math.pi

EULER_PITCH_MARGIN = 1e-3
"""Closest a floating base's ZYX Euler pitch may come to +-90 deg (its singularity), rad: the
default pitch range is +-(pi/2 - EULER_PITCH_MARGIN) (:mod:`impulsekit.modeling.spec.bases`)."""


def wrap_to_pi(a):
    """``a`` (rad, scalar or array) brought into ``[-pi, pi)``; a float for a scalar input.

    Parameters
    ----------
    a : float or array_like
        Angles, rad.

    Returns
    -------
    float or ndarray
        The wrapped angles, rad, same shape as ``a``.
    """
    if np.ndim(a) == 0:
        return float((float(a) + math.pi) % TWO_PI - math.pi)
    return np.mod(np.asarray(a, dtype=float) + math.pi, TWO_PI) - math.pi


def wrap_smooth(d, atan2, sin, cos):
    """``atan2(sin d, cos d)``: ``d`` wrapped into ``(-pi, pi]`` with the given backend's functions
    (numpy: ``np.arctan2, np.sin, np.cos``; casadi: ``ca.atan2, ca.sin, ca.cos``), smooth in ``d``.

    Parameters
    ----------
    d : casadi.SX, casadi.MX or array_like
        Angles, rad.
    atan2, sin, cos : callable
        The backend's functions (casadi's or numpy's).

    Returns
    -------
    same type as d
        The wrapped angles, rad.
    """
    return atan2(sin(d), cos(d))


def wrap_into_range(q, lo, hi):
    """Angles ``q`` brought into ``[lo, lo + 2 pi)``, then capped at ``hi`` (a range covering a full turn).

    An unlimited range (``lo = -inf``, e.g. a continuous joint or a base's yaw) brings them
    into ``[-pi, pi)``.

    Parameters
    ----------
    q : array_like
        Angles, rad.
    lo, hi : float or array_like
        The range, rad.

    Returns
    -------
    ndarray
        The angles in range, rad.
    """
    q = np.asarray(q, dtype=float)
    lo = np.asarray(lo, dtype=float)
    start = np.where(np.isfinite(lo), lo, -math.pi)  # -inf + (anything mod 2 pi) would be NaN
    return np.minimum(start + np.mod(q - start, TWO_PI), hi)


def wrap_into_limits(q: np.ndarray, types, limits: np.ndarray) -> np.ndarray:
    """Postures ``q`` (K, n): each revolute joint's representative ``q + 2 pi k`` inside its limits
    if one exists, else its value in ``[-pi, pi)``. Prismatic joints are left as they are.

    Parameters
    ----------
    q : ndarray, shape (K, n)
        Postures, rad or m.
    types : sequence of str
        Joint types (``"revolute"``, ``"prismatic"``, ...); only revolute joints are wrapped.
    limits : ndarray, shape (n, 2)
        Joint limits, rad or m.

    Returns
    -------
    ndarray, shape (K, n)
        The wrapped postures.
    """
    q = np.array(q, dtype=float)
    for j, t in enumerate(types):
        if t != "revolute":
            continue
        lo, hi = limits[j]
        col = wrap_to_pi(q[:, j])
        if math.isfinite(lo):
            k = np.ceil((lo - col) / TWO_PI)
            cand = col + TWO_PI * k
            col = np.where(cand <= hi + 1e-12, cand, col)
        q[:, j] = col
    return q


def angle_distance(d, period):
    """``|d|`` reduced by whole periods to the shortest distance (``period`` inf: no reduction).

    Parameters
    ----------
    d : float or array_like
        Differences, rad (or m).
    period : float or array_like
        The period, rad (2 pi for revolute joints, inf for prismatic ones).

    Returns
    -------
    float or ndarray
        The shortest distances, non-negative.
    """
    d = np.abs(np.asarray(d, dtype=float))
    period = np.broadcast_to(np.asarray(period, dtype=float), d.shape)
    finite = np.isfinite(period)
    safe = np.where(finite, period, 1.0)
    r = np.mod(d, safe)
    return np.where(finite, np.minimum(r, safe - r), d)


def rpy_matrix(rpy) -> list[list[float]]:
    """URDF roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll).

    Parameters
    ----------
    rpy : sequence of 3 floats
        Roll, pitch, yaw, rad (fixed axes x, y, z).

    Returns
    -------
    list of list of float, shape (3, 3)
        The rotation matrix, row-major, mapping the rotated frame's coordinates to the parent's.
    """
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
