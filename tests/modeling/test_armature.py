"""Armature (reflected rotor inertia) in I* (issue 28 item 1), against Pinocchio's ``model.armature``.

The reference for a serial arm is Pinocchio's CRBA with ``model.armature`` set, whose M is
the link inertia matrix plus diag(armature); for mimic joints the transfer G = d phi / d phi_a
is built by hand from the mimic table and the effective mass is
1 / (n^T J G (G^T (M + diag(a)) G)^-1 G^T J^T n): a dependent joint's armature is reflected
too. Nothing of impulsekit's derivation enters either reference.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

import impulsekit as ik
from impulsekit.core.errors import SpecError
from impulsekit.modeling.derive import derive
from impulsekit.modeling.spec import parse_spec
from tests.modeling.test_mimic import gripper_data, transfer
from tests.support.pinspec import SpecModel

pin = pytest.importorskip("pinocchio")

ARM = {"name": "geared", "gravity": [0, 0, -9.81], "chain": [{"name": "arm", "link": [
    {"name": "l1", "joint": {"name": "j1", "type": "revolute", "axis": [0, 0, 1], "limits": [-3, 3], "armature": 0.35},
     "mass": 2.0, "com": [0.1, 0.0, 0.05], "inertia": [0.02, 0.03, 0.025, 0.001, 0.0, 0.0]},
    {"name": "l2", "joint": {"name": "j2", "type": "revolute", "axis": [0, 1, 0], "xyz": [0.2, 0, 0.1], "rpy": [0.1, 0, 0],
                             "limits": [-2, 2], "rotor_inertia": 2e-5, "gear_ratio": 100},
     "mass": 1.2, "com": [0.15, 0.01, 0.0], "inertia": [0.004, 0.01, 0.009]},
    {"name": "l3", "joint": {"name": "j3", "type": "prismatic", "axis": [1, 0, 0], "xyz": [0.3, 0, 0], "limits": [-0.2, 0.2],
                             "armature": 0.8},
     "mass": 0.5, "com": [0.05, 0, 0], "inertia": [0.001, 0.002, 0.002]},
]}], "contact": {"chain": "arm", "link": "l3", "xyz": [0.1, 0.02, 0.0]}}
ARMATURE = np.array([0.35, 2e-5 * 100**2, 0.8])


def _without_keys(data: dict) -> dict:
    d = copy.deepcopy(data)
    for ch in d["chain"]:
        for lk in ch["link"]:
            for k in ("armature", "rotor_inertia", "gear_ratio"):
                lk["joint"].pop(k, None)
    return d


@pytest.fixture(scope="module")
def geared(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("armature")
    with_a = derive(parse_spec(ARM, "geared.toml"), tmp / "with")
    without = derive(parse_spec(ARM, "geared.toml"), tmp / "without", armature=False)
    plain = derive(parse_spec(_without_keys(ARM), "plain.toml"), tmp / "plain")
    return ik.load(with_a), with_a, without, plain


def _pinocchio_effective_mass(M: np.ndarray, J: np.ndarray, n: np.ndarray) -> float:
    return 1.0 / float(n @ J @ np.linalg.solve(M, J.T) @ n)


def test_armature_is_in_the_inertia_and_the_effective_mass_as_pinocchio_has_it(geared):
    """I* and the effective mass with armature equal Pinocchio's CRBA with model.armature set (and differ from the link-only M)."""
    model = geared[0]
    assert model.manifest["armature"] == pytest.approx(list(ARMATURE))
    sm = SpecModel(ARM)
    sm.model.armature = ARMATURE.copy()
    rng = np.random.default_rng(28)
    for _ in range(3):
        q = rng.uniform(model.limits[:, 0] * 0.8, model.limits[:, 1] * 0.8)
        sm.kinematics(q)
        M = sm.inertia(q)
        J = sm.jacobian("contact")[:3]
        np.testing.assert_allclose(model.inertia(q), M, rtol=0, atol=1e-12)
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        want = _pinocchio_effective_mass(M, J, n)
        assert model.effective_mass(q, n) == pytest.approx(want, rel=1e-10)
        link_only = _pinocchio_effective_mass(M - np.diag(ARMATURE), J, n)
        assert abs(want - link_only) > 1e-3 * want  # the armature is large enough to be seen


def test_no_armature_reproduces_the_model_without_armature_byte_for_byte(geared):
    """derive(armature=False) (--no-armature) writes the same files as the spec with no armature keys."""
    _, _, without, plain = geared
    files = sorted(p.relative_to(plain) for p in plain.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(without) for p in without.rglob("*") if p.is_file())
    for rel in files:
        assert (without / rel).read_bytes() == (plain / rel).read_bytes(), rel
    assert "armature" not in ik.load(without).manifest


def test_a_dependent_joints_armature_is_reflected_through_g(tmp_path):
    """Mimic joints: I*_a = G^T (M + diag(a)) G, with armature on an independent and on a (cross-chain) dependent joint."""
    data = gripper_data()
    data["chain"][0]["link"][0]["joint"]["armature"] = 0.02  # left/wrist, independent
    data["chain"][1]["link"][1]["joint"]["armature"] = 0.005  # right/knuckle, follows left/knuckle (-1x)
    data["chain"][0]["link"][2]["joint"]["armature"] = 0.001  # left/tip, follows left/knuckle (-1x)
    model = ik.load(derive(parse_spec(data, "gripper.toml"), tmp_path / "g"))
    sm = SpecModel(data)
    a = np.zeros(len(sm.joints))
    for name, v in (("left/wrist", 0.02), ("right/knuckle", 0.005), ("left/tip", 0.001)):
        a[sm.joints.index(name)] = v
    G, c = transfer(model, model.manifest["mimic"])
    rng = np.random.default_rng(5)
    for _ in range(2):
        qa = rng.uniform(-0.5, 0.5, size=2)
        phi = G @ qa + c
        sm.kinematics(phi)
        M = sm.inertia(phi)
        J = sm.jacobian("contact")[:3]
        Ia = G.T @ (M + np.diag(a)) @ G
        np.testing.assert_allclose(model.inertia(qa), Ia, rtol=0, atol=1e-12)
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        assert model.effective_mass(qa, n) == pytest.approx(_pinocchio_effective_mass(Ia, J @ G, n), rel=1e-10)


@pytest.mark.parametrize(("joint", "top", "message"), [
    ({"armature": -0.1}, {}, "chain[0].link[0].joint.armature: expected a non-negative armature"),
    ({"armature": 0.1, "gear_ratio": 3}, {}, "chain[0].link[0].joint.armature: expected either armature or rotor_inertia and gear_ratio"),
    ({"rotor_inertia": 1e-5}, {}, "chain[0].link[0].joint.gear_ratio: expected rotor_inertia and gear_ratio together"),
    ({"rotor_inertia": 1e-5, "gear_ratio": 0}, {}, "chain[0].link[0].joint.gear_ratio: expected a finite, non-zero gear ratio"),
    ({}, {"armature": "no"}, "armature: expected true or false"),
])
def test_bad_armature_is_one_line_naming_the_field(joint, top, message):
    data = copy.deepcopy(_without_keys(ARM)) | top
    data["chain"][0]["link"][0]["joint"].update(joint)
    with pytest.raises(SpecError, match=message.replace(".", r"\.").replace("[", r"\[").replace("]", r"\]")):
        parse_spec(data, "bad.toml")


def test_armature_false_and_a_chain_table_set_the_armature():
    """armature = false at the top leaves every armature out (with a note); a chain's armature table sets named joints."""
    off = parse_spec(dict(ARM, armature=False), "off.toml")
    assert off.armatures == (0.0, 0.0, 0.0) and any("armature left out" in n for n in off.notes)
    assert off.spec_hash() == parse_spec(_without_keys(ARM), "plain.toml").spec_hash()
    data = _without_keys(ARM)
    data["chain"][0]["armature"] = {"j1": 0.1, "j3": {"rotor_inertia": 1e-4, "gear_ratio": 50}}
    assert parse_spec(data, "t.toml").armatures == pytest.approx((0.1, 0.0, 0.25))
    data["chain"][0]["armature"] = {"nope": 0.1}
    with pytest.raises(SpecError, match=r"chain\[0\]\.armature\.nope: expected a moving joint of this chain: j1, j2, j3"):
        parse_spec(data, "t.toml")
