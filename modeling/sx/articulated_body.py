"""The mobility by the articulated-body recursion in body-local frames: the spatial serial impulse's cheap form.

:mod:`impulsekit.modeling.sx.articulated_world` runs the recursion in world axes about the world origin,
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

What the generated C spends (``bench/reports/impulse.md``): a libm ``sin``/``cos`` pair per joint
is more than half the function, and forces every live value out of the registers around the
call; :func:`~impulsekit.modeling.sx.spatial_algebra.sincos` evaluates both in about 60 branch-free arithmetic operations.
Rotations about a frame axis use the double angle (11 operations per symmetric 2x2 block
instead of 21), and the pivots enter as products with ``-1/D`` (casadi turns ``x * (1/D)``
back into a division).

The frames are built from the :class:`~impulsekit.modeling.spec.ArmSpec` the kinematics were
derived from (the same placements, axes, masses and inertias), so the recursion shares no
expressions with the other generated functions: it is its own function's C unit.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from impulsekit.core import portable
from impulsekit.core.angles import rpy_matrix
from impulsekit.modeling.sx.spatial_algebra import (
    _add,
    _angles,
    _apply,
    _axis_matrix,
    _mul,
    _neg,
    _rotate_axis,
    _rt_vec,
    _shift,
    sincos,
    snap,
)
from impulsekit.modeling.sx.translate import Translator
from impulsekit.modeling.symbolic.kinematics import ArmKinematics

FORM_LOCAL = "articulated_local"
"""The ``form`` of an entry evaluated by :func:`local_mobility` (body-local frames)."""

_EPS = 1e-12  # a placement within this of the Denavit-Hartenberg form takes it
_SNAP = 1e-15


# ------------------------------------------------- constants (numpy arrays, products in a fixed order: core.portable)


def _frame(rot, xyz) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = np.asarray(rot, dtype=float)
    t[:3, 3] = np.asarray(xyz, dtype=float)
    return t


def _inv(t: np.ndarray) -> np.ndarray:
    r = t[:3, :3].T
    return _frame(r, -portable.matmul(r, t[:3, 3]))


def _perp(a: np.ndarray) -> np.ndarray:
    """A unit vector normal to the unit vector a (deterministic)."""
    e = np.eye(3)[int(np.argmin(np.abs(a)))]
    x = e - portable.dot(e, a) * a
    return x / portable.norm(x)


def _body_frame(axis: np.ndarray, child: np.ndarray | None) -> np.ndarray:
    """B in the link frame (4x4): z the joint axis through the link origin, x the common normal to ``child``'s axis.

    ``child`` is ``(origin, unit axis)`` of the first moving child's joint in this link's frame,
    or None (any x normal to the axis). B's origin is the normal's foot on this joint's axis;
    for parallel axes the normal through the link origin.
    """
    a = axis / portable.norm(axis)
    origin = np.zeros(3)
    x = None
    if child is not None:
        o, b = child
        n = np.cross(a, b)
        if portable.norm(n) > 1e-9:  # skew or intersecting: the feet of the common normal
            n = n / portable.norm(n)
            # o + t b - s a is parallel to n: project out n and solve for s, t
            ab = portable.dot(a, b)
            m = np.array([[portable.dot(a, a), -ab], [ab, -portable.dot(b, b)]])
            s, _ = portable.solve(m, [portable.dot(a, o), portable.dot(b, o)])
            origin = s * a
            x = n if portable.dot(o + 0.0 - origin, n) >= 0 else -n
        else:  # parallel: the normal through the link origin
            w = o - portable.dot(o, a) * a
            if portable.norm(w) > 1e-9:
                x = w / portable.norm(w)
    if x is None:
        x = _perp(a)
    x = x - portable.dot(x, a) * a
    x = x / portable.norm(x)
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
    c = portable.matmul(r, com) + to_b[:3, 3]
    ic = portable.chain(r, inertia, r.T)
    cx = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
    out = np.zeros((6, 6))
    out[:3, :3] = ic - portable.matmul(mass * cx, cx)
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
            up = portable.matmul(t, base)
        j = link.joint
        pre = portable.matmul(up, _frame(rpy_matrix(j.rpy), j.xyz))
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
        ca_, sa = snap(math.cos(alpha)), snap(math.sin(alpha))
        rx = np.array([[1.0, 0, 0], [0, ca_, -sa], [0, sa, ca_]])
        ct, st = math.cos(theta0), math.sin(theta0)
        rz = np.array([[ct, -st, 0], [st, ct, 0], [0, 0, 1.0]])
        d = portable.dot(rv, z)
        if np.max(np.abs(portable.matmul(rx, rz) - rc)) < _EPS and portable.norm(rv - rv[0] * np.eye(3)[0] - d * z) < _EPS:
            steps = []
            if not revolute and abs(theta0) > _SNAP:
                steps.append(("rotz", (snap(ct), snap(st))))
            # Rx(alpha) (y + d z) + a x = Rx(alpha) (y + a x + d z): one shift, then the rotation about x
            a = float(rv[0])
            if abs(d) > _SNAP or abs(a) > _SNAP:
                steps.append(("shift", [a if abs(a) > _SNAP else 0.0, 0.0, d if abs(d) > _SNAP else 0.0]))
            if sa != 0.0 or ca_ != 1.0:
                steps.append(("rotx", (ca_, sa)))
            return (theta0 if revolute and abs(theta0) > _SNAP else 0.0), steps
    return 0.0, [("rot", [[snap(v) for v in row] for row in rc]), ("shift", [snap(v) for v in rv])]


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
            child = (k.pre[:3, 3], portable.matmul(k.pre[:3, :3], k.axis / portable.norm(k.axis)))
        body.frame = _body_frame(body.axis, child)
    for body in bodies.values():
        if body.anchor is None:
            t = portable.matmul(body.pre, body.frame)
        else:
            t = portable.chain(_inv(bodies[body.anchor].frame), body.pre, body.frame)
        body.theta0, body.steps = _steps(t, body.kind == "revolute")
    for bi in range(len(kin.bodies)):
        anchor, t = place[bi]
        link = links[bi][1]
        if anchor is not None and link.mass > 0:
            to_b = portable.matmul(_inv(bodies[anchor].frame), t)
            bodies[anchor].inertia += _spatial_inertia(link.mass, link.com, link.inertia, to_b)
    for body in bodies.values():
        scale = max(float(np.max(np.abs(body.inertia))), 1e-300)
        body.inertia = np.where(np.abs(body.inertia) < _SNAP * scale, 0.0, body.inertia)
    cbi = kin.bodies.index(kin.contact_body)
    anchor, t = place[cbi]
    if anchor is None:
        raise ValueError("the contact is on a link that no joint moves")
    x = portable.chain(_inv(bodies[anchor].frame), t, np.append(np.asarray(kin.spec.contact.xyz, dtype=float), 1.0))
    tree = {bi: body for bi, body in bodies.items() if kin.root_body(bi) == root}
    return tree, x[:3], anchor


# ----------------------------------------------------------------------------- the recursion


def local_applies(kin: ArmKinematics) -> bool:
    """Whether :func:`local_mobility` models ``kin``: spatial, no dependent (mimic) joint, the contact moved by a joint.

    Parameters
    ----------
    kin : ArmKinematics
        A serial model's kinematics, one that
        :func:`impulsekit.modeling.sx.articulated_world.recursion_applies` accepts.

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
    root = kin.root_body(kin.bodies.index(kin.contact_body))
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
