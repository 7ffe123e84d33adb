"""Kinematics in kinematic influence coefficient (KIC) form (docs/math.md): frames, G and H.

For every body: rotation, position, the first-order KICs G of its centre of mass and of its
angular velocity and the second-order KICs H; for the contact point G^{v_I} and H^{v_I}.
G and H are built geometrically (joint axis cross lever arm, and the derivative of that
product); nothing is simplified. Dynamics, closure constraints and the impulse build on
these in :mod:`~impulsekit.modeling.symbolic.dynamics`,
:mod:`~impulsekit.modeling.symbolic.constraints` and :mod:`~impulsekit.modeling.symbolic.impulse`.

Conventions:

* ``H[k][l] = dG[:, k] / dphi_l`` so that ``x'' = G phi'' + sum_kl H[k][l] phi'_k phi'_l``.
  For a point, H is the Hessian of its position and symmetric in (k, l); for an angular
  velocity it is not.
* Planar models keep in-plane components only: translations x, y; rotation about z.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp

from impulsekit.core.angles import rpy_matrix
from impulsekit.modeling.spec.parameters import Param, uses_parameters
from impulsekit.modeling.spec.types import ArmSpec, Frame, Joint
from impulsekit.modeling.symbolic.ladder import ZERO3, Ladder, Vec, add, cross, is_zero, matmul, matvec, scale, transpose
from impulsekit.modeling.symbolic.parameters import to_sympy


def num(v: float) -> sp.Expr:
    """A spec number as a sympy constant: exact 0 and +-1, otherwise the double as a Float.

    Parameters
    ----------
    v : float
        The number.

    Returns
    -------
    sympy.Expr
        ``Integer(0)``, ``Integer(1)``, ``Integer(-1)`` (within 1e-15) or ``Float(v)``; a
        number given by parameters, its expression over them
        (:func:`~impulsekit.modeling.symbolic.parameters.to_sympy`).
    """
    if isinstance(v, Param):
        return to_sympy(v)
    if abs(v) < 1e-15:
        return sp.Integer(0)
    if abs(v - 1.0) < 1e-15:
        return sp.Integer(1)
    if abs(v + 1.0) < 1e-15:
        return sp.Integer(-1)
    return sp.Float(float(v))


def num_matrix(m) -> list[Vec]:
    """A matrix of spec numbers as sympy constants, entry by entry (:func:`num`).

    Parameters
    ----------
    m : sequence of sequence of float
        The matrix, row by row.

    Returns
    -------
    list of Vec
        The rows of sympy constants.
    """
    return [[num(v) for v in row] for row in m]


def rpy_sym(rpy) -> list[Vec]:
    """URDF roll-pitch-yaw as sympy constants (:func:`num_matrix` of the float matrix), or symbolic when parameters give an angle.

    Parameters
    ----------
    rpy : sequence of 3 float
        Roll, pitch, yaw, rad; a :class:`~impulsekit.modeling.spec.parameters.Param` among them
        makes the matrix Rz(yaw) Ry(pitch) Rx(roll) in sympy.

    Returns
    -------
    list of Vec
        The rotation, row by row.
    """
    if not uses_parameters(rpy):
        return num_matrix(rpy_matrix(rpy))
    r, p, y = (num(v) for v in rpy)
    cr, sr, cp, sp_, cy, sy = sp.cos(r), sp.sin(r), sp.cos(p), sp.sin(p), sp.cos(y), sp.sin(y)
    return [[cy * cp, cy * sp_ * sr - sy * cr, cy * sp_ * cr + sy * sr],
            [sy * cp, sy * sp_ * sr + cy * cr, sy * sp_ * cr - cy * sr],
            [-sp_, cp * sr, cp * cr]]


@dataclass
class JointKin:
    """A moving joint in world coordinates.

    Parameters
    ----------
    index : int
        Global joint index (the position in ``ArmKinematics.q``).
    type : {"revolute", "prismatic"}
        The joint type.
    z : Vec
        The joint's world axis (unit).
    """

    index: int  # global joint index
    type: str
    z: Vec  # world axis (unit)


@dataclass
class BodyKin:
    """A link in world coordinates.

    Positions and vectors are in the world frame, m; sympy expressions in the joints and the
    ladder's names.

    Parameters
    ----------
    chain : str
        The chain's name.
    name : str
        The link's name.
    mass : float
        kg.
    rot : list of Vec
        3x3 world rotation of the link frame.
    angle : sympy.Expr or None
        Planar models: the link's absolute angle about z, rad; None for spatial models.
    origin : Vec
        Link frame origin.
    com : Vec
        Centre of mass.
    com_local : Vec
        ``com - origin``, world axes.
    inertia_world : list of Vec or None
        Inertia about the com, world axes, kg m^2; None for a massless link.
    ancestors : list of JointKin
        Moving joints from the base to this link, inboard first (a branch's start with those of
        the link its base sits on).
    offset : Vec
        ``origin - parent origin`` (the base for the first link of a chain on the fixed base),
        world axes.
    joint : JointKin or None
        The moving joint carrying this link (None: fixed).
    parent : int or None
        Index of the parent body in ``ArmKinematics.bodies`` (None: the first link of a chain
        on the fixed base; a branch's first link has the link its base sits on).
    """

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
    parent: int | None  # index of the parent body in ArmKinematics.bodies


class ArmKinematics:
    """Frames and KICs of the bodies of an :class:`~impulsekit.modeling.spec.ArmSpec` (serial chains) and its contact point.

    Attributes hold sympy expressions in the joint symbols ``q`` and the named definitions
    of ``ladder``; use ``ladder.explicit(expr)`` for an expression in ``q`` alone.

    Parameters
    ----------
    spec : ArmSpec
        The validated spec.
    progress : callable, optional
        ``progress(message)``, called once per body.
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
        self.point_levers: dict[str, dict[int, Vec]] = {}  # point name -> body index -> lever arm
        self._kinematics()

    def root_body(self, index: int) -> int:
        """The first body of the tree that body ``index`` hangs from (its chain's root, or the shared torso's).

        Parameters
        ----------
        index : int
            A body's index in :attr:`bodies`.

        Returns
        -------
        int
            The index of its outermost ancestor (itself for a root).
        """
        while self.bodies[index].parent is not None:
            index = self.bodies[index].parent
        return index

    def _kinematics(self) -> None:
        spec, L = self.spec, self.ladder
        n_bodies = sum(len(chain.links) for chain in spec.chains)
        self.bodies: list[BodyKin] = []
        self.joints: list[JointKin] = []
        self.base_origins: list[Vec] = []
        jidx = 0
        for chain in spec.chains:
            rot = rpy_sym(chain.base_rpy)
            pos = [num(v) for v in chain.base_xyz]
            angle = num(chain.base_rpy[2]) if spec.planar else None
            ancestors: list[JointKin] = []
            parent: int | None = None
            base_offset = None  # a branch: its base minus the origin of the link it sits on, world axes
            if chain.base_chain:
                parent = self.body_index(chain.base_chain, chain.base_link)
                rot, pos, angle, base_offset = self._branch_base(chain.name, self.bodies[parent], rot, angle)
                ancestors = self.bodies[parent].ancestors
            self.base_origins.append(self.bodies[parent].origin if chain.base_chain else pos)
            for link in chain.links:
                self.progress(f"kinematics: body {len(self.bodies) + 1}/{n_bodies}: {chain.name}/{link.name}")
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
                    rj = _named_rot(L, f"R_{tag}_j", matmul(rot, rpy_sym(j.rpy)))
                jk = None
                if base_offset is not None:  # a branch's first link: the lever walks on into its base link
                    d = L.vec(f"d_{tag}_b", add(base_offset, d))
                    base_offset = None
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
        self.progress("kinematics: contact point")
        self._contact()

    def _branch_base(self, name: str, on: BodyKin, rot: list[Vec], angle) -> tuple[list[Vec], Vec, sp.Expr | None, Vec]:
        """A branch's base frame on the link ``on``: rotation, origin, planar angle, and the origin's offset from ``on``'s.

        ``rot`` is the base's rotation in the frame of ``on`` (its rpy) and ``angle`` its yaw
        (planar models); the base offset is kept as a vector so that lever arms stay sums of
        offsets.
        """
        L, tag = self.ladder, f"base_{name}".replace("-", "_")
        chain = next(c for c in self.spec.chains if c.name == name)
        off = L.vec(f"o_{tag}", matvec(on.rot, [num(v) for v in chain.base_xyz]))
        pos = L.vec(f"p_{tag}", add(on.origin, off))
        if self.spec.planar:
            angle = on.angle + angle
            return self._planar_rot(tag, angle), pos, angle, off
        return _named_rot(L, f"R_{tag}", matmul(on.rot, rot)), pos, None, off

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
        """The index in ``bodies`` of a link.

        Parameters
        ----------
        chain : str
            The chain's name.
        link : str
            The link's name.

        Returns
        -------
        int
            The body index.

        Raises
        ------
        KeyError
            No such link.
        """
        for i, b in enumerate(self.bodies):
            if b.chain == chain and b.name == link:
                return i
        raise KeyError(f"{chain}/{link}")

    def levers(self, name: str, body_index: int, local: Vec) -> dict[int, Vec]:
        """Lever arms from the origin of every body on the path to the base to a point x.

        Keyed by body index. ``local`` is x minus the body's own origin (world axes);
        walking inboard adds one link offset per step, so no absolute positions are
        subtracted. For a revolute joint the carrying body's origin is the joint's origin.

        Parameters
        ----------
        name : str
            The point's name, used in the ladder's names ``r_{name}_b{i}``.
        body_index : int
            The body the point is fixed on.
        local : Vec
            x minus that body's origin, world axes, m.

        Returns
        -------
        dict of int to Vec
            ``x - origin`` of each body from ``body_index`` to the base, world axes, m.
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
        """Index of the body carried by a moving joint.

        Parameters
        ----------
        joint_index : int
            The global joint index.

        Returns
        -------
        int
            The body index.

        Raises
        ------
        KeyError
            No moving joint has that index.
        """
        for i, b in enumerate(self.bodies):
            if b.joint is not None and b.joint.index == joint_index:
                return i
        raise KeyError(joint_index)

    def point_kics(self, name: str, body_index: int, local: Vec, second_order: bool = True) -> tuple[list[Vec], list[list[Vec]] | None]:
        """First- and second-order KICs of a point fixed on a body (``local``: point - body origin).

        ``G[k] = z_k x r_k`` (revolute) or ``z_k`` (prismatic). ``H[k][l] = dG_k/dphi_l`` is
        the Hessian of the point's position, symmetric, and by the Jacobi identity
        ``H[k][l] = z_k x G_l`` for k inboard of (or equal to) l and k revolute, 0 when the
        inboard joint k is prismatic. The velocity of the point is ``v = G phi'`` (eq. 3).

        Parameters
        ----------
        name : str
            The point's name in the ladder (its levers are kept in ``point_levers[name]``).
        body_index : int
            The body the point is fixed on.
        local : Vec
            The point minus the body's origin, world axes, m.
        second_order : bool, optional
            False: G only (H is None); the bodies' P* terms contract H in casadi by the
            identity above (:mod:`impulsekit.modeling.sx.inertia_power`).

        Returns
        -------
        G : list of Vec
            ``G[k]``, the 3-vector column of joint k (world axes); ``ZERO3`` for joints not inboard.
        H : list of list of Vec or None
            ``H[k][l] = dG_k/dphi_l`` (world axes), n x n of 3-vectors.
        """
        L, n = self.ladder, self.n
        ancestors = self.bodies[body_index].ancestors
        rb = self.levers(name, body_index, local)
        r = {a.index: rb[self.joint_body(a.index)] for a in ancestors}
        self.point_levers[name] = rb
        G: list[Vec] = [ZERO3] * n
        for a in ancestors:
            G[a.index] = L.vec(f"G_{name}_{a.index}", cross(a.z, r[a.index]) if a.type == "revolute" else a.z)
        if not second_order:
            return G, None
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

    def angular_kics(self, name: str, body_index: int, second_order: bool = True) -> tuple[list[Vec], list[list[Vec]] | None]:
        """G^w (columns z_k of the revolute ancestors) and H^w_kl = dz_k/dphi_l of a body.

        Parameters
        ----------
        name : str
            The body's tag in the ladder's names.
        body_index : int
            The body.
        second_order : bool, optional
            False: Gw only (Hw is None).

        Returns
        -------
        Gw : list of Vec
            ``Gw[k]``: the angular velocity column of joint k, world axes (``ZERO3`` if not revolute
            or not inboard), so ``w = Gw phi'``.
        Hw : list of list of Vec or None
            ``Hw[k][l] = dz_k/dphi_l``, world axes (not symmetric).
        """
        L, n = self.ladder, self.n
        ancestors = self.bodies[body_index].ancestors
        Gw: list[Vec] = [ZERO3] * n
        Hw: list[list[Vec]] | None = [[ZERO3] * n for _ in range(n)] if second_order else None
        for a in ancestors:
            if a.type == "revolute":
                Gw[a.index] = a.z
                for l_j in ancestors if second_order else ():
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

    # ------------------------------------------------------------------ task-space views
    def contact_position(self) -> sp.Matrix:
        """The contact point x_I in the base frame, m.

        Returns
        -------
        sympy.Matrix, shape (m, 1)
            Its translational components (x, y for a planar model).
        """
        return sp.Matrix([self.contact_point[r] for r in self.trans])

    def contact_jacobian(self) -> sp.Matrix:
        """G^{v_I}: m x n, so that ``v_I = G^{v_I} phi'`` (eq. 3).

        Returns
        -------
        sympy.Matrix, shape (m, n)
            The contact point's first-order KICs, base frame; m per rad (revolute) or 1 (prismatic).
        """
        return sp.Matrix([[self.Gx[k][r] for k in range(self.n)] for r in self.trans])

    def contact_hessian(self) -> sp.Matrix:
        """H^{v_I} flattened: m x n^2, column k*n + l holds H_{:kl}.

        Returns
        -------
        sympy.Matrix, shape (m, n*n)
            The contact point's second-order KICs, base frame.
        """
        n = self.n
        return sp.Matrix([[self.Hx[k][l][r] for k in range(n) for l in range(n)] for r in self.trans])

    def contact_orientation(self) -> sp.Matrix:
        """Planar: the contact link's absolute angle (1 x 1); spatial: its rotation (3 x 3).

        Returns
        -------
        sympy.Matrix, shape (1, 1) or (3, 3)
            The angle about z, rad, or the link frame's rotation in the base frame.
        """
        b = self.contact_body
        if self.spec.planar:
            return sp.Matrix([[b.angle]])
        return sp.Matrix(b.rot)

    def frame_origins(self) -> sp.Matrix:
        """m x (chains + links): each chain's base, then every link origin (for drawing).

        A branch's base column is the origin of the link it sits on (``Chain.base_link``), so a
        polyline through a chain's columns joins the branch to its parent chain.

        Returns
        -------
        sympy.Matrix, shape (m, chains + links)
            The origins in the base frame, m, one per column.
        """
        cols = []
        bi = 0
        for ci, chain in enumerate(self.spec.chains):
            cols.append(self.base_origins[ci])
            for _ in chain.links:
                cols.append(self.bodies[bi].origin)
                bi += 1
        return sp.Matrix([[c[r] for c in cols] for r in self.trans])

    def com_positions(self) -> sp.Matrix:
        """The centre of mass of every body (for drawing).

        Returns
        -------
        sympy.Matrix, shape (m, bodies)
            The centres of mass in the base frame, m, one per column.
        """
        return sp.Matrix([[b.com[r] for b in self.bodies] for r in self.trans])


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
