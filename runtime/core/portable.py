"""Small dense linear algebra whose bits do not depend on the CPU: for numbers that enter artifacts.

numpy's ``@``, ``dot``, ``linalg.norm``, ``solve`` and ``svd`` call OpenBLAS/LAPACK, which
picks its kernels (FMA or not, the order of a sum) by CPU: the same spec then gives other last
digits on another machine (see ``docs/design.md``, "Deterministic artifacts"). Here every
result is built from IEEE-754 basic operations, which are correctly rounded on every CPU,
evaluated by CPython in a fixed order (no FMA contraction), and sums use :func:`math.fsum`
(exactly rounded, so independent of order). Elementwise numpy arithmetic is correctly
rounded too; reductions and transcendental ufuncs are not, and are not used here.

Meant for derive-time work on a handful of 3x3 to 12x12 matrices, not for speed.
"""

from __future__ import annotations

import math
import operator

import numpy as np


def _rows(a) -> list[list[float]]:
    return [[float(v) for v in row] for row in np.asarray(a, dtype=float)]


def dot(a, b) -> float:
    """The inner product of two vectors, exactly rounded.

    Parameters
    ----------
    a, b : array_like, shape (n,)
        The vectors.

    Returns
    -------
    float
        ``sum_i a_i b_i``, the products rounded once each, their sum exactly rounded.

    Examples
    --------
    >>> dot([0.1, 0.2], [1.0, 1.0])
    0.30000000000000004
    """
    a, b = np.ravel(np.asarray(a, dtype=float)).tolist(), np.ravel(np.asarray(b, dtype=float)).tolist()
    if len(a) != len(b):
        raise ValueError(f"dot: lengths {len(a)} and {len(b)} differ")
    return math.fsum(map(operator.mul, a, b))


def matmul(a, b) -> np.ndarray:
    """``a @ b`` for 1-D or 2-D operands, every entry an exactly rounded sum of products.

    Parameters
    ----------
    a : array_like, shape (m, k) or (k,)
    b : array_like, shape (k, n) or (k,)

    Returns
    -------
    ndarray
        Shape (m, n), (m,), (n,) or () as numpy's ``@`` gives.

    Examples
    --------
    >>> matmul([[1.0, 2.0], [3.0, 4.0]], [1.0, 1.0]).tolist()
    [3.0, 7.0]
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.ndim == 1 and b.ndim == 1:
        return np.float64(dot(a, b))
    a2 = a[None, :] if a.ndim == 1 else a
    b2 = b[:, None] if b.ndim == 1 else b
    if a2.shape[1] != b2.shape[0]:
        raise ValueError(f"matmul: shapes {a.shape} and {b.shape} do not align")
    cols = b2.T.tolist()
    out = np.array([[math.fsum(map(operator.mul, row, col)) for col in cols] for row in a2.tolist()], dtype=float)
    out = out.reshape(a2.shape[0], b2.shape[1])
    if a.ndim == 1:
        out = out[0]
    if b.ndim == 1:
        out = out[..., 0]
    return out


def chain(*mats) -> np.ndarray:
    """``m1 @ m2 @ ...`` left to right with :func:`matmul`.

    Parameters
    ----------
    *mats : array_like
        Two or more operands.

    Returns
    -------
    ndarray
        The product.
    """
    out = np.asarray(mats[0], dtype=float)
    for m in mats[1:]:
        out = matmul(out, m)
    return out


def norm(v) -> float:
    """The 2-norm of a vector (of any array, flattened), exactly rounded before the square root.

    Parameters
    ----------
    v : array_like
        The vector.

    Returns
    -------
    float
        ``sqrt(sum v_i^2)``.

    Examples
    --------
    >>> norm([3.0, 4.0])
    5.0
    """
    v = np.ravel(np.asarray(v, dtype=float)).tolist()
    return math.sqrt(math.fsum(map(operator.mul, v, v)))


def solve(a, b) -> np.ndarray:
    """``x`` with ``a x = b``: Gaussian elimination with partial pivoting, in a fixed order.

    Parameters
    ----------
    a : array_like, shape (n, n)
        The matrix.
    b : array_like, shape (n,)
        The right-hand side.

    Returns
    -------
    ndarray, shape (n,)
        The solution; non-finite entries when ``a`` is singular (a zero pivot).

    Examples
    --------
    >>> solve([[2.0, 0.0], [0.0, 4.0]], [2.0, 2.0]).tolist()
    [1.0, 0.5]
    """
    m = _rows(a)
    x = [float(v) for v in np.ravel(b)]
    n = len(m)
    for k in range(n):
        p = max(range(k, n), key=lambda i: abs(m[i][k]))  # the first of equal magnitudes
        if m[p][k] == 0.0:
            return np.full(n, math.nan)
        if p != k:
            m[k], m[p] = m[p], m[k]
            x[k], x[p] = x[p], x[k]
        for i in range(k + 1, n):
            f = m[i][k] / m[k][k]
            if f != 0.0:
                for j in range(k, n):
                    m[i][j] -= f * m[k][j]
                x[i] -= f * x[k]
    out = [0.0] * n
    for i in reversed(range(n)):
        out[i] = (x[i] - math.fsum(m[i][j] * out[j] for j in range(i + 1, n))) / m[i][i]
    return np.array(out)


def singular_values(a, sweeps: int = 60) -> np.ndarray:
    """The singular values of ``a``, descending: one-sided Jacobi rotations in a fixed order.

    The cyclic sweep over column pairs stops once no pair is rotated (every pair orthogonal to
    1e-15 relative) or after ``sweeps`` sweeps: the same rule and order on every machine.

    Parameters
    ----------
    a : array_like, shape (m, n)
        The matrix.
    sweeps : int, optional
        Most sweeps.

    Returns
    -------
    ndarray, shape (min(m, n),)
        The singular values, largest first.

    Examples
    --------
    >>> singular_values([[3.0, 0.0], [0.0, -4.0]]).tolist()
    [4.0, 3.0]
    """
    rows = _rows(a)
    if not rows or not rows[0]:
        return np.zeros(0)
    if len(rows) < len(rows[0]):  # work on the taller side: the same singular values
        rows = [list(c) for c in zip(*rows, strict=True)]
    cols = [list(c) for c in zip(*rows, strict=True)]  # n columns of length m >= n
    n = len(cols)
    for _ in range(sweeps):
        rotated = False
        for p in range(n - 1):
            for q in range(p + 1, n):
                cp, cq = cols[p], cols[q]
                alpha = math.fsum(v * v for v in cp)
                beta = math.fsum(v * v for v in cq)
                gamma = math.fsum(u * v for u, v in zip(cp, cq, strict=True))
                if gamma == 0.0 or abs(gamma) <= 1e-15 * math.sqrt(alpha * beta):
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                t = math.copysign(1.0, zeta) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                c = 1.0 / math.sqrt(1.0 + t * t)
                s = c * t
                cols[p] = [c * u - s * v for u, v in zip(cp, cq, strict=True)]
                cols[q] = [s * u + c * v for u, v in zip(cp, cq, strict=True)]
        if not rotated:
            break
    return np.array(sorted((math.sqrt(math.fsum(v * v for v in c)) for c in cols), reverse=True))


def round_significant(x: float, digits: int) -> float:
    """``x`` rounded to ``digits`` significant decimal digits (0.0 for zero; never -0.0).

    Parameters
    ----------
    x : float
        The value (inf and nan pass through).
    digits : int
        Significant digits kept.

    Returns
    -------
    float
        The rounded value.

    Examples
    --------
    >>> round_significant(1.1509855631048882, 10)
    1.150985563
    """
    x = float(x)
    if x == 0.0 or not math.isfinite(x):
        return 0.0 if x == 0.0 else x
    return float(f"{x:.{digits - 1}e}") + 0.0


def round_decimals(x: float, decimals: int) -> float:
    """``x`` rounded to ``decimals`` places after the point (never -0.0).

    Parameters
    ----------
    x : float
        The value.
    decimals : int
        Decimal places kept.

    Returns
    -------
    float
        The rounded value.

    Examples
    --------
    >>> round_decimals(-2.0455622154702193, 12)
    -2.04556221547
    >>> round_decimals(-1e-20, 12)
    0.0
    """
    return float(f"{float(x):.{decimals}f}") + 0.0
