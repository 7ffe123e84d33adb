"""The mobility by the articulated-body recursion in body-local frames: the spatial serial impulse's cheap form.

:mod:`impulsekit.modeling.articulated` runs the recursion in world axes about the world origin,
so every body needs its world rotation, its world inertia ``R I R^T`` and a general 6-vector
``S``. Here each moving body k carries a frame B_k of its own (Featherstone, *Rigid Body
Dynamics Algorithms*, ch. 4 and 7; the modified Denavit-Hartenberg placement of Craig):

* B_k's z axis is the joint axis and its origin lies on it, so ``S`` is a unit vector
  (``[0,0,1, 0,0,0]`` revolute, ``[0,0,0, 0,0,1]`` prismatic): ``U`` is a column of the
  articulated inertia ``I^A``, ``D`` one of its entries, ``u`` one entry of ``f^A``, and the
  rank-one update leaves that row and column zero;
* B_k's x axis is the common normal to the axis of its (first) moving child, and its origin
  the foot of that normal, so the constant transform from the child's joint frame to B_k is
  ``Dz(d) Rx(alpha) Dx(a)``: one rotation about x and two shifts along one axis each; the
  revolute child's angle offset theta0 is added to its coordinate before the sine and cosine.
  Where that placement does not hold (a body with two moving children, a base) the transform
  stays a general constant rotation and shift;
* body inertias (fixed descendants merged) are constants in their B frame, computed in double
  precision from the spec; entries below 1e-15 of their scale are exact zeros, as are the
  rotation entries :func:`impulsekit.modeling.symbolic.kinematics.num` would round.

Only the backward pass is built: ``d^T G I*^-1 G^T d = sum_k u_k^2 / D_k`` (the recursion is
the L^T D L factorisation of I* over the tree). The contact force ``[x x d; d]`` is applied in
the contact body's frame, ``d`` carried there from the base by the same rotations. The
joint-velocity response (``impulse_vector``) is left to the world-axes recursion.

The frames are built from the :class:`~impulsekit.modeling.spec.ArmSpec` the kinematics were
derived from (the same placements, axes, masses and inertias), so the recursion shares no
expressions with the other generated functions: it is its own function's C unit.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from impulsekit.modeling.spec.types import rpy_matrix
from impulsekit.modeling.symbolic.kinematics import ArmKinematics
from impulsekit.modeling.translate import Translator

FORM_LOCAL = "articulated_local"
"""The ``form`` of an entry evaluated by :func:`local_mobility` (body-local frames)."""

_EPS = 1e-12  # a placement within this of the Denavit-Hartenberg form takes it
_SNAP = 1e-15


# ----------------------------------------------------------------------------- constants (numpy)


def _snap(x: float) -> float:
    if abs(x) < _SNAP:
        return 0.0
    if abs(x - 1.0) < _SNAP:
        return 1.0
    if abs(x + 1.0) < _SNAP:
        return -1.0
    return float(x)


def _frame(rot, xyz) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = np.asarray(rot, dtype=float)
    t[:3, 3] = np.asarray(xyz, dtype=float)
    return t


def _inv(t: np.ndarray) -> np.ndarray:
    r = t[:3, :3].T
    return _frame(r, -r @ t[:3, 3])


def _perp(a: np.ndarray) -> np.ndarray:
    """A unit vector normal to the unit vector a (deterministic)."""
    e = np.eye(3)[int(np.argmin(np.abs(a)))]
    x = e - (e @ a) * a
    return x / np.linalg.norm(x)


def _body_frame(axis: np.ndarray, child: np.ndarray | None) -> np.ndarray:
    """B in the link frame (4x4): z the joint axis through the link origin, x the common normal to ``child``'s axis.

    ``child`` is ``(origin, unit axis)`` of the first moving child's joint in this link's frame,
    or None (any x normal to the axis). B's origin is the normal's foot on this joint's axis;
    for parallel axes the normal through the link origin.
    """
    a = axis / np.linalg.norm(axis)
    origin = np.zeros(3)
    x = None
    if child is not None:
        o, b = child
        n = np.cross(a, b)
        if np.linalg.norm(n) > 1e-9:  # skew or intersecting: the feet of the common normal
            n = n / np.linalg.norm(n)
            # o + t b - s a is parallel to n: project out n and solve for s, t
            m = np.array([[a @ a, -(a @ b)], [a @ b, -(b @ b)]])
            s, _ = np.linalg.solve(m, np.array([a @ o, b @ o]))
            origin = s * a
            x = n if (o + 0.0 - origin) @ n >= 0 else -n
        else:  # parallel: the normal through the link origin
            w = o - (o @ a) * a
            if np.linalg.norm(w) > 1e-9:
                x = w / np.linalg.norm(w)
    if x is None:
        x = _perp(a)
    x = x - (x @ a) * a
    x = x / np.linalg.norm(x)
    return _frame(np.column_stack([x, np.cross(a, x), a]), origin)


class _Body:
    """One moving body: its joint, the constant steps to its anchor, its merged inertia and the contact on it."""

    def __init__(self, index: int, kind: str, axis, pre: np.ndarray, anchor: int | None):
        self.index, self.kind, self.axis, self.pre, self.anchor = index, kind, np.asarray(axis, dtype=float), pre, anchor
        self.frame = None  # B in the link frame (4x4)
        self.inertia = np.zeros((6, 6))  # merged, B coordinates about B's origin
        self.theta0 = 0.0
        self.steps: list = []  # constant steps after the joint's own, child -> anchor


def _spatial_inertia(mass: float, com, inertia, to_b: np.ndarray) -> np.ndarray:
    """A link's spatial inertia about B's origin in B axes, ``to_b`` the link frame in B (4x4)."""
    r = to_b[:3, :3]
    c = r @ np.asarray(com, dtype=float) + to_b[:3, 3]
    ic = r @ np.asarray(inertia, dtype=float) @ r.T
    cx = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
    out = np.zeros((6, 6))
    out[:3, :3] = ic - mass * cx @ cx
    out[:3, 3:] = mass * cx
    out[3:, :3] = mass * cx.T
    out[3:, 3:] = mass * np.eye(3)
    return out


def _links(kin: ArmKinematics) -> list:
    return [(chain, link) for chain in kin.spec.chains for link in chain.links]


def _tree(kin: ArmKinematics) -> tuple[dict[int, _Body], dict[int, tuple[int | None, np.ndarray]]]:
    """The moving bodies, and every body's anchor: (moving ancestor or None, its link frame in the anchor's link frame)."""
    links = _links(kin)
    bodies: dict[int, _Body] = {}
    place: dict[int, tuple[int | None, np.ndarray]] = {}  # link frame at q = 0 in the anchor's link frame
    for bi, b in enumerate(kin.bodies):
        chain, link = links[bi]
        first = bi == 0 or links[bi - 1][0] is not chain
        base = _frame(rpy_matrix(chain.base_rpy), chain.base_xyz) if first else np.eye(4)
        if b.parent is None:
            anchor, up = None, base
        elif b.parent in bodies:
            anchor, up = b.parent, base
        else:
            anchor, t = place[b.parent]
            up = t @ base
        j = link.joint
        pre = up @ _frame(rpy_matrix(j.rpy), j.xyz)
        place[bi] = (anchor, pre)
        if j.moving:
            bodies[bi] = _Body(bi, j.type, j.axis, pre, anchor)
            place[bi] = (bi, np.eye(4))
    return bodies, place


def _steps(t: np.ndarray, revolute: bool) -> tuple[float, list]:
    """A child's joint frame in its anchor's B frame (4x4) as theta0 and the steps child -> anchor."""
    rc, rv = t[:3, :3], t[:3, 3]
    z = rc[:, 2]
    if abs(z[0]) < _EPS:
        theta0 = math.atan2(-rc[0, 1], rc[0, 0])
        alpha = math.atan2(-rc[1, 2], rc[2, 2])
        ca_, sa = _snap(math.cos(alpha)), _snap(math.sin(alpha))
        rx = np.array([[1.0, 0, 0], [0, ca_, -sa], [0, sa, ca_]])
        ct, st = math.cos(theta0), math.sin(theta0)
        rz = np.array([[ct, -st, 0], [st, ct, 0], [0, 0, 1.0]])
        d = float(rv @ z)
        if np.max(np.abs(rx @ rz - rc)) < _EPS and np.linalg.norm(rv - rv[0] * np.eye(3)[0] - d * z) < _EPS:
            steps = []
            if not revolute and abs(theta0) > _SNAP:
                steps.append(("rotz", (_snap(ct), _snap(st))))
            # Rx(alpha) (y + d z) + a x = Rx(alpha) (y + a x + d z): one shift, then the rotation about x
            a = float(rv[0])
            if abs(d) > _SNAP or abs(a) > _SNAP:
                steps.append(("shift", [a if abs(a) > _SNAP else 0.0, 0.0, d if abs(d) > _SNAP else 0.0]))
            if sa != 0.0 or ca_ != 1.0:
                steps.append(("rotx", (ca_, sa)))
            return (theta0 if revolute and abs(theta0) > _SNAP else 0.0), steps
    return 0.0, [("rot", [[_snap(v) for v in row] for row in rc]), ("shift", [_snap(v) for v in rv])]


def _layout(kin: ArmKinematics, root: int) -> tuple[dict[int, _Body], np.ndarray, int]:
    """Frames, steps and merged inertias of the moving bodies in the contact's tree; the contact point in its body's B."""
    links = _links(kin)
    bodies, place = _tree(kin)
    children: dict[int | None, list[int]] = {}
    for bi, body in bodies.items():
        children.setdefault(body.anchor, []).append(bi)
    for bi, body in bodies.items():  # parents first
        kids = children.get(bi, [])
        child = None
        if kids:
            k = bodies[kids[0]]
            child = (k.pre[:3, 3], k.pre[:3, :3] @ (k.axis / np.linalg.norm(k.axis)))
        body.frame = _body_frame(body.axis, child)
    for body in bodies.values():
        if body.anchor is None:
            t = body.pre @ body.frame
        else:
            t = _inv(bodies[body.anchor].frame) @ body.pre @ body.frame
        body.theta0, body.steps = _steps(t, body.kind == "revolute")
    for bi in range(len(kin.bodies)):
        anchor, t = place[bi]
        link = links[bi][1]
        if anchor is not None and link.mass > 0:
            to_b = _inv(bodies[anchor].frame) @ t
            bodies[anchor].inertia += _spatial_inertia(link.mass, link.com, link.inertia, to_b)
    for body in bodies.values():
        scale = max(float(np.max(np.abs(body.inertia))), 1e-300)
        body.inertia = np.where(np.abs(body.inertia) < _SNAP * scale, 0.0, body.inertia)
    cbi = kin.bodies.index(kin.contact_body)
    anchor, t = place[cbi]
    if anchor is None:
        raise ValueError("the contact is on a link that no joint moves")
    x = _inv(bodies[anchor].frame) @ t @ np.append(np.asarray(kin.spec.contact.xyz, dtype=float), 1.0)
    tree = {bi: body for bi, body in bodies.items() if _root(kin, bi) == root}
    return tree, x[:3], anchor


def _root(kin: ArmKinematics, bi: int) -> int:
    while kin.bodies[bi].parent is not None:
        bi = kin.bodies[bi].parent
    return bi


# ----------------------------------------------------------------------------- casadi arithmetic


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
        return c, s, _snap(c * c - s * s), _snap(2 * c * s), _snap(c * c - 0.5), _snap(c * s)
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
# significant bits, so k * PI_1 and k * PI_2 are exact for |k| < 2^20 (|q| < 3e6 rad)
PI_1 = 3.1415926534682512  # 0x1.921fb544p+1
PI_2 = 1.2154201012607932e-10  # 0x1.0b4611a6p-33
PI_3 = 4.044532497591901e-21
_ROUND = (6755399441055744.0, 4503599627370496.0, 2251799813685248.0)  # 1.5 * 2^52 = 2^52 + 2^51
_SIN = tuple((-1) ** n / math.factorial(2 * n + 1) for n in range(11))  # r^1 .. r^21
_COS = tuple((-1) ** n / math.factorial(2 * n) for n in range(11))  # r^0 .. r^20


def _round(x):
    """x rounded to the nearest integer (|x| < 2^51): ``(x + 1.5 2^52) - 2^52 - 2^51``, exact in IEEE double.

    Two subtractions, not one: casadi would simplify ``(x + c) - c`` back to x; ISO C (no
    fast-math) evaluates them as written.
    """
    return ((x + _ROUND[0]) - _ROUND[1]) - _ROUND[2]


def _horner(z, coefficients):
    out = coefficients[-1]
    for c in reversed(coefficients[:-1]):
        out = c + z * out
    return out


def sincos(x: ca.SX) -> tuple[ca.SX, ca.SX]:
    """``(cos x, sin x)`` in casadi arithmetic, without libm: a reduction by pi and Taylor polynomials.

    ``x = k pi + r`` with k = round(x / pi) and ``|r| <= pi/2`` (r by the three-part pi
    :data:`PI_1`, :data:`PI_2`, :data:`PI_3`); ``sin x = (-1)^k sin r``, ``cos x = (-1)^k cos r``
    with sin r to r^21 and cos r to r^20 (truncation below 2e-17 at pi/2). About 60
    instructions, branch-free, no function call: in the generated C it costs a third of a
    libm ``sincos`` call (which also forces every live value out of the registers). Within
    2e-16 of libm for |x| < 3e6 rad; beyond that the reduction loses about |x| 1e-22 rad.

    Parameters
    ----------
    x : casadi.SX
        The angle, rad.

    Returns
    -------
    tuple of casadi.SX
        ``(cos x, sin x)``.
    """
    k = _round(x * (1 / math.pi))
    r = ((x - k * PI_1) - k * PI_2) - k * PI_3
    sign = 1 - 2 * ca.fabs(k - 2 * _round(k * 0.5))  # (-1)^k
    z = r * r
    return sign * _horner(z, _COS), (sign * r) * _horner(z, _SIN)


# ----------------------------------------------------------------------------- the recursion


def local_applies(kin: ArmKinematics) -> bool:
    """Whether :func:`local_mobility` models ``kin``: spatial, no dependent (mimic) joint, the contact moved by a joint.

    Parameters
    ----------
    kin : ArmKinematics
        A serial model's kinematics, one that
        :func:`impulsekit.modeling.articulated.recursion_applies` accepts.

    Returns
    -------
    bool
        True when the body-frame recursion may be built.
    """
    if kin.spec.planar or any(link.joint.mimic is not None for _, link in _links(kin)):
        return False
    if len(_links(kin)) != len(kin.bodies):
        return False
    return bool(kin.contact_body.ancestors)


def local_mobility(kin: ArmKinematics, tr: Translator, d: ca.SX) -> ca.SX:
    """``d^T G I*^-1 G^T d / |d|^2`` of a spatial serial model by the articulated-body recursion in body frames.

    Parameters
    ----------
    kin : ArmKinematics
        The model's kinematics; its ``spec`` gives the placements, axes and inertias, its
        joint symbols ``q`` (through ``tr``) the coordinates.
    tr : Translator
        Translates the joint symbols ``kin.q[i]`` to the function's posture input.
    d : casadi.SX, shape (3, 1)
        The direction (need not be unit), base frame.

    Returns
    -------
    casadi.SX
        The mobility along d/|d|, 1/kg.

    Raises
    ------
    ValueError
        A planar model, or the contact on a link no joint moves.
    """
    if kin.spec.planar:
        raise ValueError("the body-frame recursion is for spatial models")
    root = _root(kin, kin.bodies.index(kin.contact_body))
    bodies, x, contact = _layout(kin, root)
    q = {bi: tr(kin.q[kin.bodies[bi].joint.index]) for bi in bodies}
    trig = {}
    for bi, body in bodies.items():
        if body.kind == "revolute":
            angle = q[bi] + body.theta0 if body.theta0 != 0.0 else q[bi]
            trig[bi] = sincos(angle)
    # the force direction in the contact body's frame, carried down from the base
    path = [contact]
    while bodies[path[-1]].anchor is not None:
        path.append(bodies[path[-1]].anchor)
    dv = [d[0], d[1], d[2]]
    for bi in reversed(path):
        body = bodies[bi]
        for kind, v in reversed(body.steps):
            if kind == "rot":
                dv = _rt_vec(v, dv)
            elif kind in ("rotx", "rotz"):
                dv = _rt_vec(_axis_matrix(kind, *v), dv)
        if body.kind == "revolute":
            c, s = trig[bi]
            dv = [_add(_mul(c, dv[0]), _mul(s, dv[1])), _add(_mul(c, dv[1]), _neg(_mul(s, dv[0]))), dv[2]]
    xf = [float(v) for v in x]
    inertia = {bi: [[float(v) for v in row] for row in body.inertia] for bi, body in bodies.items()}
    force: dict[int, list | None] = {bi: None for bi in bodies}
    force[contact] = [
        _add(_mul(xf[1], dv[2]), _neg(_mul(xf[2], dv[1]))),
        _add(_mul(xf[2], dv[0]), _neg(_mul(xf[0], dv[2]))),
        _add(_mul(xf[0], dv[1]), _neg(_mul(xf[1], dv[0]))),
    ] + dv
    terms = []
    for bi in sorted(bodies, reverse=True):
        body, ia, fa = bodies[bi], inertia[bi], force[bi]
        k = 2 if body.kind == "revolute" else 5
        D = ia[k][k]
        u = fa[k] if fa is not None else 0.0
        # -1/D: casadi keeps x * (-1/D) a product (it turns x * (1/D) into a division, six per joint)
        neg_inv = -1 / D
        if not (isinstance(u, float) and u == 0.0):
            terms.append(neg_inv * (u * u))
        if body.anchor is None or body.anchor not in bodies:
            continue
        ud = [_mul(ia[i][k], neg_inv) if i != k else 0.0 for i in range(6)]  # -U / D
        art = [[0.0] * 6 for _ in range(6)]
        for i in range(6):
            for j in range(i, 6):
                if i != k and j != k:
                    art[i][j] = art[j][i] = _add(ia[i][j], _mul(ia[i][k], ud[j]))
        fr = None if fa is None else [_add(fa[i], _mul(ud[i], u)) if i != k else 0.0 for i in range(6)]
        if body.kind == "revolute":
            art, fr = _rotate_axis(art, fr, 2, _angles(*trig[bi]))
        else:
            art, fr = _shift(art, fr, [0.0, 0.0, q[bi]])
        for step in body.steps:
            art, fr = _apply(art, fr, step)
        p = body.anchor
        inertia[p] = [[_add(inertia[p][i][j], art[i][j]) for j in range(6)] for i in range(6)]
        if fr is not None:
            force[p] = fr if force[p] is None else [_add(a, b) for a, b in zip(force[p], fr)]
    # -sum of -u^2/D, leaves first, each term -1/D first: of the orders tried, the fastest C
    # (casadi orders the function depth first from this sum)
    total = 0.0
    for t in terms:
        total = _add(total, t)
    d_sq = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    return -total / d_sq
