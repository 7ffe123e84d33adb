"""Mimic joints as dependent joints (issue 13, defect 6) against Pinocchio's full model and a hand-built transfer.

Pinocchio reads every mimic joint as an ordinary joint: its model is over all joints phi.
The test builds the transfer G = d phi / d phi_a by hand from the mimic multipliers (a mimic
of a mimic multiplies through) and reduces: I*_a = G^T M G, J_a = J G, gravity G^T g and the
impulse of eq. (19) from those. Nothing of impulsekit's derivation enters the reference.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import impulsekit as ik
from impulsekit.core.errors import SpecError
from impulsekit.modeling.derive import derive
from impulsekit.modeling.spec import load_spec, parse_spec
from tests.support.pinspec import SpecModel

pin = pytest.importorskip("pinocchio")

_INERTIAL = '<inertial><origin xyz="{c}"/><mass value="{m}"/><inertia ixx="{i[0]}" iyy="{i[1]}" izz="{i[2]}" ixy="{i[3]}" ixz="0" iyz="0"/></inertial>'
_LIMIT = '<limit lower="{lo}" upper="{hi}" effort="10" velocity="2"/>'

# a spatial chain with a revolute mimic (j3 = 0.7 j2 + 0.1) and a prismatic one (j5 = -1.5 j4) on the path
MIMIC_URDF = f"""<robot name="mimic_chain">
  <link name="base"/>
  <link name="l1">{_INERTIAL.format(c="0.1 0 0.05", m=1.2, i=(0.01, 0.012, 0.009, 0.001))}</link>
  <link name="l2">{_INERTIAL.format(c="0.15 0.02 0", m=0.8, i=(0.004, 0.006, 0.005, 0.0))}</link>
  <link name="l3">{_INERTIAL.format(c="0.1 0 0.01", m=0.5, i=(0.002, 0.003, 0.0025, 0.0002))}</link>
  <link name="l4">{_INERTIAL.format(c="0.05 0 0", m=0.3, i=(0.001, 0.001, 0.001, 0.0))}</link>
  <link name="l5">{_INERTIAL.format(c="0.03 0.01 0", m=0.2, i=(0.0005, 0.0006, 0.0007, 0.0))}</link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>{_LIMIT.format(lo=-3, hi=3)}</joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.2 0 0.1" rpy="0.1 0 0"/><axis xyz="0 1 0"/>{_LIMIT.format(lo=-2, hi=2)}</joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>{_LIMIT.format(lo=-2.5, hi=2.5)}<mimic joint="j2" multiplier="0.7" offset="0.1"/></joint>
  <joint name="j4" type="prismatic"><parent link="l3"/><child link="l4"/><origin xyz="0.2 0 0" rpy="0 0.2 0"/><axis xyz="1 0 0"/>{_LIMIT.format(lo=-0.2, hi=0.2)}</joint>
  <joint name="j5" type="prismatic"><parent link="l4"/><child link="l5"/><origin xyz="0.1 0 0"/><axis xyz="0 0 1"/>{_LIMIT.format(lo=-0.3, hi=0.3)}<mimic joint="j4" multiplier="-1.5"/></joint>
</robot>
"""


def _finger(side: str, y: float, wrist: dict | None, knuckle: dict | None) -> dict:
    """One finger of a parallel gripper as a chain from the (fixed) mount: wrist, knuckle, tip (tip keeps parallel: -1 x knuckle)."""
    def joint(name, axis, xyz, mimic=None):
        return {"name": name, "type": "revolute", "axis": axis, "xyz": xyz, "limits": [-2.0, 2.0], **({"mimic": mimic} if mimic else {})}
    return {"name": side, "base": {"xyz": [0.0, 0.0, 0.0]}, "link": [
        {"name": "palm", "joint": joint("wrist", [0, 0, 1], [0, 0, 0], wrist), "mass": 0.3, "com": [0.0, y / 2, 0.03], "inertia": [4e-4, 3e-4, 5e-4]},
        {"name": "finger", "joint": joint("knuckle", [1, 0, 0], [0.0, y, 0.06], knuckle), "mass": 0.08, "com": [0, 0, 0.025],
         "inertia": [2e-5, 2e-5, 5e-6]},
        {"name": "tip", "joint": joint("tip", [1, 0, 0], [0.0, 0.0, 0.05], {"joint": f"{side}/knuckle", "multiplier": -1.0}),
         "mass": 0.04, "com": [0, -y / 8, 0.015], "inertia": [5e-6, 5e-6, 2e-6]},
    ]}


def gripper_data(**top) -> dict:
    """A parallel gripper: the right finger mirrors the left (knuckle -1x, across chains; its tip a mimic of a mimic); contact on the left pad."""
    return {"name": "gripper", "gravity": [0, 0, -9.81], **top,
            "chain": [_finger("left", 0.04, None, None),
                      _finger("right", -0.04, {"joint": "left/wrist"}, {"joint": "left/knuckle", "multiplier": -1.0, "offset": 0.05})],
            "contact": {"chain": "left", "link": "tip", "xyz": [0.0, -0.005, 0.03]}}


def transfer(model: ik.Model, mimics: list[dict]) -> tuple[np.ndarray, np.ndarray]:
    """G = d phi / d phi_a (N x na) and c, with phi = G phi_a + c, from the mimic table alone."""
    names, ia = list(model.joints), [model.joints.index(j) for j in model.independent]
    rows = {names[j]: (np.eye(len(ia))[k], 0.0) for k, j in enumerate(ia)}
    pending = {m["joint"]: m for m in mimics}
    while pending:
        for name, m in list(pending.items()):
            if m["follows"] in rows:
                g, c = rows[m["follows"]]
                rows[name] = (m["multiplier"] * g, m["multiplier"] * c + m["offset"])
                del pending[name]
    return np.array([rows[n][0] for n in names]), np.array([rows[n][1] for n in names])


def reference(pm, data, fid: int, phi: np.ndarray, G: np.ndarray) -> dict:
    M = pin.crba(pm, data, phi)
    M = np.triu(M) + np.triu(M, 1).T
    J = pin.computeFrameJacobian(pm, data, phi, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
    g = pin.computeGeneralizedGravity(pm, data, phi)
    return {"inertia": G.T @ M @ G, "contact_jacobian": J @ G, "gravity": G.T @ g}


def check_against(model: ik.Model, pm, fid: int, mimics: list[dict], seed: int) -> None:
    data = pm.createData()
    G, c = transfer(model, mimics)
    rng = np.random.default_rng(seed)
    for _ in range(4):
        qa = rng.uniform(0.6 * model.limits[:, 0], 0.6 * model.limits[:, 1])
        phi = G @ qa + c
        np.testing.assert_allclose(model.assemble(qa).joints[0], phi, rtol=0, atol=1e-12)  # linear: solved exactly
        ref = reference(pm, data, fid, phi, G)
        for name in ("inertia", "contact_jacobian", "gravity"):
            got = getattr(model, name)(qa)
            np.testing.assert_allclose(got, ref[name], rtol=0, atol=1e-9 * max(1.0, np.abs(ref[name]).max()), err_msg=name)
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        e, mc, speed = float(rng.uniform(0, 1)), float(rng.uniform(0.2, 2)), 0.6
        Ja, Ia = ref["contact_jacobian"], ref["inertia"]
        want = (1 + e) * speed / (n @ Ja @ np.linalg.solve(Ia, Ja.T) @ n + 1 / mc)  # eq. (19)
        assert model.impulse(qa, n, speed=speed, workpiece_mass=mc, restitution=e) == pytest.approx(want, rel=1e-9)


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("mimic")
    urdf = tmp / "mimic_chain.urdf"
    urdf.write_text(MIMIC_URDF)
    spec = load_spec(urdf)
    return urdf, spec, ik.load(derive(spec, tmp / "mimic_chain"))


@pytest.fixture(scope="module")
def gripper(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("gripper")
    spec = parse_spec(gripper_data(), "gripper.toml")
    return spec, ik.load(derive(spec, tmp / "gripper"))


def test_mimic_joints_on_the_path_are_dependent_and_match_pinocchio(chain):
    """Defect 6: revolute and prismatic mimics on the path leave the independent set and are solved from the joints they follow."""
    urdf, spec, model = chain
    assert model.independent == ("arm/j1", "arm/j2", "arm/j4") and model.joints == tuple(f"arm/j{k}" for k in range(1, 6))
    assert model.manifest["mimic"] == [{"joint": "arm/j3", "follows": "arm/j2", "multiplier": 0.7, "offset": 0.1},
                                       {"joint": "arm/j5", "follows": "arm/j4", "multiplier": -1.5, "offset": 0.0}]
    assert "joint 'arm/j3' is mimic-dependent: arm/j3 = 0.7 * arm/j2 + 0.1 (solved from arm/j2, not an independent joint)" in spec.notes
    pm = pin.buildModelFromUrdf(str(urdf))
    check_against(model, pm, pm.getFrameId("l5"), model.manifest["mimic"], seed=11)


def test_gripper_mimics_across_chains_match_pinocchio(gripper):
    """A TOML gripper: the right finger follows the left across chains, its tip a mimic of a mimic."""
    spec, model = gripper
    assert model.independent == ("left/wrist", "left/knuckle")
    sm = SpecModel(gripper_data())
    assert sm.joints == list(model.joints)
    check_against(model, sm.model, sm.frame["contact"], model.manifest["mimic"], seed=12)


def test_another_valid_independent_set_gives_the_same_impulse(gripper, tmp_path):
    """A user may drive the gripper from the right finger's joints; an invalid set is refused with a valid one named."""
    _, a = gripper
    b = ik.load(derive(parse_spec(gripper_data(independent=["right/wrist", "right/knuckle"]), "gripper_b.toml"), tmp_path / "b"))
    assert b.independent == ("right/wrist", "right/knuckle")
    rng = np.random.default_rng(13)
    for _ in range(3):
        qa = rng.uniform(-0.5, 0.5, size=2)
        phi = a.assemble(qa).joints[0]
        n = rng.normal(size=3)
        kw = dict(speed=0.6, workpiece_mass=0.5, restitution=0.2)
        assert b.impulse(joints=phi, q=None, direction=n, **kw) == pytest.approx(a.impulse(qa, n, **kw), rel=1e-10)
    with pytest.raises(SpecError, match=r"independent: .*A_p is singular for the dependent joints .*; a valid set is left/wrist, left/knuckle"):
        derive(parse_spec(gripper_data(independent=["left/wrist", "right/wrist"]), "gripper_c.toml"), tmp_path / "c")


def test_mimic_following_a_joint_off_the_chain_is_refused(tmp_path):
    """A mimic on the path whose master is off it would move while its master is locked: refused, naming both."""
    urdf = tmp_path / "fork.urdf"
    urdf.write_text(MIMIC_URDF.replace('<mimic joint="j2" multiplier="0.7" offset="0.1"/>', '<mimic joint="side"/>').replace(
        "</robot>", '<link name="s"/><joint name="side" type="revolute"><parent link="l1"/><child link="s"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1"/></joint></robot>'))
    with pytest.raises(SpecError) as exc:
        load_spec(urdf, tip="l5")
    assert "joint 'j3'.mimic.joint: expected a joint between the root and the tip to follow" in str(exc.value)
    assert "got 'side', a joint off the chain" in str(exc.value)


def test_derive_reports_the_mimic_joints(tmp_path, capsys):
    """Derive's report names each mimic-dependent joint (the spec's notes) and the model's independent set."""
    from impulsekit.cli import main

    urdf = tmp_path / "mimic_chain.urdf"
    urdf.write_text(MIMIC_URDF)
    assert main(["derive", str(urdf), "--out", str(tmp_path / "mimic_chain"), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "mimic_chain: joint 'arm/j5' is mimic-dependent: arm/j5 = -1.5 * arm/j4 + 0" in err
    assert math.isfinite(ik.load(tmp_path / "mimic_chain").impulse([0.1, 0.2, 0.05], (1, 0, 0)))


def test_internal_impulses_of_a_mimic_chain_equal_the_lagrange_multiplier_solve(chain):
    """The coupling's impulse (closure_impulse's mimic rows) and every joint's reaction, against Pinocchio.

    Full coordinates with the mimic rows A = [e_m - k e_j] as constraints:
    [M -A^T -J^T n; A 0 0; n^T J 0 1/M_c] [dphi'; Lambda; f] = [0; 0; -(1+e) v.n]. Pinocchio's
    Newton-Euler pass (a = dphi', v = 0, no gravity, the contact impulse external) gives the
    joints' reactions, and its joint impulses are A^T Lambda: Lambda at the mimic joint, -k Lambda
    at the joint it follows, zero elsewhere.
    """
    from tests.support.numerics import impact_solve

    urdf, _, model = chain
    pm = pin.buildModelFromUrdf(str(urdf))
    pm.gravity.linear[:] = 0.0
    data, fid = pm.createData(), pm.getFrameId("l5")
    mimics = model.manifest["mimic"]
    G, c = transfer(model, mimics)
    names = list(model.joints)
    A = np.zeros((len(mimics), len(names)))
    for i, m in enumerate(mimics):
        A[i, names.index(m["joint"])], A[i, names.index(m["follows"])] = 1.0, -m["multiplier"]
    rng = np.random.default_rng(14)
    for _ in range(3):
        phi = G @ rng.uniform(0.6 * model.limits[:, 0], 0.6 * model.limits[:, 1]) + c
        M = pin.crba(pm, data, phi)
        M = np.triu(M) + np.triu(M, 1).T
        J = pin.computeFrameJacobian(pm, data, phi, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        dq, lam, f = impact_solve(M, A, J, n, 0.7, 0.3, 0.5)
        out = model.evaluate("internal_impulse", joints=phi, direction=n, velocity=0.7 * n, object_velocity=np.zeros(3),
                             restitution=0.3, workpiece_inverse_mass=2.0)
        np.testing.assert_allclose(out["closure_impulse"][0].ravel(), lam, rtol=0, atol=1e-10)
        pin.forwardKinematics(pm, data, phi)
        pin.updateFramePlacements(pm, data)
        jid = pm.frames[fid].parentJoint
        oMi = data.oMi[jid]
        F = f * n
        fext = [pin.Force.Zero() for _ in range(pm.njoints)]
        fext[jid] = pin.Force(oMi.rotation.T @ F, np.cross(oMi.rotation.T @ (data.oMf[fid].translation - oMi.translation), oMi.rotation.T @ F))
        tau = pin.rnea(pm, data, phi, np.zeros(len(phi)), dq, fext)
        np.testing.assert_allclose(tau, A.T @ lam, atol=1e-12)
        assert np.abs(lam).min() > 1e-6  # the couplings do carry impulse
        force, moment = out["internal_force"][0], out["internal_moment"][0]
        for k in range(len(phi)):
            R = data.oMi[k + 1].rotation
            np.testing.assert_allclose(force[:, k], R @ data.f[k + 1].linear, rtol=0, atol=1e-10)
            np.testing.assert_allclose(moment[:, k], R @ data.f[k + 1].angular, rtol=0, atol=1e-10)


def test_a_mimic_joint_is_not_wrapped_by_two_pi(tmp_path):
    """q_m = 2 q_j is linear, not periodic: the assembly keeps 2 q_j beyond pi (wrapped, the posture would fail its own closure)."""
    inertial = _INERTIAL.format(c="0.1 0 0", m=1, i=(1e-3, 1e-2, 1e-2, 0))
    urdf = tmp_path / "gear.urdf"
    urdf.write_text(f'<robot name="gear"><link name="a"/><link name="b">{inertial}</link><link name="c">{inertial}</link>'
                    '<joint name="j1" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint>'
                    '<joint name="j2" type="continuous"><parent link="b"/><child link="c"/><origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>'
                    '<mimic joint="j1" multiplier="2"/></joint></robot>')
    model = ik.load(derive(load_spec(urdf), tmp_path / "gear"))
    joints = model.assemble([2.5]).joints[0]
    np.testing.assert_allclose(joints, [2.5, 5.0], rtol=0, atol=1e-12)
    n = (0.3, 0.2, 0.9)
    assert model.impulse(joints=joints, q=None, direction=n) == pytest.approx(model.impulse([2.5], n), rel=1e-12)


def test_urdf_mimic_defaults_are_multiplier_one_offset_zero(tmp_path):
    """URDF's <mimic joint="..."/> without attributes: q_m = 1 * q_j + 0; the spec keeps the qualified joint followed."""
    from impulsekit.modeling.spec import Mimic

    urdf = tmp_path / "plain.urdf"
    urdf.write_text(MIMIC_URDF.replace('<mimic joint="j2" multiplier="0.7" offset="0.1"/>', '<mimic joint="j2"/>'))
    spec = load_spec(urdf)
    assert dict(spec.mimics) == {"arm/j3": Mimic("arm/j2", 1.0, 0.0), "arm/j5": Mimic("arm/j4", -1.5, 0.0)}
    assert spec.constrained and not spec.closures and spec.independent == ()


def test_mimic_joints_that_leave_their_limits_are_refused(tmp_path):
    """right/knuckle = 5 - left/knuckle cannot be within [-2, 2] for left/knuckle in [-2, 2]: one line, nothing written."""
    data = gripper_data()
    data["chain"][1]["link"][1]["joint"]["mimic"]["offset"] = 5.0
    with pytest.raises(SpecError) as exc:
        derive(parse_spec(data, "gripper.toml"), tmp_path / "out")
    assert exc.value.lines() == ["gripper.toml: mimic: expected mimic joints that stay within their limits for some posture of the "
                                 "joints they follow, got none found from 64 seeds: left/tip, right/wrist, right/knuckle, right/tip"]
    assert not (tmp_path / "out").exists()
