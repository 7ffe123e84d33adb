"""Trees of chains (issue 13): a torso with two arms based on its chest link, against Pinocchio's model of the same tree.

The spec is written from seeded random numbers (``tests/support/treearms.py``), and so is the URDF
Pinocchio reads (``buildModelFromUrdf`` of the whole tree): joint-space inertia, inertia
power (through the inverse dynamics against ``rnea``), contact Jacobian, gravity, impulse,
internal impulses (``rnea`` with the velocity jump as acceleration and the contact impulse as
external force: the spatial impulse each joint transmits to its subtree) and the frame
origins agree to 1e-9. The shared torso joints are ancestors of both arms' bodies.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from impulsekit.modeling.spec import load_spec, parse_spec
from impulsekit.modeling.sx.functions import build_functions
from impulsekit.modeling.symbolic.kic import SymbolicArm
from tests.support import treearms

pin = pytest.importorskip("pinocchio")


@pytest.fixture(scope="module")
def tree():
    """(spec, casadi functions, Pinocchio model, spec joint -> Pinocchio v index), derived once."""
    arms = treearms.torso_arms(3)
    spec = load_spec(arms.toml_path())
    model, order = arms.pinocchio()
    return spec, build_functions(SymbolicArm(spec)), model, order


def _pin(model, order, q):
    data = model.createData()
    qp = np.zeros(model.nq)
    qp[order] = q
    return data, qp


def _call(f, name, *args):
    return [np.array(v) for v in f[name][0](*args)] if f[name][0].n_out() > 1 else np.array(f[name][0](*args))


def test_spec_has_the_shared_joints_first_and_the_branches_on_the_chest(tree):
    spec, _, _, _ = tree
    assert spec.joints[:2] == ("torso/yaw", "torso/pitch")
    assert [(c.name, c.base_chain, c.base_link) for c in spec.chains] == [("torso", "", ""), ("left", "torso", "chest"), ("right", "torso", "chest")]
    arm = SymbolicArm.__new__(SymbolicArm)  # kinematics only: the ancestors the KICs walk
    from impulsekit.modeling.symbolic.kinematics import ArmKinematics

    ArmKinematics.__init__(arm, spec)
    right_hand = arm.bodies[arm.body_index("right", "l2")]
    assert [a.index for a in right_hand.ancestors] == [0, 1, 5, 6, 7]
    assert arm.bodies[right_hand.parent].name == "l1"
    first = arm.body_index("right", "l0")
    assert arm.bodies[arm.bodies[first].parent].name == "chest"


def test_tree_matches_pinocchio(tree):
    """I*, P* (inverse dynamics), G^{v_I}, gravity and F_imp at seeded random postures, to 1e-9."""
    spec, f, model, order = tree
    rng = np.random.default_rng(13)
    fid = model.getFrameId("contact")
    for _ in range(5):
        q = rng.uniform(-2.0, 2.0, len(spec.joints))
        data, qp = _pin(model, order, q)
        M = pin.crba(model, data, qp)
        M = (np.triu(M) + np.triu(M, 1).T)[np.ix_(order, order)]
        J = pin.computeFrameJacobian(model, data, qp, fid, pin.LOCAL_WORLD_ALIGNED)[:3][:, order]
        g = pin.computeGeneralizedGravity(model, data, qp)[order]
        qd = rng.normal(size=len(q))
        vp = np.zeros(model.nv)
        vp[order] = qd
        tau = pin.rnea(model, data, qp, vp, np.zeros(model.nv))[order]  # C(q, qd) qd + g
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        e, inv_mc = float(rng.uniform(0, 1)), 1 / 0.7
        want_imp = (1 + e) * 0.6 / (n @ J @ np.linalg.solve(M, J.T) @ n + inv_mc)
        got = {k: _call(f, k, q) for k in ("inertia", "contact_jacobian", "gravity")}
        np.testing.assert_allclose(got["inertia"], M, rtol=0, atol=1e-9 * np.abs(M).max())
        np.testing.assert_allclose(got["contact_jacobian"], J, rtol=0, atol=1e-9 * np.abs(J).max())
        np.testing.assert_allclose(got["gravity"].ravel(), g, rtol=0, atol=1e-9 * np.abs(g).max())
        np.testing.assert_allclose(_call(f, "inverse_dynamics", q, qd, np.zeros(len(q))).ravel(), tau, rtol=0, atol=1e-9 * np.abs(tau).max())
        imp = float(_call(f, "impulse", q, n, 0.6, e, inv_mc)[0].item())
        assert imp == pytest.approx(want_imp, rel=1e-9)


def test_internal_impulses_match_pinocchio(tree):
    """Each joint's impulsive reaction (force, and moment about its link's origin) is the spatial force rnea transmits through it.

    With v = 0, the velocity jump as acceleration, no gravity and the contact impulse as an
    external force, Pinocchio's ``data.f[i]`` is the momentum change of the subtree of joint i
    minus the external impulse on it: a torso joint carries both arms.
    """
    spec, f, model, order = tree
    gmodel = model.copy()
    gmodel.gravity.linear[:] = 0.0
    fid = model.getFrameId("contact")
    rng = np.random.default_rng(14)
    for _ in range(3):
        q = rng.uniform(-2.0, 2.0, len(spec.joints))
        n, v = rng.normal(size=3), rng.normal(size=3)
        n /= np.linalg.norm(n)
        args = (q, n, v, np.zeros(3), 0.3, 1 / 0.7)
        F, jump = _call(f, "impulse_vector", *args)
        force, moment = _call(f, "internal_impulse", *args)
        data, qp = _pin(gmodel, order, q)
        pin.framesForwardKinematics(gmodel, data, qp)
        J = pin.computeFrameJacobian(gmodel, data, qp, fid, pin.LOCAL_WORLD_ALIGNED)[:3][:, order]
        M = pin.crba(gmodel, data, qp)
        M = (np.triu(M) + np.triu(M, 1).T)[np.ix_(order, order)]
        np.testing.assert_allclose(jump.ravel(), np.linalg.solve(M, J.T @ F.ravel()), atol=1e-9 * np.abs(jump).max())  # eq. (6)
        frame = gmodel.frames[fid]
        ji = frame.parentJoint
        oMi = data.oMi[ji]
        pc = data.oMf[fid].translation
        fext = [pin.Force.Zero() for _ in range(gmodel.njoints)]
        fext[ji] = pin.Force(oMi.rotation.T @ F.ravel(), oMi.rotation.T @ np.cross(pc - oMi.translation, F.ravel()))
        a = np.zeros(gmodel.nv)
        a[order] = jump.ravel()
        pin.rnea(gmodel, data, qp, np.zeros(gmodel.nv), a, fext)
        for k, name in enumerate(spec.joints):
            i = gmodel.getJointId(name.replace("/", "__"))
            rot = data.oMi[i].rotation
            np.testing.assert_allclose(force[:, k], rot @ data.f[i].linear, atol=1e-9 * np.abs(force).max(), err_msg=name)
            np.testing.assert_allclose(moment[:, k], rot @ data.f[i].angular, atol=1e-9 * np.abs(moment).max(), err_msg=name)


def test_body_positions_are_pinocchios_frames(tree):
    """frame_origins: each chain's base column, then its links; a branch's base column is the chest's origin."""
    spec, f, model, order = tree
    q = np.random.default_rng(15).uniform(-2.0, 2.0, len(spec.joints))
    data, qp = _pin(model, order, q)
    pin.framesForwardKinematics(model, data, qp)
    origins, _ = _call(f, "body_positions", q)
    want = []
    for c in spec.chains:
        want.append(data.oMf[model.getFrameId(f"{c.base_chain}__{c.base_link}" if c.base_chain else f"{c.name}__mount")].translation)
        want += [data.oMf[model.getFrameId(f"{c.name}__{lk.name}")].translation for lk in c.links]
    np.testing.assert_allclose(origins, np.array(want).T, atol=1e-12)
    assert not math.isclose(float(np.abs(origins[:, 3] - origins[:, 0]).max()), 0.0)


def _planar_tree(planar: bool) -> dict:
    """A planar torso (one joint) with two two-link arms on its chest, branch bases offset and turned about z."""
    rng = np.random.default_rng(16)

    def link(name, joint, xyz):
        m = float(rng.uniform(0.5, 2.0))
        return {"name": name, "joint": {"name": joint, "type": "revolute", "axis": [0, 0, 1 if rng.uniform() > 0.3 else -1], "xyz": xyz},
                "mass": m, "com": [float(rng.uniform(0.05, 0.2)), float(rng.uniform(-0.05, 0.05)), 0.0],
                "inertia": [0.01 * m, 0.01 * m, float(rng.uniform(0.005, 0.02)) * m]}

    arm = lambda side, y: {"name": side, "base": {"chain": "torso", "link": "chest", "xyz": [0.4, y, 0.0], "rpy": [0, 0, float(rng.uniform(-1, 1))]},  # noqa: E731
                           "link": [link("upper", "shoulder", [0.0, 0.0, 0.0]), link("fore", "elbow", [0.3, 0.0, 0.0])]}
    return {"name": "planar_tree", "planar": planar, "gravity": [0, -9.81, 0],
            "chain": [{"name": "torso", "base": {"xyz": [0.0, 0.1, 0.0], "rpy": [0, 0, 0.3]}, "link": [link("chest", "waist", [0.0, 0.0, 0.0])]},
                      arm("left", 0.15), arm("right", -0.15)],
            "contact": {"chain": "right", "link": "fore", "xyz": [0.25, 0.0, 0.0]}}


def test_planar_tree_equals_the_same_tree_in_space():
    """The planar branch bases (angle and in-plane offset on the chest) against the spatial derivation of the same numbers."""
    f2 = build_functions(SymbolicArm(parse_spec(_planar_tree(True))))
    f3 = build_functions(SymbolicArm(parse_spec(_planar_tree(False))))
    rng = np.random.default_rng(17)
    for _ in range(3):
        q = rng.uniform(-2, 2, 5)
        # every joint axis is along z: the spatial inertia matrix is the planar one
        np.testing.assert_allclose(_call(f2, "inertia", q), _call(f3, "inertia", q), atol=1e-12)
        np.testing.assert_allclose(_call(f2, "contact_jacobian", q), _call(f3, "contact_jacobian", q)[:2], atol=1e-12)
        np.testing.assert_allclose(_call(f2, "gravity", q), _call(f3, "gravity", q), atol=1e-12)
        np.testing.assert_allclose(_call(f2, "body_positions", q)[0], _call(f3, "body_positions", q)[0][:2], atol=1e-12)


def test_example_torso_with_two_arms_reads_as_a_tree():
    spec = load_spec(Path(__file__).resolve().parents[2] / "examples" / "torso_two_arms.toml")
    assert [(c.name, c.base_chain, c.base_link) for c in spec.chains] == [("torso", "", ""), ("left", "torso", "chest"), ("right", "torso", "chest")]
    assert spec.joints[0] == "torso/waist" and len(spec.joints) == 7


def test_contact_hessian_is_the_derivative_of_the_contact_jacobian(tree):
    """H^{v_I} of the tree (the shared joints' columns included) against central differences of Pinocchio's contact Jacobian."""
    spec, f, model, order = tree
    fid = model.getFrameId("contact")
    q = np.random.default_rng(18).uniform(-2.0, 2.0, len(spec.joints))
    n, eps = len(q), 1e-6
    H = _call(f, "contact_hessian", q)  # column k*n + l: dG_k / dphi_l

    def jac(x):
        data, qp = _pin(model, order, x)
        return pin.computeFrameJacobian(model, data, qp, fid, pin.LOCAL_WORLD_ALIGNED)[:3][:, order]

    for ell in range(n):
        e = np.zeros(n)
        e[ell] = eps
        dJ = (jac(q + e) - jac(q - e)) / (2 * eps)
        np.testing.assert_allclose(H[:, [k * n + ell for k in range(n)]], dJ, atol=1e-7)
