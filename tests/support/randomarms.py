"""Seeded random serial arms for the independent cross-checks (tests only).

Two kinds of arm, each described by plain numbers so that a reference model can be built
without any code from ``modeling/``:

* :func:`spatial_arm` -> :class:`SpatialArm`: a spatial chain as URDF text (random joint
  origins and rpy, random unit axes, revolute and prismatic joints mixed, random masses,
  centres of mass and physically valid inertias under random rotations, optionally a fixed
  joint mid-chain, a fixed tool link and a massless link without ``<inertial>``).
  :meth:`SpatialArm.pinocchio` builds the same arm in Pinocchio, with an ``OP_FRAME`` at the
  contact point.
* :func:`planar_arm` -> :class:`PlanarArm`: a planar chain as inline TOML spec text
  (``planar = true``; revolute axes +-z, prismatic axes in the plane, joint offsets and yaw).
  :meth:`PlanarArm.lagrangian` is an independent sympy model of the same arm (kinetic and
  potential energy written from the planar kinematics, differentiated by sympy).

Files are written into one process-wide temporary directory (:func:`write`), named by their
content, so that two test modules asking for the same arm get the same path and the session
fixture ``derive_spec`` derives it once.
"""

from __future__ import annotations

import atexit
import hashlib
import math
import shutil
import tempfile
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

# ----------------------------------------------------------------------------- small numerics


def rpy_matrix(rpy) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random proper rotation (QR of a Gaussian matrix, signs fixed)."""
    a = rng.normal(size=(3, 3))
    qm, r = np.linalg.qr(a)
    qm = qm @ np.diag(np.sign(np.diag(r)))
    if np.linalg.det(qm) < 0:
        qm[:, 0] = -qm[:, 0]
    return qm


def random_unit(rng: np.random.Generator, dim: int = 3) -> np.ndarray:
    v = rng.normal(size=dim)
    return v / np.linalg.norm(v)


def random_inertia(rng: np.random.Generator, mass: float) -> np.ndarray:
    """A physically valid rotational inertia about the centre of mass.

    Principal moments come from second moments of a mass distribution (Ixx = Syy + Szz, ...),
    so they are positive and satisfy the triangle inequality strictly; then a random rotation.
    """
    s = mass * rng.uniform(0.002, 0.03, size=3)
    principal = np.array([s[1] + s[2], s[0] + s[2], s[0] + s[1]])
    rot = random_rotation(rng)
    inertia = rot @ np.diag(principal) @ rot.T
    return 0.5 * (inertia + inertia.T)


def fmt(v) -> str:
    """Numbers as exact (round-trip) decimal text."""
    return " ".join(repr(float(x)) for x in np.ravel(v))


# ----------------------------------------------------------------------------- files

_DIR: Path | None = None


def _dir() -> Path:
    global _DIR
    if _DIR is None:
        _DIR = Path(tempfile.mkdtemp(prefix="impulsekit_randomarms_"))
        atexit.register(shutil.rmtree, _DIR, True)
    return _DIR


def write(text: str, suffix: str, stem: str = "arm") -> Path:
    """Write ``text`` to ``<tmp>/<stem>_<hash>.<suffix>`` (once) and return the path."""
    digest = hashlib.sha256(text.encode()).hexdigest()[:12]
    path = _dir() / f"{stem}_{digest}{suffix}"
    if not path.exists():
        path.write_text(text)
    return path


# ----------------------------------------------------------------------------- spatial arms


@dataclass(frozen=True)
class UJoint:
    name: str
    type: str  # revolute | prismatic | fixed
    parent: str
    child: str
    xyz: tuple
    rpy: tuple
    axis: tuple
    lower: float
    upper: float


@dataclass(frozen=True)
class ULink:
    name: str
    mass: float | None  # None: no <inertial> element (a massless frame)
    com: tuple = (0.0, 0.0, 0.0)
    inertial_rpy: tuple = (0.0, 0.0, 0.0)
    inertia: tuple = ((0.0,) * 3,) * 3  # about the com, in the <inertial> origin's frame

    def inertia_in_link(self) -> np.ndarray:
        r = rpy_matrix(self.inertial_rpy)
        return r @ np.array(self.inertia) @ r.T


@dataclass
class SpatialArm:
    """A random spatial serial arm: URDF text plus the data to rebuild it elsewhere."""

    seed: int
    joints: list[UJoint]
    links: list[ULink]  # links[0] is the root (no inertial)
    contact_link: str
    contact_xyz: tuple
    robot_name: str = "random_arm"

    @property
    def moving(self) -> list[UJoint]:
        return [j for j in self.joints if j.type != "fixed"]

    @property
    def n(self) -> int:
        return len(self.moving)

    @property
    def joint_types(self) -> list[str]:
        return [j.type for j in self.moving]

    @cached_property
    def urdf(self) -> str:
        out = ['<?xml version="1.0"?>', f'<robot name="{self.robot_name}">']
        for lk in self.links:
            if lk.mass is None:
                out.append(f'  <link name="{lk.name}"/>')
                continue
            i = np.array(lk.inertia)
            out += [
                f'  <link name="{lk.name}">',
                "    <inertial>",
                f'      <origin xyz="{fmt(lk.com)}" rpy="{fmt(lk.inertial_rpy)}"/>',
                f'      <mass value="{lk.mass!r}"/>',
                f'      <inertia ixx="{float(i[0, 0])!r}" ixy="{float(i[0, 1])!r}" ixz="{float(i[0, 2])!r}" iyy="{float(i[1, 1])!r}" iyz="{float(i[1, 2])!r}" izz="{float(i[2, 2])!r}"/>',
                "    </inertial>",
                "  </link>",
            ]
        for j in self.joints:
            out += [
                f'  <joint name="{j.name}" type="{j.type}">',
                f'    <parent link="{j.parent}"/>',
                f'    <child link="{j.child}"/>',
                f'    <origin xyz="{fmt(j.xyz)}" rpy="{fmt(j.rpy)}"/>',
            ]
            if j.type != "fixed":
                out += [
                    f'    <axis xyz="{fmt(j.axis)}"/>',
                    f'    <limit lower="{j.lower!r}" upper="{j.upper!r}" effort="100.0" velocity="10.0"/>',
                ]
            out.append("  </joint>")
        out.append("</robot>")
        return "\n".join(out) + "\n"

    def urdf_path(self) -> Path:
        return write(self.urdf, ".urdf", stem=f"spatial{self.seed}")

    def derive_kwargs(self) -> dict:
        """Keyword arguments for ``load_spec`` / the ``derive_spec`` fixture."""
        return {"contact_link": self.contact_link, "contact_xyz": tuple(float(v) for v in self.contact_xyz)}

    def random_q(self, rng: np.random.Generator, size: int | None = None) -> np.ndarray:
        shape = (self.n,) if size is None else (size, self.n)
        q = rng.uniform(-3.0, 3.0, size=shape)  # within the revolute joints' limits (-3, 3)
        pris = np.array([t == "prismatic" for t in self.joint_types])
        q[..., pris] = rng.uniform(-0.25, 0.25, size=q[..., pris].shape)
        return q

    def pinocchio(self):
        """(pin.Model, contact frame id): the same URDF parsed by Pinocchio, plus an OP_FRAME at the contact."""
        import pinocchio as pin

        model = pin.buildModelFromXML(self.urdf)
        if model.nq != self.n or model.nv != self.n:
            raise AssertionError(f"pinocchio sees nq={model.nq}, nv={model.nv} for a {self.n}-joint arm")
        body = model.getFrameId(self.contact_link, pin.BODY)
        frame = model.frames[body]
        placement = frame.placement * pin.SE3(np.eye(3), np.array(self.contact_xyz, dtype=float))
        fid = model.addFrame(pin.Frame("contact_point", frame.parentJoint, body, placement, pin.OP_FRAME))
        return model, fid

    def massive_links(self) -> list[ULink]:
        return [lk for lk in self.links[1:] if lk.mass is not None]


def spatial_arm(
    seed: int,
    n: int = 5,
    prismatic: int = 1,
    fixed: bool = True,
    massless: bool = True,
    tool: bool = True,
) -> SpatialArm:
    """A seeded random spatial serial arm with ``n`` moving joints.

    ``prismatic`` of them (not the first) are prismatic; ``fixed`` inserts a fixed joint after
    the second moving joint (its child link carries mass); ``massless`` gives the link of
    one middle moving joint no ``<inertial>``; ``tool`` ends the chain with a fixed tool
    link that carries mass and the contact point. No ``continuous`` joints (Pinocchio gives
    them two configuration coordinates).
    """
    rng = np.random.default_rng(seed)
    pris = set(rng.choice(np.arange(1, n), size=min(prismatic, n - 1), replace=False).tolist()) if prismatic else set()
    massless_at = int(rng.integers(1, n - 1)) if massless and n >= 3 else -1
    links = [ULink("base_link", None)]
    joints: list[UJoint] = []

    def add_link(name: str, mass: bool) -> ULink:
        if not mass:
            lk = ULink(name, None)
        else:
            m = float(rng.uniform(0.3, 3.0))
            com = tuple(float(v) for v in rng.uniform(-0.15, 0.15, size=3))
            irpy = tuple(float(v) for v in rng.uniform(-math.pi, math.pi, size=3))
            inertia = random_inertia(rng, m)
            lk = ULink(name, m, com, irpy, tuple(tuple(float(v) for v in row) for row in inertia))
        links.append(lk)
        return lk

    parent = "base_link"
    for k in range(n):
        kind = "prismatic" if k in pris else "revolute"
        child = f"link{k + 1}"
        xyz = tuple(float(v) for v in rng.uniform(-0.3, 0.3, size=3))
        rpy = tuple(float(v) for v in rng.uniform(-math.pi, math.pi, size=3))
        axis = tuple(float(v) for v in random_unit(rng))
        lo, hi = (-3.0, 3.0) if kind == "revolute" else (-0.4, 0.4)
        joints.append(UJoint(f"j{k + 1}", kind, parent, child, xyz, rpy, axis, lo, hi))
        add_link(child, mass=(k != massless_at))
        parent = child
        if fixed and k == 1:
            child = f"link{k + 1}_fixed"
            xyz = tuple(float(v) for v in rng.uniform(-0.3, 0.3, size=3))
            rpy = tuple(float(v) for v in rng.uniform(-math.pi, math.pi, size=3))
            joints.append(UJoint(f"j{k + 1}_fixed", "fixed", parent, child, xyz, rpy, (0.0, 0.0, 1.0), 0.0, 0.0))
            add_link(child, mass=True)
            parent = child
    if tool:
        xyz = tuple(float(v) for v in rng.uniform(-0.2, 0.2, size=3))
        rpy = tuple(float(v) for v in rng.uniform(-math.pi, math.pi, size=3))
        joints.append(UJoint("tool_joint", "fixed", parent, "tool", xyz, rpy, (0.0, 0.0, 1.0), 0.0, 0.0))
        add_link("tool", mass=True)
        parent = "tool"
    contact_xyz = tuple(float(v) for v in rng.uniform(-0.2, 0.2, size=3))
    return SpatialArm(seed, joints, links, parent, contact_xyz, robot_name=f"random_arm_{seed}")


# ----------------------------------------------------------------------------- planar arms


@dataclass(frozen=True)
class PLink:
    """One planar link: the joint connecting it to its parent, and its body."""

    name: str
    joint: str
    type: str  # revolute | prismatic | fixed
    axis: tuple  # revolute: (0, 0, +-1); prismatic: (ax, ay, 0), in the joint frame
    xyz: tuple  # joint frame origin in the parent frame (z = 0)
    yaw: float  # joint frame yaw in the parent frame
    mass: float
    com: tuple  # link frame (z may be non-zero: it must not matter in the plane)
    inertia: tuple  # 3x3 about the com, link frame
    inertia_form: str  # how the TOML writes it: "izz" | "diag" | "six" | "matrix"


@dataclass
class PlanarArm:
    seed: int
    links: list[PLink]
    base_xyz: tuple
    base_yaw: float
    gravity: tuple
    contact_xyz: tuple
    name: str = "planar_random"

    @property
    def moving(self) -> list[PLink]:
        return [lk for lk in self.links if lk.type != "fixed"]

    @property
    def n(self) -> int:
        return len(self.moving)

    @property
    def joint_types(self) -> list[str]:
        return [lk.type for lk in self.moving]

    @staticmethod
    def izz(lk: PLink) -> float:
        """The in-plane inertia about the com: the zz entry in the link frame (all rotations are about z)."""
        return float(lk.inertia[2][2])

    @cached_property
    def toml(self) -> str:
        out = [
            f'name = "{self.name}"',
            "planar = true",
            f"gravity = [{', '.join(repr(float(v)) for v in self.gravity)}]",
            "",
            "[[chain]]",
            'name = "arm"',
            f"base = {{ xyz = [{', '.join(repr(float(v)) for v in self.base_xyz)}], rpy = [0.0, 0.0, {self.base_yaw!r}] }}",
        ]
        for lk in self.links:
            i = np.array(lk.inertia)
            if lk.inertia_form == "izz":
                inertia = f"[{float(i[2, 2])!r}]"
            elif lk.inertia_form == "diag":
                inertia = f"[{float(i[0, 0])!r}, {float(i[1, 1])!r}, {float(i[2, 2])!r}]"
            elif lk.inertia_form == "six":
                inertia = f"[{float(i[0, 0])!r}, {float(i[1, 1])!r}, {float(i[2, 2])!r}, {float(i[0, 1])!r}, {float(i[0, 2])!r}, {float(i[1, 2])!r}]"
            else:
                inertia = "[" + ", ".join("[" + ", ".join(repr(float(v)) for v in row) + "]" for row in i) + "]"
            lim = ""
            if lk.type == "revolute":
                lim = ", limits = [-3.0, 3.0]"
            elif lk.type == "prismatic":
                lim = ", limits = [-0.5, 0.5]"
            vec = lambda v: "[" + ", ".join(repr(float(x)) for x in v) + "]"  # noqa: E731
            out += [
                "",
                "[[chain.link]]",
                f'name = "{lk.name}"',
                f'joint = {{ name = "{lk.joint}", type = "{lk.type}", axis = {vec(lk.axis)}, xyz = {vec(lk.xyz)}, rpy = [0.0, 0.0, {lk.yaw!r}]{lim} }}',
                f"mass = {lk.mass!r}",
                f"com = {vec(lk.com)}",
                f"inertia = {inertia}",
            ]
        out += ["", "[contact]", 'chain = "arm"', f'link = "{self.links[-1].name}"', f"xyz = [{', '.join(repr(float(v)) for v in self.contact_xyz)}]", ""]
        return "\n".join(out)

    def toml_path(self) -> Path:
        return write(self.toml, ".toml", stem=f"planar{self.seed}")

    def random_q(self, rng: np.random.Generator, size: int | None = None) -> np.ndarray:
        shape = (self.n,) if size is None else (size, self.n)
        q = rng.uniform(-3.0, 3.0, size=shape)  # within the revolute joints' limits (-3, 3)
        pris = np.array([t == "prismatic" for t in self.joint_types])
        q[..., pris] = rng.uniform(-0.3, 0.3, size=q[..., pris].shape)
        return q

    def link_angles(self, q) -> np.ndarray:
        """Absolute angle of every link about z (plain numpy, from the description)."""
        q = np.asarray(q, dtype=float)
        theta, out, k = self.base_yaw, [], 0
        for lk in self.links:
            theta = theta + lk.yaw
            if lk.type != "fixed":
                if lk.type == "revolute":
                    theta = theta + np.sign(lk.axis[2]) * q[..., k]
                k += 1
            out.append(theta * np.ones(q.shape[:-1]))
        return np.stack(out, axis=-1)

    def lagrangian(self) -> PlanarLagrangian:
        """The independent sympy model (built once per arm and process: it takes about a second)."""
        key = self.toml
        if key not in _LAGRANGIANS:
            _LAGRANGIANS[key] = _planar_lagrangian(self)
        return _LAGRANGIANS[key]


_LAGRANGIANS: dict[str, PlanarLagrangian] = {}


def planar_arm(seed: int, n: int = 4, prismatic: int = 1, fixed: bool = True, gravity: tuple | None = None) -> PlanarArm:
    """A seeded random planar arm with ``n`` moving joints (``prismatic`` of them prismatic, not the first)."""
    rng = np.random.default_rng(seed)
    pris = set(rng.choice(np.arange(1, n), size=min(prismatic, n - 1), replace=False).tolist()) if prismatic else set()
    forms = ["izz", "diag", "six", "matrix"]
    links: list[PLink] = []

    def body(name, joint, kind, axis, xyz, yaw):
        m = float(rng.uniform(0.3, 3.0))
        com = (float(rng.uniform(-0.2, 0.3)), float(rng.uniform(-0.1, 0.1)), float(rng.uniform(-0.05, 0.05)))
        form = forms[len(links) % len(forms)]
        if form in ("izz", "diag"):
            s = m * rng.uniform(0.002, 0.03, size=3)
            inertia = np.diag([s[1] + s[2], s[0] + s[2], s[0] + s[1]])
            if form == "izz":  # the spec stores [izz] as the thin disc (izz/2, izz/2, izz)
                inertia = np.diag([inertia[2, 2] / 2, inertia[2, 2] / 2, inertia[2, 2]])
        else:
            inertia = random_inertia(rng, m)
        links.append(PLink(name, joint, kind, axis, xyz, yaw, m, com, tuple(tuple(float(v) for v in r) for r in inertia), form))

    for k in range(n):
        xyz = (float(rng.uniform(0.05, 0.4)), float(rng.uniform(-0.1, 0.1)), 0.0) if k else (0.0, 0.0, 0.0)
        yaw = float(rng.uniform(-1.0, 1.0))
        if k in pris:
            a = random_unit(rng, 2)
            axis = (float(a[0]), float(a[1]), 0.0)
            kind = "prismatic"
        else:
            axis = (0.0, 0.0, 1.0 if rng.uniform() < 0.6 else -1.0)
            kind = "revolute"
        body(f"link{k + 1}", f"j{k + 1}", kind, axis, xyz, yaw)
        if fixed and k == 1:
            body(f"link{k + 1}_fixed", f"j{k + 1}_fixed", "fixed", (0.0, 0.0, 1.0),
                 (float(rng.uniform(0.05, 0.2)), float(rng.uniform(-0.1, 0.1)), 0.0), float(rng.uniform(-1.0, 1.0)))
    if gravity is None:
        g = 9.81 * random_unit(rng, 2)
        gravity = (float(g[0]), float(g[1]), 0.0)
    base_xyz = (float(rng.uniform(-0.2, 0.2)), float(rng.uniform(-0.2, 0.2)), 0.0)
    base_yaw = float(rng.uniform(-math.pi, math.pi))
    contact = (float(rng.uniform(0.1, 0.5)), float(rng.uniform(-0.1, 0.1)), 0.0)
    return PlanarArm(seed, links, base_xyz, base_yaw, gravity, contact, name=f"planar_random_{seed}")


@dataclass
class PlanarLagrangian:
    """Independent sympy model of a planar arm: T(q, qd), V(q), and numeric callables.

    ``inertia(q)`` = d^2 T / dqd^2, ``inertia_derivative(q)[j, k, l]`` = dM_jk/dq_l,
    ``gravity(q)`` = dV/dq (the joint load holding the arm still), ``christoffel(q)[j, k, l]``
    = 1/2 (dM_jk/dq_l + dM_jl/dq_k - dM_kl/dq_j), ``contact_position(q)``,
    ``contact_jacobian(q)``, ``com_positions(q)`` (2 x links), ``kinetic_energy(q, qd)``.
    """

    arm: PlanarArm
    q: list = field(default_factory=list)
    qd: list = field(default_factory=list)
    funcs: dict = field(default_factory=dict)

    def inertia(self, q) -> np.ndarray:
        return np.array(self.funcs["M"](*q), dtype=float)

    def inertia_derivative(self, q) -> np.ndarray:
        n = self.arm.n
        d = np.array(self.funcs["dM"](*q), dtype=float)  # (n*n, n): row j*n+k, column l
        return d.reshape(n, n, n)

    def christoffel(self, q) -> np.ndarray:
        d = self.inertia_derivative(q)
        return 0.5 * (d + np.transpose(d, (0, 2, 1)) - np.transpose(d, (2, 0, 1)))

    def gravity(self, q) -> np.ndarray:
        return np.array(self.funcs["g"](*q), dtype=float).reshape(-1)

    def contact_position(self, q) -> np.ndarray:
        return np.array(self.funcs["x"](*q), dtype=float).reshape(-1)

    def contact_jacobian(self, q) -> np.ndarray:
        return np.array(self.funcs["J"](*q), dtype=float)

    def com_positions(self, q) -> np.ndarray:
        return np.array(self.funcs["c"](*q), dtype=float)

    def kinetic_energy(self, q, qd) -> float:
        return float(self.funcs["T"](*q, *qd))

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """Euler-Lagrange: M qdd + sum_kl Gamma_jkl qd_k qd_l + dV/dq."""
        qd = np.asarray(qd, dtype=float)
        return self.inertia(q) @ qdd + np.einsum("jkl,k,l->j", self.christoffel(q), qd, qd) + self.gravity(q)


def _planar_lagrangian(arm: PlanarArm) -> PlanarLagrangian:
    import sympy as sp

    n = arm.n
    q = list(sp.symbols(f"q0:{n}", real=True))
    qd = list(sp.symbols(f"qd0:{n}", real=True))

    def rot(t):
        return sp.Matrix([[sp.cos(t), -sp.sin(t)], [sp.sin(t), sp.cos(t)]])

    def exact(v):
        return sp.nsimplify(v) if v in (0.0, 1.0, -1.0) else sp.Float(v)

    theta = exact(arm.base_yaw)
    p = sp.Matrix([exact(arm.base_xyz[0]), exact(arm.base_xyz[1])])
    coms, angles, k = [], [], 0
    for lk in arm.links:
        pj = p + rot(theta) * sp.Matrix([exact(lk.xyz[0]), exact(lk.xyz[1])])
        theta = theta + exact(lk.yaw)
        if lk.type == "revolute":
            theta = theta + (1 if lk.axis[2] > 0 else -1) * q[k]
            p = pj
            k += 1
        elif lk.type == "prismatic":
            p = pj + q[k] * rot(theta) * sp.Matrix([exact(lk.axis[0]), exact(lk.axis[1])])
            k += 1
        else:
            p = pj
        coms.append(p + rot(theta) * sp.Matrix([exact(lk.com[0]), exact(lk.com[1])]))
        angles.append(theta)
    x = p + rot(theta) * sp.Matrix([exact(arm.contact_xyz[0]), exact(arm.contact_xyz[1])])
    qv, qdv = sp.Matrix(q), sp.Matrix(qd)
    # kinetic energy of every body: 1/2 m |c'|^2 + 1/2 Izz w^2, with c' = dc/dq qd, w = dtheta/dq qd
    T = sp.Integer(0)
    V = sp.Integer(0)
    g = sp.Matrix([exact(arm.gravity[0]), exact(arm.gravity[1])])
    for lk, c, th in zip(arm.links, coms, angles):
        vc = c.jacobian(qv) * qdv
        w = (sp.Matrix([th]).jacobian(qv) * qdv)[0]
        T += sp.Rational(1, 2) * exact(lk.mass) * (vc.T * vc)[0] + sp.Rational(1, 2) * exact(PlanarArm.izz(lk)) * w**2
        V += -exact(lk.mass) * (g.T * c)[0]
    M = sp.hessian(T, qdv)
    dM = sp.Matrix([[sp.diff(M[j, kk], q[l]) for l in range(n)] for j in range(n) for kk in range(n)])
    grav = sp.Matrix([sp.diff(V, qi) for qi in q])
    J = x.jacobian(qv)
    C = sp.Matrix.hstack(*coms)
    funcs = {
        "M": sp.lambdify(q, M, "numpy", cse=True),
        "dM": sp.lambdify(q, dM, "numpy", cse=True),
        "g": sp.lambdify(q, grav, "numpy", cse=True),
        "x": sp.lambdify(q, x, "numpy", cse=True),
        "J": sp.lambdify(q, J, "numpy", cse=True),
        "c": sp.lambdify(q, C, "numpy", cse=True),
        "T": sp.lambdify(q + qd, T, "numpy", cse=True),
    }
    return PlanarLagrangian(arm, q, qd, funcs)


# ----------------------------------------------------------------------------- Pinocchio reference


class PinocchioArm:
    """The spatial arm evaluated with Pinocchio: I*, G, g, rnea, aba, body velocities."""

    def __init__(self, arm: SpatialArm):
        import pinocchio as pin

        self.pin = pin
        self.arm = arm
        self.model, self.fid = arm.pinocchio()
        self.data = self.model.createData()

    def inertia(self, q) -> np.ndarray:
        pin = self.pin
        m = pin.crba(self.model, self.data, np.asarray(q, dtype=float)).copy()
        return np.triu(m) + np.triu(m, 1).T

    def contact_position(self, q) -> np.ndarray:
        pin = self.pin
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return self.data.oMf[self.fid].translation.copy()

    def contact_rotation(self, q) -> np.ndarray:
        """World rotation of the contact link's frame."""
        pin = self.pin
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return self.data.oMf[self.model.getFrameId(self.arm.contact_link, pin.BODY)].rotation.copy()

    def contact_jacobian(self, q) -> np.ndarray:
        pin = self.pin
        j = pin.computeFrameJacobian(self.model, self.data, np.asarray(q, dtype=float), self.fid, pin.LOCAL_WORLD_ALIGNED)
        return j[:3].copy()

    def contact_acceleration(self, q, qd, qdd) -> np.ndarray:
        """Classical (not spatial) acceleration of the contact point: G qdd + qd^T H qd."""
        pin = self.pin
        pin.forwardKinematics(self.model, self.data, np.asarray(q, float), np.asarray(qd, float), np.asarray(qdd, float))
        pin.updateFramePlacements(self.model, self.data)
        return pin.getFrameClassicalAcceleration(self.model, self.data, self.fid, pin.LOCAL_WORLD_ALIGNED).linear.copy()

    def gravity(self, q) -> np.ndarray:
        return self.pin.computeGeneralizedGravity(self.model, self.data, np.asarray(q, dtype=float)).copy()

    def rnea(self, q, qd, qdd) -> np.ndarray:
        return self.pin.rnea(self.model, self.data, np.asarray(q, float), np.asarray(qd, float), np.asarray(qdd, float)).copy()

    def aba(self, q, qd, tau) -> np.ndarray:
        return self.pin.aba(self.model, self.data, np.asarray(q, float), np.asarray(qd, float), np.asarray(tau, float)).copy()

    def inertia_derivative(self, q) -> np.ndarray:
        """dM[j, k, l] = dM_jk / dq_l, exact, from RNEA derivatives with qd = 0, qdd = e_k, no gravity."""
        pin = self.pin
        model = self.model.copy()
        model.gravity = pin.Motion.Zero()
        data = model.createData()
        n = model.nv
        out = np.zeros((n, n, n))
        zero = np.zeros(n)
        for k in range(n):
            e = np.zeros(n)
            e[k] = 1.0
            dtau_dq, _, _ = pin.computeRNEADerivatives(model, data, np.asarray(q, float), zero, e)
            out[:, k, :] = dtau_dq
        return out

    def kinetic_energy_bodies(self, q, qd) -> float:
        """sum over URDF links of 1/2 m |v_c|^2 + 1/2 w^T (R I R^T) w, velocities from Pinocchio frames.

        Masses, centres of mass and inertias are the description's (not Pinocchio's merged bodies).
        """
        pin = self.pin
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, np.asarray(q, float), np.asarray(qd, float))
        pin.updateFramePlacements(model, data)
        total = 0.0
        for lk in self.arm.massive_links():
            fid = model.getFrameId(lk.name, pin.BODY)
            pose = data.oMf[fid]
            vel = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            w, vo = vel.angular, vel.linear
            r = pose.rotation
            c = r @ np.array(lk.com)
            vc = vo + np.cross(w, c)
            iw = r @ lk.inertia_in_link() @ r.T
            total += 0.5 * lk.mass * vc @ vc + 0.5 * w @ iw @ w
        return total

    def kinetic_energy(self, q, qd) -> float:
        return float(self.pin.computeKineticEnergy(self.model, self.data, np.asarray(q, float), np.asarray(qd, float)))


# ----------------------------------------------------------------------------- shared cases

SPATIAL_CASES = {
    # id: keyword arguments of spatial_arm; 4 to 7 joints, prismatic joints, fixed joints, massless links
    "spatial4": dict(seed=101, n=4, prismatic=1, fixed=True, massless=True, tool=True),
    "spatial6": dict(seed=102, n=6, prismatic=2, fixed=True, massless=False, tool=True),
    "spatial7": dict(seed=103, n=7, prismatic=2, fixed=False, massless=True, tool=False),
}

PLANAR_CASES = {
    # id: keyword arguments of planar_arm
    "planar3": dict(seed=201, n=3, prismatic=1, fixed=False),
    "planar4": dict(seed=202, n=4, prismatic=1, fixed=True),
    "planar5": dict(seed=203, n=5, prismatic=2, fixed=True),
}
