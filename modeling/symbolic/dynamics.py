"""Dynamics in KIC form (DESIGN.md section 3): I* and gravity, and T = I* phi'' + phi'^T P* phi' + gravity.

The body sums that make the inertia matrix and the gravity load from the KICs of
:mod:`~impulsekit.modeling.symbolic.kinematics`, and the inverse and forward dynamics over
named I*, gravity and velocity terms (solved by named LDL^T factors of I*).

Conventions:

* ``I*[j][k] = sum_i m_i G^{c_i}_j . G^{c_i}_k + G^{w_i}_j . I_i^w G^{w_i}_k``.
* ``P*[j][k][l] = sum_i m_i G^{c_i}_j . H^{c_i}_{kl} + G^{w_i}_j . (I_i^w H^{w_i}_{kl}
  + G^{w_i}_k x I_i^w G^{w_i}_l)``, so ``T = I* phi'' + phi'^T P* phi' + gravity``.
  Only the part symmetric in (k, l) enters the dynamics; it equals the Christoffel symbols.
  P* (an n^3 array) and the velocity terms ``phi'^T P* phi'`` are not built here: the export
  makes them in casadi from the translated body KICs (:mod:`impulsekit.modeling.inertia_power`)
  and binds them to the placeholders ``vt_j`` of :meth:`DynamicsModel.dynamics_model`.
* ``gravity`` is the joint load that holds the arm still against gravity,
  ``-sum_i m_i G^{c_i T} g`` (positive where the actuator must push).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from impulsekit.modeling.symbolic.kinematics import ArmKinematics, BodyKin, num
from impulsekit.modeling.symbolic.ladder import Ladder, Vec, dot, is_zero, matvec, scale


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
        P* and velocity terms (:mod:`impulsekit.modeling.inertia_power`).
    """

    inertia: list[list[sp.Expr]]
    gravity: list[sp.Expr]
    body_kics: dict[int, tuple]  # body index -> (G^c, G^w columns, point name)


def body_sums(kin: ArmKinematics) -> BodySums:
    """Sum I* and gravity over the massive bodies of ``kin``, naming them in ``kin.ladder``.

    The sums are those of the module docstring's conventions; each entry is one sympy ``Add``
    of its terms (accumulating with ``+=`` re-flattens the sum at every body: O(n^4)).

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
    inertia: list[list[list]] = [[[] for _ in range(n)] for _ in range(n)]
    grav: list[list] = [[] for _ in range(n)]
    body_kics: dict[int, tuple] = {}
    for bi, b in enumerate(kin.bodies):
        if b.mass <= 0:
            continue
        kin.progress(f"dynamics: body {bi + 1}/{len(kin.bodies)}: {b.chain}/{b.name}")
        body_kics[bi] = _add_body(kin, bi, b, g, inertia, grav)
    kin.progress("dynamics: inertia, gravity")
    # I* is named entry by entry: the impulse model and the dynamics both build on it.
    named = [[None] * n for _ in range(n)]
    for j in range(n):
        for k in range(j, n):
            s = L.define(f"I_{j}_{k}", sp.Add(*inertia[j][k]))
            named[j][k] = named[k][j] = s
    return BodySums(named, [L.define(f"g_{j}", sp.Add(*e)) for j, e in enumerate(grav)], body_kics)


def _add_body(kin: ArmKinematics, bi: int, b: BodyKin, g: Vec, inertia: list, grav: list) -> tuple:
    """Append one body's terms to the lists of ``inertia`` (j <= k) and ``grav`` (in place); return its KICs."""
    L = kin.ladder
    tag = f"{b.chain}_{b.name}".replace("-", "_")
    m = num(b.mass)
    Gc, _ = kin.point_kics(f"c_{tag}", bi, b.com_local, second_order=False)
    idx = [a.index for a in b.ancestors]
    Gw, _ = kin.angular_kics(f"w_{tag}", bi, second_order=False)
    Iw = b.inertia_world
    IwG = {k: L.vec(f"IwG_{tag}_{k}", matvec(Iw, Gw[k])) for k in idx if not is_zero(Gw[k])}
    # m G^c_j named once per column: each I* term is then a dot product of symbols (a number
    # times a sum would make sympy distribute the number over the sum, for every entry)
    mGc = {j: L.vec(f"mG_{tag}_{j}", scale(m, Gc[j])) for j in idx}
    mg = [-m * gr for gr in g]
    for j in idx:
        grav[j].append(dot(Gc[j], mg))
        for k in idx:
            if k < j:
                continue
            inertia[j][k].append(dot(mGc[j], Gc[k]))
            if j in IwG and k in IwG:
                inertia[j][k].append(dot(Gw[j], IwG[k]))
    return (Gc, Gw, f"c_{tag}")
