"""Reading MJCF with MuJoCo's compiler (issue 28 item 2), against MuJoCo's own numbers and Pinocchio's MJCF reader.

The references (:mod:`tests.support.mjref`): MuJoCo compiles the file with its meshes replaced
inline (nothing of impulsekit's reader) and gives ``mj_fullM`` (armature included), ``mj_jac``
of the contact point and ``qfrc_bias`` at zero velocity, joints off the chain at ``qpos0``;
Pinocchio reads the file with ``buildModelFromMJCF``. What the reader took from a file is
also checked without a derive: the spec's numbers rebuilt in Pinocchio
(:func:`tests.support.pinspec.spec_data`, ``model.armature`` set) against MuJoCo.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import impulsekit as ik
from impulsekit.cli import main
from impulsekit.core.errors import SpecError
from impulsekit.modeling.spec import load_spec
from tests.support.mjref import MujocoArm, PinocchioArm
from tests.support.pinspec import SpecModel, spec_data

pytest.importorskip("mujoco")
pin = pytest.importorskip("pinocchio")

MJCF = Path(__file__).resolve().parents[2] / "data" / "mjcf"
ARMS = [  # file, contact body, contact point in its frame
    ("franka_emika_panda/scene.xml", "hand", (0.0, 0.0, 0.1)),
    ("universal_robots_ur5e/ur5e.xml", "wrist_3_link", (0.0, 0.1, 0.0)),
    ("kuka_iiwa_14/iiwa14.xml", "link7", (0.0, 0.0, 0.05)),
    ("trs_so_arm100/so_arm100.xml", "Fixed_Jaw", (0.0, -0.05, 0.0)),
    ("ufactory_xarm7/xarm7.xml", "link7", (0.0, 0.0, 0.05)),
    ("own/features.xml", "hand", (0.03, 0.0, 0.01)),
]


def _postures(limits: np.ndarray, count: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(limits[:, 0]), limits[:, 0], -np.pi)
    hi = np.where(np.isfinite(limits[:, 1]), limits[:, 1], np.pi)
    return [rng.uniform(lo, hi) for _ in range(count)]


def _close(got: np.ndarray, want: np.ndarray, what: str, tol: float = 1e-9) -> None:
    np.testing.assert_allclose(got, want, rtol=0, atol=tol * max(1.0, float(np.abs(want).max())), err_msg=what)


@pytest.mark.parametrize(("rel", "body", "xyz"), ARMS, ids=[a[0].split("/")[1] for a in ARMS])
def test_the_spec_read_from_mjcf_is_the_model_mujoco_compiles(rel, body, xyz):
    """Every Menagerie arm and the feature file: the spec's numbers in Pinocchio equal MuJoCo's M, mj_jac and gravity."""
    spec = load_spec(MJCF / rel, contact_link=body, contact_xyz=xyz)
    names = [j.split("/", 1)[1] for j in spec.joints]
    ref = MujocoArm(MJCF / rel, names)
    sm = SpecModel(spec_data(spec))
    assert sm.joints == list(spec.joints)
    sm.model.armature = np.array(spec.armatures)
    np.testing.assert_array_equal(spec.armatures, ref.model.dof_armature[ref.dofs])  # MuJoCo's own armature, read through
    for q in _postures(np.array(spec.limits), 3, seed=len(names)):
        want = ref.at(q, body, xyz)
        sm.kinematics(q)
        _close(sm.inertia(q), want["inertia"], "M")
        _close(sm.jacobian("contact")[:3], want["contact_jacobian"], "mj_jac")
        _close(pin.computeGeneralizedGravity(sm.model, sm.data, q), want["gravity"], "qfrc_bias")


@pytest.fixture(scope="module")
def so_arm(tmp_path_factory):
    """The SO-ARM100 (the smallest Menagerie arm here, 5 joints) derived as a new user would: the CLI with --contact-link and --contact-xyz."""
    out = tmp_path_factory.mktemp("mjcf") / "so_arm100"
    import contextlib
    import io

    err, std = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(std):
        assert main(["derive", str(MJCF / "trs_so_arm100" / "so_arm100.xml"), "--contact-link", "Fixed_Jaw", "--contact-xyz", "0,-0.05,0",
                     "--out", str(out), "--quiet"]) == 0
    return ik.load(out), std.getvalue() + err.getvalue()


SO_ARM_CONTACT = ("Fixed_Jaw", (0.0, -0.05, 0.0))


def test_derived_arm_agrees_with_mujoco_and_pinocchio(so_arm):
    """I* (armature included), G, gravity and the impulse of a derived Menagerie arm against mj_fullM, mj_jac, qfrc_bias and Pinocchio."""
    model, _ = so_arm
    names = [j.split("/", 1)[1] for j in model.joints]
    xml = MJCF / "trs_so_arm100" / "so_arm100.xml"
    body, xyz = SO_ARM_CONTACT
    mj, pn = MujocoArm(xml, names), PinocchioArm(xml, names)
    rng = np.random.default_rng(7)
    for q in _postures(model.limits, 3, seed=28):
        want = mj.at(q, body, xyz)
        for name in ("inertia", "contact_jacobian", "gravity"):
            _close(getattr(model, name)(q), want[name], name)
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        J, M = want["contact_jacobian"], want["inertia"]
        impulse = 0.6 / (n @ J @ np.linalg.solve(M, J.T) @ n + 1 / 0.7)  # eq. (19), e = 0
        assert model.impulse(q, n, speed=0.6, workpiece_mass=0.7) == pytest.approx(impulse, rel=1e-10)
        other = pn.at(q, body, xyz)
        for name in ("inertia", "contact_jacobian", "gravity"):
            _close(getattr(model, name)(q), other[name], f"pinocchio {name}")


def test_derive_reports_the_reader_armature_and_what_was_skipped(so_arm):
    model, out = so_arm
    m = model.manifest
    assert m["reader"].startswith("mjcf (mujoco 3.")
    assert m["armature"] == [0.1] * 5 and "damping" not in m
    assert m["efforts"] == [3.5] * 5  # the position actuators' forcerange (gear 1)
    assert any("mesh geom" in s for s in m["skipped"])
    assert "so_arm100: read with mjcf (mujoco 3." in out and "so_arm100: skipped: 23 mesh geom(s)" in out
    assert "model name so_arm100: the --out folder's name" in out
    assert "lumped 1 attached link" in out  # the moving jaw, locked at qpos0
    # the panda's scene (an <include>): damping, efforts and what is skipped, from the spec
    panda = load_spec(MJCF / "franka_emika_panda" / "scene.xml", contact_link="hand")
    assert panda.name == "panda_scene" and panda.armatures == (0.1,) * 7
    assert [j.damping for j in panda.joint_specs] == [1.0] * 7 and panda.efforts == (87.0,) * 4 + (12.0,) * 3
    assert any("actuator8" in s for s in panda.skipped) and any("texture" in s for s in panda.skipped)


@pytest.fixture(scope="module")
def loop(tmp_path_factory):
    from impulsekit.modeling.derive import derive

    spec = load_spec(MJCF / "own" / "loop.xml", contact_link="p3", contact_xyz=(0.1, 0.0, 0.0))
    return ik.load(derive(spec, tmp_path_factory.mktemp("loop") / "loop"))


def test_a_connect_equality_closes_the_loop_as_mujoco_constrains_it(loop):
    """The connect is a point closure: I*_a = G^T M G with G from MuJoCo's constraint Jacobian (armature on dependent joints too)."""
    model = loop
    assert model.closed and len(model.independent) == 2
    names = [j.split("/", 1)[1] for j in model.joints]
    mj = MujocoArm(MJCF / "own" / "loop.xml", names)
    ia = [model.joints.index(j) for j in model.independent]
    ip = [k for k in range(len(names)) if k not in ia]
    anchor1 = mj.model.eq_data[0][0:3]
    anchor2 = mj.model.eq_data[0][3:6]
    mujoco = mj.mj
    for qa in ([0.1, -0.1], [-0.15, 0.2]):
        phi = model.assemble(qa).joints[0]
        want = mj.at(phi, "p3", (0.1, 0.0, 0.0))
        m, d = mj.model, mj.data
        jac = []
        for body, anchor in (("p3", anchor1), ("r2", anchor2)):
            b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body)
            jp = np.zeros((3, m.nv))
            mujoco.mj_jac(m, d, jp, None, d.xpos[b] + d.xmat[b].reshape(3, 3) @ anchor, b)
            jac.append(jp[:, mj.dofs])
        p1 = d.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "p3")] + d.xmat[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "p3")].reshape(3, 3) @ anchor1
        p2 = d.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "r2")] + d.xmat[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "r2")].reshape(3, 3) @ anchor2
        np.testing.assert_allclose(p1, p2, atol=1e-10)  # the assembled posture closes MuJoCo's loop
        A = jac[0] - jac[1]
        G = np.zeros((len(names), 2))
        G[ia] = np.eye(2)
        G[ip] = -np.linalg.solve(A[:, ip], A[:, ia])
        _close(model.inertia(qa), G.T @ want["inertia"] @ G, "I*_a")
        _close(model.contact_jacobian(qa), want["contact_jacobian"] @ G, "G_a")
        _close(model.gravity(qa), G.T @ want["gravity"], "gravity")


def _variant(tmp_path: Path, old: str, new: str, name: str = "variant.xml") -> Path:
    text = (MJCF / "own" / "features.xml").read_text()
    assert old in text
    out = tmp_path / name
    out.write_text(text.replace(old, new))
    return out


@pytest.mark.parametrize(("old", "new", "message"), [
    ("</mujoco>", '<equality><joint name="cam" joint1="elbow" joint2="shoulder" polycoef="0 1 0.5 0 0"/></equality></mujoco>',
     "cam (joint 'elbow' = f(joint 'shoulder')).polycoef: expected a linear polycoef (a2 = a3 = a4 = 0: a mimic joint), got a nonlinear coupling 0 1 0.5 0 0"),
    ('<joint name="wrist" type="slide" axis="0 1 0" range="-0.05 0.05"/>', '<joint name="wrist" type="ball"/>',
     "joint 'wrist': expected hinge, slide or a freejoint on a body of the world, got a ball joint"),
    ('<geom type="box" size="0.04 0.03 0.02" pos="0.02 0 0"/>', '<geom type="mesh" mesh="paw"/>',
     "body 'hand': expected an <inertial>, or the mesh files of its geoms (its inertia comes from its geoms and it moves), got mesh 'paw': no file"),
    ("<worldbody>", "<worldbody><include file='missing_part.xml'/>", "missing_part.xml"),
])
def test_what_the_reader_cannot_take_is_one_line_naming_it(tmp_path, old, new, message):
    if "ball" in new:
        path = _variant(tmp_path, old, new)
        path.write_text(path.read_text().replace('<position name="wrist_servo" joint="wrist" kp="100" ctrlrange="-0.05 0.05"/>', ""))
    elif "paw" in new:
        path = _variant(tmp_path, old, new)
        path.write_text(path.read_text().replace("<worldbody>", '<asset><mesh name="paw" file="paw.stl"/></asset><worldbody>'))
    else:
        path = _variant(tmp_path, old, new)
    with pytest.raises(SpecError) as exc:
        load_spec(path, contact_link="hand")
    assert message in str(exc.value)
    assert main(["derive", str(path), "--contact-link", "hand", "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert not (tmp_path / "o").exists()


def test_a_linear_joint_equality_is_a_mimic_and_a_freejoint_a_floating_base(tmp_path):
    path = _variant(tmp_path, "</mujoco>", '<equality><joint joint1="elbow" joint2="shoulder" polycoef="0.1 -0.5 0 0 0"/></equality></mujoco>')
    spec = load_spec(path, contact_link="hand")
    assert spec.mimics[0][0] == "arm/elbow" and spec.mimics[0][1].multiplier == -0.5 and spec.mimics[0][1].offset == pytest.approx(0.1)
    free = _variant(tmp_path, '<geom type="cylinder"', '<freejoint name="float"/><geom type="cylinder"', "free.xml")
    assert load_spec(free, contact_link="hand").joints[:6] == tuple(f"arm/float.{c}" for c in ("x", "y", "z", "yaw", "pitch", "roll"))
    welded = load_spec(free, contact_link="hand", base="fixed")
    assert welded.joints == ("arm/shoulder", "arm/elbow", "arm/wrist")
    assert any("freejoint 'float' welded to the world (--base fixed)" in n for n in welded.notes)


def test_models_says_which_reader_read_the_model_and_what_it_skipped(so_arm, monkeypatch, capsys):
    """impulsekit models (text and --json, valid against its schema) names the reader, the armature and what was skipped."""
    import json

    import jsonschema

    from tests.support.schemas import command_schema, schema_registry

    model, _ = so_arm
    monkeypatch.setenv("IMPULSEKIT_PATH", str(model.path.parent))
    capsys.readouterr()
    assert main(["models", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    jsonschema.Draft202012Validator(command_schema("models"), registry=schema_registry()).validate(doc)
    entry = next(e for e in doc["models"] if e["name"] == model.path.name)
    assert entry["reader"].startswith("mjcf (mujoco 3.") and entry["armature"] is True
    assert any("mesh geom" in s for s in entry["skipped"])
    bundled = next(e for e in doc["models"] if e["name"] == "human_arm" and e["wins"])
    assert bundled["reader"] is None and bundled["skipped"] == [] and bundled["armature"] is False
    assert main(["models"]) == 0
    line = next(ln for ln in capsys.readouterr().out.splitlines() if ln.startswith(f"{model.path.name} "))
    assert "; read with mjcf (mujoco 3." in line and "; armature in I*" in line and "; skipped 23 mesh geom(s)" in line


def test_a_toml_chain_reads_mjcf_as_a_urdf_chain_with_its_keys(tmp_path):
    """[[chain]] mjcf = ... takes tip, limits and armature as a URDF chain does; the chain equals the MJCF file given alone."""
    xml = MJCF / "universal_robots_ur5e" / "ur5e.xml"
    alone = load_spec(xml, contact_link="wrist_3_link", contact_xyz=(0.0, 0.1, 0.0))
    toml = tmp_path / "ur.toml"
    toml.write_text(f'name = "ur"\n[[chain]]\nname = "arm"\nmjcf = "{xml}"\ntip = "wrist_3_link"\n'
                    'limits = { elbow_joint = [-1.0, 1.0] }\narmature = { wrist_3_joint = 0.5 }\n'
                    '[contact]\nchain = "arm"\nlink = "wrist_3_link"\nxyz = [0.0, 0.1, 0.0]\n')
    spec = load_spec(toml)
    assert spec.joints == alone.joints and spec.reader == alone.reader and spec.skipped == alone.skipped
    assert spec.armatures == alone.armatures[:-1] + (0.5,)
    assert spec.limits[2] == (-1.0, 1.0) and spec.limits[1] == alone.limits[1]
    assert [lk.inertia for lk in spec.chains[0].links] == [lk.inertia for lk in alone.chains[0].links]
    toml.write_text(toml.read_text().replace('mjcf = "', 'urdf = "x.urdf"\nmjcf = "'))
    with pytest.raises(SpecError, match=r"chain\[0\]: expected exactly one of urdf = \"file\", mjcf = \"file\" or \[\[chain.link\]\] tables, got 'urdf and mjcf'"):
        load_spec(toml)


def test_a_weld_is_a_weld_closure_whose_residual_is_mujocos(tmp_path):
    """At postures off the assembly, the spec closure's frames differ as MuJoCo's weld residual says (position, and sin(angle/2))."""
    import mujoco

    from impulsekit.core.angles import rpy_matrix

    xml = MJCF / "own" / "weld.xml"
    spec = load_spec(xml, contact_link="w2", contact_xyz=(0.1, 0.0, 0.0))
    (cl,) = spec.closures
    assert cl.type == "weld" and (cl.a.link, cl.b.link) == ("w2", "v1")
    m = mujoco.MjModel.from_xml_path(str(xml))
    d = mujoco.MjData(m)
    for q in ([0.3, -0.2, 0.5], [1.0, 0.4, -0.7]):
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        poses = []
        for fr in (cl.a, cl.b):
            b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, fr.link)
            R = d.xmat[b].reshape(3, 3)
            poses.append((d.xpos[b] + R @ np.array(fr.xyz), R @ np.array(rpy_matrix(fr.rpy))))
        (pa, Ra), (pb, Rb) = poses
        angle = np.arccos(np.clip((np.trace(Ra.T @ Rb) - 1) / 2, -1, 1))
        assert np.linalg.norm(pa - pb) == pytest.approx(np.linalg.norm(d.efc_pos[:3]), rel=1e-12)
        assert np.sin(angle / 2) == pytest.approx(np.linalg.norm(d.efc_pos[3:6]), rel=1e-9)
