"""Dynamics in KIC form (docs/math.md): I* and gravity, and T = I* phi'' + phi'^T P* phi' + gravity.

The body sums that make the inertia matrix and the gravity load from the KICs of
:mod:`~impulsekit.modeling.symbolic.kinematics`, and the inverse and forward dynamics over
named I*, gravity and velocity terms (solved by named LDL^T factors of I*).

Conventions:

* ``I*[j][k] = sum_i m_i G^{c_i}_j . G^{c_i}_k + G^{w_i}_j . I_i^w G^{w_i}_k + delta_jk a_j``, a_j the joint's
  armature (reflected rotor inertia, :mod:`~impulsekit.modeling.spec.armature`; constant, so P* has no term of it).
* ``P*[j][k][l] = sum_i m_i G^{c_i}_j . H^{c_i}_{kl} + G^{w_i}_j . (I_i^w H^{w_i}_{kl}
  + G^{w_i}_k x I_i^w G^{w_i}_l)``, so ``T = I* phi'' + phi'^T P* phi' + gravity``.
  Only the part symmetric in (k, l) enters the dynamics; it equals the Christoffel symbols.
  P* (an n^3 array) and the velocity terms ``phi'^T P* phi'`` are not built here: the export
  makes them in casadi from the translated body KICs (:mod:`impulsekit.modeling.sx.inertia_power`)
  and binds them to the placeholders ``vt_j`` of :meth:`DynamicsModel.dynamics_model`.
* ``gravity`` is the joint load that holds the arm still against gravity,
  ``-sum_i m_i G^{c_i T} g`` (positive where the actuator must push).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from impulsekit.modeling.spec.parameters import uses_parameters
from impulsekit.modeling.symbolic.kinematics import ArmKinematics, BodyKin, num
from impulsekit.modeling.symbolic.ladder import ZERO3, Ladder, Vec, add, cross, dot, is_zero, matvec, scale


class DynamicsModel:
    """Inverse and forward dynamics over named I*, gravity and velocity terms; the LDL^T solves of I* they share.

    Needs ``ladder``, ``n``, ``inertia`` (n x n named entries) and ``gravity`` (n); the
    velocity terms phi'^T P* phi' are placeholders bound by the export. The impulse model (:class:`~impulsekit.modeling.symbolic.impulse.ImpulseDynamics`)
    builds on the same factors.
    """

    ladder: Ladder
    n: int

    def ldl(self) -> tuple[list[list], list]:
        """Named LDL^T factors of I* (unit lower L, diagonal D); cached.

        Returns
        -------
        L : list of list of sympy.Expr
            n x n unit lower triangular factor (the strict lower part named ``L_i_j``).
        D : list of sympy.Expr
            The n diagonal entries, named ``D_j``.
        """
        if hasattr(self, "_ldl"):
            return self._ldl
        L, n, A = self.ladder, self.n, self.inertia
        Lf = [[sp.Integer(0)] * n for _ in range(n)]
        E = [[sp.Integer(0)] * n for _ in range(n)]  # E_ik = L_ik D_k, kept to save the products
        D = [sp.Integer(0)] * n
        for j in range(n):
            D[j] = L.define(f"D_{j}", A[j][j] - sp.Add(*[Lf[j][k] * E[j][k] for k in range(j)]))
            for i in range(j + 1, n):
                E[i][j] = L.define(f"E_{i}_{j}", A[i][j] - sp.Add(*[Lf[i][k] * E[j][k] for k in range(j)]))
                Lf[i][j] = L.define(f"L_{i}_{j}", E[i][j] / D[j])
        self._ldl = (Lf, D)
        return self._ldl

    def solve_inertia(self, name: str, b: list) -> tuple[list, list]:
        """x = I*^{-1} b by the named LDL^T factors; also returns y = L^{-1} b (for b^T I*^{-1} b).

        Parameters
        ----------
        name : str
            Prefix of the ladder's names of y and x.
        b : list of sympy.Expr
            The right-hand side, n entries.

        Returns
        -------
        x : list of sympy.Expr
            I*^{-1} b.
        y : list of sympy.Expr
            L^{-1} b, so that ``b^T I*^{-1} b = sum_i y_i^2 / D_i``.
        """
        Lf, D = self.ldl()
        L, n = self.ladder, self.n
        y = []
        for i in range(n):
            y.append(L.define(f"{name}_y_{i}", b[i] - sp.Add(*[Lf[i][k] * y[k] for k in range(i)])))
        x = [None] * n
        for i in reversed(range(n)):
            x[i] = L.define(f"{name}_x_{i}", y[i] / D[i] - sp.Add(*[Lf[k][i] * x[k] for k in range(i + 1, n)]))
        return x, y

    def dynamics_model(self) -> dict:
        """Inverse dynamics T = I* phi'' + phi'^T P* phi' + gravity (eq. 2 without contact), and forward dynamics.

        Returns
        -------
        dict
            ``qd``, ``qdd``, ``tau``: the input symbols (n each); ``velocity_terms``: the
            placeholders ``vt_j`` for phi'^T P* phi' (n; the export binds them to casadi
            expressions in qd); ``torque``: T of (qd, qdd); ``acceleration``:
            phi'' = I*^{-1} (tau - bias) of (qd, tau); ``bias``: phi'^T P* phi' + gravity. Cached.
        """
        if hasattr(self, "_dyn"):
            return self._dyn
        L, n = self.ladder, self.n
        qd = [sp.Symbol(f"qd_{i}", real=True) for i in range(n)]
        qdd = [sp.Symbol(f"qdd_{i}", real=True) for i in range(n)]
        tau = [sp.Symbol(f"tau_{i}", real=True) for i in range(n)]
        vt = [sp.Symbol(f"vt_{j}", real=True) for j in range(n)]
        bias = [L.define(f"bias_{j}", vt[j] + self.gravity[j]) for j in range(n)]
        torque = [sp.Add(*[self.inertia[j][k] * qdd[k] for k in range(n)]) + bias[j] for j in range(n)]
        acc, _ = self.solve_inertia("fd", [tau[j] - bias[j] for j in range(n)])
        self._dyn = dict(qd=qd, qdd=qdd, tau=tau, velocity_terms=vt, torque=torque, acceleration=acc, bias=bias)
        return self._dyn


@dataclass
class BodySums:
    """I* (named entries) and gravity summed over the bodies, with each body's KICs.

    Parameters
    ----------
    inertia : list of list of sympy.Expr
        I*, n x n, each entry named ``I_j_k`` (symmetric).
    gravity : list of sympy.Expr
        The gravity load, n entries (named ``g_j``).
    body_kics : dict of int to tuple
        Body index -> (G^c, G^w columns, point name), for internal impulses and the casadi
        P* and velocity terms (:mod:`impulsekit.modeling.sx.inertia_power`).
    """

    inertia: list[list[sp.Expr]]
    gravity: list[sp.Expr]
    body_kics: dict[int, tuple]  # body index -> (G^c, G^w columns, point name)


def body_sums(kin: ArmKinematics) -> BodySums:
    """I* and gravity of the massive bodies of ``kin``, named in ``kin.ladder``.

    Gravity is summed body by body. I* is not (that is O(n^3) terms): each entry I*_jd, d the
    deeper of the two joints, comes from the composite inertia of the bodies B_d that joint d
    carries, about the origin o_d of its link (:func:`_composite_inertia`): O(n^2) terms.

    Parameters
    ----------
    kin : ArmKinematics
        The kinematics (its bodies' first-order KICs are built here).

    Returns
    -------
    BodySums
        I*, gravity and the massive bodies' KICs.
    """
    L, n = kin.ladder, kin.n
    g = [num(v) for v in kin.spec.gravity]
    grav: list[list] = [[] for _ in range(n)]
    body_kics: dict[int, tuple] = {}
    for bi, b in enumerate(kin.bodies):
        if b.mass <= 0:
            continue
        kin.progress(f"dynamics: body {bi + 1}/{len(kin.bodies)}: {b.chain}/{b.name}")
        body_kics[bi] = _add_body(kin, bi, b, g, grav)
    kin.progress("dynamics: inertia, gravity")
    inertia = _composite_inertia(kin, body_kics)
    for j, arm in enumerate(kin.spec.armatures):  # reflected rotor inertia (impulsekit.modeling.spec.armature): diagonal only
        if arm != 0.0:
            inertia[j][j] = inertia[j][j] + num(arm)
    # I* is named entry by entry: the impulse model and the dynamics both build on it.
    named = [[None] * n for _ in range(n)]
    for j in range(n):
        for k in range(j, n):
            s = L.define(f"I_{j}_{k}", inertia[j][k])
            named[j][k] = named[k][j] = s
    return BodySums(named, [L.define(f"g_{j}", sp.Add(*e)) for j, e in enumerate(grav)], body_kics)


def _add_body(kin: ArmKinematics, bi: int, b: BodyKin, g: Vec, grav: list) -> tuple:
    """Append one body's gravity terms to the lists of ``grav`` (in place); return its KICs."""
    tag = f"{b.chain}_{b.name}".replace("-", "_")
    m = num(b.mass)
    Gc, _ = kin.point_kics(f"c_{tag}", bi, b.com_local, second_order=False)
    Gw, _ = kin.angular_kics(f"w_{tag}", bi, second_order=False)
    mg = [-m * gr for gr in g]
    for a in b.ancestors:
        grav[a.index].append(dot(Gc[a.index], mg))
    return (Gc, Gw, f"c_{tag}")


def _composite_inertia(kin: ArmKinematics, body_kics: dict[int, tuple]) -> list[list]:
    """I*_jd for every joint j inboard of (or at) d, from the bodies B_d carried by d.

    About o_d (the origin of the link joint d carries, on its axis): mass M, first moment
    h = sum m_i r_i and rotational inertia Th = sum I_i^w + m_i (|r_i|^2 E - r_i r_i^T), with
    r_i the lever from o_d to the centre of mass i (the KICs' own levers). With e = o_d - o_j:
    revolute j and d: z_j . Th z_d + (z_j x e) . (z_d x h); revolute j, prismatic d:
    z_d . (z_j x (h + M e)); prismatic j, revolute d: z_j . (z_d x h); both prismatic: M z_j . z_d.
    These equal the body sums of the module docstring term by term.
    """
    L, n = kin.ladder, kin.n
    carrier = {b.joint.index: bi for bi, b in enumerate(kin.bodies) if b.joint is not None}
    carried: dict[int, list[int]] = {d: [] for d in range(n)}
    for bi in sorted(body_kics):
        for a in kin.bodies[bi].ancestors:
            carried[a.index].append(bi)
    out: list[list] = [[sp.Integer(0)] * n for _ in range(n)]
    for d in range(n):
        bd = carrier[d]
        jd = kin.bodies[bd].joint
        if not carried[d]:
            continue
        masses = [kin.bodies[bi].mass for bi in carried[d]]
        # a mass given by parameters stays symbolic; numbers are summed in floats as always (the same bytes)
        M = sp.Add(*[num(m) for m in masses]) if uses_parameters(masses) else num(sum(masses))
        levers = [(num(kin.bodies[bi].mass), kin.point_levers[body_kics[bi][2]][bd], kin.bodies[bi].inertia_world) for bi in carried[d]]
        h = L.vec(f"h_{d}", [sp.Add(*[m * r[c] for m, r, _ in levers]) for c in range(3)])
        if jd.type == "revolute":
            th = [[None] * 3 for _ in range(3)]
            for p in range(3):
                for q in range(p, 3):
                    if p == q:
                        terms = [iw[p][p] + m * sp.Add(*[r[c] * r[c] for c in range(3) if c != p]) for m, r, iw in levers]
                    else:
                        terms = [iw[p][q] - m * r[p] * r[q] for m, r, iw in levers]
                    th[p][q] = th[q][p] = L.define(f"Th_{d}_{p}{q}", sp.Add(*terms))
            thz = L.vec(f"Thz_{d}", matvec(th, jd.z))
            zh = L.vec(f"zh_{d}", cross(jd.z, h))
        origin = kin.levers(f"o{d}", bd, ZERO3)  # o_d - o_j, as sums of link offsets
        for a in kin.bodies[bd].ancestors:
            j = a.index
            e = origin[carrier[j]] if j != d else ZERO3
            if a.type == "revolute" and jd.type == "revolute":
                v = dot(a.z, thz) + (dot(cross(a.z, e), zh) if not is_zero(e) else 0)
            elif a.type == "revolute":
                v = dot(jd.z, cross(a.z, add(h, scale(M, e))))
            elif jd.type == "revolute":
                v = dot(a.z, zh)
            else:
                v = M * dot(a.z, jd.z)
            out[j][d] = out[d][j] = v
    return out
