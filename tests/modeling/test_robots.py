"""Real robots from ``example-robot-data`` (issue 13, defects 1-8) against Pinocchio on the same URDF.

A representative subset is derived once per module, in process (``tests/support/robots.py``: the URDF
read as ``impulsekit derive URDF --tip TIP`` reads it, casadi functions in memory, no C):
UR5 (zero-mass frames, a contact link that picks the branch), Panda (zero mass, the mimic
finger locked), the Talos left arm and SO-101 (point-mass and slender-rod inertias, a gripper
lumped), Go2's front-left leg (motor rotors welded off the path, the other legs on the fixed
base), an Allegro finger (names with dots) and the
double pendulum (no usable joint range). Their joint-space inertia, contact Jacobian, gravity
load and impulse match Pinocchio (fixed joints merged, joints off the path locked) to 1e-9.
The sweep over every chain of the package is ``bench/bench_robots.py`` (bench/reports/robots.md).
"""

from __future__ import annotations

import math
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from tests.support import robots

ROOT = robots.robots_root()
pytestmark = pytest.mark.skipif(ROOT is None, reason="example-robot-data is not installed (test extra)")

SUBSET = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand_tcp"),
    "talos_left_arm": ("talos_data/robots/talos_left_arm.urdf", "gripper_left_base_link"),
    "so101": ("so_arm_description/urdf/so101.urdf", "gripper_frame_link"),
    "go2_leg": ("go2_description/urdf/go2.urdf", "FL_foot"),
    "allegro_finger": (None, "link_2.0"),  # a copy with the fingertip's inertia made physical (see _allegro)
    "double_pendulum": ("double_pendulum_description/urdf/double_pendulum.urdf", None),
}


def _allegro(tmp: Path) -> Path:
    """The Allegro left hand with the one inertia of each fingertip link that breaks the triangle inequality replaced.

    The shipped ``link_3.0`` (and its siblings) has principal moments (2.30, 3.49, 7.27) 1e-6 kg m^2:
    no rigid body (test_allegro_fingertip_is_refused); the names (``joint_0.0``...) are kept.
    """
    src = (ROOT / "allegro_hand_description/urdf/allegro_left_hand.urdf").read_text()
    fixed = re.sub(r'(<link name="link_(3|7|11|15)\.0">.*?<inertia )[^/]*/>', r'\1ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/>',
                   src, flags=re.S)
    out = tmp / "allegro_left_hand.urdf"
    out.write_text(fixed)
    return out


@pytest.fixture(scope="module")
def chains(tmp_path_factory):
    """label -> (urdf path, tip, Derived, PinocchioChain), derived once per module."""
    tmp = tmp_path_factory.mktemp("robots")
    out = {}
    for label, (rel, tip) in SUBSET.items():
        path = _allegro(tmp) if rel is None else ROOT / rel
        derived = robots.derive_chain(path, tip)
        ref = robots.PinocchioChain(path, tip or derived.spec.chains[0].links[-1].name)
        out[label] = (path, tip, derived, ref)
    return out


@pytest.mark.parametrize("label", list(SUBSET))
def test_chain_matches_pinocchio(chains, label):
    """Defects 1-5, 7: each chain derives, has Pinocchio's joints in order, and agrees to 1e-9."""
    _, _, derived, ref = chains[label]
    assert ref.names == [j.split("/", 1)[1] for j in derived.spec.joints]
    errs = robots.max_relative_error(derived, ref, seed=sum(map(ord, label)))
    assert max(errs.values()) <= 1e-9, f"{label}: {errs}"


def test_zero_mass_frames_are_massless(chains):
    """Defect 1: UR5's tool0 and ee_link write <mass value="0"> with zero inertia: massless frames, accepted."""
    spec = chains["ur5"][2].spec
    assert [lk.name for lk in spec.chains[0].links][-1] == "tool0"
    assert spec.chains[0].links[-1].mass == 0.0


def test_lumped_mass_moves_gravity(chains):
    """Defect 4: Go2's thigh and calf rotors (0.089 kg each, fixed to the hip and thigh) are in the leg's links."""
    path, _, derived, _ = chains["go2_leg"]
    spec = derived.spec
    urdf = {lk.get("name"): float(lk.find("inertial/mass").get("value")) for lk in ET.parse(path).getroot().iter("link")
            if lk.find("inertial/mass") is not None}
    masses = {lk.name: lk.mass for lk in spec.chains[0].links}
    assert masses["FL_hip"] == pytest.approx(urdf["FL_hip"] + urdf["FL_thigh_rotor"], rel=1e-12)
    assert masses["FL_thigh"] == pytest.approx(urdf["FL_thigh"] + urdf["FL_calf_rotor"], rel=1e-12)
    assert any("FL_thigh_rotor" in n and "FL_hip" in n for n in spec.notes), spec.notes
    talos = chains["talos_left_arm"][2].spec
    assert any("gripper_left_base_link" in n and "lumped 7 attached links" in n for n in talos.notes), talos.notes


def test_moving_branches_are_locked_and_said(chains):
    """Defects 4, 6: Panda's fingers (one a <mimic>) are locked at 0 and lumped; Go2's other legs are on the fixed base; said."""
    panda = chains["panda"][2].spec
    assert any("locked 2 joints" in n and "panda_finger_joint2 = 0" in n for n in panda.notes), panda.notes
    go2 = chains["go2_leg"][2].spec
    assert any("attached to the fixed base" in n and "(9 joints among them locked at 0)" in n for n in go2.notes), go2.notes


def test_names_kept_as_given(chains):
    """Defect 3: URDF names with dots stay as given in the spec's joints and links."""
    spec = chains["allegro_finger"][2].spec
    assert spec.joints == ("arm/joint_0.0", "arm/joint_1.0", "arm/joint_2.0")
    assert [lk.name for lk in spec.chains[0].links] == ["link_0.0", "link_1.0", "link_2.0"]


def test_allegro_fingertip_is_refused():
    """Defect 2's other side: an inertia that breaks the triangle inequality is refused, naming the link and the law."""
    from impulsekit.core.errors import SpecError
    from impulsekit.modeling.spec import load_spec

    with pytest.raises(SpecError) as exc:
        load_spec(ROOT / "allegro_hand_description/urdf/allegro_left_hand.urdf", tip="link_3.0_tip")
    assert "link 'link_3.0'.inertial.inertia: expected principal moments satisfying the triangle inequality" in str(exc.value)


def test_no_usable_range_is_reported(chains):
    """Defect 7: the double pendulum's <limit lower="0" upper="0"> joints are reported, not silently unlimited."""
    spec = chains["double_pendulum"][2].spec
    assert [n for n in spec.notes if "no usable range" in n] == [
        "joint 'joint1': no usable range (lower = upper = 0): treated as unlimited",
        "joint 'joint2': no usable range (lower = upper = 0): treated as unlimited",
    ]


def test_limits_follow_the_urdf_defaults(tmp_path):
    """Defect 7: a missing lower is the URDF default 0; effort and velocity are read."""
    from impulsekit.modeling.spec import load_spec

    urdf = tmp_path / "one.urdf"
    urdf.write_text(
        '<robot name="one"><link name="a"/><link name="b"><inertial><mass value="1"/>'
        '<inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        '<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>'
        '<limit upper="1.5" effort="12" velocity="3"/></joint></robot>'
    )
    spec = load_spec(urdf)
    assert spec.limits == ((0.0, 1.5),) and spec.efforts == (12.0,) and spec.velocity_limits == (3.0,)
    assert not spec.notes


def test_mimic_off_the_path_following_the_chain_is_refused():
    """Defect 6: a chain through Panda's left finger would leave the mimic right finger (off the path) locked while its master moves.

    A mimic joint on the path is a dependent joint (tests/modeling/test_mimic.py); the right
    finger here would be a moving branch off the chain, which needs a tree.
    """
    from impulsekit.core.errors import SpecError
    from impulsekit.modeling.spec import load_spec

    with pytest.raises(SpecError) as exc:
        load_spec(ROOT / "panda_description/urdf/panda.urdf", tip="panda_leftfinger")
    assert "joint 'panda_finger_joint2'.mimic" in str(exc.value) and "it follows 'panda_finger_joint1'" in str(exc.value)
    assert "a moving branch off the chain needs a tree" in str(exc.value)


def test_empty_stub_says_what_is_missing():
    """Defect 8: the empty ur3.urdf stub names what it lacks."""
    from impulsekit.core.errors import SpecError
    from impulsekit.modeling.spec import load_spec

    with pytest.raises(SpecError) as exc:
        load_spec(ROOT / "ur_description/urdf/ur3.urdf")
    assert "got <robot> with no name attribute and no <link> element" in str(exc.value)


def test_cli_contact_link_picks_the_branch_and_reports_lumping(tmp_path):
    """Defects 5, 4: the README's example on the real UR5 derives; derive reports what it lumped; --tip exists."""
    urdf = ROOT / "ur_description/urdf/ur5_robot.urdf"
    cmd = [sys.executable, "-m", "impulsekit", "derive", str(urdf), "--quiet"]
    r = subprocess.run([*cmd, "--contact-link", "tool0", "--out", str(tmp_path / "a")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "a: link 'wrist_3_link': lumped 1 attached link (0 kg): ee_link" in r.stderr  # the model is named after --out a
    from impulsekit.modeling.spec import load_spec

    spec = load_spec(urdf, tip="ee_link")  # what --tip passes: the chain ends at ee_link, tool0 is lumped
    assert spec.contact.link == "ee_link" and "link 'wrist_3_link': lumped 1 attached link (0 kg): tool0" in spec.notes
    r = subprocess.run([*cmd, "--out", str(tmp_path / "c")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "a tree with 3 leaf links: ee_link, base, tool0" in r.stderr, r.stderr


def test_odd_names_export_valid_c(tmp_path):
    """Defect 3: names with dots, spaces, slashes, a comment end, a quote and a trigraph derive, and the C package compiles."""
    from impulsekit.modeling.derive import derive
    from impulsekit.modeling.spec import load_spec

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    inertial = '<inertial><mass value="1"/><inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial>'
    urdf = tmp_path / "odd.urdf"
    urdf.write_text(
        f'<robot name="odd"><link name="base link"/><link name="l 1.0/*">{inertial}</link><link name="l-2 */ x">{inertial}</link>'
        '<joint name="j 1.0/*" type="continuous"><parent link="base link"/><child link="l 1.0/*"/><axis xyz="0 0 1"/></joint>'
        '<joint name="ns/j.2 */ &quot;??/" type="revolute"><parent link="l 1.0/*"/><child link="l-2 */ x"/><origin xyz="0.3 0 0"/>'
        '<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="5" velocity="2"/></joint></robot>'
    )
    spec = load_spec(urdf)
    assert spec.joints == ("arm/j 1.0/*", 'arm/ns/j.2 */ "??/')
    out = derive(spec, tmp_path / "odd")
    import impulsekit as ik

    m = ik.load(out)
    assert m.joints == spec.joints
    assert math.isfinite(m.impulse([0.1, 0.2], direction=(1, 0, 0), speed=1.0))
    for c in sorted((out / "c").glob("*.c")):
        r = subprocess.run([cc, "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-fsyntax-only", "-I", str(out / "c"), str(c)],
                           capture_output=True, text=True)
        assert r.returncode == 0, f"{c.name}: {r.stderr}"
    assert np.all(np.isfinite(m.inertia([0.1, 0.2])))


def test_stated_lock_posture_lumps_like_pinocchio():
    """Defects 4, 6: ``lock = {joint = value}`` in a TOML chain locks Panda's finger (its mimic follows) at that opening.

    The hand's links (panda_link7, the fixed link8, hand, tcp and the locked fingers), combined
    in panda_link7's frame from the spec, equal the body of joint 7 in Pinocchio's reduced model.
    """
    import pinocchio as pin

    from impulsekit.modeling.spec import parse_spec, rpy_matrix

    urdf = ROOT / "panda_description/urdf/panda.urdf"
    data = {"name": "panda_open", "chain": [{"name": "arm", "urdf": str(urdf), "tip": "panda_hand_tcp", "lock": {"panda_finger_joint1": 0.03}}],
            "contact": {"chain": "arm", "link": "panda_hand_tcp"}}
    spec = parse_spec(data, "panda_open.toml")
    assert any("panda_finger_joint1 = 0.03, panda_finger_joint2 = 0.03" in n for n in spec.notes), spec.notes
    links = spec.chains[0].links
    k7 = [lk.name for lk in links].index("panda_link7")
    pose, mass, first, second = np.eye(4), 0.0, np.zeros(3), np.zeros((3, 3))
    for lk in links[k7:]:
        if lk is not links[k7]:
            step = np.eye(4)
            step[:3, :3], step[:3, 3] = np.array(rpy_matrix(lk.joint.rpy)), lk.joint.xyz
            pose = pose @ step
        rot, c = pose[:3, :3], pose[:3, :3] @ np.array(lk.com) + pose[:3, 3]
        mass += lk.mass
        first += lk.mass * c
        second += rot @ np.array(lk.inertia) @ rot.T + lk.mass * (c @ c * np.eye(3) - np.outer(c, c))  # about link7's origin
    full = pin.buildModelFromUrdf(str(urdf))
    q_ref = pin.neutral(full)
    for name in ("panda_finger_joint1", "panda_finger_joint2"):
        q_ref[full.joints[full.getJointId(name)].idx_q] = 0.03
    reduced = pin.buildReducedModel(full, [full.getJointId("panda_finger_joint1"), full.getJointId("panda_finger_joint2")], q_ref)
    body = reduced.inertias[reduced.getJointId("panda_joint7")]
    c = np.array(body.lever)
    want = np.array(body.inertia) + body.mass * (c @ c * np.eye(3) - np.outer(c, c))
    assert mass == pytest.approx(body.mass, rel=1e-12)
    np.testing.assert_allclose(first / mass, c, rtol=0, atol=1e-12)
    np.testing.assert_allclose(second, want, rtol=0, atol=1e-12)


def test_contact_on_every_axis_is_refused(tmp_path):
    """Found by the sweep (iris rotor): a contact point on the only joint's axis gave a ZeroDivisionError in derive."""
    from impulsekit.core.errors import SpecError
    from impulsekit.modeling.spec import load_spec
    from impulsekit.modeling.sx.functions import build_functions
    from impulsekit.modeling.symbolic.kic import SymbolicArm

    urdf = tmp_path / "rotor.urdf"
    urdf.write_text(
        '<robot name="rotor"><link name="a"/><link name="b"><inertial><mass value="1"/>'
        '<inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        '<joint name="j" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint></robot>'
    )
    with pytest.raises(SpecError, match="contact: expected a contact point the joints can move"):
        build_functions(SymbolicArm(load_spec(urdf)))
