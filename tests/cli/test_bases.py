"""Moving bases on the command line, as a newcomer runs them: derive --base, impulse, optimize (issue 13).

A small legged body (a trunk with a two-joint leg, no base joint in the URDF) is derived once
with ``--base floating``. The posture tools must cope with its unlimited, angle-valued base
coordinates (optimize printed NaN postures before: an unlimited revolute joint was wrapped
into ``[-inf, -inf + 2 pi)``), and a posture on the Euler singularity is refused with a line
naming the pitch.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

LEG = """<robot name="hopper">
  <link name="trunk"><inertial><origin xyz="0.02 0 0.01"/><mass value="3.0"/>
    <inertia ixx="0.02" iyy="0.05" izz="0.06" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="thigh"><inertial><origin xyz="0 0 -0.1"/><mass value="0.4"/>
    <inertia ixx="0.002" iyy="0.002" izz="0.0002" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="shank"><inertial><origin xyz="0 0 -0.1"/><mass value="0.2"/>
    <inertia ixx="0.001" iyy="0.001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="foot"/>
  <joint name="hip" type="revolute"><parent link="trunk"/><child link="thigh"/><origin xyz="0.2 0.1 0"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="5" velocity="10"/></joint>
  <joint name="knee" type="revolute"><parent link="thigh"/><child link="shank"/><origin xyz="0 0 -0.2"/>
    <axis xyz="0 1 0"/><limit lower="-2.5" upper="0" effort="5" velocity="10"/></joint>
  <joint name="ankle" type="fixed"><parent link="shank"/><child link="foot"/><origin xyz="0 0 -0.2"/></joint>
</robot>
"""


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "impulsekit.cli", *args], capture_output=True, text=True, cwd=cwd)


@pytest.fixture(scope="module")
def hopper(tmp_path_factory):
    """(folder, model dir, derive's stderr): the hopper derived with --base floating."""
    tmp = tmp_path_factory.mktemp("hopper")
    (tmp / "hopper.urdf").write_text(LEG)
    proc = run("derive", "hopper.urdf", "--tip", "foot", "--base", "floating", "--out", "hopper", "--quiet", cwd=tmp)
    assert proc.returncode == 0, proc.stderr
    return tmp, tmp / "hopper", proc.stderr


def test_derive_says_what_the_base_is(hopper):
    import impulsekit as ik

    _, out, err = hopper
    assert "link 'trunk' moves on the floating joint 'floating': components floating.x, floating.y, floating.z, " \
           "floating.yaw, floating.pitch, floating.roll" in err, err
    m = ik.load(out)
    assert m.joints == ("arm/floating.x", "arm/floating.y", "arm/floating.z", "arm/floating.yaw", "arm/floating.pitch",
                        "arm/floating.roll", "arm/hip", "arm/knee")
    assert m.total_mass == pytest.approx(3.6)


def test_impulse_on_the_euler_singularity_is_refused(hopper):
    tmp, out, _ = hopper
    proc = run("impulse", str(out), "--q", f"0,0,0,0.3,{math.pi / 2},0.1,0.5,-1", "--direction", "0,0,-1", cwd=tmp)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "arm/floating.pitch" in lines[0] and "outside its limits" in lines[0], proc.stderr
    assert "ZYX Euler pitch, kept 0.001 rad from its singularity at +-90 deg" in lines[0], proc.stderr
    ok = run("impulse", str(out), "--q", "0.5,-2,0.3,3,1.5,-3,0.5,-1", "--direction", "0,0,-1", "--json", cwd=tmp)
    assert ok.returncode == 0, ok.stderr
    assert 0 < json.loads(ok.stdout)["arm_effective_mass_kg"] < 3.6


def test_optimize_a_floating_base_answers_with_numbers(hopper):
    """Before the fix: status optimal with nan yaw, pitch, roll, impulse and contact point."""
    tmp, out, _ = hopper
    proc = run("optimize", str(out), "--point", "0.3,0.1,-0.3", "--direction", "0,0,-1", "--mass", "hard", "--starts", "3", "--json", cwd=tmp)
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout)
    assert res["success"], res["message"]
    q = np.array(list(res["joints"].values()), dtype=float)
    assert np.all(np.isfinite(q)) and np.isfinite(res["impulse"])
    assert abs(q[4]) < math.pi / 2  # the pitch keeps to its range
    assert np.allclose(res["contact_point"], [0.3, 0.1, -0.3], atol=1e-6)
    # a free body can at best strike with its whole mass: F_imp <= (1 + e) v / (1/3.6 + 1/M_c)
    assert 0 < res["arm_effective_mass"] <= 3.6 + 1e-9
    assert res["impulse"] <= 0.6 / (1 / 3.6 + 1 / 0.7) + 1e-9


@pytest.mark.parametrize("args, message", [
    (["--base", "floating"], "--base is for URDF specs"),
    (["--base", "ball"], "invalid choice: 'ball'"),
])
def test_bad_base_arguments_exit_2(tmp_path, args, message):
    spec = Path(__file__).resolve().parents[2] / "modeling" / "specs" / "human_arm.toml"
    proc = run("derive", str(spec), "--out", "x", *args, cwd=tmp_path)
    assert proc.returncode == 2 and message in proc.stderr, proc.stderr
    assert not (tmp_path / "x").exists()


def test_ik_over_unlimited_base_coordinates(hopper):
    """The posture solver with the base's x, z and angles fixed and y, hip, knee free: no NaN warning from the unlimited
    ranges (the seed cost took inf - inf), and every reachable target is reached within the limits."""
    import warnings

    import impulsekit as ik
    from impulsekit.posture import PostureSolver

    m = ik.load(hopper[1])
    pol = ",".join(f"fix:arm/floating.{c}=0" for c in ("x", "z", "yaw", "pitch", "roll"))
    pts = np.array([[x, 0.0, z] for x in (0.1, 0.2, 0.3) for z in (-0.4, -0.3, -0.2)])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = PostureSolver(m, pol).solve(pts)
    assert res.reachable.sum() >= 6
    q = res.q[res.reachable]
    np.testing.assert_allclose(m.contact_position(q), pts[res.reachable], atol=1e-9)
    assert np.all(q >= m.limits[:, 0] - 1e-9) and np.all(q <= m.limits[:, 1] + 1e-9)
