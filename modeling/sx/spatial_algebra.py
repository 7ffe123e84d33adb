"""Casadi arithmetic on spatial inertias and forces for :mod:`impulsekit.modeling.sx.articulated_body`.

Matrices are nested lists whose entries are casadi SX or Python floats; exact 0.0 and +-1.0
floats are skipped or passed through here (not left to casadi), so the sparsity of a
body-frame inertia (the zero row and column a joint's rank-one update leaves, a rotation about
a coordinate axis) costs no instruction. Spatial vectors are ``[angular; linear]`` (Plücker, about
the frame's origin); ``I`` maps motion to force. Also a branch-free sine and cosine
(:func:`sincos`) for the generated C.
"""

from __future__ import annotations

import math

import casadi as ca

_SNAP = 1e-15


def snap(x: float) -> float:
    """A constant with exact zeros and ones: 0.0, 1.0 or -1.0 within 1e-15 of them, else x.

    Parameters
    ----------
    x : float
        The number (a rotation entry, a cosine of a constant angle).

    Returns
    -------
    float
        The snapped number (as :func:`impulsekit.modeling.symbolic.kinematics.num` rounds spec numbers).
    """
    if abs(x) < _SNAP:
        return 0.0
    if abs(x - 1.0) < _SNAP:
        return 1.0
    if abs(x + 1.0) < _SNAP:
        return -1.0
    return float(x)


def _mul(a, b):
    if isinstance(a, float):
        if a == 0.0:
            return 0.0
        if a == 1.0:
            return b
        if a == -1.0:
            return -b
    if isinstance(b, float):
        if b == 0.0:
            return 0.0
        if b == 1.0:
            return a
        if b == -1.0:
            return -a
    return a * b


def _add(a, b):
    if isinstance(a, float) and a == 0.0:
        return b
    if isinstance(b, float) and b == 0.0:
        return a
    return a + b


def _dot(a, b):
    out = 0.0
    for x, y in zip(a, b):
        out = _add(out, _mul(x, y))
    return out


def _rot3(r, m, sym: bool):
    """``r m r^T`` (upper triangle mirrored when ``sym``)."""
    rm = [[_dot(r[i], [m[k][j] for k in range(3)]) for j in range(3)] for i in range(3)]
    out = [[None] * 3 for _ in range(3)]
    for i in range(3):
        for j in range(i if sym else 0, 3):
            out[i][j] = _dot(rm[i], r[j])
            if sym:
                out[j][i] = out[i][j]
    return out


def _blocks(ia):
    a = [row[:3] for row in ia[:3]]
    b = [row[3:] for row in ia[:3]]
    m = [row[3:] for row in ia[3:]]
    return a, b, m


def _join(a, b, m):
    top = [a[i] + b[i] for i in range(3)]
    bot = [[b[j][i] for j in range(3)] + m[i] for i in range(3)]
    return top + bot


def _rotate(ia, fa, r):
    """Inertia and force to the axes ``r`` maps into (``diag(r, r) I diag(r, r)^T``, ``diag(r, r) f``)."""
    a, b, m = _blocks(ia)
    bt = _rot3(r, b, False)
    out = _join(_rot3(r, a, True), bt, _rot3(r, m, True))
    f = None if fa is None else [_dot(r[i], fa[:3]) for i in range(3)] + [_dot(r[i], fa[3:]) for i in range(3)]
    return out, f


def _cross_mat(r):
    return [[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]]


def _neg(x):
    return -x


def _shift(ia, fa, r):
    """Inertia and force about a point at ``-r`` of the current origin (same axes): the child origin at r in the parent."""
    a, b, m = _blocks(ia)
    rx = _cross_mat(r)
    bn = [[_add(b[i][j], _dot(rx[i], [m[k][j] for k in range(3)])) for j in range(3)] for i in range(3)]
    an = [[None] * 3 for _ in range(3)]
    for i in range(3):
        for j in range(i, 3):
            # A + [r]x B^T - B_new [r]x
            t1 = _dot(rx[i], [b[j][k] for k in range(3)])
            t2 = _dot(bn[i], [rx[k][j] for k in range(3)])
            an[i][j] = an[j][i] = _add(_add(a[i][j], t1), _neg(t2) if not (isinstance(t2, float) and t2 == 0.0) else 0.0)
    f = None
    if fa is not None:
        n = [_add(fa[i], _dot(rx[i], fa[3:])) for i in range(3)]
        f = n + list(fa[3:])
    return _join(an, bn, m), f


def _angles(c, s) -> tuple:
    """``(c, s, cos 2t, sin 2t, cos 2t / 2, sin 2t / 2)`` from the cosine and sine of t (floats or SX)."""
    if isinstance(c, float) and isinstance(s, float):
        return c, s, snap(c * c - s * s), snap(2 * c * s), snap(c * c - 0.5), snap(c * s)
    s2h = c * s
    c2h = c * c - 0.5
    return c, s, c2h + c2h, s2h + s2h, c2h, s2h


def _sym_plane(m, i, j, k, t):
    """A symmetric 3x3 block rotated about axis k (plane i, j), by the double angle: 11 operations on its 2x2 part."""
    c, s, c2, s2, c2h, s2h = t
    sig, dl = _add(m[i][i], m[j][j]), _add(m[i][i], _neg(m[j][j]))
    e = _add(_mul(dl, c2h), _neg(_mul(m[i][j], s2)))
    half = _mul(sig, 0.5)
    out = [row[:] for row in m]
    out[i][i], out[j][j] = _add(half, e), _add(half, _neg(e))
    out[i][j] = out[j][i] = _add(_mul(dl, s2h), _mul(m[i][j], c2))
    out[i][k] = out[k][i] = _add(_mul(c, m[i][k]), _neg(_mul(s, m[j][k])))
    out[j][k] = out[k][j] = _add(_mul(s, m[i][k]), _mul(c, m[j][k]))
    return out


def _gen_plane(q, i, j, k, t):
    """A general 3x3 block ``R q R^T`` rotated about axis k: its symmetric 2x2 part by the double angle, the skew part kept."""
    c, s, c2, s2, c2h, s2h = t
    sig, dl = _add(q[i][i], q[j][j]), _add(q[i][i], _neg(q[j][j]))
    so, ko = _add(q[i][j], q[j][i]), _mul(_add(q[i][j], _neg(q[j][i])), 0.5)
    e = _add(_mul(dl, c2h), _neg(_mul(so, s2h)))
    half = _mul(sig, 0.5)
    sym = _add(_mul(dl, s2h), _mul(so, c2h))
    out = [row[:] for row in q]
    out[i][i], out[j][j] = _add(half, e), _add(half, _neg(e))
    out[i][j], out[j][i] = _add(sym, ko), _add(sym, _neg(ko))
    out[i][k], out[j][k] = _add(_mul(c, q[i][k]), _neg(_mul(s, q[j][k]))), _add(_mul(s, q[i][k]), _mul(c, q[j][k]))
    out[k][i], out[k][j] = _add(_mul(c, q[k][i]), _neg(_mul(s, q[k][j]))), _add(_mul(s, q[k][i]), _mul(c, q[k][j]))
    return out


def _rotate_axis(ia, fa, k: int, t):
    """Inertia and force to the axes of a frame turned by t about its coordinate axis k (``t`` from :func:`_angles`)."""
    c, s = t[0], t[1]
    i, j = (k + 1) % 3, (k + 2) % 3
    a, b, m = _blocks(ia)
    out = _join(_sym_plane(a, i, j, k, t), _gen_plane(b, i, j, k, t), _sym_plane(m, i, j, k, t))
    if fa is None:
        return out, None
    f = list(fa)
    for o in (0, 3):
        f[o + i] = _add(_mul(c, fa[o + i]), _neg(_mul(s, fa[o + j])))
        f[o + j] = _add(_mul(s, fa[o + i]), _mul(c, fa[o + j]))
    return out, f


def _apply(ia, fa, step):
    kind, v = step
    if kind == "rot":
        return _rotate(ia, fa, v)
    if kind in ("rotx", "rotz"):
        return _rotate_axis(ia, fa, 0 if kind == "rotx" else 2, _angles(*v))
    return _shift(ia, fa, v)


def _axis_matrix(kind: str, c: float, s: float) -> list:
    if kind == "rotx":
        return [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
    return [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]


def _rt_vec(r, v):
    """``r^T v``."""
    return [_dot([r[k][i] for k in range(3)], v) for i in range(3)]


# ----------------------------------------------------------------------------- sine and cosine

# pi in three parts (Cody and Waite; fdlibm's split of pi/2, doubled): PI_1 and PI_2 carry 33
# significant bits, so k * 2 PI_1 and k * 2 PI_2 are exact for |k| < 2^20 (|q| < 6e6 rad)
PI_1 = 3.1415926534682512  # 0x1.921fb544p+1
PI_2 = 1.2154201012607932e-10  # 0x1.0b4611a6p-33
PI_3 = 4.044532497591901e-21
_SIN = tuple((-1) ** n / math.factorial(2 * n + 1) for n in range(8))  # t^1 .. t^15
_COS = tuple((-1) ** n / math.factorial(2 * n) for n in range(9))  # t^0 .. t^16


def _horner(z, coefficients):
    out = coefficients[-1]
    for c in reversed(coefficients[:-1]):
        out = c + z * out
    return out


def sincos(x: ca.SX) -> tuple[ca.SX, ca.SX]:
    """``(cos x, sin x)`` in casadi arithmetic, without libm: a reduction by 2 pi, Taylor polynomials of the quarter angle.

    ``x = 2 pi k + r`` with ``k = floor(x / (2 pi) + 1/2)`` (so ``|r| <= pi``, r by the
    three-part pi :data:`PI_1`, :data:`PI_2`, :data:`PI_3`); with ``t = r/4``, sin t to t^15 and
    cos t to t^16 (truncation below 5e-17 at pi/4), then the double angle twice
    (``sin 2t = 2 sin t cos t``, ``cos 2t = cos^2 t - sin^2 t``). ``floor`` has a zero derivative, so casadi's derivatives of
    the pair are those of sine and cosine (an integer rounded by adding and subtracting
    1.5 2^52 would be differentiated as x / (2 pi), and the reduced angle as a constant).
    About 60 operations, branch-free, no function call (gcc inlines ``floor``): in the
    generated C a third of a libm ``sincos`` call, which also forces every live value out of
    the registers. Within 1e-15 of libm for |x| < 6e6 rad; beyond that the reduction loses
    about |x| 1e-22 rad.

    Parameters
    ----------
    x : casadi.SX
        The angle, rad.

    Returns
    -------
    tuple of casadi.SX
        ``(cos x, sin x)``.
    """
    k = ca.floor(x * (0.5 / math.pi) + 0.5)
    t = (((x - k * (2 * PI_1)) - k * (2 * PI_2)) - k * (2 * PI_3)) * 0.25
    z = t * t
    s, c = t * _horner(z, _SIN), _horner(z, _COS)
    s, c = 2 * (s * c), c * c - s * s
    return c * c - s * s, 2 * (s * c)
