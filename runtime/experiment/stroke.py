"""The sawing stroke: its geometry and timing, and finding its phase in a force record.

A :class:`Stroke` is a periodic horizontal cut (paper section 5.2: 0.1 m/s over 0.30..0.40 m,
one cycle every 2 s) followed by a return without cutting. :func:`detect_stroke_start` finds
the first cut in a record by a matched filter with that on/off pattern, blind to a constant
sensor offset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from impulsekit.core.errors import InputError
from impulsekit.experiment.windows import cumulative_impulse

TESTBED_STROKE = {"x0": 0.30, "x1": 0.40, "speed": 0.1, "period": 2.0}
"""Defaults of a stroke: the paper's testbed (section 5.2; ``impulsekit.studies.paper.TESTBED``)."""


@dataclass(frozen=True)
class Stroke:
    """A periodic horizontal sawing stroke (the paper's testbed: 0.1 m/s, 2 s period).

    The saw cuts from ``x0`` to ``x1`` at height ``height`` then returns without cutting.

    Parameters
    ----------
    height : float
        The stroke's height, m (the model's base frame).
    x0 : float, default TESTBED_STROKE["x0"]
        Where the cut begins, m.
    x1 : float, default TESTBED_STROKE["x1"]
        Where the cut ends, m.
    speed : float, default TESTBED_STROKE["speed"]
        The saw speed, m/s.
    period : float, default TESTBED_STROKE["period"]
        One cycle (cut and return), s.
    start : float, optional
        The time (s, the record's clock) at which the first analysed cut begins (None: detect
        it from the force).
    cycles : int, optional
        The number of strokes analysed (None: every stroke whose cut lies wholly inside the record).
    """

    height: float
    x0: float = TESTBED_STROKE["x0"]
    x1: float = TESTBED_STROKE["x1"]
    speed: float = TESTBED_STROKE["speed"]
    period: float = TESTBED_STROKE["period"]
    start: float | None = None
    cycles: int | None = None

    def __post_init__(self):
        for name in ("height", "x0", "x1", "speed", "period"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(f"stroke: {name}: expected a finite number, got {v!r}")
        if not self.speed > 0:
            raise InputError(f"stroke: speed: expected a positive speed in m/s, got {self.speed:g}")
        if self.x0 == self.x1:
            raise InputError(f"stroke: x: expected X0 != X1, got {self.x0:g}, {self.x1:g}")
        if self.period < self.cut_duration - 1e-12:
            raise InputError(f"stroke: period: expected at least the cutting time {self.cut_duration:g} s "
                             f"({abs(self.x1 - self.x0):g} m at {self.speed:g} m/s), got {self.period:g} s")
        if self.start is not None and not math.isfinite(self.start):
            raise InputError(f"stroke: start: expected a finite time in s, got {self.start}")
        if self.cycles is not None and not (isinstance(self.cycles, int) and self.cycles >= 1):
            raise InputError(f"stroke: cycles: expected a positive whole number, got {self.cycles!r}")

    @property
    def cut_duration(self) -> float:
        """The time one cut takes, |x1 - x0| / speed, s."""
        return abs(self.x1 - self.x0) / self.speed

    @property
    def sign(self) -> float:
        """+1.0 when the cut runs towards +x, else -1.0."""
        return 1.0 if self.x1 > self.x0 else -1.0

    def describe(self) -> str:
        """The stroke in words.

        Returns
        -------
        str
            Height, x range, speed and period.
        """
        return (f"y = {self.height:g} m, x {self.x0:g} -> {self.x1:g} m at {self.speed:g} m/s, period {self.period:g} s")


def detect_stroke_start(time: np.ndarray, force_n: np.ndarray, stroke: Stroke) -> tuple[float, int, dict]:
    """Find the first cutting stroke in a record: (start s, strokes present, diagnostics).

    The phase phi in [time[0], time[0] + period) maximises the mean impulse inside boxes
    [phi + c period, phi + c period + cut time] lying wholly inside the record (a matched
    filter with the stroke's on/off pattern; a constant sensor offset adds the same amount
    to every phase, so the bias need not be known). Each box is then a stroke that is present
    if its mean force exceeds that over its own return part by at least half the largest such
    excess; the start is the first present box, and the strokes counted are the consecutive
    present ones from there.

    Parameters
    ----------
    time : ndarray, shape (N,)
        Sample times, s.
    force_n : ndarray, shape (N,)
        The force along the stroke direction, N.
    stroke : Stroke
        The stroke (its period and cut duration are used).

    Returns
    -------
    start : float
        The time the first present stroke begins, s.
    strokes : int
        The consecutive present strokes from there.
    diagnostics : dict
        ``phase_step``, ``cutting_force``, ``return_force`` (N), ``boxes`` and ``present``.

    Raises
    ------
    InputError
        If the record is shorter than one cut, the stroke has no return part, or no cutting
        stroke is found.
    """
    t, f = np.asarray(time, float), np.asarray(force_n, float)
    P, Tc = stroke.period, stroke.cut_duration
    span = t[-1] - t[0]
    if span < Tc:
        raise InputError(f"stroke: the record ({span:g} s) is shorter than one cut ({Tc:g} s)")
    if P - Tc < 1e-3 * P:
        raise InputError("stroke: start=auto needs a return stroke (a period longer than the cut) to find the phase; give start=T")
    med = float(np.median(np.diff(t)))
    step = min(med / 4.0, Tc / 400.0)
    phases = t[0] + np.arange(0.0, P, step)
    nbox = int(math.floor(span / P)) + 1
    starts = phases[:, None] + P * np.arange(nbox)[None, :]
    ok = starts + Tc <= t[-1] + 1e-12
    s = np.where(ok, starts, t[0])
    imp = cumulative_impulse(t, f, np.clip(s + Tc, t[0], t[-1])) - cumulative_impulse(t, f, s)
    count = ok.sum(axis=1)
    score = np.where(count > 0, np.where(ok, imp, 0.0).sum(axis=1) / np.maximum(count, 1), -np.inf)
    i = int(np.argmax(score))
    boxes = starts[i][ok[i]]
    cut_mean, ret_mean = [], []
    for b in boxes:
        cut_mean.append(float((cumulative_impulse(t, f, b + Tc) - cumulative_impulse(t, f, b)) / Tc))
        r1 = min(b + P, t[-1])
        ret_mean.append(float((cumulative_impulse(t, f, r1) - cumulative_impulse(t, f, b + Tc)) / (r1 - b - Tc)) if r1 > b + Tc + med else math.nan)
    cut_mean, ret_mean = np.array(cut_mean), np.array(ret_mean)
    global_ret = np.nanmean(ret_mean) if np.isfinite(ret_mean).any() else 0.0
    excess = cut_mean - np.where(np.isfinite(ret_mean), ret_mean, global_ret)
    present = excess > 0.5 * excess.max() if excess.max() > 0 else np.zeros(len(boxes), dtype=bool)
    if not present.any():
        raise InputError(f"stroke: found no cutting stroke in the record (no {Tc:g} s stretch with more force than its return stroke); "
                         "check --direction (a sensor may report the reaction) or give start=T")
    first = int(np.argmax(present))
    n = 0
    while first + n < len(boxes) and present[first + n]:
        n += 1
    diag = {"phase_step": step, "cutting_force": float(np.mean(cut_mean[first:first + n])),
            "return_force": float(np.nanmean(ret_mean[first:first + n])) if np.isfinite(ret_mean[first:first + n]).any() else math.nan,
            "boxes": int(len(boxes)), "present": int(present.sum())}
    return float(boxes[first]), n, diag
