"""MuJoCo's and Pinocchio's own numbers for an MJCF arm (tests and benchmarks only).

MuJoCo compiles a copy of the file whose meshes are replaced by a small tetrahedron given
inline (no mesh file is read; bodies with an ``<inertial>`` keep their dynamics), so nothing
of impulsekit's MJCF reader enters the reference: M from ``mj_fullM`` (armature included),
the contact point's ``mj_jac`` and ``qfrc_bias`` at zero velocity (gravity), every joint off
the chain at ``qpos0``. Pinocchio reads the original file with ``buildModelFromMJCF``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

_TET = [0, 0, 0, 0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.01]


class MujocoArm:
    """The compiled MuJoCo model of ``xml`` and the dof addresses of ``joints`` (MJCF joint names)."""

    def __init__(self, xml: str | Path, joints: list[str]):
        import mujoco

        self.mj = mujoco
        spec = mujoco.MjSpec.from_file(str(xml))
        for mesh in spec.meshes:  # an inline placeholder: no file read
            mesh.name = mesh.name or Path(mesh.file).stem
            mesh.file = ""
            mesh.uservert = _TET
        for mat in spec.materials:
            mat.textures = [""] * len(mat.textures)
        for tex in list(spec.textures):
            spec.delete(tex) if hasattr(spec, "delete") else tex.delete()  # newer MuJoCo 3 / 3.3
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        jid = [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in joints]
        self.qpos = [int(self.model.jnt_qposadr[j]) for j in jid]
        self.dofs = [int(self.model.jnt_dofadr[j]) for j in jid]

    def at(self, q: np.ndarray, body: str, xyz) -> dict:
        """M (chain block), the contact point's translational Jacobian and the gravity load at ``q`` (the chain's joints)."""
        mj, m, d = self.mj, self.model, self.data
        d.qpos[:] = m.qpos0
        d.qpos[self.qpos] = q
        d.qvel[:] = 0.0
        mj.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        if hasattr(d, "qM"):  # MuJoCo 3.3: mj_fullM(m, dst, qM); newer 3.x: mj_fullM(m, d, dst)
            mj.mj_fullM(m, M, d.qM)
        else:
            mj.mj_fullM(m, d, M)
        b = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, body)
        point = d.xpos[b] + d.xmat[b].reshape(3, 3) @ np.asarray(xyz, dtype=float)
        jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mj.mj_jac(m, d, jacp, jacr, point, b)
        ix = np.ix_(self.dofs, self.dofs)
        return {"inertia": M[ix], "contact_jacobian": jacp[:, self.dofs], "gravity": d.qfrc_bias[self.dofs].copy()}


class PinocchioArm:
    """Pinocchio's model of ``xml`` (``buildModelFromMJCF``), the chain's joints by MJCF name."""

    def __init__(self, xml: str | Path, joints: list[str], qpos0: np.ndarray | None = None):
        import pinocchio as pin

        self.pin = pin
        self.model = pin.buildModelFromMJCF(str(xml))
        self.data = self.model.createData()
        ids = [self.model.getJointId(n) for n in joints]
        self.idx_q = [self.model.joints[i].idx_q for i in ids]
        self.idx_v = [self.model.joints[i].idx_v for i in ids]
        self.q0 = pin.neutral(self.model) if qpos0 is None else qpos0

    def at(self, q: np.ndarray, body: str, xyz) -> dict:
        pin, m, d = self.pin, self.model, self.data
        qq = self.q0.copy()
        qq[self.idx_q] = q
        M = pin.crba(m, d, qq)
        M = np.triu(M) + np.triu(M, 1).T
        g = pin.computeGeneralizedGravity(m, d, qq)
        pin.forwardKinematics(m, d, qq)
        pin.updateFramePlacements(m, d)
        fid = m.getFrameId(body)
        frame = m.frames[fid]
        pin.computeJointJacobians(m, d, qq)
        oMf = d.oMf[fid]
        point = oMf.translation + oMf.rotation @ np.asarray(xyz, dtype=float)
        J = pin.getFrameJacobian(m, d, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        r = point - oMf.translation
        Jp = J[:3] - np.cross(r, J[3:].T).T  # the point's velocity: v_frame + w x r
        del frame
        ix = np.ix_(self.idx_v, self.idx_v)
        return {"inertia": M[ix], "contact_jacobian": Jp[:, self.idx_v], "gravity": g[self.idx_v]}
