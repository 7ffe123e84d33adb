"""JSON for results: strict JSON (no NaN/Infinity literals), one convention everywhere.

Non-finite floats become the strings ``"inf"``, ``"-inf"`` and ``"nan"``; numpy arrays and
scalars become lists and numbers (:func:`json_safe`, exact: manifests use it).

Results printed or written by the command line (``--json``, result files) are also *cleaned*
(:func:`json_clean`), one documented rule:

* a float whose magnitude is below ``ZERO`` (1e-12) is written as 0.0: every quantity
  impulsekit reports is an SI value (N s, kg, m, rad, s) of order 1e-6 or larger computed in
  double precision, so anything smaller is round-off (``1.0688e-148`` N s is zero);
* every other float is rounded to ``DIGITS`` (12) significant digits, so that round-off in
  the last bits does not show (``-0.31000000000000005`` is written ``-0.31``,
  ``1.0000000000000002`` ``1.0``); 12 digits are far more than any result's accuracy.
"""

from __future__ import annotations

import math

ZERO = 1e-12
"""Magnitudes below this are zero to working precision in cleaned results."""

DIGITS = 12
"""Significant digits of a float in cleaned results."""


def clean_float(x: float) -> float:
    """One float by the cleaning rule (non-finite values are left as they are).

    Parameters
    ----------
    x : float
        The value.

    Returns
    -------
    float
        0.0 when ``|x| < ZERO``, else ``x`` rounded to ``DIGITS`` significant digits.
    """
    if not math.isfinite(x):
        return x
    if abs(x) < ZERO:
        return 0.0
    return float(f"{x:.{DIGITS}g}")


def json_clean(x):
    """:func:`json_safe` after the cleaning rule of this module's docstring.

    Parameters
    ----------
    x : object
        A value, dict, list or tuple (nested); numpy arrays and scalars allowed.

    Returns
    -------
    object
        The same data in plain Python types, every float cleaned (:func:`clean_float`).
    """
    if isinstance(x, bool) or x is None or isinstance(x, (int, str)):
        return x
    if isinstance(x, float):
        return json_safe(clean_float(x))
    if isinstance(x, dict):
        return {str(k): json_clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_clean(v) for v in x]
    if hasattr(x, "tolist"):
        return json_clean(x.tolist())
    return json_safe(x)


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
