"""Checks on the numbers a caller passes to a loaded model, and the bounds they must keep.

Every evaluation method of :class:`impulsekit.model.Model` runs its inputs through these:
real (a complex posture is refused, never cut to its real part), finite, of the right shape,
not empty, and within documented bounds beyond which the dynamics overflow to inf or NaN
(``MAX_JOINT_VALUE``, ``MAX_JOINT_LOAD``, ``MAX_SPEED``, ``MIN_WORKPIECE_MASS``). Each
failure is an :class:`impulsekit.core.errors.InputError` naming the argument.
"""

from __future__ import annotations

import numpy as np

from impulsekit.core.errors import InputError

MAX_JOINT_VALUE = 1e6
"""Largest joint position, velocity or acceleration a method accepts (rad, m, per s, per s^2):
beyond it a prismatic posture or a joint speed overflows the dynamics to inf or NaN."""

MAX_JOINT_LOAD = 1e12
"""Largest joint torque or force a method accepts (N m or N)."""

MAX_SPEED = 1e3
"""Largest contact or workpiece speed (each velocity component, and ``speed``), m/s."""

MIN_WORKPIECE_MASS = 1e-9
"""Smallest finite workpiece mass, kg (1 / M_c must stay finite)."""


def real_array(x, name: str) -> np.ndarray:
    """``x`` as a float array; complex, non-numeric and ragged input raise (never a warning).

    Parameters
    ----------
    x : array_like
        The caller's numbers.
    name : str
        The argument's name, for the error message.

    Returns
    -------
    ndarray
        ``x`` as float.

    Raises
    ------
    InputError
        Complex, non-numeric or ragged input.
    """
    try:
        if np.iscomplexobj(x):
            raise InputError(f"{name}: expected real numbers, got complex values {np.asarray(x).tolist()}")
        return np.asarray(x, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(f"{name}: expected numbers, got {short(x)}") from None


def short(x) -> str:
    """A short text form of a value for error messages.

    Parameters
    ----------
    x : object
        The value.

    Returns
    -------
    str
        Its representation, cut to a readable length.
    """
    text = repr(x)
    return text if len(text) <= 80 else text[:77] + "..."


def scalar(x, name: str) -> float:
    """One real number (a bool, a complex or a string raises :class:`InputError`).

    Parameters
    ----------
    x : float
        The caller's value.
    name : str
        The argument's name, for the error message.

    Returns
    -------
    float
        The value.
    """
    if isinstance(x, (bool, np.bool_)) or isinstance(x, (str, bytes)):
        raise InputError(f"{name}: expected a number, got {short(x)}")
    a = real_array(x, name)
    if a.size != 1:
        raise InputError(f"{name}: expected one number, got shape {a.shape}")
    return float(a.reshape(()))


def check_bounded(a: np.ndarray, name: str, bound: float, what: str, bound_name: str) -> None:
    """Raise :class:`InputError` unless every entry of ``a`` is finite and within +-bound.

    Parameters
    ----------
    a : ndarray
        The values.
    name : str
        The argument's name.
    bound : float
        The largest magnitude allowed, in the values' unit.
    what : str
        What the values are (e.g. ``"joint values"``), for the message.
    bound_name : str
        The bound's constant name (e.g. ``"MAX_JOINT_VALUE"``), for the message.
    """
    if not np.all(np.isfinite(a)):
        rows = np.atleast_2d(a)
        raise InputError(f"{name}: expected finite values, got {rows[~np.all(np.isfinite(rows), axis=1)][0].tolist()}")
    if a.size and np.max(np.abs(a)) > bound:
        raise InputError(f"{name}: expected {what} within +-{bound:g} (the bound {bound_name}), got {float(a.flat[np.argmax(np.abs(a))]):g}")
