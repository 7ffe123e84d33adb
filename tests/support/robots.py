"""The serial chains of the robots in the PyPI package ``example-robot-data``, and their Pinocchio reference.

Shared by ``tests/modeling/test_robots.py`` (a representative subset) and
``bench/bench_robots.py`` (every chain). A chain runs from the URDF's root link to a tool,
end-effector, hand or foot frame the file names; everything off that path is lumped into the
chain (impulsekit) and merged or locked (Pinocchio: ``buildModelFromUrdf`` merges fixed joints
into the parent body, ``buildReducedModel`` locks the moving joints off the path at 0, a
``<mimic>`` joint at its offset). Nothing here uses impulsekit's derivation to produce a reference.
"""

from __future__ import annotations

import math
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

# (label, URDF path under share/example-robot-data/robots, tip link or None for the only leaf)
CHAINS: list[tuple[str, str, str | None]] = [
    ("ur3", "ur_description/urdf/ur3_robot.urdf", "tool0"),
    ("ur3_gripper", "ur_description/urdf/ur3_gripper.urdf", "tool0"),
    ("ur3_limited", "ur_description/urdf/ur3_joint_limited_robot.urdf", "tool0"),
    ("ur5", "ur_description/urdf/ur5_robot.urdf", "tool0"),
    ("ur5_gripper", "ur_description/urdf/ur5_gripper.urdf", "tool0"),
    ("ur5_limited", "ur_description/urdf/ur5_joint_limited_robot.urdf", "tool0"),
    ("ur10", "ur_description/urdf/ur10_robot.urdf", "tool0"),
    ("ur10_limited", "ur_description/urdf/ur10_joint_limited_robot.urdf", "tool0"),
    ("panda", "panda_description/urdf/panda.urdf", "panda_hand_tcp"),
    ("panda_collision", "panda_description/urdf/panda_collision.urdf", "panda_hand_tcp"),
    ("kinova", "kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
    ("xarm7", "xarm_description/urdf/xarm7.urdf", "link_eef"),
    ("z1", "z1_description/urdf/z1.urdf", "gripperMover"),
    ("talos_left_arm", "talos_data/robots/talos_left_arm.urdf", "gripper_left_base_link"),
    ("talos_reduced_arm", "talos_data/robots/talos_reduced.urdf", "gripper_left_base_link"),
    ("talos_full_arm", "talos_data/robots/talos_full_v2.urdf", "gripper_right_base_link"),
    ("talos_leg", "talos_data/robots/talos_reduced_corrected.urdf", "leg_left_6_link"),
    ("baxter_left", "baxter_description/urdf/baxter.urdf", "left_gripper"),
    ("centauro_arm", "centauro_description/urdf/centauro.urdf", "ball1_tip"),
    ("centauro_leg", "centauro_description/urdf/centauro.urdf", "contact_1"),
    ("tiago", "tiago_description/robots/tiago.urdf", "hand_tool_link"),
    ("tiago_no_hand", "tiago_description/robots/tiago_no_hand.urdf", "wrist_ft_tool_link"),
    ("tiago_dual", "tiago_description/robots/tiago_dual.urdf", "hand_left_grasping_frame"),
    ("tiago_pro", "tiago_pro_description/robots/tiago_pro.urdf", "arm_left_tool_link"),
    ("pr2_right", "pr2_description/urdf/pr2.urdf", "r_gripper_tool_frame"),
    ("so100", "so_arm_description/urdf/so100.urdf", None),
    ("so101", "so_arm_description/urdf/so101.urdf", "gripper_frame_link"),
    ("solo", "solo_description/robots/solo.urdf", "FL_FOOT"),
    ("solo12", "solo_description/robots/solo12.urdf", "FL_FOOT"),
    ("anymal", "anymal_b_simple_description/robots/anymal.urdf", "LF_FOOT"),
    ("anymal_c", "anymal_c_simple_description/urdf/anymal.urdf", "LF_FOOT"),
    ("anymal_kinova", "anymal_b_simple_description/robots/anymal-kinova.urdf", "j2s6s200_end_effector"),
    ("hyq", "hyq_description/robots/hyq_no_sensors.urdf", "lf_foot"),
    ("go1", "go1_description/urdf/go1.urdf", "FL_foot"),
    ("go2", "go2_description/urdf/go2.urdf", "FL_foot"),
    ("a1", "a1_description/urdf/a1.urdf", "FL_foot"),
    ("laikago", "laikago_description/urdf/laikago.urdf", "FL_foot"),
    ("b1", "b1_description/urdf/b1.urdf", "FL_foot"),
    ("b1_z1", "b1_description/urdf/b1-z1.urdf", "gripperMover"),
    ("bolt", "bolt_description/robots/bolt.urdf", "FL_FOOT"),
    ("allegro_left", "allegro_hand_description/urdf/allegro_left_hand.urdf", "link_3.0_tip"),
    ("allegro_right", "allegro_hand_description/urdf/allegro_right_hand.urdf", "link_15.0_tip"),
    ("finger_edu", "finger_edu_description/robots/finger_edu.urdf", "finger_tip_link"),
    ("double_pendulum", "double_pendulum_description/urdf/double_pendulum.urdf", None),
    ("double_pendulum_continuous", "double_pendulum_description/urdf/double_pendulum_continuous.urdf", None),
    ("double_pendulum_simple", "double_pendulum_description/urdf/double_pendulum_simple.urdf", None),
    ("two_dofs", "asr_twodof_description/urdf/TwoDofs.urdf", "Tip"),
    ("borinot_flying_arm", "borinot_description/urdf/borinot_flying_arm_2.urdf", "flying_arm_2__ee"),
    ("hextilt_flying_arm", "hextilt_description/urdf/hextilt_flying_arm_5.urdf", "flying_arm_5__gripper"),
    ("human_arm", "human_description/robots/human.urdf", "right_hand"),
    ("icub_arm", "icub_description/robots/icub.urdf", "r_gripper"),
    ("icub_reduced_arm", "icub_description/robots/icub_reduced.urdf", "l_gripper"),
    ("g1_arm", "g1_description/urdf/g1_29dof_rev_1_0.urdf", "right_rubber_hand"),
    ("g1_hand", "g1_description/urdf/g1_29dof_with_hand_rev_1_0.urdf", "right_hand_index_1_link"),
    ("romeo_arm", "romeo_description/urdf/romeo.urdf", "r_gripper"),
    ("romeo_small_arm", "romeo_description/urdf/romeo_small.urdf", "r_gripper"),
    ("romeo_laas_arm", "romeo_description/urdf/romeo_laas_small.urdf", "l_gripper"),
    ("simple_humanoid_arm", "simple_humanoid_description/urdf/simple_humanoid.urdf", "r_wrist"),
    ("simple_humanoid_classical_arm", "simple_humanoid_description/urdf/simple_humanoid_classical.urdf", "r_wrist"),
    ("alex_arm", "alex_description/urdf/alex_nub_hands.urdf", "rightNub"),
    ("alex_sake_finger", "alex_description/urdf/alex_sake_hands.urdf", "RightSakeFingerTip1"),
    ("alex_psyonic_arm", "alex_description/urdf/alex_psyonic_hands.urdf", "RightWristRollLink"),
    ("alexander_leg", "alexander_description/urdf/alexander_v1.lowerBodyOnly.urdf", "LEFT_FOOT_IMU_LINK"),
    ("quadruped", "quadruped_description/urdf/quadruped.urdf", "FL_contact"),
    ("iris_rotor", "iris_description/robots/iris.urdf", "iris__rotor_0"),
]


def robots_root() -> Path | None:
    """``share/example-robot-data/robots`` of the installed package (a cmeel prefix), or None when it is not installed."""
    import sys
    import sysconfig

    for base in [sysconfig.get_paths()["purelib"], *sys.path]:
        cand = Path(base or ".") / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if cand.is_dir():
            return cand
    return None


def mimic_offsets(urdf: Path) -> dict[str, float]:
    """``{joint: offset}`` of every ``<mimic>`` joint, read from the XML (Pinocchio parses them as independent joints)."""
    out = {}
    for j in ET.parse(urdf).getroot().iter("joint"):
        m = j.find("mimic")
        if m is not None:
            out[j.get("name")] = float(m.get("offset", 0.0))
    return out


class PinocchioChain:
    """The chain root -> tip of a URDF in Pinocchio: fixed joints merged, every joint off the path locked."""

    def __init__(self, urdf: Path, tip: str):
        import pinocchio as pin

        self.pin = pin
        full = pin.buildModelFromUrdf(str(urdf))
        fid = full.getFrameId(tip)
        assert fid < full.nframes, f"{urdf.name}: no frame {tip!r} in Pinocchio's model"
        on_path = set()
        jid = full.frames[fid].parentJoint
        while jid > 0:
            on_path.add(jid)
            jid = full.parents[jid]
        q_ref = pin.neutral(full)
        for name, offset in mimic_offsets(urdf).items():
            if full.existJointName(name) and full.joints[full.getJointId(name)].nq == 1:
                q_ref[full.joints[full.getJointId(name)].idx_q] = offset
        locked = [j for j in range(1, full.njoints) if j not in on_path]
        self.model = pin.buildReducedModel(full, locked, q_ref) if locked else full
        self.data = self.model.createData()
        self.fid = self.model.getFrameId(tip)
        self.names = list(self.model.names[1:])

    def configuration(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio's q (cos, sin for a continuous joint) from one angle or length per joint."""
        out = []
        for k, jm in enumerate(self.model.joints[1:]):
            out += [math.cos(q[k]), math.sin(q[k])] if jm.nq == 2 else [q[k]]
        return np.array(out)

    def quantities(self, q: np.ndarray, direction: np.ndarray, speed: float, restitution: float, inv_mass: float) -> dict:
        """Joint-space inertia, contact Jacobian (origin of the tip frame, world axes), gravity load and F_imp (eq. 19)."""
        pin = self.pin
        qp = self.configuration(q)
        m = pin.crba(self.model, self.data, qp)
        m = np.triu(m) + np.triu(m, 1).T
        jac = pin.computeFrameJacobian(self.model, self.data, qp, self.fid, pin.LOCAL_WORLD_ALIGNED)[:3].copy()
        grav = pin.computeGeneralizedGravity(self.model, self.data, qp).copy()
        n = direction / np.linalg.norm(direction)
        mobility = float(n @ jac @ np.linalg.solve(m, jac.T) @ n)
        impulse = (1 + restitution) * speed / (mobility + inv_mass)
        return {"inertia": m.copy(), "contact_jacobian": jac, "gravity": grav, "impulse": impulse}


@dataclass
class Derived:
    """A chain derived in process: the spec and its casadi functions (no files, no C)."""

    spec: object
    functions: dict
    seconds: float

    def quantities(self, q, direction, speed, restitution, inv_mass) -> dict:
        f = self.functions
        out = {k: np.array(f[k][0](q)) for k in ("inertia", "contact_jacobian")}
        out["gravity"] = np.array(f["gravity"][0](q)).ravel()
        imp = f["impulse"][0](q, direction, speed, restitution, inv_mass)
        out["impulse"] = float(imp[0])
        return out


def derive_chain(urdf: Path, tip: str | None) -> Derived:
    """Read the URDF as ``impulsekit derive URDF --tip TIP`` does and build its functions in memory."""
    from impulsekit.modeling.spec import load_spec
    from impulsekit.modeling.sx.functions import build_functions
    from impulsekit.modeling.symbolic.kic import SymbolicArm

    t0 = time.perf_counter()
    spec = load_spec(urdf, tip=tip)
    functions = build_functions(SymbolicArm(spec))
    return Derived(spec, functions, time.perf_counter() - t0)


def max_relative_error(derived: Derived, ref: PinocchioChain, seed: int, n_postures: int = 3) -> dict[str, float]:
    """Largest |impulsekit - Pinocchio| / (max |Pinocchio| + 1e-300) of each quantity over seeded random postures."""
    spec = derived.spec
    rng = np.random.default_rng(seed)
    errs = {"inertia": 0.0, "contact_jacobian": 0.0, "gravity": 0.0, "impulse": 0.0}
    for _ in range(n_postures):
        lo = np.array([max(a, -math.pi) for a, _ in spec.limits])
        hi = np.array([min(b, math.pi) for _, b in spec.limits])
        q = rng.uniform(lo, hi)
        d = rng.normal(size=3)
        args = (d / np.linalg.norm(d), 0.6, float(rng.uniform(0, 1)), 1 / 0.7)
        got, want = derived.quantities(q, *args), ref.quantities(q, *args)
        for k in errs:
            g, w = np.asarray(got[k], float), np.asarray(want[k], float)
            assert g.shape == w.shape, f"{k}: shape {g.shape}, Pinocchio {w.shape}"
            errs[k] = max(errs[k], float(np.max(np.abs(g - w))) / (float(np.max(np.abs(w))) + 1e-300))
    return errs
