"""Closure constraints of the loops in sympy: h(phi) = 0, its Jacobian A = dh/dphi and second-order KICs.

Mimic joints (``q_m = k q_j + offset``) add one linear row each, after the loops' rows: a
dependent joint of the KIC formulation exactly as a closure's dependent joints are.

Built from the point and angular KICs of the two frames each closure joins
(:mod:`~impulsekit.modeling.symbolic.kinematics`). Validating the closure and reducing the
model to the independent joints happens numerically, in casadi
(:mod:`~impulsekit.modeling.sx.closure`); this module only states the constraints.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from impulsekit.core.angles import rpy_matrix
from impulsekit.modeling.symbolic.kinematics import ArmKinematics, num, num_matrix
from impulsekit.modeling.symbolic.ladder import add, matmul, matvec, transpose


@dataclass
class ClosureRows:
    """One entry per constraint row: h_i, A_i (n), the second-order KIC of row i (n x n), a label.

    Parameters
    ----------
    rows : list of sympy.Expr
        The residuals h_i (m or rad).
    jacobian : list of list of sympy.Expr
        The rows A_i of A = dh/dphi, n entries each.
    hessian : list of list of list of sympy.Expr
        The second-order KIC of each row, n x n.
    labels : list of str
        E.g. ``"closure[0] position x"``, ``"closure[0] orientation z"``.
    """

    rows: list[sp.Expr]
    jacobian: list[list[sp.Expr]]
    hessian: list[list[list[sp.Expr]]]
    labels: list[str]


def closure_constraints(kin: ArmKinematics) -> ClosureRows:
    """Closure constraints h(phi) = 0 of ``kin.spec``, their Jacobian A = dh/dphi and second derivatives.

    ``point``: the two points coincide (translation rows). ``weld``: also the frames'
    orientations, b's frame = a's frame rotated by ``rpy``. Velocity rows are
    A phi' = v_a - v_b (and w_a - w_b); ``hessian[i][k][l]`` is the second-order KIC of
    row i, so that the acceleration rows are A phi'' + phi'^T hessian phi'.
    The rotational residual is the world-frame rotation vector of the orientation error
    for small errors (1/2 vee(R_t R_b^T - R_b R_t^T)), whose derivative is w_a - w_b at
    the solution: exact rows for assembly by Newton's method.

    Parameters
    ----------
    kin : ArmKinematics
        The kinematics of a spec with closures (its frames' KICs are named in ``kin.ladder``).

    Returns
    -------
    ClosureRows
        Every row of every closure, translation rows first in each closure, then a row per
        mimic joint (``mimic chain/joint``).
    """
    L, n, spec = kin.ladder, kin.n, kin.spec
    out = ClosureRows([], [], [], [])
    for ci, cl in enumerate(spec.closures):
        ends = []
        for side, fr in (("a", cl.a), ("b", cl.b)):
            bi = kin.body_index(fr.chain, fr.link)
            b = kin.bodies[bi]
            local = L.vec(f"lk{ci}{side}", matvec(b.rot, [num(v) for v in fr.xyz]))
            x = L.vec(f"k{ci}{side}", add(b.origin, local))
            G, H = kin.point_kics(f"k{ci}{side}", bi, local)
            ends.append((bi, fr, x, G, H))
        (ba, fa, xa, Ga, Ha), (bb, fb, xb, Gb, Hb) = ends
        for r in kin.trans:
            out.rows.append(xa[r] - xb[r])
            out.jacobian.append([Ga[k][r] - Gb[k][r] for k in range(n)])
            out.hessian.append([[Ha[k][l][r] - Hb[k][l][r] for l in range(n)] for k in range(n)])
            out.labels.append(f"closure[{ci}] position {'xyz'[r]}")
        if cl.type != "weld":
            continue
        Gwa, Hwa = kin.angular_kics(f"k{ci}a", ba)
        Gwb, Hwb = kin.angular_kics(f"k{ci}b", bb)
        if spec.planar:
            A, B = kin.bodies[ba], kin.bodies[bb]
            # wrapped into (-pi, pi]: joint angles taken modulo 2 pi close the loop as well
            delta = L.define(f"kd{ci}", A.angle + num(fa.rpy[2]) + num(cl.rpy[2]) - B.angle - num(fb.rpy[2]))
            res = [sp.atan2(sp.sin(delta), sp.cos(delta))]
        else:
            Ra = matmul(kin.bodies[ba].rot, num_matrix(rpy_matrix(fa.rpy)))
            Rt = matmul(Ra, num_matrix(rpy_matrix(cl.rpy)))
            Rb = matmul(kin.bodies[bb].rot, num_matrix(rpy_matrix(fb.rpy)))
            Rt = [L.vec(f"Rt{ci}_{i}", row) for i, row in enumerate(Rt)]
            Rb = [L.vec(f"Rb{ci}_{i}", row) for i, row in enumerate(Rb)]
            E = matmul(Rt, transpose(Rb))
            res = [(E[2][1] - E[1][2]) / 2, (E[0][2] - E[2][0]) / 2, (E[1][0] - E[0][1]) / 2]
        for k, r in enumerate(kin.rotrows):
            out.rows.append(res[k])
            out.jacobian.append([Gwa[j][r] - Gwb[j][r] for j in range(n)])
            out.hessian.append([[Hwa[j][l][r] - Hwb[j][l][r] for l in range(n)] for j in range(n)])
            out.labels.append(f"closure[{ci}] orientation {'xyz'[r]}")
    _mimic_rows(kin, out)
    return out


def _mimic_rows(kin: ArmKinematics, out: ClosureRows) -> None:
    """A row per mimic joint, after the closures' rows: h = q_m - k q_j - offset (linear: A constant, no second-order KIC)."""
    names = list(kin.spec.joints)
    n = kin.n
    for name, mim in kin.spec.mimics:
        m, j = names.index(name), names.index(mim.joint)
        out.rows.append(kin.q[m] - num(mim.multiplier) * kin.q[j] - num(mim.offset))
        row = [sp.Integer(0)] * n
        row[m] = sp.Integer(1)
        row[j] = -num(mim.multiplier)
        out.jacobian.append(row)
        out.hessian.append([[sp.Integer(0)] * n for _ in range(n)])
        out.labels.append(f"mimic {name}")
