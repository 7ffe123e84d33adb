"""What every figure module shares: the grey of unreachable points, the reproducible PNG writer and
round scale factors. Imports nothing else of the package."""

from __future__ import annotations

from pathlib import Path

import numpy as np

UNREACHABLE = "#d9d9d9"


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # fixed metadata keeps the PNG bytes reproducible
    fig.savefig(path, dpi=110, bbox_inches="tight", metadata={"Software": "impulsekit", "Creation Time": None} if str(path).endswith(".png") else None)
    return path


def nice_scale(value: float, target: float) -> float:
    """The largest of 1, 2, 5 x 10^k (at most 1) that brings ``value`` within ``target``.

    Parameters
    ----------
    value : float
        The size to scale (a curve's largest radius, say).
    target : float
        The size it must not exceed once scaled.

    Returns
    -------
    float
        The factor; 1.0 when ``value`` is already within ``target`` (or not finite, or ``target <= 0``).
    """
    if not (np.isfinite(value) and value > target > 0):
        return 1.0
    k = np.floor(np.log10(target / value))
    for m in (5.0, 2.0, 1.0):
        if m * 10**k * value <= target:
            return float(m * 10**k)
    return float(10 ** (k - 1))
