"""One meaning everywhere (issue 12, semantics): joint limits through every entry point, one
default workpiece, the same number through the API and every command, help texts, file names."""

from __future__ import annotations

import argparse
import functools
import json
import math

import numpy as np
import pytest

import impulsekit as ik
from impulsekit.cli import build_parser, main
from impulsekit.core.destination import RECORD
from impulsekit.core.errors import JointLimitError

OUT = [-2.4, 9.0, 0.0]  # the posture: the elbow (0..2.7925 rad) at 9 rad
INSIDE = [0.3, 1.2, -0.2]


def cli(capsys, *args) -> tuple[int, str, str]:
    code = main(list(args))
    cap = capsys.readouterr()
    return code, cap.out, cap.err


# ----------------------------------------------------------------------------- joint limits

ENTRY_POINTS = {
    "impulse": lambda m, q, **kw: m.impulse(q, (1, 0), **kw),
    "impulse_report": lambda m, q, **kw: m.impulse_report(q, (1, 0), **kw).impulse,
    "impulse_vector": lambda m, q, **kw: m.impulse_vector(q, (1, 0), (0.6, 0), **kw)[0],
    "effective_mass": lambda m, q, **kw: m.effective_mass(q, (1, 0), **kw),
    "inertia": lambda m, q, **kw: m.inertia(q, **kw),
    "inertia_power": lambda m, q, **kw: m.inertia_power(q, **kw),
    "gravity": lambda m, q, **kw: m.gravity(q, **kw),
    "contact_jacobian": lambda m, q, **kw: m.contact_jacobian(q, **kw),
    "contact_hessian": lambda m, q, **kw: m.contact_hessian(q, **kw),
    "contact_position": lambda m, q, **kw: m.contact_position(q, **kw),
    "contact_orientation": lambda m, q, **kw: (lambda a: [math.cos(a), math.sin(a)])(m.contact_orientation(q, **kw)),  # an angle: modulo 2 pi
    "body_positions": lambda m, q, **kw: m.body_positions(q, **kw)[0],
    "inverse_dynamics": lambda m, q, **kw: m.inverse_dynamics(q, np.zeros(np.shape(q)), np.zeros(np.shape(q)), **kw),
    "forward_dynamics": lambda m, q, **kw: m.forward_dynamics(q, np.zeros(np.shape(q)), np.zeros(np.shape(q)), **kw),
}


@functools.lru_cache(maxsize=2)
def _human_arm(compiled: bool):
    return ik.load("human_arm", compiled=compiled)


@pytest.mark.parametrize("compiled", [False, True], ids=["casadi", "compiled"])
@pytest.mark.parametrize("entry", sorted(ENTRY_POINTS))
def test_every_entry_point_refuses_a_posture_outside_the_limits(entry, compiled):
    m = _human_arm(compiled)
    f = ENTRY_POINTS[entry]
    with pytest.raises(JointLimitError, match=r"arm/elbow = 9 rad is outside its limits 0\.\.2\.7925 rad"):
        f(m, OUT)
    # the opt-out evaluates the physics: the same as at a posture inside whose values are equal
    # (the elbow's function is periodic: 9 - 2 pi = 2.7168 lies inside the range)
    wrapped = [OUT[0], OUT[1] - 2 * math.pi, OUT[2]]
    np.testing.assert_allclose(f(m, OUT, check_limits=False), f(m, wrapped), rtol=1e-9, atol=1e-12)


def test_a_batch_names_the_count_and_the_first_offending_row():
    m = ik.load("human_arm")
    Q = np.array([INSIDE, INSIDE, [0.0, 1.0, 1.5], INSIDE, [0.0, -0.5, 0.0]])
    with pytest.raises(JointLimitError) as exc:
        m.impulse(Q, (1, 0))
    msg = str(exc.value)
    assert "2 of 5 postures outside the joint limits" in msg
    assert "row 2: arm/wrist = 1.5 rad is outside its limits -1.222..1.222 rad" in msg
    assert m.impulse(Q, (1, 0), check_limits=False).shape == (5,)
    assert m.impulse(Q[[0, 1, 3]], (1, 0)).shape == (3,)


def test_a_full_turn_joint_compares_modulo_two_pi():
    # the shoulder's range is -3.1416..3.1416: a full turn, so every angle has a representative inside
    m = ik.load("human_arm")
    q = [9.0, 1.2, 0.1]
    assert m.impulse(q, (1, 0)) == pytest.approx(m.impulse([9.0 - 2 * math.pi, 1.2, 0.1], (1, 0)), rel=1e-12)


def test_a_value_at_a_limit_within_the_solver_tolerance_is_inside():
    m = ik.load("human_arm")
    assert math.isfinite(m.impulse([0.0, 2.7925 + 1e-8, 0.0], (1, 0)))
    with pytest.raises(JointLimitError):
        m.impulse([0.0, 2.7925 + 1e-4, 0.0], (1, 0))


def test_a_closed_chain_checks_independent_and_given_joints():
    m = ik.load("dual_arm")
    with pytest.raises(JointLimitError, match="left/elbow"):
        m.impulse([0.0, -1.0, 0.0], (1, 0))
    # every joint given (bypassing the assembly): the dependent ones are checked too
    joints = np.zeros(m.n_joints)
    joints[m.joints.index("right/wrist")] = 3.0
    with pytest.raises(JointLimitError, match="right/wrist = 3 rad"):
        m.check_limits(joints, every_joint=True)


@pytest.mark.parametrize("command", [["impulse", "human_arm", "--q", "-2.4,9,0"], ["geometry", "human_arm", "--q", "-2.4,9,0"]])
def test_commands_refuse_a_posture_outside_the_limits_and_accept_it_with_ignore_limits(capsys, command):
    code, out, err = cli(capsys, *command)
    assert code == 2 and out == ""
    assert "arm/elbow = 9 rad is outside its limits 0..2.7925 rad" in err and "--ignore-limits" in err and len(err.splitlines()) == 1
    code, out, err = cli(capsys, *command, "--ignore-limits", "--json")
    assert code == 0, err
    assert json.loads(out)["limits_checked"] is False


# ----------------------------------------------------------------------------- one default, one number


def test_one_default_workpiece_everywhere():
    import inspect

    from impulsekit import analysis

    assert ik.model.DEFAULT_WORKPIECE == "soft" and ik.model.MATERIALS["soft"] == 0.35
    for f in (ik.Model.impulse, ik.Model.impulse_report, ik.Model.impulse_vector, analysis.impulse_map, analysis.stroke_profile,
              analysis.impulse_geometry):
        assert inspect.signature(f).parameters["workpiece_mass"].default == ik.model.DEFAULT_WORKPIECE, f.__name__
    p = build_parser()
    for name, sub in _subparsers(p).items():
        for a in sub._actions:
            if "--mass" in a.option_strings and name != "experiment":
                assert a.default is None and "default soft (0.35 kg" in a.help, name  # resolved to DEFAULT_WORKPIECE, stated in the output


def test_same_posture_and_workpiece_give_the_same_number_everywhere(capsys, tmp_path):
    m = ik.load("human_arm")
    x, y = 0.5, -0.3
    # the straight-wrist posture at (x, y): wrist 0, elbow >= 0 (two-link inverse kinematics, by hand)
    l1, l2 = 0.33, 0.26 + 0.5
    c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    q2 = math.acos(c2)
    q1 = math.atan2(y, x) - math.atan2(l2 * math.sin(q2), l1 + l2 * c2)
    q = [q1, q2, 0.0]
    np.testing.assert_allclose(m.contact_position(q), [x, y], atol=1e-12)
    api = m.impulse(q, (1, 0))  # the default workpiece
    assert api == pytest.approx(m.impulse(q, (1, 0), 0.6, 0.35), rel=1e-15)

    code, out, err = cli(capsys, "impulse", "human_arm", "--q", ",".join(repr(v) for v in q), "--json")
    assert code == 0, err
    imp = json.loads(out)
    assert imp["workpiece"] == {"name": "soft", "mass_kg": 0.35, "default": True}

    code, out, err = cli(capsys, "map", "human_arm", "--region", f"{x},{x + 0.01},{y},{y + 0.01}", "--step", "0.01", "--json",
                         "--out", str(tmp_path / "map"))
    assert code == 0, err
    mp = json.loads(out)
    row = next(r for r in _csv_rows(mp["files"][0]) if float(r["x_m"]) == x and float(r["y_m"]) == y)  # the map at (x, y)
    code, out, err = cli(capsys, "profile", "human_arm", "--height", str(y), "--x", f"{x},{x + 0.001}", "--json", "--out", str(tmp_path / "pr"))
    assert code == 0, err
    pr = json.loads(out)
    first_chip = _csv_rows(pr["files"][0])[0]  # the stroke's first chip is cut at (x, y)
    assert float(first_chip["s_m"]) == x  # along the line from the base origin
    code, out, err = cli(capsys, "optimize", "human_arm", "--point", f"{x},{y}", "--fix", "wrist=0", "--starts", "2", "--json")
    assert code == 0, err
    op = json.loads(out)  # the wrist fixed, the elbow's range >= 0: the pinned point has one posture, the one above
    np.testing.assert_allclose(list(op["joints"].values()), q, atol=1e-6)
    for value in (imp["impulse_Ns"], float(row["impulse_Ns"]), float(first_chip["impulse_Ns"]), op["impulse"]):
        assert value == pytest.approx(api, rel=1e-9)
    for js in (mp, pr, op):
        assert js["workpiece"] == {"name": "soft", "mass_kg": 0.35, "default": True}


def _csv_rows(path) -> list[dict]:
    import csv

    with open(path) as fh:
        return list(csv.DictReader(ln for ln in fh if not ln.startswith("#")))


def test_the_default_workpiece_is_stated_in_the_text_output(capsys):
    for args in (["impulse", "human_arm", "--q", "0.3,1.2,0"], ["map", "human_arm", "--step", "0.2"],
                 ["profile", "human_arm", "--height", "-0.3", "--x", "0.45,0.46"], ["geometry", "human_arm", "--q", "0.3,1.2,0"]):
        code, out, err = cli(capsys, *args)
        assert code == 0, err
        assert "soft material (M_c = 0.35 kg, the default)" in out, args
    code, out, _ = cli(capsys, "impulse", "human_arm", "--q", "0.3,1.2,0", "--mass", "hard")
    assert "hard material (M_c = 0.7 kg)" in out and "the default" not in out


def test_direction_is_normalised_and_echoed(capsys):
    code, out, err = cli(capsys, "impulse", "human_arm", "--q", "0.3,1.2,0", "--direction", "2,0")
    assert code == 0, err
    assert "direction [1, 0] (normalised from 2,0)" in out
    code, out, _ = cli(capsys, "impulse", "human_arm", "--q", "0.3,1.2,0", "--direction", "3,4", "--json")
    assert json.loads(out)["direction"] == [0.6, 0.8]


# ----------------------------------------------------------------------------- help, outputs


def _subparsers(p: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def test_every_option_of_every_subcommand_has_help():
    missing = []
    for name, sub in _subparsers(build_parser()).items():
        for a in sub._actions:
            if isinstance(a, argparse._HelpAction):
                continue
            if not a.help or a.help == argparse.SUPPRESS:
                missing.append(f"{name} {'/'.join(a.option_strings) or a.dest}")
    assert not missing, missing


def test_help_points_to_the_readme_not_a_missing_design_file():
    for name, sub in _subparsers(build_parser()).items():
        text = sub.format_help()
        assert "DESIGN.md" not in text, name


def test_written_file_names_hold_no_shell_metacharacters(tmp_path, capsys):
    code, out, err = cli(capsys, "map", "human_arm", "--policy", "fix:wrist=0,branch:elbow>=0", "--step", "0.1", "--out", str(tmp_path / "m"))
    assert code == 0, err
    names = sorted(p.name for p in (tmp_path / "m").iterdir() if p.name != RECORD)  # the record of what impulsekit wrote there
    assert names and all(set(n) <= set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_.+-") for n in names), names
    # every file written is listed, at the end of the output
    tail = out.splitlines()[-len(names):]
    assert sorted(line.split("/")[-1] for line in tail) == names and all(line.startswith("  wrote ") for line in tail)


def test_sweep_out_is_a_folder(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text('name = "tiny"\noutput = "tiny.jsonl"\nmaterials = ["soft"]\nspeeds = [0.6]\nrestitution = 0.0\n'
                    'directions = [[1, 0]]\nstarts = 2\nwarm_starts = 1\nchunk = 1\n\n[[model]]\nname = "human_arm"\n\n'
                    '[[region]]\nname = "p"\npoint = [0.5, -0.3]\n')
    code, out, err = cli(capsys, "sweep", str(spec), "--out", str(tmp_path / "res"), "--workers", "1", "--no-progress", "--json")
    assert code == 0, err
    assert (tmp_path / "res").is_dir() and (tmp_path / "res" / "tiny.jsonl").is_file()
    assert json.loads(out)["results"] == str(tmp_path / "res" / "tiny.jsonl")


def test_an_infeasible_result_says_why_once(capsys):
    code, out, err = cli(capsys, "optimize", "human_arm", "--point", "3,3", "--starts", "2")
    assert code == 1
    msg = err.strip().splitlines()[-1].split(": ", 2)[-1]
    assert len(msg) > 10 and (out + err).count(msg) == 1


def test_synthetic_force_data_is_labelled_synthetic(tmp_path, capsys):
    from impulsekit.experiment import read_forces
    from tests.support.schemas import EXAMPLE_FORCES

    assert read_forces(EXAMPLE_FORCES).kind == "synthetic"
    code, out, err = cli(capsys, "experiment", "testbed", str(EXAMPLE_FORCES), "--stroke", "y=-0.25")
    assert code == 0, err
    assert "synthetic" in out.splitlines()[0] and "model vs measurement" not in out
    # the same samples without the header comment are measurements
    plain = tmp_path / "f.csv"
    plain.write_text("\n".join(ln for ln in EXAMPLE_FORCES.read_text().splitlines() if not ln.startswith("#")) + "\n")
    assert read_forces(plain).kind == "measured"


# ----------------------------------------------------------------------------- models


def _readme_spec() -> str:
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    return text.split("```toml\n", 1)[1].split("```", 1)[0]


def test_the_readme_validation_example_reports_every_problem(tmp_path, capsys):
    spec = _readme_spec().replace("mass = 2.10", "mass = -2.0").replace('link = "forearm"\nxyz', 'link = "hand"\nxyz')
    assert "mass = -2.0" in spec and 'link = "hand"' in spec
    (tmp_path / "bad.toml").write_text(spec)
    code, out, err = cli(capsys, "derive", str(tmp_path / "bad.toml"), "--out", str(tmp_path / "g"))
    assert code == 2 and not (tmp_path / "g").exists()
    lines = err.splitlines()
    assert any(ln.endswith("chain[0].link[0].mass: expected a positive finite mass in kg, got -2.0") for ln in lines), err
    assert any(ln.endswith("contact.link: expected a link of chain 'arm': upper_arm, forearm, got 'hand'") for ln in lines), err


URDF = """<?xml version="1.0"?>
<robot name="{name}">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.1 0 0"/><mass value="1.0"/>
    <inertia ixx="0.001" iyy="0.004" izz="0.004" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
"""


@pytest.mark.parametrize("robot, expected", [("My-Arm 2", "my_arm_2"), ("7dof", "arm_7dof"), ("", "some_file")])
def test_a_urdf_model_is_named_after_its_robot(tmp_path, robot, expected):
    from impulsekit.modeling.spec import load_spec

    path = tmp_path / "Some File.urdf"
    path.write_text(URDF.format(name=robot))
    assert load_spec(path).name == expected
