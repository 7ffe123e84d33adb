"""P* and the velocity terms phi'^T P* phi' in casadi, from the translated body KICs (no n^3 array in sympy).

The sympy model stays the source of every body's KICs (the centre-of-mass columns G^{c_i}, the
joint axes z_k that make G^{w_i}, the world inertias I_i^w); this module only contracts them,
with the second-order KICs written by the identities of
:mod:`~impulsekit.modeling.symbolic.kinematics`: ``H^{c}_{kl} = z_a x G^{c}_b`` for the inboard
joint a of (k, l) revolute (else 0), and ``H^{w}_{kl} = z_l x z_k`` for revolute l before k.

* :func:`inertia_power_sx` gives exactly the documented
  ``P*_jkl = sum_i m_i G^{c_i}_j . H^{c_i}_{kl} + G^{w_i}_j . (I_i^w H^{w_i}_{kl} + G^{w_i}_k x I_i^w G^{w_i}_l)``
  (docs/math.md, non-symmetric part included) as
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

from impulsekit.modeling.spec.parameters import Param
from impulsekit.modeling.sx.translate import Translator
from impulsekit.modeling.symbolic.kinematics import num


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
        bodies.append(BodyTerms(tr(num(b.mass)) if isinstance(b.mass, Param) else float(b.mass), path, {k: vec(Gc[k]) for k in path}, tr.matrix(b.inertia_world)))
    return bodies, JointAxes(z, rev, ancestry)


def _carried(bodies: list[BodyTerms], n: int) -> list[list[int]]:
    """For each joint d, the bodies it carries (B_d)."""
    out: list[list[int]] = [[] for _ in range(n)]
    for i, b in enumerate(bodies):
        for d in b.path:
            out[d].append(i)
    return out


class _Pairs:
    """The O(n^2) pair quantities of P*, each column block built by one casadi call per joint."""

    def __init__(self, bodies: list[BodyTerms], axes: JointAxes):
        n, z = axes.n, axes.z
        self.n, self.z, self.rev = n, z, axes.revolute
        self.anc = [sorted(a - {d}) for d, a in enumerate(axes.ancestry)]  # strict ancestors, inboard first
        self.desc = [[j for j in range(n) if d in axes.ancestry[j] and j != d] for d in range(n)]  # strict descendants
        self.at = [{p: c for c, p in enumerate(a)} for a in self.anc]
        carried = _carried(bodies, n)
        G = [ca.horzcat(*[b.Gc.get(k, ca.SX(3, 1)) for k in range(n)]) for b in bodies]
        self.Y = []  # Y[d][:, c] = sum_{i in B_d} m_i Gc_p x Gc_d for p = anc[d][c]
        self.U = []  # U[d][:, c] = J_d z_p for p = (anc[d] + [d])[c], J_d = sum_{i in B_d} I_i^w
        for d in range(n):
            cols, y, J = self.anc[d], ca.SX(3, len(self.anc[d])), ca.SX(3, 3)
            for i in carried[d]:
                if cols:
                    y += bodies[i].mass * ca.cross(G[i][:, cols], ca.repmat(G[i][:, d], 1, len(cols)))
                J += bodies[i].inertia
            self.Y.append(y)
            self.U.append(J @ ca.horzcat(*[z[p] for p in cols + [d]]))
        # R[l][:, c] = (J_j z_l) x z_j for j = desc[l][c]
        self.R = [ca.horzcat(*[ca.cross(self.U[j][:, self.at[j][l]], z[j]) for j in self.desc[l]]) if self.desc[l] else None
                  for l in range(n)]  # fmt: skip

    def u(self, d: int, p: int) -> ca.SX:
        """J_d z_p for p = d or an ancestor of d."""
        return self.U[d][:, len(self.anc[d]) if p == d else self.at[d][p]]

    def y(self, b: int, j: int) -> ca.SX:
        """Y_bj = sum m_i Gc_b x Gc_j over the bodies carried by the deeper of b, j (j != b, related)."""
        return -self.Y[b][:, self.at[b][j]] if j in self.at[b] else self.Y[j][:, self.at[j][b]]


def inertia_power_sx(bodies: list[BodyTerms], axes: JointAxes) -> ca.SX:
    """P* flattened, n x n^2, entry (j, k*n + l) = P*_jkl (the module docstring's formula).

    Each column (k, l) is one vector over j: for j inboard of (or at) the deeper joint b of
    (k, l) the bodies are B_b, for j outboard of b they are B_j.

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
    P = _Pairs(bodies, axes)
    # per deeper joint b: Y_bj and J_d z_j (d the deeper of j, b) as 3 x n blocks over the related j
    related = [P.anc[b] + [b] + P.desc[b] for b in range(n)]
    Yb = [ca.horzcat(*[P.y(b, j) if j != b else ca.SX(3, 1) for j in related[b]]) for b in range(n)]
    Ub = [ca.horzcat(*[(P.u(b, j) if j not in P.desc[b] else P.u(j, j)) if rev[j] else ca.SX(3, 1) for j in related[b]]) for b in range(n)]
    cols = []
    for k in range(n):
        for l in range(n):
            col = ca.SX(n, 1)
            if l in P.at[k] or l == k:
                a, b = l, k
            elif k in P.at[l]:
                a, b = k, l
            else:
                cols.append(col)
                continue
            vals = ca.SX(1, len(related[b]))
            if rev[a]:
                vals += z[a].T @ Yb[b]
            if rev[k] and rev[l]:
                if l < k:
                    vals += ca.cross(z[l], z[k]).T @ Ub[b]
                inner = [j for j in P.anc[b] + [b] if rev[j] and j != k]  # d = b: z_j . (z_k x J_b z_l)
                if inner:
                    w = ca.cross(z[k], P.u(b, l))
                    vals[:, [related[b].index(j) for j in inner]] += w.T @ ca.horzcat(*[z[j] for j in inner])
                outer = [c for c, j in enumerate(P.desc[l]) if j in P.desc[b] and rev[j]]  # d = j: z_k . (J_j z_l x z_j)
                if outer:
                    vals[:, [related[b].index(P.desc[l][c]) for c in outer]] += z[k].T @ P.R[l][:, outer]
            col[related[b], :] = vals.T
            cols.append(col)
    return ca.horzcat(*cols)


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
