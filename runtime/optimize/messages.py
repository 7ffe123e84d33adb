"""The short texts the optimisers put into their messages: vectors and counts of statuses; the warning of a renamed result field."""

from __future__ import annotations

import warnings

import numpy as np

RENAMED_ACTIVE = "active is renamed active_constraints, as in every result's JSON (to_dict)"


def renamed_active(result):
    """``result.active``: the old name of ``result.active_constraints``, with a DeprecationWarning.

    Parameters
    ----------
    result : object
        A result with ``active_constraints``.

    Returns
    -------
    list
        ``result.active_constraints``.
    """
    warnings.warn(RENAMED_ACTIVE, DeprecationWarning, stacklevel=3)
    return result.active_constraints


def format_vector(v) -> str:
    """``[a, b, ...]`` with 4 significant digits each, for messages.

    Parameters
    ----------
    v : array_like
        Numbers.

    Returns
    -------
    str
        The text.
    """
    return "[" + ", ".join(f"{x:.4g}" for x in np.asarray(v, float).ravel()) + "]"


def count_summary(items) -> str:
    """``"a x3, b x1"``: each distinct item with its count, the most frequent first (IPOPT statuses in messages).

    Parameters
    ----------
    items : iterable of str
        The items.

    Returns
    -------
    str
        The summary.
    """
    d: dict[str, int] = {}
    for s in items:
        d[s] = d.get(s, 0) + 1
    return ", ".join(f"{k} x{v}" for k, v in sorted(d.items(), key=lambda kv: -kv[1]))
