"""Keys of a task's inputs by value, so that a resolved task is reused for equal inputs, and
copies of JSON-like task data that share nothing mutable."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np


def json_copy(d):
    """A copy of JSON-like data (dicts, lists, scalars) that shares nothing mutable with ``d``.

    Parameters
    ----------
    d : object
        Dicts, lists and scalars, nested.

    Returns
    -------
    object
        The copy.
    """
    if isinstance(d, dict):
        return {k: json_copy(x) for k, x in d.items()}
    if isinstance(d, list):
        return [json_copy(x) for x in d]
    return d


_KEY_ATOMS = (str, bool, int, float, np.floating, np.integer, type(None))


def task_key(*parts) -> tuple | None:
    """A hashable key of a task's inputs by value (constraints, direction, speed, ...), or None if some part cannot be keyed.

    Numbers, strings, None, tuples and lists of them, numpy arrays (by shape and values),
    mappings (by their items) and the frozen dataclasses of :mod:`impulsekit.optimize.regions`
    (by type and every field) are keyed; anything else (an object the key cannot see into)
    gives None: the task is then resolved every time.

    Parameters
    ----------
    *parts : object
        The inputs of :func:`~impulsekit.optimize.task.resolve_task` after the model.

    Returns
    -------
    tuple or None
        Equal for equal inputs.
    """
    try:
        return tuple(_key(x) for x in parts)
    except _Unkeyable:
        return None


def immutable(x) -> bool:
    """Whether ``x`` cannot change after the fact: numbers, strings, None, and tuples and region dataclasses of them.

    Parameters
    ----------
    x : object
        A task input (see :func:`task_key`).

    Returns
    -------
    bool
        True if ``x`` and everything in it is immutable (lists, arrays, mappings and other objects are not).
    """
    if isinstance(x, _KEY_ATOMS):
        return True
    if type(x) is tuple:
        return all(immutable(y) for y in x)
    if dataclasses.is_dataclass(x) and not isinstance(x, type) and type(x).__module__ == _REGIONS and type(x).__dataclass_params__.frozen:
        return all(immutable(getattr(x, f.name)) for f in dataclasses.fields(x))
    return False


class _Unkeyable(Exception):
    pass


def _key(x):
    if isinstance(x, _KEY_ATOMS):
        return (type(x).__name__, x)
    if isinstance(x, (tuple, list)):
        return ("seq", tuple(_key(y) for y in x))
    if isinstance(x, np.ndarray):
        if x.dtype.kind not in "biuf":
            raise _Unkeyable
        return ("nd", x.shape, x.tobytes(), x.dtype.str)
    if isinstance(x, Mapping):
        return ("map", tuple((_key(k), _key(v)) for k, v in x.items()))
    if dataclasses.is_dataclass(x) and not isinstance(x, type) and type(x).__module__ == _REGIONS and type(x).__dataclass_params__.frozen:
        return (type(x).__name__, tuple(_key(getattr(x, f.name)) for f in dataclasses.fields(x)))
    raise _Unkeyable


_REGIONS = "impulsekit.optimize.regions"
