"""derive's ``inertia_power`` option: one meaning in the TOML spec, on the command line and in the manifest.

true: P* is derived; false: it is not; absent: only up to INERTIA_POWER_MAX_JOINTS moving joints.
The command line's --inertia-power / --no-inertia-power replaces the spec's key, and the manifest
records what was asked (its ``spec``) and what was left out (``omitted_functions``); the runtime,
asked for P* of a model derived without it, raises FunctionNotDerivedError saying how to derive it.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import impulsekit as ik
from impulsekit.core.errors import ArtifactError, FunctionNotDerivedError
from impulsekit.modeling.derive import derive
from impulsekit.modeling.spec import load_spec
from impulsekit.modeling.spec import types as spec_types

ROOT = Path(__file__).resolve().parents[2]
HUMAN = ROOT / "modeling" / "specs" / "human_arm.toml"
Q = [0.3, 0.8, -0.4]


def _spec_with(tmp_path: Path, line: str | None) -> Path:
    """human_arm.toml with a top-level ``inertia_power`` line (top-level keys come before any table)."""
    text = HUMAN.read_text()
    if line is not None:
        text = f"{line}\n{text}"
    path = tmp_path / "arm.toml"
    path.write_text(text)
    return path


def _derive_cli(spec: Path, out: Path, *flags: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "impulsekit.cli", "derive", str(spec), "--out", str(out), "--quiet", *flags]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)


def _manifest(out: Path) -> dict:
    return json.loads((out / "manifest.json").read_text())


def test_toml_key_parses_and_is_hashed_only_when_set(tmp_path):
    plain = load_spec(_spec_with(tmp_path, None))
    assert plain.inertia_power is None and "inertia_power" not in plain.to_dict()
    assert plain.spec_hash() == load_spec(HUMAN).spec_hash()  # specs without the key keep their hash
    off = load_spec(_spec_with(tmp_path, "inertia_power = false"))
    on = load_spec(_spec_with(tmp_path, "inertia_power = true"))
    assert (off.inertia_power, on.inertia_power) == (False, True)
    assert off.to_dict()["inertia_power"] is False
    assert len({plain.spec_hash(), off.spec_hash(), on.spec_hash()}) == 3
    assert plain.derives_inertia_power and on.derives_inertia_power and not off.derives_inertia_power


def test_default_follows_the_moving_joint_count(monkeypatch):
    from tests.support.randomarms import spatial_arm

    for n in (spec_types.INERTIA_POWER_MAX_JOINTS, spec_types.INERTIA_POWER_MAX_JOINTS + 1):
        arm = spatial_arm(1, n=n)
        spec = load_spec(arm.urdf_path(), **arm.derive_kwargs())
        assert len(spec.joints) == n
        assert spec.derives_inertia_power == (n <= spec_types.INERTIA_POWER_MAX_JOINTS), n


def test_spec_false_omits_it_and_the_runtime_says_how_to_derive_it(tmp_path):
    out = tmp_path / "off"
    proc = _derive_cli(_spec_with(tmp_path, "inertia_power = false"), out)
    assert proc.returncode == 0, proc.stderr
    assert "inertia_power not derived" in proc.stderr  # derive says what it left out
    m = _manifest(out)
    assert "inertia_power" not in m["functions"] and not (out / "inertia_power.casadi").exists()
    assert m["spec"]["inertia_power"] is False
    assert "--inertia-power" in m["omitted_functions"]["inertia_power"]
    assert not any("inertia_power" in name for name in m["c_sources"])
    model, bundled = ik.load(out), ik.load("human_arm")
    with pytest.raises(FunctionNotDerivedError) as exc:
        model.inertia_power(Q)
    msg = str(exc.value)
    assert "\n" not in msg and str(out) in msg and "inertia_power = true" in msg and "--inertia-power" in msg
    assert isinstance(exc.value, ArtifactError)
    with pytest.raises(ArtifactError, match="no function 'nonsense'"):  # other names keep their message
        model.function("nonsense")
    # everything else is the model with P*: same functions, same values
    for name in ("inertia", "gravity", "contact_jacobian"):
        np.testing.assert_allclose(getattr(model, name)(Q), getattr(bundled, name)(Q), rtol=0, atol=1e-14)
    qd, qdd = [0.5, -1.0, 2.0], [0.1, 0.2, -0.3]
    a = model.evaluate("inverse_dynamics", q=Q, qd=qd, qdd=qdd)["tau"]
    b = bundled.evaluate("inverse_dynamics", q=Q, qd=qd, qdd=qdd)["tau"]
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


def test_command_line_replaces_the_spec_key(tmp_path):
    on = tmp_path / "on"
    assert _derive_cli(_spec_with(tmp_path, "inertia_power = false"), on, "--inertia-power").returncode == 0
    m = _manifest(on)
    assert m["spec"]["inertia_power"] is True and "omitted_functions" not in m and "inertia_power" in m["functions"]
    np.testing.assert_allclose(ik.load(on).inertia_power(Q), ik.load("human_arm").inertia_power(Q), rtol=0, atol=1e-14)
    off = tmp_path / "off"
    assert _derive_cli(_spec_with(tmp_path, None), off, "--no-inertia-power").returncode == 0
    m = _manifest(off)
    assert m["spec"]["inertia_power"] is False and "inertia_power" in m["omitted_functions"]
    assert m["spec_sha256"] == load_spec(_spec_with(tmp_path, "inertia_power = false")).spec_hash()  # the same model as the key's


def test_library_default_omits_it_above_the_limit(tmp_path, monkeypatch):
    monkeypatch.setattr(spec_types, "INERTIA_POWER_MAX_JOINTS", 2)  # the 3-joint arm is "large"
    out = derive(load_spec(HUMAN), tmp_path / "big")
    m = _manifest(out)
    assert "inertia_power" not in m["functions"] and "inertia_power" not in m["spec"]  # the key was not set
    assert "3 moving joints, more than 2" in m["omitted_functions"]["inertia_power"]
    out = derive(load_spec(HUMAN), tmp_path / "asked", inertia_power=True)
    assert "inertia_power" in _manifest(out)["functions"]


def test_manifest_schema_checks_omitted_functions(tmp_path):
    out = derive(load_spec(HUMAN), tmp_path / "off", inertia_power=False)
    m = _manifest(out)
    m["omitted_functions"] = {"inertia_power": 3}
    (out / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(ArtifactError, match="omitted_functions: expected an object of function names to reasons"):
        ik.load(out)


def test_help_states_the_default_limit():
    proc = subprocess.run([sys.executable, "-m", "impulsekit.cli", "derive", "--help"], capture_output=True, text=True, cwd=ROOT)
    assert f"up to {spec_types.INERTIA_POWER_MAX_JOINTS} moving joints" in " ".join(proc.stdout.split())


def test_closed_chain_says_so_before_assembling(tmp_path):
    out = tmp_path / "dual_arm"
    assert _derive_cli(ROOT / "modeling" / "specs" / "dual_arm.toml", out, "--no-inertia-power").returncode == 0
    model = ik.load(out)
    with pytest.raises(FunctionNotDerivedError, match="--inertia-power"):
        model.inertia_power([0.1] * model.n)  # a posture that does not assemble: the missing function is said first
    assert "inertia_power" not in model.function_names and {"inertia", "joint_kic", "closure"} <= set(model.function_names)
