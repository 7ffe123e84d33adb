"""The command line end to end, as a user runs it (subprocesses, exit codes, one-line errors)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import impulsekit as ik

ROOT = Path(__file__).resolve().parents[2]


def run(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "impulsekit.cli", *args], capture_output=True, text=True, cwd=cwd)


def test_help_lists_every_subcommand():
    proc = run("--help")
    assert proc.returncode == 0
    for cmd in ("derive", "impulse", "models", "map", "geometry", "profile", "paper", "compare-arms", "optimize", "stroke", "sweep",
                "export-c", "experiment"):
        assert cmd in proc.stdout
        sub = run(cmd, "--help")
        assert sub.returncode == 0 and "usage: impulsekit " + cmd in sub.stdout


def test_impulse_json_agrees_with_the_library():
    proc = run("impulse", "human_arm", "--q", "0.3,1.2,-0.2", "--direction", "1,0", "--speed", "0.6", "--mass", "soft", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    m = ik.load("human_arm")
    assert out["impulse_Ns"] == pytest.approx(m.impulse([0.3, 1.2, -0.2], (1, 0), 0.6, 0.35), rel=1e-11)
    assert out["workpiece"] == {"name": "soft", "mass_kg": 0.35, "default": False} and out["singular"] is False
    assert out["impulse_vector_Ns"][0] == pytest.approx(-out["impulse_Ns"])


def test_impulse_text_and_singular_wall():
    proc = run("impulse", "human_arm", "--q", "0,0,0", "--mass", "wall")
    assert proc.returncode == 0, proc.stderr
    assert "impulse F_imp       inf N s" in proc.stdout
    assert "singular" in proc.stdout
    js = json.loads(run("impulse", "human_arm", "--q", "0,0,0", "--mass", "wall", "--json").stdout)
    assert js["impulse_Ns"] == "inf" and js["singular"] is True and js["workpiece"] == {"name": "wall", "mass_kg": "inf", "default": False}
    # the default workpiece is the soft material (not a wall): finite at the singular posture, and said so
    js = json.loads(run("impulse", "human_arm", "--q", "0,0,0", "--json").stdout)
    assert js["impulse_Ns"] == pytest.approx(0.6 * 0.35) and js["workpiece"]["default"] is True


@pytest.mark.parametrize(
    "args, message",
    [
        (["impulse", "human_arm", "--q", "0,0"], "--q: expected 3 joint values"),
        (["impulse", "human_arm", "--q", "0,nan,0"], "--q: expected finite numbers"),
        (["impulse", "human_arm", "--q", "0,a,0"], "--q: expected comma-separated numbers"),
        (["impulse", "human_arm", "--q", "0,1,0", "--direction", "0,0"], "--direction: expected a non-zero vector"),
        (["impulse", "human_arm", "--q", "0,1,0", "--mass", "-2"], "workpiece mass: expected a positive mass"),
        (["impulse", "human_arm", "--q", "0,1,0", "--speed", "nan"], "--speed: expected a non-negative speed"),
        (["impulse", "human_arm", "--q", "0,1,0", "--restitution", "2"], r"restitution: expected a coefficient in [0, 1]"),
        (["impulse", "no_such_model", "--q", "0,1,0"], "unknown model 'no_such_model'"),
        (["derive", "missing.toml"], "missing.toml: file: expected an existing spec file, got no such file"),
        (["impulse", "human_arm"], "the following arguments are required: --q"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(args, message):
    proc = run(*args)
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr


def test_derive_then_evaluate_a_urdf_arm(tmp_path):
    urdf = tmp_path / "two_link.urdf"
    urdf.write_text(
        """<robot name="two_link"><link name="base"/>
        <link name="a"><inertial><origin xyz="0.2 0 0"/><mass value="1.5"/><inertia ixx="0.001" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
        <link name="b"><inertial><origin xyz="0.15 0 0"/><mass value="1.0"/><inertia ixx="0.001" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
        <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
        <joint name="j2" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0.4 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
        </robot>"""
    )
    proc = run("derive", str(urdf), "--contact-xyz", "0.3,0,0", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "generated" / "two_link" / "manifest.json").is_file()
    m = ik.load(tmp_path / "generated" / "two_link")
    assert m.joints == ("arm/j1", "arm/j2")
    # two links folded straight: contact at 0.4 + 0.3 along x
    assert m.contact_position([0.0, 0.0]) == pytest.approx([0.7, 0.0, 0.0])
    # ik.load finds ./generated/<name> by name from that directory
    js = run("impulse", "two_link", "--q", "0.1,0.5", "--direction", "0,1,0", "--json", cwd=tmp_path)
    assert js.returncode == 0, js.stderr
    assert json.loads(js.stdout)["impulse_Ns"] > 0


def _models_json(cwd: Path, search: Path | None = None) -> dict:
    import os

    env = {k: v for k, v in os.environ.items() if k != "IMPULSEKIT_PATH"}
    if search is not None:
        env["IMPULSEKIT_PATH"] = str(search)
    proc = subprocess.run([sys.executable, "-m", "impulsekit.cli", "models", "--json"], capture_output=True, text=True, cwd=cwd, env=env)
    assert proc.returncode == 0, proc.stderr
    text = subprocess.run([sys.executable, "-m", "impulsekit.cli", "models"], capture_output=True, text=True, cwd=cwd, env=env)
    assert text.returncode == 0, text.stderr
    return json.loads(proc.stdout) | {"text": text.stdout}


def test_models_user_folder_shadows_a_bundled_model(tmp_path):
    import shutil

    from impulsekit.catalog import bundled_dir

    user = tmp_path / "mine"
    shutil.copytree(bundled_dir() / "human_arm", user / "human_arm")
    work = tmp_path / "work"
    work.mkdir()
    out = _models_json(work, user)
    assert [r["origin"] for r in out["search_path"]] == ["IMPULSEKIT_PATH", "./generated", "bundled"]
    entries = [m for m in out["models"] if m["name"] == "human_arm"]
    assert [(m["origin"], m["wins"]) for m in entries] == [("IMPULSEKIT_PATH", True), ("bundled", False)]
    mine, bundled = entries
    assert Path(mine["path"]) == (user / "human_arm").resolve() and mine["joints"] == ["arm/shoulder", "arm/elbow", "arm/wrist"]
    assert Path(bundled["path"]) == (bundled_dir() / "human_arm").resolve() and bundled["shadowed_by"] == mine["path"]
    assert f"human_arm [bundled] {bundled['path']}: shadowed by {mine['path']}" in out["text"]
    assert f"human_arm [IMPULSEKIT_PATH] {mine['path']}: 3 joints" in out["text"]
    # the other bundled models are not shadowed
    assert all(m["wins"] for m in out["models"] if m["name"] == "testbed")


def test_models_lists_a_model_in_generated(tmp_path):
    import shutil

    from impulsekit.catalog import bundled_dir

    shutil.copytree(bundled_dir() / "testbed", tmp_path / "generated" / "my_testbed")
    out = _models_json(tmp_path)
    mine = [m for m in out["models"] if m["name"] == "my_testbed"]
    assert len(mine) == 1 and mine[0]["origin"] == "./generated" and mine[0]["wins"]
    assert Path(mine[0]["path"]) == (tmp_path / "generated" / "my_testbed").resolve()
    assert f"my_testbed [./generated] {mine[0]['path']}: 3 joints" in out["text"]
    assert {m["name"] for m in out["models"] if m["origin"] == "bundled"} >= {"human_arm", "testbed"}


def test_a_urdf_derived_with_out_is_named_and_looked_up_by_that_folder(tmp_path, monkeypatch, capsys):
    """derive xarm7.urdf --out xarm7 named the model uf_robot (its <robot name>): `impulse uf_robot` and the
    C header's `Regenerate with: impulsekit export-c uf_robot` failed. The folder's name is the model's now."""
    from impulsekit.cli import main

    monkeypatch.chdir(tmp_path)
    urdf = ROOT / "tests" / "data" / "urdf" / "foreign_namespaces.urdf"  # <robot name="foreign">
    assert main(["derive", str(urdf), "--out", "xarm7", "--quiet"]) == 0
    assert "model name xarm7: the --out folder's name" in capsys.readouterr().out
    assert json.loads((tmp_path / "xarm7" / "manifest.json").read_text())["model"] == "xarm7"
    assert main(["impulse", "xarm7", "--q", "0.1,0.2", "--direction", "1,0,0", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["model"] == "xarm7"
    assert main(["export-c", "xarm7", "--out", "c", "--functions", "impulse"]) == 0
    capsys.readouterr()
    regen = (tmp_path / "c" / "xarm7.h").read_text().split("Regenerate with:")[1].splitlines()[1].strip(" *")
    assert regen.startswith("impulsekit export-c xarm7 ")
    assert main([w if w != "DIR" else "c2" for w in regen.split()[1:]]) == 0  # the command as printed runs
    assert (tmp_path / "c2" / "xarm7.h").is_file()
    # a TOML keeps its author's name; a folder of another name is said, and --name makes them one
    assert main(["derive", str(urdf), "--out", "other", "--name", "foreign", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "model name foreign: --name" in out and "model name foreign: the folder other has another name" in out


def test_every_readme_section_a_help_text_names_exists():
    """derive --help pointed to the README's 'Spec files', a section that does not exist."""
    import re

    from impulsekit.cli import build_parser

    readme = (ROOT / "README.md").read_text()
    sections = set(re.findall(r"^#+ (.+)$", readme, re.M)) | set(re.findall(r"\*\*([^*]+?)\.\*\*", readme))
    sub = next(a for a in build_parser()._actions if a.dest == "command").choices
    named = [(cmd, ref) for cmd, p in sub.items() for a in p._actions for ref in re.findall(r"README's '([^']+)'", a.help or "")]
    assert named, "no help text names a README section (the pattern went stale)"
    assert [(c, r) for c, r in named if r not in sections] == []
