"""Bounds on the sizes a caller asks for, checked before any work starts.

A size from the command line or a sweep file (starts, grid points, knots, samples, the tooth
pitch and window of an experiment) is checked against a stated bound here, with an estimate of
what the run would take, before anything is allocated or solved. The bounds are generous for
real use; setting ``IMPULSEKIT_NO_SIZE_LIMITS=1`` lifts them for a run that means to go further.
"""

from __future__ import annotations

import math
import os

from impulsekit.core.errors import InputError

ENV = "IMPULSEKIT_NO_SIZE_LIMITS"
"""Set to 1 to lift every bound of this module (a run that means to go further)."""

MAX_STARTS = 10_000
"""Multi-start seeds of one optimisation (each an IPOPT solve)."""
MAX_GRID_POINTS = 4_000_000
"""Points of one impulse map or 3-D grid (each an inverse-kinematics solve; about 1 kB each)."""
MAX_KNOTS = 2_000
"""Knots of one trajectory (the NLP grows with the square of the knots in memory)."""
MAX_SAMPLES = 1_000_000
"""Directions drawn on one impulse ellipse or ellipsoid surface."""
MAX_POINTS = 10_000
"""Points of one stroke optimisation (one NLP over all of them)."""
MIN_D_SAW = 1e-5
"""Smallest tooth pitch of an experiment's model, m (chips per stroke grow as 1 / d_saw)."""
MIN_WINDOW = 1e-5
"""Smallest integration window of an experiment, s (windows per record grow as 1 / window)."""


def lifted() -> bool:
    """Whether :data:`ENV` lifts the bounds for this run.

    Returns
    -------
    bool
        True when the variable is set to ``1``.
    """
    return os.environ.get(ENV, "") == "1"


def _how(larger: bool = False) -> str:
    return f"use a {'larger' if larger else 'smaller'} value, or set {ENV}=1 to go further on purpose"


def check_count(value, what: str, bound: int, noun: str, each: str = "") -> int:
    """``value`` as an int within ``1..bound``, or :class:`InputError` saying the bound.

    Parameters
    ----------
    value : int
        The size asked for.
    what : str
        Where it came from (``"--starts"``, ``"sweep.toml: starts"``).
    bound : int
        The largest value accepted (unless :func:`lifted`).
    noun : str
        What is counted, plural (``"starts"``).
    each : str, optional
        What one of them costs, for the message (``"an IPOPT solve each"``).

    Returns
    -------
    int
        The value.

    Raises
    ------
    InputError
        The value is below 1 or above the bound.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or int(value) != value or value < 1:
        raise InputError(f"{what}: expected a whole number of {noun} >= 1, got {value!r}")
    if value > bound and not lifted():
        cost = f", {each}" if each else ""
        raise InputError(f"{what}: {int(value):,} {noun} is more than the bound of {bound:,}{cost}; {_how()}")
    return int(value)


def check_grid(shape: tuple[int, ...], what: str) -> None:
    """Refuse a grid of more than :data:`MAX_GRID_POINTS` points before it is made.

    Parameters
    ----------
    shape : tuple of int
        Points along each axis.
    what : str
        Where the step came from (``"--step"``).

    Raises
    ------
    InputError
        The grid is larger than the bound.
    """
    total = math.prod(shape)
    if total > MAX_GRID_POINTS and not lifted():
        dims = " x ".join(f"{n:,}" for n in shape)
        raise InputError(f"{what}: a grid of {dims} = {total:,} points is more than the bound of {MAX_GRID_POINTS:,} "
                         f"(about {total * 1e3 / 1e9:.3g} GB and an inverse-kinematics solve per point); {_how()}")


def grid_size(lo: float, hi: float, step: float) -> int:
    """Points of ``analysis.grid(lo, hi, step)`` without making it (the step must be positive).

    Parameters
    ----------
    lo, hi : float
        The range, m.
    step : float
        The step, m.

    Returns
    -------
    int
        The number of points (at least 1); a huge number for a tiny step, never an overflow.
    """
    n = (hi - lo) / step
    return 1 if not n > 0 else int(min(n, 1e18)) + 1


def check_floor(value: float, what: str, floor: float, unit: str, grows: str) -> float:
    """``value`` positive and at least ``floor``, or :class:`InputError` saying why.

    Parameters
    ----------
    value : float
        The quantity.
    what : str
        Where it came from (``"--d-saw"``).
    floor : float
        The smallest value accepted (unless :func:`lifted`).
    unit : str
        Its unit, for the message.
    grows : str
        What grows as it shrinks (``"chips per stroke"``).

    Returns
    -------
    float
        The value.

    Raises
    ------
    InputError
        Not positive, or below the floor.
    """
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise InputError(f"{what}: expected a positive length or duration in {unit}, got {value!r}")
    if value < floor and not lifted():
        raise InputError(f"{what}: {value:g} {unit} is below the bound of {floor:g} {unit} ({grows} grow as its inverse); {_how(larger=True)}")
    return float(value)
