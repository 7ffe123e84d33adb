"""core.portable: CPU-independent small linear algebra, checked against exact rational arithmetic and LAPACK."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from impulsekit.core import portable


def _exact_dot(a, b) -> Fraction:
    return sum((Fraction(float(x)) * Fraction(float(y)) for x, y in zip(a, b, strict=True)), Fraction(0))


def test_dot_is_within_a_rounding_of_each_product_and_independent_of_order():
    rng = np.random.default_rng(3)
    for _ in range(200):
        n = int(rng.integers(1, 13))
        a, b = rng.normal(size=n) * 10.0 ** rng.integers(-8, 8, size=n), rng.normal(size=n)
        got = portable.dot(a, b)
        # each product is rounded once (|err| <= ulp/2 of it), the sum of the rounded products exactly once
        bound = sum(abs(float(x) * float(y)) for x, y in zip(a, b, strict=True)) * 2.0 ** -53 + math.ulp(got)
        assert abs(Fraction(got) - _exact_dot(a, b)) <= Fraction(bound)
        perm = rng.permutation(n)
        assert portable.dot(a[perm], b[perm]) == got  # fsum: the order of the terms cannot change a bit


def test_matmul_matches_numpy_shapes_and_values():
    rng = np.random.default_rng(4)
    for sa, sb in [((3, 3), (3, 3)), ((4, 2), (2, 5)), ((3,), (3, 4)), ((2, 3), (3,)), ((5,), (5,))]:
        a, b = rng.normal(size=sa), rng.normal(size=sb)
        got, ref = portable.matmul(a, b), a @ b
        assert np.shape(got) == np.shape(ref)
        np.testing.assert_allclose(got, ref, rtol=1e-14, atol=1e-15)
    with pytest.raises(ValueError, match="do not align"):
        portable.matmul(np.ones((2, 3)), np.ones((2, 3)))


def test_solve_against_exact_rational_elimination():
    rng = np.random.default_rng(5)
    for n in (1, 2, 3, 6):
        a, b = rng.normal(size=(n, n)) + 3 * np.eye(n), rng.normal(size=n)
        m = [[Fraction(float(v)) for v in row] + [Fraction(float(bi))] for row, bi in zip(a, b, strict=True)]
        for k in range(n):  # exact Gauss-Jordan
            p = next(i for i in range(k, n) if m[i][k] != 0)
            m[k], m[p] = m[p], m[k]
            m[k] = [v / m[k][k] for v in m[k]]
            for i in range(n):
                if i != k:
                    m[i] = [vi - m[i][k] * vk for vi, vk in zip(m[i], m[k], strict=True)]
        exact = [float(row[-1]) for row in m]
        np.testing.assert_allclose(portable.solve(a, b), exact, rtol=1e-12, atol=1e-14)
    assert not np.all(np.isfinite(portable.solve([[1.0, 2.0], [2.0, 4.0]], [1.0, 1.0])))


def test_singular_values_match_lapack_on_random_and_rank_deficient_matrices():
    rng = np.random.default_rng(6)
    for shape in [(2, 4), (3, 7), (6, 6), (7, 3), (1, 5)]:
        a = rng.normal(size=shape)
        np.testing.assert_allclose(portable.singular_values(a), np.linalg.svd(a, compute_uv=False), rtol=1e-12, atol=1e-14)
    r = rng.normal(size=(3, 1)) @ rng.normal(size=(1, 5))  # rank one
    sv = portable.singular_values(r)
    assert sv[0] == pytest.approx(np.linalg.norm(r), rel=1e-13) and np.all(sv[1:] < 1e-14 * sv[0])
    assert portable.singular_values(np.zeros((2, 3))).tolist() == [0.0, 0.0]


def test_rounding_keeps_the_stated_digits_and_never_writes_minus_zero():
    assert portable.round_significant(1.1509855631048882, 10) == 1.150985563
    assert portable.round_significant(-0.00012345678, 3) == -0.000123
    assert portable.round_decimals(-2.0455622154702193, 12) == -2.04556221547
    for tiny in (-1e-20, -0.0, 1e-30):
        z = portable.round_decimals(tiny, 12)
        assert z == 0.0 and math.copysign(1.0, z) == 1.0
    assert math.copysign(1.0, portable.round_significant(-0.0, 10)) == 1.0
    assert portable.round_significant(math.inf, 10) == math.inf
