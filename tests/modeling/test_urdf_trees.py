"""URDF trees (issue 13): a TOML chain from a URDF whose tips or frames lie on several branches derives as a tree of chains.

Talos' upper body from ``example-robot-data`` (``talos_reduced.urdf``): the torso (2 joints)
and both arms out to their fourth link (the rest of each arm, the head, the grippers lumped
with their joints locked at 0; the legs on the fixed base). It is derived once, in memory,
and compared with Pinocchio's model of the whole URDF (``buildModelFromUrdf``, every joint
off the kept paths locked at 0 with ``buildReducedModel``): joint-space inertia, contact
Jacobian, gravity and impulse at seeded random postures to 1e-9. Reading alone (no
derivation): contact and closure frames on two branches split the chain the same way, and the
frames, bases and independent joints that name the table are renamed to the branch.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from impulsekit.core.errors import SpecError
from impulsekit.modeling.spec import load_spec, parse_spec
from impulsekit.modeling.sx.functions import build_functions
from impulsekit.modeling.symbolic.kic import SymbolicArm
from tests.support import robots

ROOT = robots.robots_root()
pytestmark = pytest.mark.skipif(ROOT is None, reason="example-robot-data is not installed (test extra)")
pin = pytest.importorskip("pinocchio")

TALOS = "talos_data/robots/talos_reduced.urdf"
CONTACT = ("arm_left_4_link", (0.0, 0.0, -0.2))


def _spec_text(urdf: Path) -> str:
    return (f'name = "talos_upper"\n\n[[chain]]\nname = "talos"\nurdf = "{urdf}"\ntips = {{ right = "arm_right_4_link" }}\n\n'
            f'[contact]\nchain = "talos"\nlink = "{CONTACT[0]}"\nxyz = [{", ".join(map(str, CONTACT[1]))}]\n')


class PinocchioTree:
    """The URDF in Pinocchio with every joint off the paths to ``tips`` locked at 0 (a mimic joint at its offset), and a contact frame."""

    def __init__(self, urdf: Path, tips: list[str], contact: tuple[str, tuple]):
        full = pin.buildModelFromUrdf(str(urdf))
        keep = set()
        for tip in tips:
            jid = full.frames[full.getFrameId(tip)].parentJoint
            while jid > 0:
                keep.add(jid)
                jid = full.parents[jid]
        q_ref = pin.neutral(full)
        for name, offset in robots.mimic_offsets(urdf).items():
            if full.existJointName(name) and full.joints[full.getJointId(name)].nq == 1:
                q_ref[full.joints[full.getJointId(name)].idx_q] = offset
        self.model = pin.buildReducedModel(full, [j for j in range(1, full.njoints) if j not in keep], q_ref)
        link = self.model.frames[self.model.getFrameId(contact[0])]
        place = link.placement * pin.SE3(np.eye(3), np.array(contact[1]))
        self.fid = self.model.addFrame(pin.Frame("contact", link.parentJoint, self.model.getFrameId(contact[0]), place, pin.FrameType.OP_FRAME))
        self.data = self.model.createData()
        self.names = list(self.model.names[1:])


@pytest.fixture(scope="module")
def talos(tmp_path_factory):
    """(spec, casadi functions, PinocchioTree), derived once."""
    urdf = ROOT / TALOS
    path = tmp_path_factory.mktemp("urdf_trees") / "talos_upper.toml"
    path.write_text(_spec_text(urdf))
    spec = load_spec(path)
    ref = PinocchioTree(urdf, ["arm_left_4_link", "arm_right_4_link"], CONTACT)
    return spec, build_functions(SymbolicArm(spec)), ref


def test_talos_upper_body_is_a_trunk_and_two_branches(talos):
    spec, _, ref = talos
    assert [(c.name, c.base_chain, c.base_link, sum(lk.joint.moving for lk in c.links)) for c in spec.chains] == [
        ("talos", "", "", 2), ("talos_arm_left_4_link", "talos", "torso_2_link", 4), ("right", "talos", "torso_2_link", 4)]
    assert spec.contact.chain == "talos_arm_left_4_link"
    assert [j.split("/", 1)[1] for j in spec.joints] == ref.names  # Pinocchio's depth-first order is the spec's
    assert any("derives as 3 chains" in n for n in spec.notes)
    assert any(n.startswith("chain 'right': link 'arm_right_4_link': lumped") and "arm_right_5_joint = 0" in n for n in spec.notes)


def test_talos_upper_body_matches_pinocchio(talos):
    """I*, G^{v_I}, gravity and F_imp of the tree against Pinocchio's reduced tree, to 1e-9."""
    spec, f, ref = talos
    rng = np.random.default_rng(130)
    model, data = ref.model, ref.data
    for _ in range(4):
        q = rng.uniform([max(lo, -math.pi) for lo, _ in spec.limits], [min(hi, math.pi) for _, hi in spec.limits])
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        J = pin.computeFrameJacobian(model, data, q, ref.fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        g = pin.computeGeneralizedGravity(model, data, q)
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        e, inv_mc = float(rng.uniform(0, 1)), 1 / 0.7
        want = (1 + e) * 0.6 / (n @ J @ np.linalg.solve(M, J.T) @ n + inv_mc)
        for got, ref_value in ((np.array(f["inertia"][0](q)), M), (np.array(f["contact_jacobian"][0](q)), J),
                               (np.array(f["gravity"][0](q)).ravel(), g)):
            np.testing.assert_allclose(got, ref_value, rtol=0, atol=1e-9 * np.abs(ref_value).max())
        assert float(f["impulse"][0](q, n, 0.6, e, inv_mc)[0]) == pytest.approx(want, rel=1e-9)


def _frames_spec(**extra) -> dict:
    """The Talos URDF with the contact on the left arm and a point closure to the right arm: the frames alone pick the branches."""
    data = {
        "name": "talos_frames",
        "chain": [{"name": "talos", "urdf": str(ROOT / TALOS)}],
        "closure": [{"type": "point", "a": {"chain": "talos", "link": "arm_left_7_link"}, "b": {"chain": "talos", "link": "arm_right_7_link"}}],
        "contact": {"chain": "talos", "link": "arm_left_7_link", "xyz": [0, 0, -0.1]},
    }
    data.update(extra)
    return data


def test_frames_on_two_branches_split_the_urdf_and_are_renamed():
    spec = parse_spec(_frames_spec(independent=["talos/torso_1_joint", "talos/arm_right_2_joint"]))
    names = [c.name for c in spec.chains]
    assert names == ["talos", "talos_arm_left_7_link", "talos_arm_right_7_link"]
    assert spec.contact.chain == "talos_arm_left_7_link"
    assert (spec.closures[0].a.chain, spec.closures[0].b.chain) == ("talos_arm_left_7_link", "talos_arm_right_7_link")
    assert spec.independent == ("talos/torso_1_joint", "talos_arm_right_7_link/arm_right_2_joint")
    assert len(spec.joints) == 16


def test_a_chain_based_on_a_split_urdf_chain_is_renamed_too():
    arm = {"name": "tool", "base": {"chain": "talos", "link": "arm_left_7_link"}, "link": [
        {"name": "stick", "joint": {"name": "slide", "type": "prismatic", "axis": [0, 0, 1]}, "mass": 0.2, "inertia": [1e-4, 1e-4, 1e-4]}]}
    spec = parse_spec(_frames_spec(chain=[_frames_spec()["chain"][0], arm]))
    assert spec.chains[-1].base_chain == "talos_arm_left_7_link"


def test_tips_refused_with_one_line_each(tmp_path):
    bad = _frames_spec()
    bad["chain"][0]["tips"] = ["no_such_link"]
    with pytest.raises(SpecError) as info:
        parse_spec(bad, "talos.toml")
    assert any(re.search(r"chain\[0\]\.urdf: expected a link of the URDF: .*, got 'no_such_link'", line) for line in info.value.lines()), info.value.lines()
    bad["chain"][0]["tips"] = {"left arm": "arm_left_7_link"}
    with pytest.raises(SpecError) as info:
        parse_spec(bad, "talos.toml")
    assert any("chain[0].tips: expected a list of URDF link names, or a table {branch = \"link\"} of plain branch names" in line for line in info.value.lines())


def test_an_unreadable_urdf_is_reported_once(tmp_path):
    """The tree reader reads the URDF first and falls back to the serial reader: a missing file is still one line."""
    data = {"name": "x", "chain": [{"name": "a", "urdf": "nope.urdf"}], "contact": {"chain": "a", "link": "l"}}
    with pytest.raises(SpecError) as info:
        parse_spec(data, "x.toml", base_dir=tmp_path)
    lines = [line for line in info.value.lines() if "nope.urdf" in line]
    assert len(lines) == 1, lines
