"""The impulse model (eqs. 6, 12, 19) over named I* and G^{v_I}, and the internal impulses at the joints.

Frictionless rigid impact with the workpiece's effective mass (docs/math.md):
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


def internal_impulses(arm, jump: list | None = None, impulse: list | None = None, closure_impulse: list | None = None) -> dict:
    """Impulsive reactions carried by every moving joint at the impact (serial chains, trees and closed chains).

    For joint k carrying body b_k, the bodies outboard of it (the subtree S_k: the rest of its
    chain and every branch based on it, so a joint shared by branches carries them all) change
    momentum only through the joint, the contact and the closures:
    ``R_k = sum_{i in S_k} m_i dv_ci - F~_I [contact in S_k] - sum_c L_c`` (force impulse the
    inboard side exerts on S_k) and, about the origin of b_k,
    ``M_k = sum_{i in S_k} (r_ik x m_i dv_ci + I_i^w dw_i) - r_kx x F~_I [contact in S_k] - ...``,
    with dv = G dphi', dw = G^w dphi' and dphi' from eq. (6). A closure impulse Lambda acts on
    its frame a and, opposite (Newton's third law), on its frame b: ``L_c`` is the part of it on
    S_k. For a revolute joint the component of M_k along its axis is the actuator's impulsive
    torque: zero in this model, except at mimic joints and the joints they follow (the
    coupling's impulse).

    Parameters
    ----------
    arm : SymbolicArm
        Its kinematics (bodies, levers), the KICs of its massive bodies (``body_kics``) and
        its impulse model.
    jump : list of sympy.Expr, optional
        The velocity jump of every joint, rad/s or m/s (a closed chain's, over all joints);
        default: eq. (6) of ``arm``'s own (serial) impulse model.
    impulse : list of sympy.Expr, optional
        With ``jump``: the external impulse F~_I on the arm at the contact, N s (task rows).
    closure_impulse : list of sympy.Expr, optional
        The closure impulses Lambda, one per row of ``arm.closure_rows`` (mimic rows, which act
        inside the joints, are not applied to bodies): the impulse on frame a, N s (position
        rows) or N m s (orientation rows), world axes.

    Returns
    -------
    dict
        ``force`` (n x task rows, N s) and ``moment`` (n x rotation rows, N m s), world axes.
    """
    L, n = arm.ladder, arm.n
    if jump is None:
        imp = arm.impulse_model()
        jump = [L.define(f"jump_{k}", e) for k, e in enumerate(imp["velocity_jump"])]
        impulse = [L.define(f"F_{r}", e) for r, e in enumerate(imp["impulse_vector"])]
    F3 = _task3(arm, impulse)
    contact_bi = arm.bodies.index(arm.contact_body)
    loads = _closure_loads(arm, closure_impulse) if closure_impulse is not None else []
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
        subtree = _outboard(arm.bodies, bk)  # in a tree: every branch based outboard of joint k too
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
        for bi, point, f, mo in loads:  # the closure impulses on S_k's frames
            if bi in subtree:
                R = sub(R, f)
                M = sub(M, add(cross(arm.point_levers[point][bk], f), mo))
        force.append([R[r] for r in arm.trans])
        moment.append([M[r] for r in arm.rotrows])
    return {"force": force, "moment": moment}


def _task3(arm, rows: list) -> list:
    """Task rows (2 planar, 3 spatial) as a 3-vector, zero out of the plane."""
    return list(rows) + [sp.Integer(0)] * (3 - len(rows))


def _closure_loads(arm, lam: list) -> list[tuple[int, str, list, list]]:
    """``(body, point name, force, moment)`` on each closure frame: +Lambda on frame a, -Lambda on frame b.

    Rows follow :func:`~impulsekit.modeling.symbolic.constraints.closure_constraints`: per
    closure its translation rows (``arm.trans``), then a weld's rotation rows (``arm.rotrows``).
    """
    out, i = [], 0
    for ci, cl in enumerate(arm.spec.closures):
        f, mo = [sp.Integer(0)] * 3, [sp.Integer(0)] * 3
        for r in arm.trans:
            f[r], i = lam[i], i + 1
        if cl.type == "weld":
            for r in arm.rotrows:
                mo[r], i = lam[i], i + 1
        out.append((arm.body_index(cl.a.chain, cl.a.link), f"k{ci}a", f, mo))
        out.append((arm.body_index(cl.b.chain, cl.b.link), f"k{ci}b", scale(sp.Integer(-1), f), scale(sp.Integer(-1), mo)))
    return out


def _outboard(bodies, bk: int) -> list[int]:
    """The indices of body ``bk`` and of every body whose parent walk passes through it."""
    out = []
    for i in range(len(bodies)):
        j = i
        while j is not None and j != bk:
            j = bodies[j].parent
        if j == bk:
            out.append(i)
    return out
