"""The symbolic model in kinematic influence coefficient (KIC) form (DESIGN.md section 3).

For every body: rotation, position, first-order KICs G of its centre of mass and of its
angular velocity, second-order KICs H; for the contact point G^{v_I} and H^{v_I}; the
inertia matrix I*, the inertia power array P* and the gravity load, all referenced to the
independent joint set (for a serial arm: all joints). G and H are built geometrically
(joint axis cross lever arm, and the derivative of that product); nothing is simplified.

Conventions
-----------
* ``H[k][l] = dG[:, k] / dphi_l`` so that ``x'' = G phi'' + sum_kl H[k][l] phi'_k phi'_l``.
  For a point, H is the Hessian of its position and symmetric in (k, l); for an angular
  velocity it is not.
* ``P*[j][k][l] = sum_i m_i G^{c_i}_j . H^{c_i}_{kl} + G^{w_i}_j . (I_i^w H^{w_i}_{kl}
  + G^{w_i}_k x I_i^w G^{w_i}_l)``, so ``T = I* phi'' + phi'^T P* phi' + gravity``.
  Only the part symmetric in (k, l) enters the dynamics; it equals the Christoffel symbols.
* ``gravity`` is the joint load that holds the arm still against gravity,
  ``-sum_i m_i G^{c_i T} g`` (positive where the actuator must push).
* Planar models keep in-plane components only: translations x, y; rotation about z.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp
from impulsekit.modeling.spec import ArmSpec, Frame, Joint, rpy_matrix
from impulsekit.modeling.symbolic.ladder import ZERO3, Ladder, Vec, add, cross, dot, is_zero, matmul, matvec, scale, sub, transpose

log = logging.getLogger(__name__)


def num(v: float) -> sp.Expr:
    """A spec number as a sympy constant: exact 0 and +-1, otherwise the double as a Float."""
    if abs(v) < 1e-15:
        return sp.Integer(0)
    if abs(v - 1.0) < 1e-15:
        return sp.Integer(1)
    if abs(v + 1.0) < 1e-15:
        return sp.Integer(-1)
    return sp.Float(float(v))


def num_matrix(m) -> list[Vec]:
    return [[num(v) for v in row] for row in m]


class ImpulseDynamics:
    """The impulse model (eqs. 6, 12, 19) and the dynamics, over named I*, P*, gravity and G^{v_I}.

    Shared by the serial model (over all joints) and the reduced model of a closed chain
    (over the independent joints). Needs ``ladder``, ``n``, ``m``, ``inertia`` (n x n named
    entries), ``inertia_power`` (n x n x n), ``gravity`` (n) and ``contact_jacobian()``.
    """

    ladder: Ladder
    n: int
    m: int

    def ldl(self) -> tuple[list[list], list]:
        """Named LDL^T factors of I* (unit lower L, diagonal D); cached."""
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
        """x = I*^{-1} b by the named LDL^T factors; also returns y = L^{-1} b (for b^T I*^{-1} b)."""
        Lf, D = self.ldl()
        L, n = self.ladder, self.n
        y = []
        for i in range(n):
            y.append(L.define(f"{name}_y_{i}", b[i] - sp.Add(*[Lf[i][k] * y[k] for k in range(i)])))
        x = [None] * n
        for i in reversed(range(n)):
            x[i] = L.define(f"{name}_x_{i}", y[i] / D[i] - sp.Add(*[Lf[k][i] * x[k] for k in range(i + 1, n)]))
        return x, y

    def impulse_model(self) -> dict[str, sp.Expr]:
        """Eqs. (12), (19) and (6) in sympy, with their inputs as symbols.

        Inputs: ``direction`` d (m, need not be unit), ``speed`` |v_I|, ``restitution`` e,
        ``workpiece_inverse_mass`` 1/M_c (0: a rigid wall), ``velocity`` v_I,
        ``object_velocity`` v_c. Outputs: ``impulse`` F_imp (eq. 19, with the (1+e) of
        eq. 12, non-negative), ``mobility`` n^T G I*^{-1} G^T n (the arm's inverse
        effective mass along n), ``impulse_vector`` F~_I on the arm (eq. 12; the workpiece
        receives -F~_I) and ``velocity_jump`` d phi' (eq. 6).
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

    def dynamics_model(self) -> dict:
        """Inverse dynamics T = I* phi'' + phi'^T P* phi' + gravity, and forward dynamics."""
        if hasattr(self, "_dyn"):
            return self._dyn
        L, n = self.ladder, self.n
        qd = [sp.Symbol(f"qd_{i}", real=True) for i in range(n)]
        qdd = [sp.Symbol(f"qdd_{i}", real=True) for i in range(n)]
        tau = [sp.Symbol(f"tau_{i}", real=True) for i in range(n)]
        P = self.inertia_power
        bias = [
            L.define(f"bias_{j}", sp.Add(*[P[j][k][l] * qd[k] * qd[l] for k in range(n) for l in range(n)]) + self.gravity[j])
            for j in range(n)
        ]
        torque = [sp.Add(*[self.inertia[j][k] * qdd[k] for k in range(n)]) + bias[j] for j in range(n)]
        acc, _ = self.solve_inertia("fd", [tau[j] - bias[j] for j in range(n)])
        self._dyn = dict(qd=qd, qdd=qdd, tau=tau, torque=torque, acceleration=acc, bias=bias)
        return self._dyn


@dataclass
class JointKin:
    """A moving joint in world coordinates."""

    index: int  # global joint index
    type: str
    z: Vec  # world axis (unit)


@dataclass
class BodyKin:
    """A link in world coordinates."""

    chain: str
    name: str
    mass: float
    rot: list[Vec]  # 3x3 world rotation of the link frame
    angle: sp.Expr | None  # planar models: the link's absolute angle about z
    origin: Vec  # link frame origin
    com: Vec
    com_local: Vec  # com - origin, world axes
    inertia_world: list[Vec]  # about the com, world axes
    ancestors: list[JointKin]  # moving joints from the base to this link, inboard first
    offset: Vec  # origin - parent origin (the base for a chain's first link), world axes
    joint: JointKin | None  # the moving joint carrying this link (None: fixed)
    parent: int | None  # index of the parent body in SymbolicArm.bodies


class SymbolicArm(ImpulseDynamics):
    """Symbolic KIC model of an :class:`~impulsekit.modeling.spec.ArmSpec` (serial chains).

    Attributes hold sympy expressions in the joint symbols ``q`` and the named definitions
    of ``ladder``; use ``ladder.explicit(expr)`` for an expression in ``q`` alone.
    """

    def __init__(self, spec: ArmSpec, progress: Callable[[str], None] | None = None):
        self.spec = spec
        self.progress = progress or (lambda msg: None)
        self.ladder = Ladder()
        self.n = len(spec.joints)
        self.m = spec.task_dim
        self.q = [sp.Symbol(f"q_{i}", real=True) for i in range(self.n)]
        self.trans = [0, 1] if spec.planar else [0, 1, 2]  # task (translation) rows
        self.rotrows = [2] if spec.planar else [0, 1, 2]
        self._rot_cache: dict = {}
        self._levers: dict[str, dict[int, Vec]] = {}  # point name -> body index -> lever arm
        self.body_kics: dict[int, tuple] = {}  # body index -> (G^c, G^w) columns, for internal impulses
        self._kinematics()
        self._dynamics()
        self._closures()

    # ------------------------------------------------------------------ kinematics
    def _kinematics(self) -> None:
        spec, L = self.spec, self.ladder
        self.progress("kinematics")
        self.bodies: list[BodyKin] = []
        self.joints: list[JointKin] = []
        self.base_origins: list[Vec] = []
        jidx = 0
        for chain in spec.chains:
            rot = num_matrix(rpy_matrix(chain.base_rpy))
            pos = [num(v) for v in chain.base_xyz]
            angle = num(chain.base_rpy[2]) if spec.planar else None
            self.base_origins.append(pos)
            ancestors: list[JointKin] = []
            parent: int | None = None
            for link in chain.links:
                tag = f"{chain.name}_{link.name}".replace("-", "_")
                j: Joint = link.joint
                # joint frame, fixed in the parent frame; offsets are kept as vectors so that
                # lever arms are sums of offsets, never differences of absolute positions
                d = L.vec(f"d_{tag}", matvec(rot, [num(v) for v in j.xyz]))
                pj = L.vec(f"p_{tag}_j", add(pos, d))
                if spec.planar:
                    angle = angle + num(j.rpy[2])
                    rj = self._planar_rot(f"{tag}_j", angle)
                else:
                    rj = _named_rot(L, f"R_{tag}_j", matmul(rot, num_matrix(rpy_matrix(j.rpy))))
                jk = None
                offset = d
                if j.moving:
                    qi = self.q[jidx]
                    axis = [num(v) for v in j.axis]
                    if spec.planar and j.type == "revolute":
                        z = [0, 0, sp.Integer(1 if j.axis[2] > 0 else -1)]
                    else:
                        z = L.vec(f"z_{tag}", matvec(rj, axis))
                    if j.type == "revolute":
                        if spec.planar:
                            angle = angle + z[2] * qi
                            rot = self._planar_rot(tag, angle)
                        else:
                            c = L.define(f"c_{tag}", sp.cos(qi))
                            s = L.define(f"s_{tag}", sp.sin(qi))
                            rot = _named_rot(L, f"R_{tag}", matmul(rj, _axis_rotation(axis, c, s)))
                        pos = pj
                    else:
                        rot = rj
                        slide = scale(qi, z)
                        pos = L.vec(f"p_{tag}", add(pj, slide))
                        offset = L.vec(f"d_{tag}_q", add(d, slide))
                    jk = JointKin(jidx, j.type, z)
                    ancestors = ancestors + [jk]
                    self.joints.append(jk)
                    jidx += 1
                else:
                    rot = rj
                    pos = pj
                lc = L.vec(f"lc_{tag}", matvec(rot, [num(v) for v in link.com]))
                com = L.vec(f"c_{tag}", add(pos, lc))
                iw = _world_inertia(L, f"Iw_{tag}", rot, num_matrix(link.inertia)) if link.mass > 0 else None
                self.bodies.append(
                    BodyKin(chain.name, link.name, link.mass, rot, angle if spec.planar else None, pos, com, lc, iw, ancestors,
                            offset, jk, parent)
                )
                parent = len(self.bodies) - 1
        self._contact()

    def _planar_rot(self, tag: str, angle: sp.Expr) -> list[Vec]:
        L = self.ladder
        # one (cos, sin) pair per distinct absolute angle, however many frames share it
        cache = self._rot_cache
        key = angle
        if key not in cache:
            c = L.define(f"c_{tag}", sp.cos(angle))
            s = L.define(f"s_{tag}", sp.sin(angle))
            cache[key] = [[c, -s, 0], [s, c, 0], [0, 0, sp.Integer(1)]]
        return cache[key]

    def body_index(self, chain: str, link: str) -> int:
        for i, b in enumerate(self.bodies):
            if b.chain == chain and b.name == link:
                return i
        raise KeyError(f"{chain}/{link}")

    def levers(self, name: str, body_index: int, local: Vec) -> dict[int, Vec]:
        """Lever arms from the origin of every body on the path to the base to a point x.

        Keyed by body index. ``local`` is x minus the body's own origin (world axes);
        walking inboard adds one link offset per step, so no absolute positions are
        subtracted. For a revolute joint the carrying body's origin is the joint's origin.
        """
        L = self.ladder
        out: dict[int, Vec] = {}
        r, bi = list(local), body_index
        while bi is not None:
            b = self.bodies[bi]
            out[bi] = L.vec(f"r_{name}_b{bi}", r)
            if b.parent is not None:
                r = add(r, b.offset)
            bi = b.parent
        return out

    def joint_body(self, joint_index: int) -> int:
        """Index of the body carried by a moving joint."""
        for i, b in enumerate(self.bodies):
            if b.joint is not None and b.joint.index == joint_index:
                return i
        raise KeyError(joint_index)

    def point_kics(self, name: str, body_index: int, local: Vec) -> tuple[list[Vec], list[list[Vec]]]:
        """First- and second-order KICs of a point fixed on a body (``local``: point - body origin).

        ``G[k] = z_k x r_k`` (revolute) or ``z_k`` (prismatic). ``H[k][l] = dG_k/dphi_l`` is
        the Hessian of the point's position, symmetric, and by the Jacobi identity
        ``H[k][l] = z_k x G_l`` for k inboard of (or equal to) l and k revolute, 0 when the
        inboard joint k is prismatic.
        """
        L, n = self.ladder, self.n
        ancestors = self.bodies[body_index].ancestors
        rb = self.levers(name, body_index, local)
        r = {a.index: rb[self.joint_body(a.index)] for a in ancestors}
        self._levers[name] = rb
        G: list[Vec] = [ZERO3] * n
        for a in ancestors:
            G[a.index] = L.vec(f"G_{name}_{a.index}", cross(a.z, r[a.index]) if a.type == "revolute" else a.z)
        H: list[list[Vec]] = [[ZERO3] * n for _ in range(n)]
        for ia, k_j in enumerate(ancestors):
            if k_j.type != "revolute":
                continue
            for l_j in ancestors[ia:]:
                k, l = k_j.index, l_j.index
                h = cross(k_j.z, G[l])
                if not is_zero(h):
                    H[k][l] = H[l][k] = L.vec(f"H_{name}_{k}_{l}", h)
        return G, H

    def angular_kics(self, name: str, body_index: int) -> tuple[list[Vec], list[list[Vec]]]:
        """G^w (columns z_k of the revolute ancestors) and H^w_kl = dz_k/dphi_l of a body."""
        L, n = self.ladder, self.n
        ancestors = self.bodies[body_index].ancestors
        Gw: list[Vec] = [ZERO3] * n
        Hw: list[list[Vec]] = [[ZERO3] * n for _ in range(n)]
        for a in ancestors:
            if a.type == "revolute":
                Gw[a.index] = a.z
                for l_j in ancestors:
                    dz = self._dz(a, l_j)
                    if not is_zero(dz):
                        Hw[a.index][l_j.index] = L.vec(f"H{name}_{a.index}_{l_j.index}", dz)
        return Gw, Hw

    def _dz(self, k_j: JointKin, l_j: JointKin) -> Vec:
        """d z_k / d phi_l: the axis turns with revolute joints inboard of it."""
        if l_j.type == "revolute" and l_j.index < k_j.index:
            return cross(l_j.z, k_j.z)
        return ZERO3

    def _contact(self) -> None:
        c: Frame = self.spec.contact
        bi = self.body_index(c.chain, c.link)
        b = self.bodies[bi]
        local = self.ladder.vec("lx_contact", matvec(b.rot, [num(v) for v in c.xyz]))
        self.contact_body = b
        self.contact_point = self.ladder.vec("x_contact", add(b.origin, local))
        self.Gx, self.Hx = self.point_kics("x", bi, local)

    # ------------------------------------------------------------------ dynamics
    def _dynamics(self) -> None:
        L, n = self.ladder, self.n
        g = [num(v) for v in self.spec.gravity]
        inertia = [[sp.Integer(0)] * n for _ in range(n)]
        power = [[[sp.Integer(0)] * n for _ in range(n)] for _ in range(n)]
        grav = [sp.Integer(0)] * n
        for bi, b in enumerate(self.bodies):
            if b.mass <= 0:
                continue
            self.progress(f"body {bi + 1}/{len(self.bodies)}: {b.chain}/{b.name}")
            tag = f"{b.chain}_{b.name}".replace("-", "_")
            m = num(b.mass)
            Gc, Hc = self.point_kics(f"c_{tag}", bi, b.com_local)
            idx = [a.index for a in b.ancestors]
            Gw, Hw = self.angular_kics(f"w_{tag}", bi)
            self.body_kics[bi] = (Gc, Gw, f"c_{tag}")
            Iw = b.inertia_world
            IwG = {k: L.vec(f"IwG_{tag}_{k}", matvec(Iw, Gw[k])) for k in idx if not is_zero(Gw[k])}
            for j in idx:
                grav[j] += -m * dot(Gc[j], g)
                for k in idx:
                    if k < j:
                        continue
                    term = m * dot(Gc[j], Gc[k])
                    if j in IwG and k in IwG:
                        term += dot(Gw[j], IwG[k])
                    inertia[j][k] += term
                    if k != j:
                        inertia[k][j] = inertia[j][k]
            for k in idx:
                for l in idx:
                    hc, hw = Hc[k][l], Hw[k][l]
                    # I^w H^w_kl + G^w_k x I^w G^w_l: the angular part, shared by every j
                    ang: Vec = ZERO3
                    if not is_zero(hw):
                        ang = add(ang, matvec(Iw, hw))
                    if k in IwG and l in IwG:
                        ang = add(ang, cross(Gw[k], IwG[l]))
                    ang = L.vec(f"A_{tag}_{k}_{l}", ang) if not is_zero(ang) else ZERO3
                    for j in idx:
                        t = sp.Integer(0)
                        if not is_zero(hc):
                            t += m * dot(Gc[j], hc)
                        if j in IwG and not is_zero(ang):
                            t += dot(Gw[j], ang)
                        power[j][k][l] += t
        self.progress("inertia, inertia power, gravity")
        # I* is named entry by entry: the impulse model and the dynamics both build on it.
        self.inertia = [[None] * n for _ in range(n)]
        for j in range(n):
            for k in range(j, n):
                s = L.define(f"I_{j}_{k}", inertia[j][k])
                self.inertia[j][k] = self.inertia[k][j] = s
        self.inertia_power = power
        self.gravity = [L.define(f"g_{j}", e) for j, e in enumerate(grav)]

    # ------------------------------------------------------------------ loop closures
    def _closures(self) -> None:
        """Closure constraints h(phi) = 0, their Jacobian A = dh/dphi and second derivatives.

        ``point``: the two points coincide (translation rows). ``weld``: also the frames'
        orientations, b's frame = a's frame rotated by ``rpy``. Velocity rows are
        A phi' = v_a - v_b (and w_a - w_b); ``hessian[i][k][l]`` is the second-order KIC of
        row i, so that the acceleration rows are A phi'' + phi'^T hessian phi'.
        The rotational residual is the world-frame rotation vector of the orientation error
        for small errors (1/2 vee(R_t R_b^T - R_b R_t^T)), whose derivative is w_a - w_b at
        the solution: exact rows for assembly by Newton's method.
        """
        L, n, spec = self.ladder, self.n, self.spec
        self.closure_rows: list[sp.Expr] = []
        self.closure_jacobian_rows: list[list[sp.Expr]] = []
        self.closure_hessian_rows: list[list[list[sp.Expr]]] = []
        self.closure_labels: list[str] = []
        for ci, cl in enumerate(spec.closures):
            ends = []
            for side, fr in (("a", cl.a), ("b", cl.b)):
                bi = self.body_index(fr.chain, fr.link)
                b = self.bodies[bi]
                local = L.vec(f"lk{ci}{side}", matvec(b.rot, [num(v) for v in fr.xyz]))
                x = L.vec(f"k{ci}{side}", add(b.origin, local))
                G, H = self.point_kics(f"k{ci}{side}", bi, local)
                ends.append((bi, fr, x, G, H))
            (ba, fa, xa, Ga, Ha), (bb, fb, xb, Gb, Hb) = ends
            for r in self.trans:
                self.closure_rows.append(xa[r] - xb[r])
                self.closure_jacobian_rows.append([Ga[k][r] - Gb[k][r] for k in range(n)])
                self.closure_hessian_rows.append([[Ha[k][l][r] - Hb[k][l][r] for l in range(n)] for k in range(n)])
                self.closure_labels.append(f"closure[{ci}] position {'xyz'[r]}")
            if cl.type != "weld":
                continue
            Gwa, Hwa = self.angular_kics(f"k{ci}a", ba)
            Gwb, Hwb = self.angular_kics(f"k{ci}b", bb)
            if spec.planar:
                A, B = self.bodies[ba], self.bodies[bb]
                # wrapped into (-pi, pi]: joint angles taken modulo 2 pi close the loop as well
                delta = L.define(f"kd{ci}", A.angle + num(fa.rpy[2]) + num(cl.rpy[2]) - B.angle - num(fb.rpy[2]))
                res = [sp.atan2(sp.sin(delta), sp.cos(delta))]
            else:
                Ra = matmul(self.bodies[ba].rot, num_matrix(rpy_matrix(fa.rpy)))
                Rt = matmul(Ra, num_matrix(rpy_matrix(cl.rpy)))
                Rb = matmul(self.bodies[bb].rot, num_matrix(rpy_matrix(fb.rpy)))
                Rt = [L.vec(f"Rt{ci}_{i}", row) for i, row in enumerate(Rt)]
                Rb = [L.vec(f"Rb{ci}_{i}", row) for i, row in enumerate(Rb)]
                E = matmul(Rt, transpose(Rb))
                res = [(E[2][1] - E[1][2]) / 2, (E[0][2] - E[2][0]) / 2, (E[1][0] - E[0][1]) / 2]
            for k, r in enumerate(self.rotrows):
                self.closure_rows.append(res[k])
                self.closure_jacobian_rows.append([Gwa[j][r] - Gwb[j][r] for j in range(n)])
                self.closure_hessian_rows.append([[Hwa[j][l][r] - Hwb[j][l][r] for l in range(n)] for j in range(n)])
                self.closure_labels.append(f"closure[{ci}] orientation {'xyz'[r]}")

    def closure_residual(self) -> sp.Matrix:
        return sp.Matrix(self.closure_rows)

    def closure_jacobian(self) -> sp.Matrix:
        return sp.Matrix(self.closure_jacobian_rows)

    def closure_hessian(self) -> sp.Matrix:
        """Rows of the closure, flattened: column k*n + l holds d(A_i,k)/dphi_l."""
        n = self.n
        return sp.Matrix([[h[k][l] for k in range(n) for l in range(n)] for h in self.closure_hessian_rows])

    # ------------------------------------------------------------------ task-space views
    def contact_position(self) -> sp.Matrix:
        return sp.Matrix([self.contact_point[r] for r in self.trans])

    def contact_jacobian(self) -> sp.Matrix:
        """G^{v_I}: m x n."""
        return sp.Matrix([[self.Gx[k][r] for k in range(self.n)] for r in self.trans])

    def contact_hessian(self) -> sp.Matrix:
        """H^{v_I} flattened: m x n^2, column k*n + l holds H_{:kl}."""
        n = self.n
        return sp.Matrix([[self.Hx[k][l][r] for k in range(n) for l in range(n)] for r in self.trans])

    def contact_orientation(self) -> sp.Matrix:
        """Planar: the contact link's absolute angle (1 x 1); spatial: its rotation (3 x 3)."""
        b = self.contact_body
        if self.spec.planar:
            return sp.Matrix([[b.angle]])
        return sp.Matrix(b.rot)

    def inertia_matrix(self) -> sp.Matrix:
        return sp.Matrix(self.inertia)

    def inertia_power_matrix(self) -> sp.Matrix:
        """P* flattened: n x n^2, entry (j, k*n + l) = P*_jkl."""
        n = self.n
        return sp.Matrix([[self.inertia_power[j][k][l] for k in range(n) for l in range(n)] for j in range(n)])

    def gravity_vector(self) -> sp.Matrix:
        return sp.Matrix(self.gravity)

    def frame_origins(self) -> sp.Matrix:
        """m x (chains + links): each chain's base, then every link origin (for drawing)."""
        cols = []
        bi = 0
        for ci, chain in enumerate(self.spec.chains):
            cols.append(self.base_origins[ci])
            for _ in chain.links:
                cols.append(self.bodies[bi].origin)
                bi += 1
        return sp.Matrix([[c[r] for c in cols] for r in self.trans])

    def com_positions(self) -> sp.Matrix:
        return sp.Matrix([[b.com[r] for b in self.bodies] for r in self.trans])

    def internal_impulse_model(self) -> dict:
        """Impulsive reactions carried by every moving joint at the impact (serial chains).

        For joint k carrying body b_k, the bodies outboard of it (the subtree S_k) change
        momentum only through the joint and the contact:
        ``R_k = sum_{i in S_k} m_i dv_ci - F~_I [contact in S_k]`` (force impulse the
        inboard side exerts on S_k) and, about the origin of b_k,
        ``M_k = sum_{i in S_k} (r_ik x m_i dv_ci + I_i^w dw_i) - r_kx x F~_I [contact in S_k]``,
        with dv = G dphi', dw = G^w dphi' and dphi' from eq. (6). For a revolute joint the
        component of M_k along its axis is the actuator's impulsive torque, zero in this model.
        """
        imp = self.impulse_model()
        L, n = self.ladder, self.n
        jump = [L.define(f"jump_{k}", e) for k, e in enumerate(imp["velocity_jump"])]
        F = [L.define(f"F_{r}", e) for r, e in enumerate(imp["impulse_vector"])]
        F3 = F + [sp.Integer(0)] * (3 - len(F))
        contact_bi = self.bodies.index(self.contact_body)
        # momentum and angular momentum changes of each body
        dp, dl = {}, {}
        for bi, (Gc, Gw, _) in self.body_kics.items():
            b = self.bodies[bi]
            dv = [sp.Add(*[Gc[k][r] * jump[k] for k in range(n) if Gc[k] is not ZERO3]) for r in range(3)]
            dp[bi] = L.vec(f"dp_b{bi}", scale(num(b.mass), dv))
            dw = [sp.Add(*[Gw[k][r] * jump[k] for k in range(n) if Gw[k] is not ZERO3]) for r in range(3)]
            dl[bi] = L.vec(f"dl_b{bi}", matvec(b.inertia_world, dw)) if not is_zero(dw) else ZERO3
        force, moment = [], []
        for k in range(n):
            bk = self.joint_body(k)
            chain = self.bodies[bk].chain
            subtree = [i for i in range(bk, len(self.bodies)) if self.bodies[i].chain == chain]
            R = [sp.Integer(0)] * 3
            M = [sp.Integer(0)] * 3
            for i in subtree:
                if i in dp:
                    R = add(R, dp[i])
                    lever = self._levers[self.body_kics[i][2]][bk]
                    M = add(M, add(cross(lever, dp[i]), dl[i]))
            if contact_bi in subtree:
                R = sub(R, F3)
                M = sub(M, cross(self._levers["x"][bk], F3))
            force.append([R[r] for r in self.trans])
            moment.append([M[r] for r in self.rotrows])
        return {"force": force, "moment": moment}



class ReducedArm(ImpulseDynamics):
    """The impulse model and dynamics over placeholders for the reduced quantities of a closed chain.

    ``inertia`` (I*_aa), ``inertia_power`` (P*_aaa), ``gravity`` and the contact KIC
    ``G_a^{v_I}`` are free symbols; the export computes their values in casadi from the
    full-coordinate model and the closure (DESIGN.md section 3), keeping the A_p solves in
    the casadi graph, and binds them to these symbols.
    """

    def __init__(self, n: int, m: int):
        self.ladder = Ladder()
        self.n, self.m = n, m
        sym = lambda name: sp.Symbol(name, real=True)  # noqa: E731
        self.inertia = [[sym(f"Ia_{min(j, k)}_{max(j, k)}") for k in range(n)] for j in range(n)]
        self.inertia_power = [[[sym(f"Pa_{j}_{k}_{l}") for l in range(n)] for k in range(n)] for j in range(n)]
        self.gravity = [sym(f"ga_{j}") for j in range(n)]
        self.jacobian = [[sym(f"Ga_{r}_{k}") for k in range(n)] for r in range(m)]

    def contact_jacobian(self) -> sp.Matrix:
        return sp.Matrix(self.jacobian)

    def placeholders(self) -> dict[str, list]:
        return {"inertia": self.inertia, "inertia_power": self.inertia_power, "gravity": self.gravity, "jacobian": self.jacobian}


def _named_rot(L: Ladder, name: str, m: list[Vec]) -> list[Vec]:
    return [[L.define(f"{name}_{i}{j}", m[i][j]) for j in range(3)] for i in range(3)]


def _axis_rotation(a: Vec, c: sp.Expr, s: sp.Expr) -> list[Vec]:
    """Rodrigues: R = I + s K + (1 - c) K^2 for the unit axis a."""
    K = [[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]]
    K2 = matmul(K, K)
    one = sp.Integer(1)
    return [[(one if i == j else 0) + s * K[i][j] + (1 - c) * K2[i][j] for j in range(3)] for i in range(3)]


def _world_inertia(L: Ladder, name: str, rot: list[Vec], inertia: list[Vec]) -> list[Vec]:
    """R I R^T, named, symmetric."""
    ri = matmul(rot, inertia)
    full = matmul(ri, transpose(rot))
    out = [[None] * 3 for _ in range(3)]
    for i in range(3):
        for j in range(i, 3):
            out[i][j] = out[j][i] = L.define(f"{name}_{i}{j}", full[i][j])
    return out
