"""Checks on the numbers a caller passes to a loaded model, and the bounds they must keep.

Every evaluation method of :class:`impulsekit.model.Model` runs its inputs through these:
real (a complex posture is refused, never cut to its real part), finite, of the right shape,
not empty, and within documented bounds beyond which the dynamics overflow to inf or NaN
(``MAX_JOINT_VALUE``, ``MAX_JOINT_LOAD``, ``MAX_SPEED``, ``MIN_WORKPIECE_MASS``). Each
failure is an :class:`impulsekit.core.errors.InputError` naming the argument.

One validator per quantity, used by every module that takes it: :func:`joint_values` (a
posture, joint velocities or loads), :func:`every_joint` (a closed chain's every joint),
:func:`vectors` (task-space vectors, velocities), :func:`direction` (the contact normal),
:func:`contact_speed`, :func:`restitution` and :func:`workpiece_inverse_mass`. The one-posture
path of :meth:`impulsekit.model.Model.impulse` checks a posture once, element-wise against one
range per column (:func:`posture_range`, :func:`one_posture`: shape, finiteness, the bound and
the joint limits at once) and the direction in plain floats (:func:`direction_floats`, bit for bit :func:`direction`),
answering None wherever the validator would raise (the general path then raises its error).
"""

from __future__ import annotations

import math
import operator

import numpy as np

from impulsekit.core.docs import fill_doc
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

MATERIALS = {"soft": 0.35, "hard": 0.7}
"""Workpiece effective masses of the paper (kg): plastic and steel (section 5)."""

DEFAULT_WORKPIECE = "soft"
"""The workpiece every entry point (API and command line) assumes when none is given: the
paper's soft material, M_c = 0.35 kg. impulsekit models sawing, where the saw cuts a chip of
finite effective mass (eq. 14); a rigid wall (eq. 13) is the limit case, and against it the
impulse is unbounded at a kinematic singularity, so it is a poor silent default."""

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
    if type(x) is float:  # the common case, without numpy: the same value
        return x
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


# ----------------------------------------------------------------------------- joint values


def joint_values(q, n: int, joint_names, name: str = "q") -> np.ndarray:
    """Independent-joint values (positions, velocities, accelerations or loads) as an (N, n) array.

    Parameters
    ----------
    q : array_like, shape (n,) or (N, n)
        The values, rad or m (per s, per s^2; N m or N for ``tau``).
    n : int
        The number of independent joints.
    joint_names : sequence of str
        Their names, for the message.
    name : str, default "q"
        The argument's name; ``"tau"`` holds joint loads, bounded by ``MAX_JOINT_LOAD``.

    Returns
    -------
    ndarray, shape (N, n)
        The values, N >= 1: real, finite and within ``MAX_JOINT_VALUE`` (``MAX_JOINT_LOAD`` for ``tau``).

    Raises
    ------
    InputError
        Not real, the wrong shape, an empty batch, not finite or beyond the bound.
    """
    a = real_array(q, name)
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != n:
        raise InputError(f"{name}: expected {n} joint values ({', '.join(joint_names)}), got shape {np.shape(a)}")
    if a.shape[0] == 0:
        raise InputError(f"{name}: expected at least one posture, got an empty batch (shape {a.shape})")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name}: expected finite joint values, got {a[~np.all(np.isfinite(a), axis=1)][0].tolist()}")
    if name == "tau":
        check_bounded(a, name, MAX_JOINT_LOAD, "joint loads in N m or N", "MAX_JOINT_LOAD")
    else:
        check_bounded(a, name, MAX_JOINT_VALUE, "joint values", "MAX_JOINT_VALUE")
    return a


def every_joint(joints, joint_names) -> tuple[np.ndarray, bool]:
    """A closed chain's every joint, given instead of assembled: shape and bounds (the closure is the assembly's check).

    Parameters
    ----------
    joints : array_like, shape (n_joints,) or (N, n_joints)
        Every joint, rad or m.
    joint_names : sequence of str
        Every joint's name, for the message.

    Returns
    -------
    joints : ndarray, shape (N, n_joints)
        The values, real, finite and within ``MAX_JOINT_VALUE``.
    batch : bool
        ``joints`` was given as a batch (2-D).

    Raises
    ------
    InputError
        Not real, the wrong shape, empty, not finite or beyond the bound.
    """
    a = real_array(joints, "joints")
    batch = a.ndim == 2
    a = np.atleast_2d(a)
    if a.ndim != 2 or a.shape[1] != len(joint_names) or a.shape[0] == 0 or not np.all(np.isfinite(a)):
        raise InputError(f"joints: expected {len(joint_names)} finite values ({', '.join(joint_names)}), got shape {np.shape(a)}")
    check_bounded(a, "joints", MAX_JOINT_VALUE, "joint values", "MAX_JOINT_VALUE")
    return a, batch


_PLAIN_TYPES = frozenset({float, int, np.float64})
"""Element types of a list or tuple that :func:`_plain` reads as floats (exactly what ``float(v)`` gives)."""


def _plain(x, size: int) -> list[float] | None:
    """``x`` as ``size`` Python floats when it is plainly one vector (list, tuple, 1-D float array), else None."""
    t = type(x)
    if t is np.ndarray:
        return x.tolist() if x.ndim == 1 and x.shape[0] == size and x.dtype == np.float64 else None
    if t is list or t is tuple:
        # floats and ints only: a complex scalar (numpy's among them), a bool or a string is the general path's to refuse or read
        if len(x) != size or not set(map(type, x)) <= _PLAIN_TYPES:
            return None
        return list(map(float, x))
    return None


def posture_range(n: int, table, tolerance: float) -> tuple[list[float], list[float]]:
    """The values one posture may take, column by column: what :func:`joint_values` and the limit check accept.

    Every column is within ``MAX_JOINT_VALUE``; a column of ``table`` (the binding joint
    limits, :func:`impulsekit.limits.binding_limits`) also within its limits widened by
    ``tolerance``, as :func:`impulsekit.limits.check` compares them.

    Parameters
    ----------
    n : int
        The number of columns (independent joints).
    table : list of tuple
        ``(column, joint, lo, hi, unit)`` of each binding limit; empty for no limit check.
    tolerance : float
        How far a value may pass a limit (``impulsekit.limits.LIMIT_TOLERANCE``).

    Returns
    -------
    lo, hi : list of float
        The inclusive range of each column.
    """
    lo, hi = [-MAX_JOINT_VALUE] * n, [MAX_JOINT_VALUE] * n
    for col, _, a, b, _ in table:
        lo[col] = max(lo[col], a - tolerance)
        hi[col] = min(hi[col], b + tolerance)
    return lo, hi


def one_posture(q, lo: list[float], hi: list[float]) -> list[float] | None:
    """One posture as Python floats when it is plainly one vector and every value is in range, else None.

    The whole check at once, column against range in two element-wise comparisons (``map``
    over the floats, cheaper than numpy's call overhead for one posture): a NaN fails them,
    an infinite value or one beyond ``MAX_JOINT_VALUE`` or a joint limit is outside
    ``[lo, hi]`` (:func:`posture_range`). None leaves the posture to the general path, which
    raises the error or (a batch, another type) evaluates it.

    Parameters
    ----------
    q : object
        The caller's posture.
    lo, hi : list of float
        :func:`posture_range`.

    Returns
    -------
    list of float or None
        The values, as :func:`joint_values` would give them (its first row).
    """
    qs = _plain(q, len(lo))
    if qs is None or not (all(map(operator.le, lo, qs)) and all(map(operator.le, qs, hi))):
        return None
    return qs


# ----------------------------------------------------------------------------- task-space vectors


def vectors(v, n_rows: int, size: int, name: str, speed: bool = False) -> np.ndarray:
    """Task-space vectors, one row for every posture or one per posture.

    Parameters
    ----------
    v : array_like, shape (size,) or (1 or n_rows, size)
        The vectors.
    n_rows : int
        The number of postures.
    size : int
        The components per vector (the task dimension m).
    name : str
        The argument's name.
    speed : bool, default False
        The vectors are velocities: each component within ``MAX_SPEED`` m/s.

    Returns
    -------
    ndarray, shape (1, size) or (n_rows, size)
        The vectors, finite reals.

    Raises
    ------
    InputError
        Not real, the wrong shape, not finite or (``speed``) beyond ``MAX_SPEED``.
    """
    a = real_array(v, name)
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != size or a.shape[0] not in (1, n_rows):
        raise InputError(f"{name}: expected {size} components (or one row per posture), got shape {np.shape(a)}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name}: expected finite values, got {short(a.tolist())}")
    if speed:
        check_bounded(a, name, MAX_SPEED, "velocity components in m/s", "MAX_SPEED")
    return a


def direction(d, n_rows: int, size: int) -> np.ndarray:
    """The contact normal n as unit rows.

    Each row is scaled by its largest component before it is normalised, so that
    (1e308, 1e308) normalises too.

    Parameters
    ----------
    d : array_like, shape (size,) or (1 or n_rows, size)
        The direction(s), any non-zero length.
    n_rows : int
        The number of postures.
    size : int
        The components (the task dimension m).

    Returns
    -------
    ndarray, shape (1, size) or (n_rows, size)
        Unit rows.

    Raises
    ------
    InputError
        Not a finite vector of ``size`` components, or a zero one.
    """
    a = vectors(d, n_rows, size, "direction")
    big = np.max(np.abs(a), axis=1)
    if np.any(~(big > 0)):
        raise InputError(f"direction: expected a non-zero vector, got {short(a.tolist())}")
    a = a / big[:, None]
    norms = np.linalg.norm(a, axis=1)
    if np.any(big * norms < 1e-12):
        raise InputError(f"direction: expected a non-zero vector, got {short((a * big[:, None]).tolist())}")
    return a / norms[:, None]


def direction_floats(d, size: int) -> list[float] | None:
    """One direction as a unit vector of Python floats, bit for bit :func:`direction`'s row.

    The same steps in the same order: scaled by its largest magnitude, then divided by its
    length (the squares summed in order, as numpy's reduction over so few entries does).

    Parameters
    ----------
    d : object
        The caller's direction.
    size : int
        The components (the task dimension m).

    Returns
    -------
    list of float or None
        The unit vector when ``d`` is a list, tuple or 1-D float64 array of ``size`` finite
        components, not all zero, that :func:`direction` accepts; None otherwise
        (:func:`direction` then normalises or refuses it).
    """
    ds = _plain(d, size)
    if ds is None or not all(map(math.isfinite, ds)):
        return None
    big = max(map(abs, ds))
    if not big > 0:
        return None
    a = [x / big for x in ds]
    s = 0.0
    for x in a:
        s += x * x
    norm = math.sqrt(s)
    if big * norm < 1e-12:
        return None
    return [x / norm for x in a]


# ----------------------------------------------------------------------------- the contact


def contact_speed(speed, name: str = "speed") -> float:
    """The contact speed |v_I| along n, m/s: non-negative, finite, at most ``MAX_SPEED``.

    Parameters
    ----------
    speed : float
        The caller's speed.
    name : str, default "speed"
        The argument's name, for the message.

    Returns
    -------
    float
        The speed.

    Raises
    ------
    InputError
        Not one real number, negative, not finite or above ``MAX_SPEED``.
    """
    v = scalar(speed, name)
    if not math.isfinite(v) or v < 0:
        raise InputError(f"{name}: expected a non-negative finite speed in m/s, got {v}")
    if v > MAX_SPEED:
        raise InputError(f"{name}: expected at most {MAX_SPEED:g} m/s (the bound MAX_SPEED), got {v:g}")
    return v


def restitution(e, name: str = "restitution") -> float:
    """The coefficient of restitution e of eq. (12), in [0, 1].

    Parameters
    ----------
    e : float
        The caller's coefficient.
    name : str, default "restitution"
        The argument's name, for the message.

    Returns
    -------
    float
        The coefficient.

    Raises
    ------
    InputError
        Not one real number, or outside [0, 1] (NaN included).
    """
    e = scalar(e, name)
    if not 0.0 <= e <= 1.0:
        raise InputError(f"{name}: expected a coefficient in [0, 1], got {e}")
    return e


def workpiece_inverse_mass(mass: float | str) -> float:
    """The inverse workpiece mass 1 / M_c of eq. (13).

    Parameters
    ----------
    mass : float or str
        A mass in kg, ``"soft"``/``"hard"`` (see ``MATERIALS``), or ``inf``/``"wall"`` (a rigid
        wall).

    Returns
    -------
    float
        1 / M_c in 1/kg; 0 for a rigid wall.

    Raises
    ------
    InputError
        Not a known material or a mass of at least ``MIN_WORKPIECE_MASS`` kg.
    """
    if type(mass) is float and mass >= MIN_WORKPIECE_MASS:  # the common case, in short: the same rule and value
        return 0.0 if mass == math.inf else 1.0 / mass
    if isinstance(mass, (bool, np.bool_)):
        raise InputError(f"workpiece mass: expected a mass in kg, soft, hard or wall, got {mass!r}")
    if isinstance(mass, str):
        key = mass.strip().lower()
        if key in MATERIALS:
            return 1.0 / MATERIALS[key]
        if key in ("wall", "inf", "infinity", "rigid"):
            return 0.0
        try:
            mass = float(key)
        except ValueError:
            raise InputError(f"workpiece mass: expected a mass in kg, soft, hard or wall, got {mass!r}") from None
    mass = scalar(mass, "workpiece mass")
    if math.isnan(mass) or mass <= 0:
        raise InputError(f"workpiece mass: expected a positive mass in kg (inf for a rigid wall), got {mass}")
    if mass < MIN_WORKPIECE_MASS:
        raise InputError(f"workpiece mass: expected at least {MIN_WORKPIECE_MASS:g} kg (the bound MIN_WORKPIECE_MASS), got {mass:g}")
    return 0.0 if math.isinf(mass) else 1.0 / mass


def workpiece(mass: float | str) -> dict:
    """The workpiece as results describe it: ``{"name": soft|hard|wall|custom, "mass_kg": M_c}``.

    ``mass_kg`` is ``inf`` for a rigid wall (written ``"inf"`` in JSON, see
    :mod:`impulsekit.core.jsonout`); a mass equal to a material's is named after it.

    Parameters
    ----------
    mass : float or str
        M_c in kg, a material name (``soft``, ``hard``) or ``inf``/``"wall"``.

    Returns
    -------
    dict
        ``{"name": str, "mass_kg": float}``.

    Raises
    ------
    InputError
        ``mass`` is not a positive mass or a known material.
    """
    inv = workpiece_inverse_mass(mass)
    if inv == 0.0:
        return {"name": "wall", "mass_kg": math.inf}
    kg = 1.0 / inv
    name = next((k for k, v in MATERIALS.items() if abs(v - kg) <= 1e-12 * v), "custom")
    return {"name": name, "mass_kg": kg}


# ----------------------------------------------------------------------------- shared parameter docs

_Q = """\
q : array_like, shape (n,) or (N, n)
    Independent joint values, rad (revolute) or m (prismatic); a batch has one posture a row."""
_POSTURE_OPTIONS = """\
joints : array_like, shape (n_joints,) or (N, n_joints), optional
    Closed chains only: every joint, already assembled (checked against the closure).
guess : array_like, shape (n_joints,), optional
    Closed chains only: the assembly's starting point, which picks the branch.
check_limits : bool, default True
    Refuse a posture outside the joint limits (:class:`JointLimitError`); False evaluates it anyway."""
_DIRECTION = """\
direction : array_like, shape (2,) or (3,)
    Contact normal n in the base frame (normalised here), the direction of the stroke."""
_CONTACT = """\
workpiece_mass : float or {"soft", "hard", "wall"}, default DEFAULT_WORKPIECE ("soft")
    The workpiece's (chip's) effective mass M_c, kg: ``"soft"`` 0.35, ``"hard"`` 0.7, ``inf``
    or ``"wall"`` for a rigid wall (eq. 13).
restitution : float, default 0.0
    Coefficient of restitution e in [0, 1] (eq. 12)."""
posture_doc = fill_doc(q=_Q, posture_options=_POSTURE_OPTIONS, posture_parameters=_Q + "\n" + _POSTURE_OPTIONS, direction=_DIRECTION,
                        contact=_CONTACT)
"""Decorator: the posture-taking methods' shared parameters filled into their docstrings: ``{q}``, ``{posture_options}`` (joints, guess,
check_limits), ``{posture_parameters}`` (both), ``{direction}``, ``{contact}`` (workpiece_mass, restitution)."""
