"""A seeded random torso with two arms (a tree of chains), as a TOML spec and as the same tree in Pinocchio (tests only).

:func:`torso_arms` draws the numbers once (joint origins and rpy, unit axes, masses, centres of
mass, physically valid inertias, the arms' bases on the chest link); :meth:`TorsoArms.toml`
writes them as an impulsekit spec (the arms as chains with ``base = { chain = "torso", link =
"chest", ... }``) and :meth:`TorsoArms.urdf` as one URDF tree, which
:meth:`TorsoArms.pinocchio` reads with ``buildModelFromUrdf``. Nothing here uses impulsekit's
derivation; the Pinocchio side never sees the spec.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from tests.support.randomarms import fmt, random_inertia, random_unit, rpy_matrix, write


def rpy_of(r: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw of a rotation matrix (R = Rz(y) Ry(p) Rx(r), pitch away from +-pi/2)."""
    pitch = math.atan2(-r[2, 0], math.hypot(r[0, 0], r[1, 0]))
    return (math.atan2(r[2, 1], r[2, 2]), pitch, math.atan2(r[1, 0], r[0, 0]))


@dataclass
class TLink:
    name: str
    joint: str
    type: str
    axis: np.ndarray
    xyz: np.ndarray
    rpy: np.ndarray
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    limits: tuple[float, float]


@dataclass
class TChain:
    name: str
    links: list[TLink]
    base_xyz: np.ndarray
    base_rpy: np.ndarray
    on: tuple[str, str] | None = None  # (chain, link) the base sits on


@dataclass
class TorsoArms:
    """The numbers of a torso with two arms; ``closure`` adds a weld between the hands (the saw)."""

    chains: list[TChain]
    contact: tuple[str, str, np.ndarray]
    closure: tuple[tuple[str, str, np.ndarray], tuple[str, str, np.ndarray, np.ndarray]] | None = None
    independent: list[str] = field(default_factory=list)

    @property
    def joints(self) -> list[str]:
        """Qualified names, chains in file order (torso first)."""
        return [f"{c.name}/{lk.joint}" for c in self.chains for lk in c.links if lk.type != "fixed"]

    def toml(self, name: str = "torso_arms") -> str:
        out = [f'name = "{name}"', "gravity = [0.0, 0.0, -9.81]"]
        if self.independent:
            out.append("independent = [" + ", ".join(f'"{j}"' for j in self.independent) + "]")
        for c in self.chains:
            out += ["", "[[chain]]", f'name = "{c.name}"']
            base = f"xyz = [{_l(c.base_xyz)}], rpy = [{_l(c.base_rpy)}]"
            if c.on:
                base = f'chain = "{c.on[0]}", link = "{c.on[1]}", ' + base
            out.append(f"base = {{ {base} }}")
            for lk in c.links:
                i = lk.inertia
                lim = f", limits = [{lk.limits[0]!r}, {lk.limits[1]!r}]" if lk.type != "fixed" else ""
                out += ["[[chain.link]]", f'name = "{lk.name}"',
                        f'joint = {{ name = "{lk.joint}", type = "{lk.type}", axis = [{_l(lk.axis)}], xyz = [{_l(lk.xyz)}], rpy = [{_l(lk.rpy)}]{lim} }}',
                        f"mass = {lk.mass!r}", f"com = [{_l(lk.com)}]",
                        f"inertia = [{_l([i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]])}]"]
        if self.closure:
            (ca, la, xa), (cb, lb, xb, rb) = self.closure
            out += ["", "[[closure]]", 'type = "weld"', f'a = {{ chain = "{ca}", link = "{la}", xyz = [{_l(xa)}] }}',
                    f'b = {{ chain = "{cb}", link = "{lb}", xyz = [{_l(xb)}], rpy = [{_l(rb)}] }}']
        c, lk, x = self.contact
        out += ["", "[contact]", f'chain = "{c}"', f'link = "{lk}"', f"xyz = [{_l(x)}]", ""]
        return "\n".join(out)

    def toml_path(self, name: str = "torso_arms"):
        return write(self.toml(name), ".toml", name)

    def urdf(self) -> str:
        """One URDF tree: world -> torso mount -> torso links; chest -> each arm's mount -> its links; frames at the contact and closure points."""
        out = ['<robot name="torso_arms">', '  <link name="world"/>']
        for c in self.chains:
            parent = "world" if c.on is None else f"{c.on[0]}__{c.on[1]}"
            mount = f"{c.name}__mount"
            out += [f'  <link name="{mount}"/>', _joint(f"{c.name}__mount_joint", "fixed", parent, mount, c.base_xyz, c.base_rpy)]
            parent = mount
            for lk in c.links:
                child = f"{c.name}__{lk.name}"
                out.append(_joint(f"{c.name}__{lk.joint}", lk.type, parent, child, lk.xyz, lk.rpy, lk.axis, lk.limits))
                i = lk.inertia
                out += [f'  <link name="{child}"><inertial><origin xyz="{fmt(lk.com)}" rpy="0 0 0"/><mass value="{lk.mass!r}"/>'
                        f'<inertia ixx="{fmt(i[0, 0])}" ixy="{fmt(i[0, 1])}" ixz="{fmt(i[0, 2])}" iyy="{fmt(i[1, 1])}" iyz="{fmt(i[1, 2])}" izz="{fmt(i[2, 2])}"/>'
                        "</inertial></link>"]
                parent = child
        frames = [("contact", self.contact[0], self.contact[1], self.contact[2], np.zeros(3))]
        if self.closure:
            (ca, la, xa), (cb, lb, xb, rb) = self.closure
            frames += [("weld_a", ca, la, xa, np.zeros(3)), ("weld_b", cb, lb, xb, rb)]
        for name, c, lk, x, r in frames:
            out += [f'  <link name="{name}"/>', _joint(f"{name}_joint", "fixed", f"{c}__{lk}", name, x, r)]
        out.append("</robot>")
        return "\n".join(out) + "\n"

    def pinocchio(self):
        """``(model, joint order)``: Pinocchio's model of :meth:`urdf` and, for each spec joint, its index in Pinocchio's v."""
        import pinocchio as pin

        model = pin.buildModelFromUrdf(str(write(self.urdf(), ".urdf", "torso_arms")))
        order = [model.joints[model.getJointId(j.replace("/", "__"))].idx_v for j in self.joints]
        return model, order


def _l(v) -> str:
    return ", ".join(repr(float(x)) for x in np.ravel(v))


def _joint(name, jtype, parent, child, xyz, rpy, axis=None, limits=None) -> str:
    s = f'  <joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/><origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>'
    if jtype != "fixed":
        s += f'<axis xyz="{fmt(axis)}"/><limit lower="{limits[0]!r}" upper="{limits[1]!r}" effort="100" velocity="10"/>'
    return s + "</joint>"


def _link(rng, name: str, joint: str, jtype: str, reach: float) -> TLink:
    mass = float(rng.uniform(0.5, 3.0))
    lim = (-3.0, 3.0) if jtype == "revolute" else (-0.2, 0.2)
    return TLink(name, joint, jtype, random_unit(rng), rng.uniform(-reach, reach, 3), rng.uniform(-1.0, 1.0, 3), mass,
                 rng.uniform(-0.1, 0.1, 3), random_inertia(rng, mass), lim)


def torso_arms(seed: int, arm_joints: tuple[int, int] = (3, 3), prismatic: bool = True, torso_joints: int = 2) -> TorsoArms:
    """A random torso (one or two revolute joints, the chest last) with a left and a right arm based on the chest.

    ``arm_joints``: the moving joints of the left and the right arm. The right arm's second
    joint is prismatic when ``prismatic``; the left arm ends in a fixed tool link (its own
    body). The contact point is on the left arm's last moving link.
    """
    rng = np.random.default_rng(seed)
    torso = TChain("torso", [_link(rng, "waist", "yaw", "revolute", 0.1), _link(rng, "chest", "pitch", "revolute", 0.3)][2 - torso_joints:],
                   np.array([0.0, 0.0, 0.5]), np.zeros(3))
    torso.links[-1].name = "chest"
    torso.links[0].axis = np.array([0.0, 0.0, 1.0])
    arms = []
    for (side, sign), count in zip((("left", 1.0), ("right", -1.0)), arm_joints):
        links = []
        for k in range(count):
            jtype = "prismatic" if prismatic and side == "right" and k == 1 else "revolute"
            links.append(_link(rng, f"l{k}", f"j{k}", jtype, 0.25))
        if side == "left":
            tool = _link(rng, "tool", "tool_mount", "fixed", 0.1)
            links.append(tool)
        arms.append(TChain(side, links, np.array([0.05, sign * 0.2, 0.3]) + rng.uniform(-0.05, 0.05, 3), rng.uniform(-0.5, 0.5, 3),
                           ("torso", "chest")))
    last = f"l{arm_joints[0] - 1}"
    return TorsoArms([torso, *arms], ("left", last, rng.uniform(-0.1, 0.1, 3)))


def with_saw(arms: TorsoArms, q: np.ndarray, independent: list[str] | None = None) -> TorsoArms:
    """The same tree with the hands welded to one saw: frame b on the right hand placed where frame a is at posture ``q``.

    ``q``: one value per joint of :attr:`TorsoArms.joints`; the weld then holds at ``q``.
    """
    import pinocchio as pin

    model, order = arms.pinocchio()
    data = model.createData()
    qp = np.zeros(model.nq)
    qp[order] = q
    pin.framesForwardKinematics(model, data, qp)
    last = [lk.name for lk in arms.chains[2].links if lk.type != "fixed"][-1]
    xa = np.array([0.05, 0.02, -0.03])
    ta = data.oMf[model.getFrameId(f"left__{arms.contact[1]}")].homogeneous @ _pose(xa, np.zeros(3))
    tb_link = data.oMf[model.getFrameId(f"right__{last}")].homogeneous
    tb = np.linalg.inv(tb_link) @ ta  # frame b in the right hand's frame, on frame a at q
    closure = (("left", arms.contact[1], xa), ("right", last, tb[:3, 3], np.array(rpy_of(tb[:3, :3]))))
    return TorsoArms(arms.chains, arms.contact, closure, list(independent or []))


def _pose(xyz, rpy) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = rpy_matrix(rpy)
    t[:3, 3] = xyz
    return t
