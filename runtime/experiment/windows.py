"""The windowed impulse: the exact integral of sampled force over fixed time windows.

The force between two samples is the straight line joining them, so the impulse up to any
time is the trapezoid rule over the samples before it plus the partial interval to it, where
the force is interpolated linearly (:func:`cumulative_impulse`). A window's impulse is the
difference of two such integrals, so the two partial intervals at its edges are counted
exactly, whatever the sample spacing (paper section 5.2: 10 ms windows). numpy only.
"""

from __future__ import annotations

import math

import numpy as np

from impulsekit.core.errors import InputError


def cumulative_impulse(time: np.ndarray, force: np.ndarray, at) -> np.ndarray:
    """Integral of the force from ``time[0]`` to each of ``at`` (s), N s.

    The force between samples is the straight line joining them, so this is the trapezoid rule
    over the samples up to the last one before ``at`` plus the partial interval to ``at``,
    where the force is interpolated linearly. It is exact for forces that are piecewise linear
    between samples (and for piecewise-constant forces whose jumps lie midway between two
    samples).

    Parameters
    ----------
    time : ndarray, shape (N,)
        Sample times, s, increasing.
    force : ndarray, shape (N,) or (N, k)
        Forces, N.
    at : array_like, shape (M,)
        Upper limits, s; they must lie within [time[0], time[-1]].

    Returns
    -------
    ndarray, shape (M,) or (M, k)
        The impulse up to each limit, N s.

    Raises
    ------
    InputError
        If a limit lies outside the record.
    """
    t = np.asarray(time, float)
    f = np.asarray(force, float)
    a = np.asarray(at, float)
    if np.any(a < t[0] - 1e-9 * max(1.0, abs(t[0]))) or np.any(a > t[-1] + 1e-9 * max(1.0, abs(t[-1]))):
        raise InputError(f"integration limits: expected times within the record {t[0]:g}..{t[-1]:g} s")
    a = np.clip(a, t[0], t[-1])
    dt = np.diff(t)
    seg = 0.5 * (f[1:] + f[:-1]) * (dt if f.ndim == 1 else dt[:, None])
    c = np.concatenate([np.zeros((1,) + f.shape[1:]), np.cumsum(seg, axis=0)])
    k = np.clip(np.searchsorted(t, a, side="right") - 1, 0, t.size - 2)
    h = a - t[k]
    frac = h / (t[k + 1] - t[k])
    if f.ndim == 2:
        h, frac = h[..., None], frac[..., None]
    fa = f[k] + (f[k + 1] - f[k]) * frac
    return c[k] + 0.5 * (f[k] + fa) * h


def window_edges(t_first: float, t_last: float, width: float, anchor: float) -> np.ndarray:
    """Edges ``anchor + k width`` of every whole window inside [t_first, t_last], s.

    Parameters
    ----------
    t_first : float
        The record's first time, s.
    t_last : float
        The record's last time, s.
    width : float
        Window width, s.
    anchor : float
        A time on the window grid (e.g. the first stroke's start), s.

    Returns
    -------
    ndarray, shape (K+1,)
        The edges, s.

    Raises
    ------
    InputError
        If ``width`` is not a positive finite duration or is longer than the record.
    """
    if not (width > 0 and math.isfinite(width)):
        raise InputError(f"window: expected a positive duration in s, got {width}")
    eps = 1e-9
    k0 = math.ceil((t_first - anchor) / width - eps)
    k1 = math.floor((t_last - anchor) / width + eps)
    if k1 - k0 < 1:
        raise InputError(f"window: {width:g} s is longer than the record ({t_last - t_first:g} s)")
    return np.clip(anchor + np.arange(k0, k1 + 1) * width, t_first, t_last)


def window_impulses(time: np.ndarray, force_n: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Impulse in each window [edges[k], edges[k+1]], N s (see :func:`cumulative_impulse`).

    Parameters
    ----------
    time : ndarray, shape (N,)
        Sample times, s.
    force_n : ndarray, shape (N,) or (N, k)
        Forces, N.
    edges : ndarray, shape (K+1,)
        Window edges, s, within the record.

    Returns
    -------
    ndarray, shape (K,) or (K, k)
        Per window, N s.

    Examples
    --------
    The trapezoid pulse 0, 2, 2, 0 N at 0, 10, 20, 30 ms holds 0.04 N s, split at 15 ms:

    >>> import numpy as np
    >>> from impulsekit.experiment import window_impulses
    >>> t, f = np.array([0.0, 0.01, 0.02, 0.03]), np.array([0.0, 2.0, 2.0, 0.0])
    >>> print(np.round(window_impulses(t, f, np.array([0.0, 0.015, 0.03])), 12))
    [0.02 0.02]
    """
    return np.diff(cumulative_impulse(time, force_n, edges))
