"""Moving bases (issue 13): planar and floating base joints against Pinocchio's ``JointModelPlanar`` / ``JointModelFreeFlyer``.

Three models, each derived once per module in process (casadi functions in memory, no C):

* ``random_floating``: a seeded random spatial chain (``tests/support/randomarms.py``) whose root link
  hangs from a ``<joint type="floating">`` in the URDF; Pinocchio parses the same text (its
  URDF reader makes the floating joint a free flyer);
* ``mobile_planar``: another random chain on a TOML chain with ``base = { type = "planar" }``
  (a mobile base moving in the world's horizontal plane); Pinocchio: the URDF with a
  ``JointModelPlanar`` root joint;
* ``urdf_planar``: a random chain whose root hangs from a ``<joint type="planar">`` (axis z);
  Pinocchio parses the same text (a ``JointModelPlanar``);
* ``solo_floating``: Solo's front-left leg with ``--base floating`` (the trunk, the other legs
  locked on it, free); Pinocchio: ``buildModelFromUrdf(path, JointModelFreeFlyer())``, the
  other legs locked with ``buildReducedModel``.

Pinocchio's configuration holds a quaternion (free flyer) or (cos, sin) (planar) and its
velocity is the base's body-frame twist, where impulsekit's coordinates are positions and
ZYX Euler angles with their rates. So the comparisons are of quantities invariant to the
velocity coordinates, or mapped through the rate Jacobian T (v_pinocchio = T phi'), written
here from the definitions: I* = T^T M T, G = J T, J M^-1 J^T = G I*^-1 G^T, the impulse of
eq. (19), and, from ``pinocchio.impulseDynamics`` against a rigid wall, the impulse vector,
the velocity jump (T d phi' = v_after - v_before) and the contact point's velocity after impact.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from tests.support import randomarms as ra
from tests.support import robots

pin = pytest.importorskip("pinocchio")

TOL = 1e-9


def _rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / (np.max(np.abs(b)) + 1e-300))


def _rpy(roll, pitch, yaw) -> np.ndarray:
    return ra.rpy_matrix((roll, pitch, yaw))


class BaseReference:
    """A Pinocchio model whose first joint is a free flyer or a planar joint, and the map from impulsekit's coordinates."""

    def __init__(self, model, fid: int, kind: str):
        self.model, self.fid, self.kind = model, fid, kind
        self.data = model.createData()
        self.nb = 6 if kind == "floating" else 3  # base coordinates on impulsekit's side

    def configuration(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio's q: position and quaternion (x, y, z, w) of R = Rz(yaw) Ry(pitch) Rx(roll); planar (x, y, cos, sin)."""
        rest = list(q[self.nb:])
        if self.kind == "floating":
            quat = pin.Quaternion(_rpy(q[5], q[4], q[3])).coeffs()
            return np.array(list(q[:3]) + list(quat) + rest)
        return np.array([q[0], q[1], math.cos(q[2]), math.sin(q[2])] + rest)

    def rate_map(self, q: np.ndarray) -> np.ndarray:
        """T with v_pinocchio = T phi': the base's body-frame twist from the position and angle rates."""
        n = len(q)
        T = np.eye(n)
        if self.kind == "floating":
            yaw, pitch, roll = q[3], q[4], q[5]
            R = _rpy(roll, pitch, yaw)
            rz, ry = _rpy(0, 0, yaw), _rpy(0, pitch, 0)
            E = np.column_stack([(0, 0, 1), rz @ (0, 1, 0), rz @ ry @ (1, 0, 0)])  # omega_world = E (yaw', pitch', roll')
            T[:3, :3], T[3:6, 3:6] = R.T, R.T @ E
        else:
            c, s = math.cos(q[2]), math.sin(q[2])
            T[:2, :2] = [[c, s], [-s, c]]
        return T

    def quantities(self, q):
        """(M, J, T): joint-space inertia, contact Jacobian (world axes, origin of the contact frame) and the rate map."""
        qp = self.configuration(q)
        M = pin.crba(self.model, self.data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        J = pin.computeFrameJacobian(self.model, self.data, qp, self.fid, pin.LOCAL_WORLD_ALIGNED)[:3].copy()
        return M, J, self.rate_map(q)


def _massive_root(urdf: str) -> str:
    """The random arm's URDF with a massive root link (a free base body must have mass)."""
    inertial = ('<link name="base_link">\n    <inertial>\n      <origin xyz="0.03 -0.02 0.05" rpy="0.3 -0.2 0.1"/>\n'
                '      <mass value="4.2"/>\n      <inertia ixx="0.09" ixy="0.004" ixz="-0.003" iyy="0.07" iyz="0.002" izz="0.05"/>\n'
                "    </inertial>\n  </link>")
    assert '<link name="base_link"/>' in urdf
    return urdf.replace('<link name="base_link"/>', inertial)


def _contact_frame(model, link: str, xyz) -> int:
    body = model.getFrameId(link, pin.BODY)
    frame = model.frames[body]
    placement = frame.placement * pin.SE3(np.eye(3), np.asarray(xyz, float))
    return model.addFrame(pin.Frame("contact_point", frame.parentJoint, body, placement, pin.OP_FRAME))


def _build(spec):
    from impulsekit.modeling.sx.functions import build_functions
    from impulsekit.modeling.symbolic.kic import SymbolicArm

    return build_functions(SymbolicArm(spec))


def _random_floating():
    from impulsekit.modeling.spec import load_spec

    arm = ra.spatial_arm(seed=131, n=4, prismatic=1, fixed=True, massless=True, tool=True)
    text = _massive_root(arm.urdf).replace("</robot>", '  <link name="ground"/>\n  <joint name="free" type="floating">\n'
                                            '    <parent link="ground"/>\n    <child link="base_link"/>\n  </joint>\n</robot>')
    path = ra.write(text, ".urdf", stem="floating131")
    spec = load_spec(path, **arm.derive_kwargs())
    model = pin.buildModelFromXML(text)
    assert model.joints[1].shortname() == "JointModelFreeFlyer", model.joints[1].shortname()
    return spec, BaseReference(model, _contact_frame(model, arm.contact_link, arm.contact_xyz), "floating")


def _mobile_planar():
    from impulsekit.modeling.spec import load_spec

    arm = ra.spatial_arm(seed=132, n=4, prismatic=1, fixed=False, massless=False, tool=True)
    text = _massive_root(arm.urdf)
    upath = ra.write(text, ".urdf", stem="mobile132")
    cx = ", ".join(repr(float(v)) for v in arm.contact_xyz)
    toml = (f'name = "mobile"\n\n[[chain]]\nname = "arm"\nurdf = "{upath.name}"\nbase = {{ type = "planar" }}\n\n'
            f'[contact]\nchain = "arm"\nlink = "{arm.contact_link}"\nxyz = [{cx}]\n')
    spec = load_spec(ra.write(toml, ".toml", stem="mobile132"))
    model = pin.buildModelFromXML(text, pin.JointModelPlanar())
    return spec, BaseReference(model, _contact_frame(model, arm.contact_link, arm.contact_xyz), "planar")


def _urdf_planar():
    from impulsekit.modeling.spec import load_spec

    arm = ra.spatial_arm(seed=133, n=3, prismatic=0, fixed=True, massless=False, tool=True)
    text = _massive_root(arm.urdf).replace("</robot>", '  <link name="ground"/>\n  <joint name="cart" type="planar">\n'
                                            '    <parent link="ground"/>\n    <child link="base_link"/>\n    <axis xyz="0 0 1"/>\n'
                                            '  </joint>\n</robot>')
    spec = load_spec(ra.write(text, ".urdf", stem="urdfplanar133"), **arm.derive_kwargs())
    model = pin.buildModelFromXML(text)
    assert model.joints[1].shortname() == "JointModelPlanar", model.joints[1].shortname()
    return spec, BaseReference(model, _contact_frame(model, arm.contact_link, arm.contact_xyz), "planar")


def _solo(base: str):
    from impulsekit.modeling.spec import load_spec

    path = robots.robots_root() / "solo_description/robots/solo.urdf"
    spec = load_spec(path, tip="FL_FOOT", base=base)
    if base == "fixed":
        return spec, None
    full = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    fid = full.getFrameId("FL_FOOT")
    on_path, jid = set(), full.frames[fid].parentJoint
    while jid > 0:
        on_path.add(jid)
        jid = full.parents[jid]
    model = pin.buildReducedModel(full, [j for j in range(1, full.njoints) if j not in on_path], pin.neutral(full))
    return spec, BaseReference(model, model.getFrameId("FL_FOOT"), "floating")


CASES = ["random_floating", "mobile_planar", "urdf_planar", "solo_floating"]


@pytest.fixture(scope="module")
def models():
    """case -> (spec, casadi functions, BaseReference), derived once per module; and ``solo_fixed``: (spec, functions, None)."""
    makers = {"random_floating": _random_floating, "mobile_planar": _mobile_planar, "urdf_planar": _urdf_planar}
    if robots.robots_root() is not None:
        makers["solo_floating"] = lambda: _solo("floating")
        makers["solo_fixed"] = lambda: _solo("fixed")
    out = {}
    for case, make in makers.items():
        spec, ref = make()
        out[case] = (spec, _build(spec), ref)
    return out


def _case(models, case):
    if case not in models:
        pytest.skip("example-robot-data is not installed (test extra)")
    return models[case]


def _postures(spec, rng, k=3):
    """Seeded random postures: base positions within 1 m, angles anywhere (pitch within its range), joints within their limits."""
    out = []
    for _ in range(k):
        q = []
        for (lo, hi), t in zip(spec.limits, spec.joint_types):
            lo, hi = max(lo, -math.pi if t == "revolute" else -1.0), min(hi, math.pi if t == "revolute" else 1.0)
            q.append(rng.uniform(lo, hi))
        out.append(np.array(q))
    return out


@pytest.mark.parametrize("case", CASES)
def test_names_and_structure(models, case):
    """One base joint with named components, the base body's mass on the last one, massless frames between."""
    spec = _case(models, case)[0]
    kind = "planar" if case in ("mobile_planar", "urdf_planar") else "floating"
    joint = {"random_floating": "free", "urdf_planar": "cart"}.get(case, kind)
    comps = ["x", "y", "yaw"] if kind == "planar" else ["x", "y", "z", "yaw", "pitch", "roll"]
    assert list(spec.joints[: len(comps)]) == [f"arm/{joint}.{c}" for c in comps]
    links = spec.chains[0].links
    assert [lk.mass for lk in links[: len(comps) - 1]] == [0.0] * (len(comps) - 1)
    assert links[len(comps) - 1].name == "base_link" and links[len(comps) - 1].mass > 0
    types = spec.joint_types[: len(comps)]
    assert types == (("prismatic",) * 2 + ("revolute",) if kind == "planar" else ("prismatic",) * 3 + ("revolute",) * 3)
    pitch = [lim for name, lim in zip(spec.joints, spec.limits) if name.endswith(".pitch")]
    assert all(math.pi / 2 - 2e-3 < hi < math.pi / 2 and lo == -hi for lo, hi in pitch)
    others = [lim for name, lim in zip(spec.joints[: len(comps)], spec.limits) if not name.endswith(".pitch")]
    assert others == [(-math.inf, math.inf)] * len(others)


@pytest.mark.parametrize("case", CASES)
def test_inertia_and_jacobian_through_the_rate_map(models, case):
    """I* = T^T M T and G = J T (M, J: Pinocchio's, body-frame base twist), J M^-1 J^T = G I*^-1 G^T, gravity = T^T g."""
    spec, f, ref = _case(models, case)
    rng = np.random.default_rng(sum(map(ord, case)))
    for q in _postures(spec, rng):
        M, J, T = ref.quantities(q)
        inertia = np.array(f["inertia"][0](q))
        G = np.array(f["contact_jacobian"][0](q))
        assert _rel(inertia, T.T @ M @ T) < TOL, case
        assert _rel(G, J @ T) < TOL, case
        assert _rel(G @ np.linalg.solve(inertia, G.T), J @ np.linalg.solve(M, J.T)) < TOL, case
        grav = pin.computeGeneralizedGravity(ref.model, ref.data, ref.configuration(q))
        assert _rel(np.array(f["gravity"][0](q)).ravel(), T.T @ grav) < TOL, case


@pytest.mark.parametrize("case", CASES)
def test_impulse_against_impulse_dynamics(models, case):
    """Eq. (19) against Pinocchio's mobility; eq. (12) and (6) against ``pinocchio.impulseDynamics`` on the contact normal.

    A rigid wall (1/M_c = 0) along a random n, a random restitution and a random motion
    before impact: the impulse vector is Pinocchio's contact impulse times n, the velocity
    jump mapped through T is its v_after - v_before, and the contact point's velocity after
    impact agrees.
    """
    spec, f, ref = _case(models, case)
    rng = np.random.default_rng(7 + sum(map(ord, case)))
    for q in _postures(spec, rng):
        M, J, T = ref.quantities(q)
        n = ra.random_unit(rng)
        e, speed, inv_mc = float(rng.uniform(0, 1)), 0.6, float(rng.uniform(0.5, 3))
        mob = float(n @ J @ np.linalg.solve(M, J.T) @ n)
        imp, mob_ik = (float(np.asarray(x).ravel()[0]) for x in f["impulse"][0](q, n, speed, e, inv_mc))
        assert abs(mob_ik - mob) < TOL * mob and abs(imp - (1 + e) * speed / (mob + inv_mc)) < TOL * imp, case
        qd = rng.normal(size=len(q))
        v_before = T @ qd
        v_contact = J @ v_before
        vo = f["impulse_vector"][0](q, n, v_contact, np.zeros(3), e, 0.0)
        fvec, jump = np.array(vo[0]).ravel(), np.array(vo[1]).ravel()
        v_after = pin.impulseDynamics(ref.model, ref.data, ref.configuration(q), v_before, (n @ J)[None, :], e, 0.0)
        lam = float(np.ravel(ref.data.impulse_c)[0])
        assert _rel(fvec, lam * n) < TOL, case
        assert _rel(T @ jump, v_after - v_before) < TOL, case
        G = np.array(f["contact_jacobian"][0](q))
        assert _rel(G @ (qd + jump), J @ v_after) < TOL, case
        assert abs(n @ J @ v_after + e * (n @ v_contact)) < TOL * abs(n @ v_contact), case  # the wall's restitution law


def test_free_base_lowers_the_effective_mass(models):
    """The physics of the issue: Solo's foot on a free trunk has a smaller effective mass than on a fixed one, same leg posture."""
    spec_f, f_free, _ = _case(models, "solo_floating")
    spec_x, f_fixed, _ = models["solo_fixed"]
    assert spec_x.joints == ("arm/FL_HFE", "arm/FL_KFE") and spec_f.joints[6:] == spec_x.joints
    rng = np.random.default_rng(13)
    ratios = []
    for _ in range(6):
        leg = rng.uniform(-math.pi, math.pi, 2)
        q_free = np.concatenate([[0.0, 0.0, 0.0], rng.uniform(-math.pi, math.pi, 3) * [1, 0.45, 1], leg])
        # the fixed base's frame is the free trunk's frame at its pose: turn n into the trunk frame
        R = _rpy(q_free[5], q_free[4], q_free[3])
        n = ra.random_unit(rng)
        m_free = float(np.array(f_free["effective_mass"][0](q_free, n)[0]).ravel()[0])
        m_fixed = float(np.array(f_fixed["effective_mass"][0](leg, R.T @ n)[0]).ravel()[0])
        ratios.append(m_free / m_fixed)
        total = sum(lk.mass for lk in spec_f.chains[0].links)
        assert m_free < total + 1e-12  # never more than the whole robot's mass
    assert max(ratios) < 0.999, ratios


@pytest.mark.parametrize("case", ["random_floating", "solo_floating"])
def test_free_flyer_momentum_matches_the_external_impulse(models, case):
    """Nothing holds a free-flying system: its momentum changes by the contact impulse alone.

    Linear momentum from the centres of mass (impulsekit's body positions, differentiated by
    central differences, and its velocity jump): sum_i m_i dv_ci = F~_I. Angular momentum
    about the centre of mass from Pinocchio's centroidal momentum at the velocities mapped
    through T: dh_G = (x_I - c) x F~_I.
    """
    spec, f, ref = _case(models, case)
    rng = np.random.default_rng(23 + len(case))
    masses = np.array([lk.mass for c in spec.chains for lk in c.links])
    for q in _postures(spec, rng, k=2):
        n = ra.random_unit(rng)
        qd = rng.normal(size=len(q))
        v_contact = np.array(f["contact_jacobian"][0](q)) @ qd
        vo = f["impulse_vector"][0](q, n, v_contact, np.zeros(3), 0.3, 1 / 0.7)
        fvec, jump = np.array(vo[0]).ravel(), np.array(vo[1]).ravel()
        h = 1e-6
        dcom = np.zeros(3)
        for k in range(len(q)):
            dq = np.zeros(len(q))
            dq[k] = h
            plus, minus = (np.array(f["body_positions"][0](q + s * dq)[1]) for s in (1, -1))
            dcom += ((plus - minus) / (2 * h) @ masses) * jump[k]
        assert _rel(dcom, fvec) < 1e-7, case  # central differences: O(h^2)
        T, qp = ref.rate_map(q), ref.configuration(q)
        h0 = pin.computeCentroidalMomentum(ref.model, ref.data, qp, T @ qd)
        l0, a0 = h0.linear.copy(), h0.angular.copy()
        h1 = pin.computeCentroidalMomentum(ref.model, ref.data, qp, T @ (qd + jump))
        c = ref.data.com[0].copy()
        x = np.array(f["contact_position"][0](q)).ravel()
        assert _rel(h1.linear - l0, fvec) < TOL, case
        assert _rel(h1.angular - a0, np.cross(x - c, fvec)) < TOL, case
        # the free joint carries nothing: the internal impulse at every base component vanishes
        io = f["internal_impulse"][0](q, n, v_contact, np.zeros(3), 0.3, 1 / 0.7)
        force, moment = np.array(io[0]), np.array(io[1])
        scale = np.linalg.norm(fvec) * (1 + np.linalg.norm(x))
        assert np.max(np.abs(force[:, :6])) < TOL * scale and np.max(np.abs(moment[:, :6])) < TOL * scale, case
        assert np.max(np.abs(force[:, 6:])) > 1e-3 * np.linalg.norm(fvec), case  # the leg's joints do carry the blow


def test_components_named_for_the_manifest(models):
    """Component names with dots are kept (the manifest and C map them to safe identifiers)."""
    spec = _case(models, "solo_floating")[0]
    assert all(re.fullmatch(r"arm/floating\.(x|y|z|yaw|pitch|roll)", j) for j in spec.joints[:6])
    assert any("lumped 9 attached links" in n and "base_link" in n for n in spec.notes), spec.notes


@pytest.mark.parametrize("case", ["random_floating", "solo_floating"])
def test_impulse_right_at_the_ends_of_the_pitch_range(models, case):
    """At pitch = +-PITCH_BOUND (1e-3 rad from the Euler singularity, the closest a posture may come) the effective mass
    still matches Pinocchio's quaternion model to 1e-9 (the error grows as about 1e-17 / distance^2)."""
    from impulsekit.modeling.spec.bases import PITCH_BOUND

    spec, f, ref = _case(models, case)
    rng = np.random.default_rng(41)
    for sign in (1.0, -1.0):
        for q in _postures(spec, rng, k=2):
            q[4] = sign * PITCH_BOUND
            M, J, _ = ref.quantities(q)
            n = ra.random_unit(rng)
            mob = float(n @ J @ np.linalg.solve(M, J.T) @ n)
            got = float(np.array(f["effective_mass"][0](q, n)[1]).ravel()[0])
            assert abs(got - mob) < TOL * mob, (case, sign, got, mob)


PLANAR_MODEL = """name = "planar_mobile"
planar = true

[[chain]]
name = "arm"
base = { type = "planar" }

[[chain.link]]
name = "cart"
joint = { type = "fixed", xyz = [0.1, -0.2, 0] }
mass = 5.0
com = [0.05, 0.02, 0]
inertia = [0.05, 0.08, 0.11]

[[chain.link]]
name = "upper"
joint = { name = "shoulder", type = "revolute", axis = [0, 0, 1], xyz = [0.2, 0.1, 0], rpy = [0, 0, 0.3] }
mass = 1.5
com = [0.15, 0.01, 0]
inertia = [0.002, 0.02, 0.021]

[[chain.link]]
name = "fore"
joint = { name = "elbow", type = "revolute", axis = [0, 0, -1], xyz = [0.3, 0, 0] }
mass = 0.9
com = [0.12, -0.02, 0]
inertia = [0.001, 0.01, 0.0105]

[contact]
chain = "arm"
link = "fore"
xyz = [0.25, 0.03, 0]
"""

PLANAR_URDF = """<robot name="planar_mobile">
  <link name="cart"><inertial><origin xyz="0.05 0.02 0"/><mass value="5.0"/>
    <inertia ixx="0.05" iyy="0.08" izz="0.11" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="upper"><inertial><origin xyz="0.15 0.01 0"/><mass value="1.5"/>
    <inertia ixx="0.002" iyy="0.02" izz="0.021" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="fore"><inertial><origin xyz="0.12 -0.02 0"/><mass value="0.9"/>
    <inertia ixx="0.001" iyy="0.01" izz="0.0105" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="shoulder" type="revolute"><parent link="cart"/><child link="upper"/><origin xyz="0.2 0.1 0" rpy="0 0 0.3"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/><origin xyz="0.3 0 0"/>
    <axis xyz="0 0 -1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>
"""


def test_planar_model_on_a_planar_base():
    """``planar = true`` with ``base = { type = "planar" }`` on inline links (the first link's fixed joint becomes the base
    joint) against Pinocchio's JointModelPlanar under the same arm: I* through the rate map, G in the plane, mobility.

    The cart's fixed joint sits at (0.1, -0.2) in the base frame, where Pinocchio's planar joint sits at the origin: a
    constant shift of the whole arm, which changes neither I*, G nor the mobility.
    """
    from impulsekit.modeling.spec import load_spec

    spec = load_spec(ra.write(PLANAR_MODEL, ".toml", stem="planar_mobile"))
    assert spec.joints == ("arm/planar.x", "arm/planar.y", "arm/planar.yaw", "arm/shoulder", "arm/elbow")
    f = _build(spec)
    model = pin.buildModelFromXML(PLANAR_URDF, pin.JointModelPlanar())
    ref = BaseReference(model, _contact_frame(model, "fore", (0.25, 0.03, 0.0)), "planar")
    rng = np.random.default_rng(5)
    for _ in range(3):
        q = np.concatenate([rng.uniform(-1, 1, 2), rng.uniform(-3, 3, 3)])
        M, J, T = ref.quantities(q)
        inertia = np.array(f["inertia"][0](q))
        G = np.array(f["contact_jacobian"][0](q))
        assert _rel(inertia, T.T @ M @ T) < TOL
        assert _rel(G, (J @ T)[:2]) < TOL
        n = ra.random_unit(rng, 2)
        mob = float(n @ (J @ np.linalg.solve(M, J.T))[:2, :2] @ n)
        got = float(np.array(f["effective_mass"][0](q, n)[1]).ravel()[0])
        assert abs(got - mob) < TOL * mob


def test_planar_base_moves_in_the_world_plane_normal_to_gravity():
    """A tilted chain base (rpy) on a planar base: the base slides along two orthogonal horizontal world axes and turns
    about the vertical (the default normal is against gravity, not the base frame's z)."""
    from impulsekit.modeling.spec import load_spec

    text = PLANAR_MODEL.replace('planar = true\n', 'gravity = [0, 0, -9.81]\n').replace(
        'base = { type = "planar" }', 'base = { type = "planar", rpy = [0.4, -0.3, 0.2], xyz = [0.1, 0.2, 0.3] }')
    spec = load_spec(ra.write(text, ".toml", stem="tilted_mobile"))
    f = _build(spec)
    rng = np.random.default_rng(9)
    for _ in range(3):
        q = np.concatenate([rng.uniform(-1, 1, 2), rng.uniform(-3, 3, 3)])
        G = np.array(f["contact_jacobian"][0](q))
        u, w = G[:, 0], G[:, 1]
        assert abs(u[2]) < 1e-12 and abs(w[2]) < 1e-12
        np.testing.assert_allclose([u @ u, w @ w, u @ w], [1, 1, 0], atol=1e-12)
        origins = np.array(f["body_positions"][0](q)[0])  # the chain's base, then planar.x, planar.y, cart, ...
        x = np.array(f["contact_position"][0](q)).ravel()
        np.testing.assert_allclose(G[:, 2], np.cross([0, 0, 1], x - origins[:, 3]), atol=1e-12)  # yaw about the cart's vertical
        rb = _rpy(0.4, -0.3, 0.2)
        np.testing.assert_allclose(origins[:, 3], [0.1, 0.2, 0.3] + rb @ [0.1, -0.2, 0] + q[0] * u + q[1] * w, atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_plane_axes_are_orthonormal_and_right_handed(seed):
    from impulsekit.modeling.spec.bases import plane_axes

    a = ra.random_unit(np.random.default_rng(seed))
    u, w = (np.array(v) for v in plane_axes(tuple(a)))
    np.testing.assert_allclose([u @ u, w @ w, u @ w, u @ a, w @ a], [1, 1, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(np.cross(u, w), a, atol=1e-15)
    assert plane_axes((0.0, 0.0, 1.0)) == ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))


@pytest.mark.parametrize("limits", ['{ "floating.z" = [0, 1] }', '{ "floating.pitch" = [-1.5697963267948966, 1.5697963267948966] }'])
def test_limiting_a_component_keeps_the_default_pitch_range(tmp_path, limits):
    """``limits = { "floating.z" = [0, 1] }`` (the README's example) was refused with a pitch-range error: the default
    range +-(90 deg - 1e-3 rad) failed the 1e-3 rad clearance check by one rounding; the same range given explicitly too."""
    from impulsekit.modeling.spec import load_spec

    text = (Path(__file__).resolve().parents[2] / "tests/data/bad_specs/base_pitch_range_singular.toml").read_text()
    path = tmp_path / "b.toml"
    path.write_text(text.replace('limits = { "floating.pitch" = [-2.0, 1.0] }', f"limits = {limits}"))
    spec = load_spec(path)
    pitch = dict(zip(spec.joints, spec.limits))["arm/floating.pitch"]
    assert pitch == pytest.approx((-(math.pi / 2 - 1e-3), math.pi / 2 - 1e-3), abs=1e-15)
