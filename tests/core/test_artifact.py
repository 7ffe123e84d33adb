"""Generated artifacts: deterministic, verified on load, bundled ones not stale; runtime without sympy."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import impulsekit as ik
from impulsekit.core.errors import ArtifactError

ROOT = Path(__file__).resolve().parents[2]
SPECS = ROOT / "modeling" / "specs"
BUNDLED = sorted(p.stem for p in SPECS.glob("*.toml"))


def _derive(spec: Path, out: Path, env: dict | None = None) -> None:
    subprocess.run(
        [sys.executable, "-m", "impulsekit.cli", "derive", str(spec), "--out", str(out), "--quiet"],
        check=True, capture_output=True, text=True, cwd=ROOT, env=env,
    )


def _files(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def test_derivation_is_deterministic_across_hash_seeds(tmp_path):
    outs = []
    for seed in ("1", "12345"):
        env = dict(os.environ, PYTHONHASHSEED=seed)
        out = tmp_path / f"seed{seed}"
        _derive(SPECS / "testbed.toml", out, env=env)
        outs.append(_files(out))
    assert outs[0] == outs[1]


def test_runtime_never_imports_sympy():
    code = (
        "import sys\nimport impulsekit as ik\nimport impulsekit.cli\n"
        "m = ik.load('human_arm')\n"
        "m.impulse([0.2, 1.0, 0.1], (1, 0), 0.6, 0.35)\n"
        "m.inertia_power([0.2, 1.0, 0.1])\n"
        "impulsekit.cli.main(['impulse', 'human_arm', '--q', '0.2,1,0.1', '--json'])\n"
        "bad = sorted(k for k in sys.modules if k == 'sympy' or k.startswith('sympy.') or k.startswith('impulsekit.modeling'))\n"
        "assert not bad, bad\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr


@pytest.fixture()
def copy_of_human_arm(tmp_path) -> Path:
    dst = tmp_path / "human_arm"
    shutil.copytree(ROOT / "generated" / "human_arm", dst)
    return dst


def test_tampered_function_file_is_rejected(copy_of_human_arm):
    f = copy_of_human_arm / "impulse.casadi"
    f.write_bytes(f.read_bytes().replace(b"0.33", b"0.34", 1) + b" ")
    with pytest.raises(ArtifactError, match=r"impulse\.casadi: sha256: expected"):
        ik.load(copy_of_human_arm)


def test_tampered_c_source_is_rejected(copy_of_human_arm):
    h = copy_of_human_arm / "c" / "human_arm.h"
    h.write_text(h.read_text() + "/* edited */\n")
    with pytest.raises(ArtifactError, match=r"human_arm\.h: sha256: expected"):
        ik.load(copy_of_human_arm)


@pytest.mark.skipif(shutil.which("make") is None or shutil.which("cc") is None, reason="needs make and a C compiler")
def test_bundled_c_package_builds_and_runs(tmp_path):
    pkg = tmp_path / "c"
    shutil.copytree(ROOT / "generated" / "human_arm" / "c", pkg)
    subprocess.run(["make", "-s"], cwd=pkg, check=True, capture_output=True)
    proc = subprocess.run(["./example"], cwd=pkg, capture_output=True, text=True, check=True)
    assert "impulse" in proc.stdout


def test_missing_function_file_is_rejected(copy_of_human_arm):
    (copy_of_human_arm / "inertia.casadi").unlink()
    with pytest.raises(ArtifactError, match=r"functions\.inertia: expected file inertia\.casadi, got no such file"):
        ik.load(copy_of_human_arm)


def test_bad_manifest_is_rejected(copy_of_human_arm):
    mf = copy_of_human_arm / "manifest.json"
    data = json.loads(mf.read_text())
    data["format"] = 99
    mf.write_text(json.dumps(data))
    with pytest.raises(ArtifactError, match="format: expected 1, got 99"):
        ik.load(copy_of_human_arm)
    mf.write_text("{not json")
    with pytest.raises(ArtifactError, match="not valid JSON"):
        ik.load(copy_of_human_arm)


def test_unknown_model_and_plain_directory(tmp_path):
    with pytest.raises(ArtifactError, match="unknown model .no_such_arm.*known: .*human_arm"):
        ik.load("no_such_arm")
    with pytest.raises(ArtifactError, match="no manifest.json"):
        ik.load(tmp_path)


def test_manifest_signatures_match_the_functions(human_arm):
    for name, entry in human_arm.manifest["functions"].items():
        f = human_arm.function(name)
        assert [i["name"] for i in entry["inputs"]] == [f.name_in(i) for i in range(f.n_in())]
        assert [o["shape"] for o in entry["outputs"]] == [list(f.size_out(i)) for i in range(f.n_out())]
        assert all(o["unit"] for o in entry["outputs"])
    assert human_arm.manifest["spec_sha256"] == __import__("impulsekit.modeling.spec", fromlist=["x"]).load_spec(SPECS / "human_arm.toml").spec_hash()


def test_batch_matches_single_and_inputs_are_validated(human_arm):
    rng = np.random.default_rng(3)
    Q = rng.uniform(-1, 1, (20000 + 17, 3))  # more than one mapped chunk, ragged tail; half of them past the elbow's limit
    batch = human_arm.impulse(Q, (1, 0), 0.6, 0.35, check_limits=False)
    idx = [0, 8191, 8192, 16384, len(Q) - 1]
    single = [human_arm.impulse(Q[i], (1, 0), 0.6, 0.35, check_limits=False) for i in idx]
    np.testing.assert_allclose(batch[idx], single, rtol=1e-14)
    for bad, match in [
        (dict(q=[0, 0]), "q: expected 3 joint values"),
        (dict(q=[0, np.nan, 0]), "q: expected finite"),
        (dict(direction=(0, 0)), "direction: expected a non-zero vector"),
        (dict(direction=(1, 0, 0)), "direction: expected 2 components"),
        (dict(workpiece_mass=-1.0), "workpiece mass: expected a positive mass"),
        (dict(workpiece_mass="granite"), "workpiece mass: expected a mass in kg, soft, hard or wall"),
        (dict(speed=-0.1), "speed: expected a non-negative"),
        (dict(restitution=1.5), r"restitution: expected a coefficient in \[0, 1\]"),
    ]:
        kw = dict(q=[0.1, 1.0, 0.0], direction=(1, 0), speed=0.6, workpiece_mass=0.35, restitution=0.0)
        kw.update(bad)
        with pytest.raises(ik.InputError, match=match):
            human_arm.impulse(kw.pop("q"), **kw)


UNLIMITED_SPEC = """
name = "unlimited"
planar = true
gravity = [0, -9.81, 0]

[[chain]]
name = "arm"

[[chain.link]]
name = "link1"
joint = { name = "joint1", type = "revolute", axis = [0, 0, 1] }
mass = 1.0
com = [0.1, 0, 0]
inertia = [0.01]

[[chain.link]]
name = "link2"
joint = { name = "joint2", type = "revolute", axis = [0, 0, 1], xyz = [0.2, 0, 0], limits = [-2.0, 2.0] }
mass = 0.5
com = [0.1, 0, 0]
inertia = [0.005]

[contact]
chain = "arm"
link = "link2"
xyz = [0.2, 0, 0]
"""


def _reject_constant(name):
    raise ValueError(f"not strict JSON: {name}")


def test_manifest_is_strict_json_and_unlimited_joints_read_back_as_inf(tmp_path):
    spec = tmp_path / "unlimited.toml"
    spec.write_text(UNLIMITED_SPEC)
    out = tmp_path / "unlimited"
    _derive(spec, out)
    text = (out / "manifest.json").read_text()
    raw = json.loads(text, parse_constant=_reject_constant)  # no Infinity / NaN literals
    assert raw["limits"] == [["-inf", "inf"], [-2.0, 2.0]]
    joint = raw["spec"]["chains"][0]["links"][0]["joint"]
    assert (joint["lower"], joint["upper"]) == ("-inf", "inf")
    m = ik.load(out)
    assert m.manifest["limits"][0] == [-np.inf, np.inf]
    assert m.manifest["spec"]["chains"][0]["links"][0]["joint"]["upper"] == np.inf
    np.testing.assert_array_equal(m.joint_limits, [[-np.inf, np.inf], [-2.0, 2.0]])
    for f in (out / "c").iterdir():  # the C package of a derived model names the command that made it
        if f.name != "export.json":
            head = "\n".join(f.read_text().splitlines()[:6])
            assert "impulsekit derive" in head and "impulsekit export-c" not in head, f.name
    info = json.loads((out / "c" / "export.json").read_text())
    assert info["generated_by"].startswith("impulsekit derive")


def test_manifest_written_with_infinity_literals_still_reads(copy_of_human_arm):
    """Older manifests hold the non-standard literal Infinity; they read the same as the strings."""
    mf = copy_of_human_arm / "manifest.json"
    data = json.loads(mf.read_text())
    data["limits"][0] = [-float("inf"), float("inf")]
    mf.write_text(json.dumps(data, allow_nan=True))
    m = ik.load(copy_of_human_arm)
    assert m.manifest["limits"][0] == [-np.inf, np.inf]


def test_generated_readme_names_the_regenerate_command_of_every_bundled_model():
    text = (ROOT / "generated" / "README.md").read_text()
    assert "do not edit" in text
    for name in BUNDLED:
        assert f"impulsekit derive modeling/specs/{name}.toml --out generated/{name}" in text
