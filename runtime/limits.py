"""Joint limits of a posture: the one rule every posture-taking entry point applies.

A posture outside the spec's joint limits is an error by default (:class:`JointLimitError`
names the joint, its value and its range; for a batch also how many postures are outside and
the first row). ``check_limits=False`` in the API and ``--ignore-limits`` on the command line
evaluate the physics anyway. Numpy only; no model loading here.
"""

from __future__ import annotations

import math

import numpy as np

from impulsekit.core.angles import EULER_PITCH_MARGIN
from impulsekit.core.errors import JointLimitError

LIMIT_TOLERANCE = 1e-6
"""How far (rad or m) a posture may pass a joint limit and still count as inside: the bound
tolerance of the solvers (Newton, IPOPT) that produce postures at a limit."""

FULL_TURN_TOLERANCE = 1e-4
"""A revolute joint whose range spans at least 2 pi minus this (rad) is a full-turn joint: every
angle has a representative inside its range (``core.angles.wrap_into_limits``, which the
posture solver and the optimisers apply), so its check compares modulo 2 pi and always passes."""

HINT = "(check_limits=False, or --ignore-limits on the command line, evaluates it anyway)"


def binding_limits(model, every_joint: bool) -> list[tuple[int, str, float, float, str]]:
    """(column, joint, lo, hi, unit) of each joint of ``model`` whose limits bind.

    Columns index the independent joints, or every joint with ``every_joint``. Full-turn
    revolute joints and joints without finite limits are left out.

    Parameters
    ----------
    model : Model
        The loaded model.
    every_joint : bool
        Index every joint (a closed chain's full posture) instead of the independent ones.

    Returns
    -------
    list of tuple of (int, str, float, float, str)
        The column in a posture, the joint's name, its lower and upper limit (rad or m;
        ``+-inf`` on an open side) and the unit ``"rad"`` or ``"m"``.
    """
    idx = range(model.n_joints) if every_joint else model.independent_index
    rows = []
    for col, j in enumerate(idx):
        lo, hi = (float(v) for v in model.joint_limits[j])
        revolute = model.all_joint_types[j] == "revolute"
        if revolute and hi - lo >= 2 * math.pi - FULL_TURN_TOLERANCE:
            continue
        if math.isfinite(lo) or math.isfinite(hi):
            rows.append((col, model.joints[j], lo, hi, "rad" if revolute else "m"))
    return rows


def check(model_name: str, table, q, *, batch: bool | None = None, name: str = "q") -> None:
    """Raise :class:`JointLimitError` when a row of ``q`` ((n,) or (N, n)) breaks a limit of ``table``.

    ``table`` is :func:`binding_limits`' list; ``batch`` (default: ``q`` is 2-D) picks the
    message: one posture names the joint, value and range; a batch adds the count and the
    first offending row (0-based).

    Parameters
    ----------
    model_name : str
        The model's name, for the message.
    table : list of tuple
        :func:`binding_limits`' list.
    q : array_like, shape (n,) or (N, n)
        Postures, rad or m, in the table's columns.
    batch : bool or None, optional
        Word the message for a batch; default: ``q`` is 2-D.
    name : str, optional
        The argument's name in the message.

    Raises
    ------
    JointLimitError
        A value is outside its joint's limits by more than :data:`LIMIT_TOLERANCE`.
    """
    a = np.asarray(q, dtype=float)
    batch = a.ndim == 2 if batch is None else batch
    a = np.atleast_2d(a)
    bad = np.zeros(len(a), dtype=bool)
    first = None
    for col, joint, lo, hi, unit in table:
        v = a[:, col]
        out = (v < lo - LIMIT_TOLERANCE) | (v > hi + LIMIT_TOLERANCE)
        if out.any():
            row = int(np.flatnonzero(out)[0])
            if first is None or row < first[0]:
                first = (row, joint, float(v[row]), lo, hi, unit)
            bad |= out
    if first is None:
        return
    row, joint, val, lo, hi, unit = first
    what = f"{joint} = {val:.6g} {unit} is outside its limits {lo:g}..{hi:g} {unit}"
    if joint.endswith(".pitch") and lo == -hi and abs(hi - (math.pi / 2 - EULER_PITCH_MARGIN)) < 1e-12:  # a floating base's pitch
        what += f" (a floating base's ZYX Euler pitch, kept {EULER_PITCH_MARGIN:g} rad from its singularity at +-90 deg)"
    if batch:
        raise JointLimitError(f"{name}: {int(bad.sum())} of {len(a)} postures outside the joint limits of {model_name}; "
                              f"the first, row {row}: {what} {HINT}")
    raise JointLimitError(f"{name}: {what} {HINT}")


def within(table, q: list[float]) -> bool:
    """True when one posture of plain floats keeps every limit of ``table`` (the rule of :func:`check`).

    Parameters
    ----------
    table : list of tuple
        :func:`binding_limits`' list.
    q : list of float
        One posture, in the table's columns.

    Returns
    -------
    bool
        No value is outside its joint's limits by more than :data:`LIMIT_TOLERANCE`.
    """
    for col, _, lo, hi, _ in table:
        if not lo - LIMIT_TOLERANCE <= q[col] <= hi + LIMIT_TOLERANCE:
            return False
    return True
