"""The Halton low-discrepancy sequence: deterministic, well-spread seeds for Newton and IPOPT starts."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from impulsekit.core.errors import InputError


def halton(count: int, dim: int, skip: int = 0) -> np.ndarray:
    """The first ``count`` points (after ``skip``) of the Halton sequence in [0, 1)^dim (a fresh copy).

    Parameters
    ----------
    count : int
        Number of points.
    dim : int
        Dimension.
    skip : int, default 0
        Points of the sequence to skip.

    Returns
    -------
    ndarray, shape (count, dim)
        The points.
    """
    return _halton(count, dim, skip).copy()


@lru_cache(maxsize=256)
def _halton(count: int, dim: int, skip: int) -> np.ndarray:
    primes = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53, 59, 61, 67, 71]
    if dim > len(primes):
        raise InputError(f"halton: at most {len(primes)} dimensions, got {dim}")
    out = np.zeros((count, dim))
    for j in range(dim):
        b = primes[j]
        for i in range(count):
            f, r, k = 1.0, 0.0, i + 1 + skip
            while k > 0:
                f /= b
                r += f * (k % b)
                k //= b
            out[i, j] = r
    return out
