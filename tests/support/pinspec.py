"""A Pinocchio model of a TOML spec's inline chains, written from the spec's numbers (tests only).

Every chain hangs from the universe at its base; each inline link becomes a Pinocchio joint
(revolute or prismatic about its unit axis) with the link's body, a fixed joint's link is
appended to the body of the joint before it. Frames mark the contact point and each
closure's two frames. Mimic joints are ordinary independent joints here: the tests build
the transfer to the independent set by hand. Nothing from ``modeling/`` is used.
"""

from __future__ import annotations

import numpy as np

from tests.support.randomarms import rpy_matrix


def _inertia(raw, planar: bool) -> np.ndarray:
    if len(raw) == 1:  # a planar [izz]: the thin disc the spec stores
        return np.diag([raw[0] / 2, raw[0] / 2, raw[0]])
    if len(raw) == 3 and not isinstance(raw[0], list):
        return np.diag(raw)
    if len(raw) == 6:
        ixx, iyy, izz, ixy, ixz, iyz = raw
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    return np.array(raw, dtype=float)


class SpecModel:
    """Pinocchio's model of ``data`` (the parsed TOML of an inline-link spec).

    Attributes: ``model``, ``data``, ``joints`` (qualified names in spec order, one per
    Pinocchio joint, id = index + 1), ``frame`` (``"contact"``, ``"closure0a"``, ... -> frame id).
    """

    def __init__(self, data: dict):
        import pinocchio as pin

        self.pin = pin
        model = pin.Model()
        model.gravity.linear[:] = np.array(data.get("gravity", [0, -9.81, 0] if data.get("planar") else [0, 0, -9.81]), dtype=float)
        self.joints: list[str] = []
        where: dict[tuple[str, str], tuple[int, pin.SE3]] = {}  # (chain, link) -> (joint id, link frame in that joint's frame)
        for ch in data["chain"]:
            base = ch.get("base", {})
            parent, pose = 0, pin.SE3(rpy_matrix(base.get("rpy", [0, 0, 0])), np.array(base.get("xyz", [0, 0, 0]), dtype=float))
            for lk in ch["link"]:
                j = lk["joint"]
                pose = pose * pin.SE3(rpy_matrix(j.get("rpy", [0, 0, 0])), np.array(j.get("xyz", [0, 0, 0]), dtype=float))
                if j["type"] != "fixed":
                    axis = np.array(j.get("axis", [0, 0, 1]), dtype=float)
                    axis /= np.linalg.norm(axis)
                    jm = pin.JointModelRevoluteUnaligned(axis) if j["type"] in ("revolute", "continuous") else pin.JointModelPrismaticUnaligned(axis)
                    parent = model.addJoint(parent, jm, pose, f"{ch['name']}/{j['name']}")
                    self.joints.append(f"{ch['name']}/{j['name']}")
                    pose = pin.SE3.Identity()
                inertia = pin.Inertia(float(lk["mass"]), np.array(lk.get("com", [0, 0, 0]), dtype=float), _inertia(lk["inertia"], data.get("planar")))
                model.appendBodyToJoint(parent, inertia, pose)
                where[(ch["name"], lk["name"])] = (parent, pose)
        self.frame: dict[str, int] = {}
        frames = [("contact", data["contact"])] + [(f"closure{i}{e}", cl[e]) for i, cl in enumerate(data.get("closure", [])) for e in "ab"]
        for name, fr in frames:
            jid, pose = where[(fr["chain"], fr["link"])]
            local = pose * pin.SE3(rpy_matrix(fr.get("rpy", [0, 0, 0])), np.array(fr.get("xyz", [0, 0, 0]), dtype=float))
            self.frame[name] = model.addFrame(pin.Frame(name, jid, 0, local, pin.FrameType.OP_FRAME))
        self.model = model
        self.data = model.createData()

    def kinematics(self, q: np.ndarray) -> None:
        pin = self.pin
        pin.forwardKinematics(self.model, self.data, q)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)

    def jacobian(self, frame: str) -> np.ndarray:
        """The 6 x N Jacobian of a frame at its origin, world axes (linear rows first); call :meth:`kinematics` first."""
        pin = self.pin
        return pin.getFrameJacobian(self.model, self.data, self.frame[frame], pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)

    def inertia(self, q: np.ndarray) -> np.ndarray:
        M = self.pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T

    def local_force(self, frame: str, force: np.ndarray, moment: np.ndarray):
        """A world force (at the frame's origin) and moment as a pin.Force in its parent joint's frame, and that joint's id."""
        pin = self.pin
        fr = self.model.frames[self.frame[frame]]
        oMi = self.data.oMi[fr.parentJoint]
        p = self.data.oMf[self.frame[frame]].translation
        lin = oMi.rotation.T @ force
        ang = oMi.rotation.T @ (moment + np.cross(p - oMi.translation, force))
        return fr.parentJoint, pin.Force(lin, ang)


def spec_data(spec) -> dict:
    """The inline-link TOML data of a validated spec's chains (every number as the spec holds it), for :class:`SpecModel`.

    A reader's spec (URDF, MJCF) is read back into Pinocchio this way from its numbers alone,
    with no derivation: the reference for what the reader took from the file.
    """
    chains = []
    for ch in spec.chains:
        links = [{"name": lk.name, "joint": {"name": lk.joint.name, "type": lk.joint.type, "axis": list(lk.joint.axis),
                                            "xyz": list(lk.joint.xyz), "rpy": list(lk.joint.rpy)},
                  "mass": lk.mass, "com": list(lk.com), "inertia": [list(r) for r in lk.inertia]} for lk in ch.links]
        chains.append({"name": ch.name, "base": {"xyz": list(ch.base_xyz), "rpy": list(ch.base_rpy)}, "link": links})
    c = spec.contact
    return {"name": spec.name, "gravity": list(spec.gravity), "chain": chains,
            "contact": {"chain": c.chain, "link": c.link, "xyz": list(c.xyz), "rpy": list(c.rpy)}}
