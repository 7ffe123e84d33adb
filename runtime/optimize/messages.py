"""The short texts the optimisers put into their messages: vectors and counts of statuses."""

from __future__ import annotations

import numpy as np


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
