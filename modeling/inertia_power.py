"""P* and the velocity terms phi'^T P* phi' in casadi, from the translated body KICs (no n^3 array in sympy).

The sympy model stays the source of every body's KICs (the centre-of-mass columns G^{c_i}, the
joint axes z_k that make G^{w_i}, the world inertias I_i^w); this module only contracts them,
with the second-order KICs written by the identities of
:mod:`~impulsekit.modeling.symbolic.kinematics`: ``H^{c}_{kl} = z_a x G^{c}_b`` for the inboard
joint a of (k, l) revolute (else 0), and ``H^{w}_{kl} = z_l x z_k`` for revolute l before k.

* :func:`inertia_power_sx` gives exactly the documented
  ``P*_jkl = sum_i m_i G^{c_i}_j . H^{c_i}_{kl} + G^{w_i}_j . (I_i^w H^{w_i}_{kl} + G^{w_i}_k x I_i^w G^{w_i}_l)``
  (DESIGN.md section 3, non-symmetric part included) as
  ``z_a . Y_bj + (J_d z_j) . (z_l x z_k) + (J_d z_l) . (z_j x z_k)``, with
  ``Y_bj = sum_{i in B_d} m_i G^{c_i}_b x G^{c_i}_j`` and ``J_d = sum_{i in B_d} I_i^w`` over the
  bodies B_d carried by the deepest joint d of (j, k, l): O(n^2) pair quantities and a few
  flops per entry, O(n^3) in all instead of the body sum's O(n^4).
* :func:`velocity_terms_sx` gives ``phi'^T P* phi'`` without P*: per body the drifts
  ``a_c = H^c : phi' phi'`` and ``a_w = H^w : phi' phi'`` by prefix sums along its path (O(n)),
  then ``sum_i G^{c_i T} m_i a_c + G^{w_i T} (I^w a_w + w x I^w w)``: O(n^2) in all.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from impulsekit.modeling.translate import Translator


@dataclass
class BodyTerms:
    """One massive body's translated KICs.

    Parameters
    ----------
    mass : float
        kg.
    path : list of int
        The moving joints carrying the body, inboard first (global joint indices).
    Gc : dict of int to casadi.SX
        Joint index -> the 3 x 1 column G^{c}_k of the centre of mass, world axes (m/rad or 1).
    inertia : casadi.SX
        3 x 3 inertia about the centre of mass, world axes, kg m^2.
    """

    mass: float
    path: list[int]
    Gc: dict[int, ca.SX]
    inertia: ca.SX


@dataclass
class JointAxes:
    """Every moving joint's translated axis and ancestry.

    Parameters
    ----------
    z : list of casadi.SX
        3 x 1 world axis of each joint (unit).
    revolute : list of bool
        Whether each joint is revolute.
    ancestry : list of set of int
        Each joint's ancestors, itself included (the joints whose motion moves its axis' body).
    """

    z: list[ca.SX]
    revolute: list[bool]
    ancestry: list[set[int]]

    @property
    def n(self) -> int:
        """Number of moving joints."""
        return len(self.z)


def translate_terms(arm, tr: Translator) -> tuple[list[BodyTerms], JointAxes]:
    """The massive bodies' KICs and the joint axes of ``arm``, translated by ``tr``.

    Parameters
    ----------
    arm : SymbolicArm
        The symbolic model (its ``bodies``, ``joints`` and ``body_kics``).
    tr : Translator
        The sympy -> casadi translator over the joints.

    Returns
    -------
    bodies : list of BodyTerms
        One per massive body, in body order.
    axes : JointAxes
        The n joint axes, types and ancestries.
    """
    vec = lambda v: ca.vertcat(*[tr(e) for e in v])  # noqa: E731
    n = arm.n
    z = [None] * n
    rev = [False] * n
    ancestry: list[set[int]] = [set() for _ in range(n)]
    for b in arm.bodies:
        if b.joint is not None:
            j = b.joint.index
            z[j] = vec(b.joint.z)
            rev[j] = b.joint.type == "revolute"
            ancestry[j] = {a.index for a in b.ancestors}
    bodies = []
    for bi, (Gc, _, _) in sorted(arm.body_kics.items()):
        b = arm.bodies[bi]
        path = [a.index for a in b.ancestors]
        bodies.append(BodyTerms(float(b.mass), path, {k: vec(Gc[k]) for k in path}, tr.matrix(b.inertia_world)))
    return bodies, JointAxes(z, rev, ancestry)


def _carried(bodies: list[BodyTerms], n: int) -> list[list[int]]:
    """For each joint d, the bodies it carries (B_d)."""
    out: list[list[int]] = [[] for _ in range(n)]
    for i, b in enumerate(bodies):
        for d in b.path:
            out[d].append(i)
    return out


def _deepest(axes: JointAxes, js) -> int | None:
    """The joint of ``js`` that all the others are ancestors of (None: they are not on one path)."""
    d = max(js, key=lambda j: len(axes.ancestry[j]))
    return d if all(j in axes.ancestry[d] for j in js) else None


def inertia_power_sx(bodies: list[BodyTerms], axes: JointAxes) -> ca.SX:
    """P* flattened, n x n^2, entry (j, k*n + l) = P*_jkl (the module docstring's formula).

    Parameters
    ----------
    bodies : list of BodyTerms
        The massive bodies (:func:`translate_terms`).
    axes : JointAxes
        The joint axes.

    Returns
    -------
    casadi.SX, shape (n, n*n)
        The inertia power array; kg m^2, kg m or kg by joint types.
    """
    n, z, rev = axes.n, axes.z, axes.revolute
    carried = _carried(bodies, n)
    pairs = {(p, q): _deepest(axes, (p, q)) for p in range(n) for q in range(n)}
    Y: dict[tuple[int, int], ca.SX] = {}  # Y_pq = sum_{i in B_d} m_i Gc_p x Gc_q, d the deeper of p, q
    for (p, q), d in pairs.items():
        if d is None or p >= q or not carried[d]:
            continue
        y = sum((b.mass * ca.cross(b.Gc[p], b.Gc[q]) for b in (bodies[i] for i in carried[d])), ca.SX.zeros(3, 1))
        Y[p, q] = y
        Y[q, p] = -y
    J = [sum((bodies[i].inertia for i in carried[d]), ca.SX.zeros(3, 3)) for d in range(n)]
    U: dict[tuple[int, int], ca.SX] = {}  # U_dp = J_d z_p
    C: dict[tuple[int, int], ca.SX] = {}  # C_pq = z_p x z_q
    for (p, q), d in pairs.items():
        if d is not None and rev[p] and rev[q]:
            U[d, p] = J[d] @ z[p]
            U[d, q] = J[d] @ z[q]
            if p != q:
                C[p, q] = ca.cross(z[p], z[q])
    out = ca.SX(n, n * n)
    for j in range(n):
        for k in range(n):
            for l in range(n):
                d = _deepest(axes, (j, k, l))
                if d is None or not carried[d]:
                    continue
                a, b = (k, l) if len(axes.ancestry[k]) <= len(axes.ancestry[l]) else (l, k)
                terms = []
                if rev[a] and b != j:
                    terms.append(ca.dot(z[a], Y[b, j]))
                if rev[j] and rev[k] and rev[l]:
                    if l < k:
                        terms.append(ca.dot(U[d, j], C[l, k]))
                    if j != k:
                        terms.append(ca.dot(U[d, l], C[j, k]))
                if terms:
                    out[j, k * n + l] = sum(terms[1:], terms[0])
    return out


def velocity_terms_sx(bodies: list[BodyTerms], axes: JointAxes, qd: ca.SX) -> ca.SX:
    """phi'^T P* phi' (n): the velocity-product joint loads, without P* (the module docstring).

    Parameters
    ----------
    bodies : list of BodyTerms
        The massive bodies (:func:`translate_terms`).
    axes : JointAxes
        The joint axes.
    qd : casadi.SX, shape (n, 1)
        The joint velocities, rad/s or m/s (any SX expression, e.g. G_a^phi qd_a).

    Returns
    -------
    casadi.SX, shape (n, 1)
        ``sum_kl P*_jkl qd_k qd_l``, N m or N.
    """
    n, z, rev = axes.n, axes.z, axes.revolute
    out = [ca.SX(0)] * n
    for b in bodies:
        ac = ca.SX.zeros(3, 1)  # H^c : qd qd = sum_a qd_a z_a x (qd_a G_a + 2 sum_{b after a} qd_b G_b)
        after = ca.SX.zeros(3, 1)
        for p in reversed(b.path):
            upto = after + qd[p] * b.Gc[p]
            if rev[p]:
                ac += qd[p] * ca.cross(z[p], after + upto)
            after = upto
        aw = ca.SX.zeros(3, 1)  # H^w : qd qd = sum_{l < k} qd_k qd_l z_l x z_k
        w = ca.SX.zeros(3, 1)
        for k in sorted(b.path):
            if rev[k]:
                wk = qd[k] * z[k]
                aw += ca.cross(w, wk)
                w += wk
        Iw = b.inertia @ w
        tau = b.inertia @ aw + ca.cross(w, Iw)
        f = b.mass * ac
        for j in b.path:
            out[j] += ca.dot(b.Gc[j], f) + (ca.dot(z[j], tau) if rev[j] else 0)
    return ca.vertcat(*out)
