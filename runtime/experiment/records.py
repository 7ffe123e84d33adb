"""Force records in SI units: the samples, their spacing and gaps, the sensor offset, and
the force along a direction.

A :class:`ForceRecord` is what :func:`impulsekit.experiment.forces.read_forces` returns and
:func:`impulsekit.experiment.synthetic.synthesize_forces` simulates. The sensor offset
(:class:`Bias`) is estimated from a quiet interval as the time-weighted mean, with its
standard error. Reading and writing files is :mod:`impulsekit.experiment.forces`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from impulsekit.core.errors import InputError
from impulsekit.experiment.windows import cumulative_impulse

GAP_FACTOR = 4.0
"""A spacing between consecutive samples longer than this many median spacings is a gap."""


@dataclass(frozen=True)
class ForceRecord:
    """Force samples along time, in SI units.

    Parameters
    ----------
    source : str
        Where the samples came from (a file name).
    time : ndarray, shape (N,)
        Sample times, s, strictly increasing (not necessarily uniform).
    force : ndarray, shape (N, k)
        Forces, N, k = 2 (Fx, Fy) or 3 (Fx, Fy, Fz), in the sensor's frame.
    axes : tuple of str, default ("x", "y")
        Names of the force components, ("x", "y"[, "z"]).
    columns : dict, optional
        The header cell each quantity was read from, {"time": ..., "x": ..., ...}.
    units : dict, optional
        The unit each quantity was converted from, {"time": "ms", "x": "N", ...}.
    dropped_rows : tuple of int, default ()
        Rows of the file skipped because a force cell was missing.
    synthetic : bool, default False
        The file's header comments say the data are synthetic (simulated, not measured).
    """

    source: str
    time: np.ndarray
    force: np.ndarray
    axes: tuple[str, ...] = ("x", "y")
    columns: dict = field(default_factory=dict)
    units: dict = field(default_factory=dict)
    dropped_rows: tuple[int, ...] = ()
    synthetic: bool = False

    @property
    def kind(self) -> str:
        """``"synthetic"`` or ``"measured"``: what every output and figure calls the data."""
        return "synthetic" if self.synthetic else "measured"

    def __post_init__(self):
        t = np.asarray(self.time, float)
        f = np.asarray(self.force, float)
        if t.ndim != 1 or f.ndim != 2 or f.shape[0] != t.size or f.shape[1] != len(self.axes):
            raise InputError(f"{self.source}: force record: expected time (N,) and force (N, {len(self.axes)}), got {t.shape}, {f.shape}")
        if t.size < 2 or not np.all(np.diff(t) > 0):
            raise InputError(f"{self.source}: force record: expected at least 2 samples at strictly increasing times")
        object.__setattr__(self, "time", t)
        object.__setattr__(self, "force", f)

    @property
    def spacing(self) -> np.ndarray:
        """The spacings between consecutive samples, (N - 1,), s."""
        return np.diff(self.time)

    def sampling(self) -> dict:
        """Sample spacing statistics, s: median, min, max, and whether it is uniform (within 1 %).

        Returns
        -------
        dict
            ``samples``, ``start``, ``end``, ``median_spacing``, ``min_spacing``, ``max_spacing`` (s),
            ``rate`` (1/s) and ``uniform``.
        """
        d = self.spacing
        med = float(np.median(d))
        return {"samples": int(self.time.size), "start": float(self.time[0]), "end": float(self.time[-1]), "median_spacing": med,
                "min_spacing": float(d.min()), "max_spacing": float(d.max()), "rate": 1.0 / med,
                "uniform": bool(d.max() - d.min() <= 0.01 * med)}

    def gaps(self, max_gap: float | None = None) -> list[tuple[float, float]]:
        """Stretches where the force is not known.

        Parameters
        ----------
        max_gap : float, optional
            The longest spacing that is not a gap, s; default ``GAP_FACTOR`` median spacings.

        Returns
        -------
        list of (float, float)
            (t_before, t_after) of every spacing longer than ``max_gap``, s.
        """
        d = self.spacing
        limit = GAP_FACTOR * float(np.median(d)) if max_gap is None else float(max_gap)
        idx = np.nonzero(d > limit)[0]
        return [(float(self.time[i]), float(self.time[i + 1])) for i in idx]

    def with_bias_removed(self, bias: Bias) -> ForceRecord:
        """The record with a sensor offset subtracted from every sample.

        Parameters
        ----------
        bias : Bias
            The offset (:func:`estimate_bias`).

        Returns
        -------
        ForceRecord
            A copy, forces minus ``bias.value``.
        """
        return replace(self, force=self.force - bias.value[None, :])


@dataclass(frozen=True)
class Bias:
    """Sensor offset (N, per axis) estimated over ``interval`` (s) as the time-weighted mean.

    Parameters
    ----------
    value : ndarray, shape (k,)
        The offset per axis, N.
    stderr : ndarray, shape (k,)
        The standard error of that mean assuming uncorrelated sample noise: the samples'
        standard deviation over sqrt(samples), N.
    std : ndarray, shape (k,)
        The samples' standard deviation per axis, N.
    interval : (float, float)
        The quiet interval [t0, t1], s.
    samples : int
        Samples in the interval.
    automatic : bool, default False
        The interval was chosen automatically.
    """

    value: np.ndarray
    stderr: np.ndarray
    std: np.ndarray
    interval: tuple[float, float]
    samples: int
    automatic: bool = False

    def along(self, d: np.ndarray) -> tuple[float, float]:
        """(bias, its standard error) along the unit direction d, N.

        Parameters
        ----------
        d : ndarray, shape (k,)
            A unit direction in the sensor's frame.

        Returns
        -------
        bias : float
            The offset along ``d``, N.
        stderr : float
            Its standard error, N.
        """
        return float(self.value @ d), float(math.sqrt(np.sum((self.stderr * d) ** 2)))


def estimate_bias(record: ForceRecord, interval: tuple[float, float], automatic: bool = False) -> Bias:
    """The sensor offset from a quiet interval [t0, t1] (s) of the record.

    Parameters
    ----------
    record : ForceRecord
        The samples.
    interval : (float, float)
        The quiet interval [t0, t1], s, inside the record.
    automatic : bool, default False
        Record that the interval was chosen automatically.

    Returns
    -------
    Bias
        The time-weighted mean force over the interval and its standard error.

    Raises
    ------
    InputError
        If t1 <= t0, the interval is not inside the record, or it holds fewer than 2 samples.
    """
    t0, t1 = (float(v) for v in interval)
    t = record.time
    if not t1 > t0:
        raise InputError(f"quiet interval: expected T0 < T1, got {t0:g}..{t1:g} s")
    if t0 < t[0] - 1e-9 or t1 > t[-1] + 1e-9:
        raise InputError(f"quiet interval: {t0:g}..{t1:g} s is not inside the record {record.source} ({t[0]:g}..{t[-1]:g} s)")
    sel = (t >= t0) & (t <= t1)
    n = int(sel.sum())
    if n < 2:
        raise InputError(f"quiet interval: {t0:g}..{t1:g} s holds {n} samples of {record.source}, expected at least 2")
    c = cumulative_impulse(t, record.force, [t0, t1])
    value = (c[1] - c[0]) / (t1 - t0)
    std = np.std(record.force[sel], axis=0, ddof=1)
    return Bias(value, std / math.sqrt(n), std, (t0, t1), n, automatic)


def project(record: ForceRecord, direction) -> tuple[np.ndarray, np.ndarray]:
    """The force along a direction. A 2-D direction on a 3-axis record gets n_z = 0.

    Parameters
    ----------
    record : ForceRecord
        The samples.
    direction : array_like, shape (2,) or (3,)
        The direction in the sensor's frame (normalised here, overflow-safe).

    Returns
    -------
    direction : ndarray, shape (k,)
        The unit direction.
    force : ndarray, shape (N,)
        The force along it, N.

    Raises
    ------
    InputError
        If the direction is not a non-zero vector of numbers of the record's size, or has
        n_z != 0 on a record without Fz.
    """
    try:
        d = np.asarray(direction, float).ravel()
    except (TypeError, ValueError):
        raise InputError(f"direction: expected a vector of numbers, got {direction!r}") from None
    k = record.force.shape[1]
    if d.size == 2 and k == 3:
        d = np.r_[d, 0.0]
    if d.size == 3 and k == 2:
        if abs(d[2]) > 0:
            raise InputError(f"direction: {record.source} has no Fz, expected a direction with n_z = 0, got {d.tolist()}")
        d = d[:2]
    big = float(np.max(np.abs(d))) if d.size and np.all(np.isfinite(d)) else math.nan
    if d.size != k or not big > 0 or big * np.linalg.norm(d / big) < 1e-12:
        raise InputError(f"direction: expected a non-zero vector of {k} components, got {np.asarray(direction).tolist()}")
    d = d / big  # scaled first: (1e308, 1e308) normalises instead of overflowing to NaN
    d = d / np.linalg.norm(d)
    return d, record.force @ d
