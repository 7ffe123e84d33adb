"""The impulse model (eqs. 6, 12, 19) over named I* and G^{v_I}, and the internal impulses at the joints.

Frictionless rigid impact with the workpiece's effective mass (DESIGN.md section 3):
``F~_I = -(1+e) (v_I - v_c)^T n / (n^T (G I*^{-1} G^T + M_c^{-1}) n) n`` (eq. 12), its
magnitude for v_I = |v_I| n (eq. 19) and the joint velocity jump ``I*^{-1} G^T F~_I`` (eq. 6),
by the LDL^T factors of :class:`~impulsekit.modeling.symbolic.dynamics.DynamicsModel`.
The internal impulses follow from the momentum change of the bodies outboard of each joint.
"""

from __future__ import annotations

import sympy as sp

from impulsekit.modeling.symbolic.dynamics import DynamicsModel
from impulsekit.modeling.symbolic.kinematics import num
from impulsekit.modeling.symbolic.ladder import ZERO3, add, cross, is_zero, matvec, scale, sub


class ImpulseDynamics(DynamicsModel):
    """The impulse model (eqs. 6, 12, 19) and the dynamics, over named I*, gravity and G^{v_I}.

    Shared by the serial model (over all joints) and the reduced model of a closed chain
    (over the independent joints). Needs ``ladder``, ``n``, ``m``, ``inertia`` (n x n named
    entries), ``gravity`` (n) and ``contact_jacobian()``.
    """

    m: int

    def impulse_model(self) -> dict[str, sp.Expr]:
        """Eqs. (12), (19) and (6) in sympy, with their inputs as symbols.

        Inputs: ``direction`` d (m, need not be unit), ``speed`` |v_I|, ``restitution`` e,
        ``workpiece_inverse_mass`` 1/M_c (0: a rigid wall), ``velocity`` v_I,
        ``object_velocity`` v_c. Outputs: ``impulse`` F_imp (eq. 19, with the (1+e) of
        eq. 12, non-negative), ``mobility`` n^T G I*^{-1} G^T n (the arm's inverse
        effective mass along n), ``impulse_vector`` F~_I on the arm (eq. 12; the workpiece
        receives -F~_I) and ``velocity_jump`` d phi' (eq. 6).

        Returns
        -------
        dict of str to sympy.Expr
            The input symbols ``d``, ``v``, ``vc`` (m each), ``speed``, ``restitution``, ``inv_mc``;
            the outputs ``impulse`` (N s), ``mobility`` (1/kg), ``impulse_vector`` (m entries,
            N s) and ``velocity_jump`` (n entries, rad/s or m/s). Cached.
        """
        if hasattr(self, "_impulse"):
            return self._impulse
        L, n, m = self.ladder, self.n, self.m
        d = [sp.Symbol(f"d_{r}", real=True) for r in range(m)]
        v = [sp.Symbol(f"v_{r}", real=True) for r in range(m)]
        vc = [sp.Symbol(f"vc_{r}", real=True) for r in range(m)]
        speed, e, inv_mc = sp.symbols("speed restitution inv_mc", real=True)
        # with d not normalised: n^T G I*^-1 G^T n = (w^T I*^-1 w) / |d|^2, w = G^T d; no square root
        d2 = L.define("d_sq", sp.Add(*[x**2 for x in d]))
        G = self.contact_jacobian()
        w = [L.define(f"w_{k}", sp.Add(*[G[r, k] * d[r] for r in range(m)])) for k in range(n)]
        x, y = self.solve_inertia("imp", w)
        Lf, D = self.ldl()
        mobility = L.define("mobility", sp.Add(*[y[i] ** 2 / D[i] for i in range(n)]) / d2)  # n^T G I*^-1 G^T n
        denom = L.define("denominator", mobility + inv_mc)  # eqs. (12), (19)
        impulse = (1 + e) * speed / denom  # eq. (19), magnitude
        inv_norm = L.define("d_inv_norm", 1 / sp.sqrt(d2))
        nh = [L.define(f"n_{r}", d[r] * inv_norm) for r in range(m)]
        approach = sp.Add(*[(v[r] - vc[r]) * nh[r] for r in range(m)])
        coef = L.define("impulse_coef", -(1 + e) * approach / denom)  # eq. (12)
        self._impulse = dict(
            d=d, v=v, vc=vc, speed=speed, restitution=e, inv_mc=inv_mc,
            impulse=impulse, mobility=mobility,
            impulse_vector=[coef * nh[r] for r in range(m)],
            velocity_jump=[coef * inv_norm * x[k] for k in range(n)],  # eq. (6): I*^-1 G^T F~_I
        )
        return self._impulse


def internal_impulses(arm) -> dict:
    """Impulsive reactions carried by every moving joint at the impact (serial chains).

    For joint k carrying body b_k, the bodies outboard of it (the subtree S_k) change
    momentum only through the joint and the contact:
    ``R_k = sum_{i in S_k} m_i dv_ci - F~_I [contact in S_k]`` (force impulse the
    inboard side exerts on S_k) and, about the origin of b_k,
    ``M_k = sum_{i in S_k} (r_ik x m_i dv_ci + I_i^w dw_i) - r_kx x F~_I [contact in S_k]``,
    with dv = G dphi', dw = G^w dphi' and dphi' from eq. (6). For a revolute joint the
    component of M_k along its axis is the actuator's impulsive torque, zero in this model.

    Parameters
    ----------
    arm : SymbolicArm
        Its kinematics (bodies, levers), the KICs of its massive bodies (``body_kics``) and
        its impulse model.

    Returns
    -------
    dict
        ``force`` (n x task rows, N s) and ``moment`` (n x rotation rows, N m s), world axes.
    """
    imp = arm.impulse_model()
    L, n = arm.ladder, arm.n
    jump = [L.define(f"jump_{k}", e) for k, e in enumerate(imp["velocity_jump"])]
    F = [L.define(f"F_{r}", e) for r, e in enumerate(imp["impulse_vector"])]
    F3 = F + [sp.Integer(0)] * (3 - len(F))
    contact_bi = arm.bodies.index(arm.contact_body)
    # momentum and angular momentum changes of each body
    dp, dl = {}, {}
    for bi, (Gc, Gw, _) in arm.body_kics.items():
        b = arm.bodies[bi]
        dv = [sp.Add(*[Gc[k][r] * jump[k] for k in range(n) if Gc[k] is not ZERO3]) for r in range(3)]
        dp[bi] = L.vec(f"dp_b{bi}", scale(num(b.mass), dv))
        dw = [sp.Add(*[Gw[k][r] * jump[k] for k in range(n) if Gw[k] is not ZERO3]) for r in range(3)]
        dl[bi] = L.vec(f"dl_b{bi}", matvec(b.inertia_world, dw)) if not is_zero(dw) else ZERO3
    force, moment = [], []
    for k in range(n):
        bk = arm.joint_body(k)
        chain = arm.bodies[bk].chain
        subtree = [i for i in range(bk, len(arm.bodies)) if arm.bodies[i].chain == chain]
        R = [sp.Integer(0)] * 3
        M = [sp.Integer(0)] * 3
        for i in subtree:
            if i in dp:
                R = add(R, dp[i])
                lever = arm.point_levers[arm.body_kics[i][2]][bk]
                M = add(M, add(cross(lever, dp[i]), dl[i]))
        if contact_bi in subtree:
            R = sub(R, F3)
            M = sub(M, cross(arm.point_levers["x"][bk], F3))
        force.append([R[r] for r in arm.trans])
        moment.append([M[r] for r in arm.rotrows])
    return {"force": force, "moment": moment}
