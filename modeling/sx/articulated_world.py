"""The impulse by the articulated-body recursion: O(n) in casadi from the KIC model's own link quantities.

The impulse needs only the scalar mobility ``n^T G I*^-1 G^T n`` (eqs. 12, 19) and, for the
joint velocity jump (eq. 6), ``I*^-1 G^T n``. Both follow from the articulated-body algorithm
(Featherstone, *Rigid Body Dynamics Algorithms*, ch. 7) at zero velocity and gravity with the
force ``d`` applied at the contact point and no joint torque:

* backward pass, leaves to base: the articulated inertia ``I^A`` and force ``f^A`` of each body,
  ``U = I^A S``, ``D = S^T U``, ``u = S^T f^A``; the parent receives ``I^A - U U^T / D`` and
  ``f^A - U u / D``. Then ``d^T G I*^-1 G^T d = sum_i u_i^2 / D_i`` (the ABA is the
  ``L^T D L`` factorisation of I* over the tree, so no forward pass is needed for the scalar);
* forward pass, base to leaves: ``phi''_i = (u_i - U_i^T a_parent) / D_i``,
  ``a_i = a_parent + S_i phi''_i``, which is ``I*^-1 G^T d``.

Everything is in world axes with spatial vectors referred to the world origin (Plücker
coordinates ``[w; v_O]``, so no transforms are needed between bodies): a revolute joint through
the point p with axis z has ``S = [z; p x z]``, a prismatic one ``S = [0; z]``; a body of mass m,
centre of mass c and inertia I_c has ``[[I_c + m (|c|^2 1 - c c^T), m [c]x], [m [c]x^T, m 1]]``;
the force d at the contact point x is ``[x x d; d]``. Planar models use the three-component
form ``[w_z; v_x; v_y]`` with each subtree referred to its body's origin instead: a revolute
joint's S is then ``[+-1, 0, 0]``, U, D and u are entries of I^A and f^A, and moving to the
parent shifts them by the link offset (no absolute positions). The link quantities (rotation, origins, centres of mass, world
inertias, joint axes) are the sympy kinematics of
:class:`~impulsekit.modeling.symbolic.kinematics.ArmKinematics`, translated by the model's
:class:`~impulsekit.modeling.sx.translate.Translator`, so the recursion shares its trigonometry
and frames with every other generated function.

:func:`choose_forms` builds the ``impulse``, ``impulse_vector`` and ``effective_mass`` entries of
a serial model both ways (this recursion and the LDL^T of the explicit I*), for a spatial model
the two scalar entries also by the body-frame recursion of
:mod:`impulsekit.modeling.sx.articulated_body`, and keeps, entry by entry, the one with fewer
casadi instructions (ties keep the earlier of LDL^T, this recursion, body frames); the choice is
recorded as the entry's ``form``. Closed chains keep the LDL^T of their reduced I* (the
recursion would need the closure constraint's multipliers), and so does any model
:func:`recursion_applies` rejects.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from impulsekit.modeling.sx.articulated_body import FORM_LOCAL, local_applies, local_mobility
from impulsekit.modeling.sx.translate import Translator
from impulsekit.modeling.symbolic.kinematics import ArmKinematics, BodyKin

FORM_ARTICULATED = "articulated_body"
"""The ``form`` of an entry evaluated by the articulated-body recursion (:func:`articulated_impulse`)."""
FORM_LDL = "ldl"
"""The ``form`` of an entry evaluated by the LDL^T factors of the explicit I*."""
FORMS_BY_FUNCTION = ("impulse", "impulse_vector", "effective_mass")
"""The generated functions that may take another form than the LDL^T."""
LOCAL_FUNCTIONS = ("impulse", "effective_mass")
"""The scalar entries that may take :data:`FORM_LOCAL` (the body-frame recursion has no forward pass)."""


@dataclass
class ArticulatedImpulse:
    """The mobility and the joint response of a unit-free contact force, by the articulated-body recursion.

    Parameters
    ----------
    mobility : casadi.SX
        ``d^T G I*^-1 G^T d / |d|^2``, 1/kg (the arm's inverse effective mass along n = d/|d|).
    response : casadi.SX, shape (n, 1)
        ``I*^-1 G^T d``, rad/(s N s) or m/(s N s) per unit of d; zero for joints of chains the
        contact is not on.
    d_sq : casadi.SX
        ``|d|^2``.
    """

    mobility: ca.SX
    response: ca.SX
    d_sq: ca.SX


# ----------------------------------------------------------------------------- spatial quantities


def _vec(tr: Translator, v) -> list:
    return [tr(e) for e in v]


def _cross(a: list, b: list) -> list:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _body_inertia(tr: Translator, b: BodyKin, planar: bool) -> list | None:
    """The body's spatial inertia about the world origin, world axes (None: massless)."""
    if b.mass <= 0 or b.inertia_world is None:
        return None
    m = float(b.mass)
    c = _vec(tr, b.com)
    mc = [m * x for x in c]
    if planar:
        izz = tr(b.inertia_world[2][2])
        return [[izz + mc[0] * c[0] + mc[1] * c[1], -mc[1], mc[0]], [-mc[1], m, 0.0], [mc[0], 0.0, m]]
    ic = [_vec(tr, row) for row in b.inertia_world]
    out = [[0.0] * 6 for _ in range(6)]
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        out[i][i] = ic[i][i] + (mc[j] * c[j] + mc[k] * c[k])
        for j2 in range(i + 1, 3):
            out[i][j2] = out[j2][i] = ic[i][j2] - mc[i] * c[j2]
        out[3 + i][3 + i] = m
    skew = [[0.0, -mc[2], mc[1]], [mc[2], 0.0, -mc[0]], [-mc[1], mc[0], 0.0]]  # m [c]x
    for i in range(3):
        for j in range(3):
            out[i][3 + j] = out[3 + j][i] = skew[i][j]
    return out


def _motion(tr: Translator, b: BodyKin, planar: bool) -> list:
    """The joint's motion subspace S carrying body ``b``: ``[z; p x z]`` (revolute) or ``[0; z]``."""
    z = _vec(tr, b.joint.z)
    if b.joint.type == "revolute":
        p = _vec(tr, b.origin)  # a revolute joint's point is the carried body's origin
        if planar:
            s = z[2]
            return [s, s * p[1], -(s * p[0])]
        return z + _cross(p, z)
    return [0.0, z[0], z[1]] if planar else [0.0, 0.0, 0.0] + z


def _contact_force(tr: Translator, kin: ArmKinematics, d: ca.SX, planar: bool) -> list:
    """The force d at the contact point x as a spatial force about the world origin, ``[x x d; d]``."""
    x = _vec(tr, kin.contact_point)
    if planar:
        return [x[0] * d[1] - x[1] * d[0], d[0], d[1]]
    f = [d[0], d[1], d[2]]
    return _cross(x, f) + f


def _add_sym(a: list | None, b: list) -> list:
    if a is None:
        return [row[:] for row in b]
    k = len(b)
    return [[a[i][j] + b[i][j] for j in range(k)] for i in range(k)]


def _matvec(a: list, s: list) -> list:
    k = len(s)
    out = []
    for i in range(k):
        acc = 0.0
        for j in range(k):
            acc = acc + a[i][j] * s[j]
        out.append(acc)
    return out


def _dot(a: list, b: list):
    acc = 0.0
    for x, y in zip(a, b):
        acc = acc + x * y
    return acc


# ----------------------------------------------------------------------------- the recursion


@dataclass
class _Joint:
    S: list
    U: list
    D: object
    u: object  # S^T f^A (0.0 when no force reaches the joint)


def _backward(kin: ArmKinematics, tr: Translator, d: ca.SX, bodies: list[int]) -> dict[int, _Joint]:
    """Leaves to base over ``bodies`` (one tree, parents before children): U, D, u of every moving joint."""
    planar = kin.spec.planar
    inertia: dict[int, list | None] = {bi: _body_inertia(tr, kin.bodies[bi], planar) for bi in bodies}
    force: dict[int, list | None] = {bi: None for bi in bodies}
    contact = kin.bodies.index(kin.contact_body)
    force[contact] = _contact_force(tr, kin, d, planar)
    joints: dict[int, _Joint] = {}
    for bi in reversed(bodies):
        b = kin.bodies[bi]
        ia, fa, parent = inertia[bi], force[bi], b.parent
        if b.joint is None:  # a fixed joint: the body moves with its parent
            if parent is not None:
                if ia is not None:
                    inertia[parent] = _add_sym(inertia[parent], ia)
                if fa is not None:
                    force[parent] = fa if force[parent] is None else [x + y for x, y in zip(force[parent], fa)]
            continue
        S = _motion(tr, b, planar)
        if ia is None:  # nothing outboard has mass: the joint moves freely, I* would be singular
            ia = [[0.0] * len(S) for _ in S]
        U = _matvec(ia, S)
        D = _dot(S, U)
        u = _dot(S, fa) if fa is not None else 0.0
        joints[bi] = _Joint(S, U, D, u)
        if parent is None:
            continue
        inv_d = 1 / D
        Ud = [x * inv_d for x in U]
        k = len(S)
        art = [[None] * k for _ in range(k)]
        for i in range(k):
            for j in range(i, k):
                art[i][j] = art[j][i] = ia[i][j] - U[i] * Ud[j]
        inertia[parent] = _add_sym(inertia[parent], art)
        if fa is not None:
            fp = [fa[i] - Ud[i] * u for i in range(k)]
            force[parent] = fp if force[parent] is None else [x + y for x, y in zip(force[parent], fp)]
    return joints


def _planar_body_inertia(tr: Translator, b: BodyKin) -> list | None:
    """Planar: the body's inertia about its own origin, world axes, ``[w_z; v_x; v_y]`` (None: massless)."""
    if b.mass <= 0 or b.inertia_world is None:
        return None
    m = float(b.mass)
    lc = [tr(b.com_local[0]), tr(b.com_local[1])]
    mlc = [m * lc[0], m * lc[1]]
    a = tr(b.inertia_world[2][2]) + (mlc[0] * lc[0] + mlc[1] * lc[1])
    return [[a, -mlc[1], mlc[0]], [-mlc[1], m, 0.0], [mlc[0], 0.0, m]]


def _planar_shift(ia: list, r: list) -> list:
    """A planar spatial inertia about point P, re-referred to Q = P - r (T^T I T, v_P = v_Q + w z x r)."""
    tdot = lambda v: v[1] * r[0] - v[0] * r[1]  # noqa: E731  t . v with t = z x r = (-r_y, r_x)
    a, b, c = ia[0][0], [ia[0][1], ia[0][2]], [[ia[1][1], ia[1][2]], [ia[2][1], ia[2][2]]]
    ct = [c[0][1] * r[0] - c[0][0] * r[1], c[1][1] * r[0] - c[0][1] * r[1]]  # C t
    b2 = [b[0] + ct[0], b[1] + ct[1]]
    a2 = a + tdot(b) + tdot(b2)
    return [[a2, b2[0], b2[1]], [b2[0], c[0][0], c[0][1]], [b2[1], c[0][1], c[1][1]]]


def _planar_backward(kin: ArmKinematics, tr: Translator, d: ca.SX, bodies: list[int]) -> tuple[dict, dict, dict]:
    """Planar, each subtree referred to its body's origin: U, D, u of every moving joint, the signs and offsets.

    A revolute joint's S about its body's origin is ``[s, 0, 0]`` (s = +-1, the axis sign): its
    ``U`` is the first column of I^A, ``D`` its first entry and ``u`` the moment, taken here with
    s = 1; ``signs`` holds s for the joint velocity. Moving to the parent's origin shifts I^A and
    f^A by the body's offset r (``_planar_shift``; the moment gains ``t . f``).
    """
    inertia = {bi: _planar_body_inertia(tr, kin.bodies[bi]) for bi in bodies}
    force: dict[int, list | None] = {bi: None for bi in bodies}
    contact = kin.bodies.index(kin.contact_body)
    lever = kin.point_levers["x"][contact]  # contact point - contact body origin, world axes
    lx = [tr(lever[0]), tr(lever[1])]
    force[contact] = [lx[0] * d[1] - lx[1] * d[0], d[0], d[1]]
    joints, signs, offsets = {}, {}, {}
    for bi in reversed(bodies):
        b = kin.bodies[bi]
        ia, fa = inertia[bi], force[bi]
        if b.joint is not None:
            if ia is None:
                ia = [[0.0] * 3 for _ in range(3)]
            if b.joint.type == "revolute":
                S, signs[bi] = [1.0, 0.0, 0.0], tr(b.joint.z[2])
            else:
                z = _vec(tr, b.joint.z)
                S, signs[bi] = [0.0, z[0], z[1]], 1.0
            U = _matvec(ia, S)
            D = _dot(S, U)
            u = _dot(S, fa) if fa is not None else 0.0
            joints[bi] = _Joint(S, U, D, u)
            if b.parent is None:
                continue
            if S[0] == 0.0:  # prismatic: the general rank-one update
                inv_d = 1 / D
                Ud = [x * inv_d for x in U]
                ia = [[ia[i][j] - U[i] * Ud[j] for j in range(3)] for i in range(3)]
                fa = [fa[i] - Ud[i] * u for i in range(3)] if fa is not None else None
            else:  # revolute: nothing rotational is left about the joint, C - b b^T / a
                Ud = [U[1] / D, U[2] / D]
                cxy = ia[1][2] - U[1] * Ud[1]
                ia = [[0.0, 0.0, 0.0], [0.0, ia[1][1] - U[1] * Ud[0], cxy], [0.0, cxy, ia[2][2] - U[2] * Ud[1]]]
                fa = [0.0, fa[1] - Ud[0] * u, fa[2] - Ud[1] * u] if fa is not None else None
        if b.parent is None:
            continue
        r = [tr(b.offset[0]), tr(b.offset[1])]
        offsets[bi] = r
        if ia is not None:
            inertia[b.parent] = _add_sym(inertia[b.parent], _planar_shift(ia, r))
        if fa is not None:
            fs = [fa[0] + (fa[2] * r[0] - fa[1] * r[1]), fa[1], fa[2]]
            force[b.parent] = fs if force[b.parent] is None else [x + y for x, y in zip(force[b.parent], fs)]
    return joints, signs, offsets


def articulated_impulse(kin: ArmKinematics, tr: Translator, d: ca.SX, response: bool = True) -> ArticulatedImpulse:
    """The mobility along d, and ``I*^-1 G^T d``, by the articulated-body recursion (serial chains and trees).

    Parameters
    ----------
    kin : ArmKinematics
        The model's kinematics (its bodies' frames, centres of mass, world inertias, joint axes
        and the contact point, world axes); its ``ladder`` names are translated through ``tr``.
    tr : Translator
        Translates the kinematics' sympy expressions, the joint symbols bound to the posture.
    d : casadi.SX, shape (m, 1)
        The direction (need not be unit), base frame; m = 2 (planar) or 3.
    response : bool, optional
        Also run the forward pass for ``I*^-1 G^T d`` (default); False leaves ``response``
        zero (the scalar needs only the backward pass).

    Returns
    -------
    ArticulatedImpulse
        ``mobility`` (1/kg), ``response`` (n entries) and ``d_sq``.

    Raises
    ------
    ValueError
        The bodies are not ordered parents first (the recursion's assumption).
    """
    for bi, b in enumerate(kin.bodies):
        if b.parent is not None and b.parent >= bi:
            raise ValueError(f"body {b.chain}/{b.name} comes before its parent: the recursion needs parents first")
    root = kin.root_body(kin.bodies.index(kin.contact_body))
    bodies = [bi for bi in range(len(kin.bodies)) if kin.root_body(bi) == root]
    if kin.spec.planar:
        joints, signs, offsets = _planar_backward(kin, tr, d, bodies)
    else:
        joints, signs, offsets = _backward(kin, tr, d, bodies), {}, {}
    d_sq = _dot([d[r] for r in range(d.shape[0])], [d[r] for r in range(d.shape[0])])
    total = 0.0
    for bi in bodies:  # inboard first, as the LDL^T form sums
        jt = joints.get(bi)
        if jt is not None:
            total = total + jt.u * jt.u / jt.D
    out = ca.SX.zeros(kin.n, 1)
    if response:
        accel: dict[int, list | None] = {}
        for bi in bodies:
            b = kin.bodies[bi]
            ap = accel[b.parent] if b.parent is not None else None
            if ap is not None and bi in offsets:  # planar: the parent's acceleration at this body's origin
                r = offsets[bi]
                ap = [ap[0], ap[1] - ap[0] * r[1], ap[2] + ap[0] * r[0]]
            jt = joints.get(bi)
            if jt is None:
                accel[bi] = ap
                continue
            num = jt.u - _dot(jt.U, ap) if ap is not None else jt.u
            qdd = num / jt.D
            out[b.joint.index] = qdd * signs.get(bi, 1.0)
            step = [s * qdd for s in jt.S]
            accel[bi] = step if ap is None else [x + y for x, y in zip(ap, step)]
    return ArticulatedImpulse(total / d_sq, out, d_sq)


# ----------------------------------------------------------------------------- the choice of form


def recursion_applies(kin: ArmKinematics) -> bool:
    """Whether :func:`articulated_impulse` models ``kin``: one independent revolute or prismatic coordinate per moving joint.

    Anything else (a joint driven by another's coordinate, a joint type without a single
    motion axis) keeps the LDL^T form, which holds for any I*.

    Parameters
    ----------
    kin : ArmKinematics
        The serial model's kinematics.

    Returns
    -------
    bool
        True when every body's joint is revolute or prismatic and the joint indices are
        ``0 .. n-1``, each carried by exactly one body, parents listed before children.
    """
    moving = [b.joint for b in kin.bodies if b.joint is not None]
    if any(j.type not in ("revolute", "prismatic") for j in moving):
        return False
    if sorted(j.index for j in moving) != list(range(kin.n)):
        return False
    return all(b.parent is None or b.parent < bi for bi, b in enumerate(kin.bodies))


def _articulated_outputs(name: str, art: ArticulatedImpulse, sym: dict, outs: list) -> list:
    """The outputs of entry ``name`` (same names, units and formulas as the LDL^T form) over the recursion."""
    d, e, inv_mc = sym["direction"], sym["restitution"], sym["workpiece_inverse_mass"]
    mob = art.mobility
    denom = mob + inv_mc
    if name == "impulse":
        values = [(1 + e) * sym["speed"] / denom, mob]
    elif name == "effective_mass":
        values = [1 / mob, mob]
    else:  # impulse_vector: eq. (12) and the joint velocity jump of eq. (6)
        inv_norm = 1 / ca.sqrt(art.d_sq)
        nh = d * inv_norm
        coef = -(1 + e) * ca.dot(sym["velocity"] - sym["object_velocity"], nh) / denom
        values = [coef * nh, coef * inv_norm * art.response]
    if len(values) != len(outs):
        raise ValueError(f"{name}: the articulated-body form has {len(values)} outputs, the table {len(outs)}")
    return [(label, v, unit) for (label, _, unit), v in zip(outs, values)]


def _instructions(name: str, ins: list, outs: list) -> int:
    f = ca.Function(name, [x for _, x, _ in ins], [ca.SX(y) if not isinstance(y, ca.SX) else y for _, y, _ in outs], {"cse": True})
    return int(f.n_instructions())


def choose_forms(kin: ArmKinematics | None, tr: Translator | None, sym: dict, table: list) -> list:
    """The function table with each of :data:`FORMS_BY_FUNCTION` in its cheaper form, and that form recorded.

    For a serial model, the ``impulse``, ``impulse_vector`` and ``effective_mass`` rows are built
    both over the LDL^T factors of I* (the table's own outputs) and by :func:`articulated_impulse`;
    for a spatial one (:func:`~impulsekit.modeling.sx.articulated_body.local_applies`) the rows of
    :data:`LOCAL_FUNCTIONS` also by
    :func:`~impulsekit.modeling.sx.articulated_body.local_mobility`. Each keeps the form whose
    casadi function (``cse``) has the fewest instructions, the earlier candidate on a tie
    (LDL^T, world axes, body frames), so the choice is deterministic. Those rows gain a fourth
    element, the form (:data:`FORM_LDL`, :data:`FORM_ARTICULATED` or
    :data:`~impulsekit.modeling.sx.articulated_body.FORM_LOCAL`). ``kin=None`` (a closed chain, whose table is
    over its reduced I*) only records :data:`FORM_LDL`.

    Parameters
    ----------
    kin : ArmKinematics or None
        The serial model's kinematics; None for a closed chain.
    tr : Translator or None
        Its translator, the joint symbols bound to the posture input.
    sym : dict of str to casadi.SX
        The functions' inputs by role: ``direction`` (m), ``speed``, ``restitution``,
        ``workpiece_inverse_mass``, ``velocity`` and ``object_velocity`` (m each).
    table : list of tuple
        ``(name, inputs, outputs)`` rows (:func:`impulsekit.modeling.sx.functions.function_table`).

    Returns
    -------
    list of tuple
        The same rows, those of :data:`FORMS_BY_FUNCTION` as ``(name, inputs, outputs, form)``.
    """
    # the recursions sum link inertias only: a model with armature keeps the LDL^T form over its I*
    serial = kin is not None and recursion_applies(kin) and not any(kin.spec.armatures)
    art = articulated_impulse(kin, tr, sym["direction"]) if serial else None
    local = None
    if serial and local_applies(kin):  # the scalar entries may also take the body-frame recursion
        local = ArticulatedImpulse(local_mobility(kin, tr, sym["direction"]), ca.SX.zeros(kin.n, 1), art.d_sq)
    out = []
    for row in table:
        name, ins, outs = row
        if name not in FORMS_BY_FUNCTION:
            out.append(row)
            continue
        form = FORM_LDL
        candidates = [(FORM_ARTICULATED, art)] if art is not None else []
        if local is not None and name in LOCAL_FUNCTIONS:
            candidates.append((FORM_LOCAL, local))
        best = _instructions(name, ins, outs) if candidates else 0
        for cand_form, cand in candidates:
            alt = _articulated_outputs(name, cand, sym, outs)
            count = _instructions(name, ins, alt)
            if count < best:
                outs, form, best = alt, cand_form, count
        out.append((name, ins, outs, form))
    return out
