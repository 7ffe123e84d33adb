"""JSON for results: strict JSON (no NaN/Infinity literals), one convention everywhere.

Non-finite floats become the strings ``"inf"``, ``"-inf"`` and ``"nan"``; numpy arrays and
scalars become lists and numbers.
"""

from __future__ import annotations

import math


def json_safe(x):
    """A value made JSON-ready, recursively: numpy arrays and scalars as lists and numbers, dict keys
    as str, and non-finite floats as the strings ``"inf"``, ``"-inf"``, ``"nan"`` (strict JSON).

    Parameters
    ----------
    x : object
        A value, dict, list or tuple (nested).

    Returns
    -------
    object
        The same data in plain Python types.
    """
    if isinstance(x, float) and not math.isfinite(x):
        return "inf" if x > 0 else "-inf" if x < 0 else "nan"
    if isinstance(x, dict):
        return {str(k): json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    if hasattr(x, "tolist"):  # numpy arrays and scalars
        return json_safe(x.tolist())
    return x
