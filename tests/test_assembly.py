"""Closed chains through the same runtime API and command line as serial arms."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import impulsekit as ik
from impulsekit.analysis import grid, impulse_map, stroke_profile
from impulsekit.assembly import AssemblyError
from impulsekit.posture import PostureSolver

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def dual():
    return ik.load("dual_arm")


def test_independent_posture_and_joints_give_the_same_numbers(dual):
    ref = np.array(dual.manifest["closure"]["reference"])
    q = ref[dual.independent_index] + 0.02
    asm = dual.assemble(q)
    J = asm.joints[0]
    assert dual._assembler.check(J)[0] < 1e-10
    for name in ("inertia", "contact_jacobian", "contact_position", "gravity"):
        np.testing.assert_allclose(getattr(dual, name)(q), getattr(dual, name)(joints=J), rtol=1e-12, atol=1e-15)
    assert dual.impulse(q, (1, 0), 0.6, "soft") == pytest.approx(dual.impulse(None, (1, 0), 0.6, "soft", joints=J), rel=1e-12)
    rep = dual.impulse_report(q, (1, 0), 0.6, "hard")
    assert rep.velocity_jump.shape == (3,) and not rep.singular


def test_assembly_failures_are_reported(dual):
    rrr = ik.load("rrr3")
    far = np.array(rrr.manifest["closure"]["reference"])[rrr.independent_index] + 2.5
    with pytest.raises(AssemblyError, match="the closure does not assemble for q ="):
        rrr.impulse(far, (1, 0), 0.6, "soft")
    ref = np.array(rrr.manifest["closure"]["reference"])[rrr.independent_index]
    vals = rrr.impulse(np.vstack([ref, far]), (1, 0), 0.6, "soft")
    assert math.isfinite(vals[0]) and math.isnan(vals[1])
    assert list(rrr.last_assembly.assembled) == [True, False]
    bad = np.array(dual.manifest["closure"]["reference"]) + 0.1
    with pytest.raises(AssemblyError, match="expected a posture that closes the loops of dual_arm"):
        dual.inertia(joints=bad)


def test_posture_policies_maps_and_profiles_on_a_closed_chain(dual):
    solver = PostureSolver(dual, "straight_wrist")
    pts = np.array([[0.5, -0.3], [0.6, -0.1], [0.45, 0.2]])
    ik = solver.solve(pts)
    assert ik.reachable.all()
    J = ik.joints
    np.testing.assert_allclose(dual.contact_position(None, joints=J), pts, atol=1e-9)
    assert np.allclose(J[:, dual.joints.index("left/wrist")], 0.0)
    assert np.all(dual._assembler.check(J) < 1e-9)
    mp_soft = impulse_map(dual, grid(0.4, 0.6, 0.1), grid(-0.3, 0.1, 0.1), "straight_wrist", workpiece_mass="soft")
    mp_hard = impulse_map(dual, mp_soft.x, mp_soft.y, "straight_wrist", workpiece_mass="hard")
    ok = mp_soft.reachable
    assert ok.any() and np.all(mp_hard.impulse[ok] > mp_soft.impulse[ok])
    i, j = np.argwhere(ok)[0]
    q = solver.posture([mp_soft.x[j], mp_soft.y[i]])
    assert mp_soft.impulse[i, j] == pytest.approx(dual.impulse(q, (1, 0), 0.6, "soft", guess=solver.solve([[mp_soft.x[j], mp_soft.y[i]]]).joints[0]), rel=1e-10)
    p = stroke_profile(dual, -0.3, 0.45, 0.55, speed=0.6, workpiece_mass="soft", policy="straight_wrist")
    assert p.fully_reachable() and p.mean() > 0


def test_command_line_on_closed_chains(tmp_path):
    ref = ik.load("five_bar").manifest["closure"]["reference"]
    q = f"{ref[0]:.6f},{ref[2]:.6f}"
    proc = subprocess.run([sys.executable, "-m", "impulsekit.cli", "impulse", "five_bar", "--q", q, "--mass", "soft", "--json"],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["impulse_Ns"] > 0 and list(out["joints"]) == ["left/base", "right/base"]
    bad = subprocess.run([sys.executable, "-m", "impulsekit.cli", "impulse", "rrr3", "--q", "3,3,3"], capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and "does not assemble" in bad.stderr and "Traceback" not in bad.stderr
    mp = subprocess.run([sys.executable, "-m", "impulsekit.cli", "map", "dual_arm", "--step", "0.1", "--json"], capture_output=True, text=True, cwd=ROOT)
    assert mp.returncode == 0, mp.stderr
    assert json.loads(mp.stdout)["reachable_fraction"] > 0.5


def test_closed_chain_wraps_flags_and_explains(dual):
    """impulsekit.assembly.ClosedChain: the model's assembly is its result, limits and messages included."""
    from impulsekit.assembly import ClosedChain

    chain = dual._chain
    assert isinstance(chain, ClosedChain) and chain.assembler is dual._assembler
    ref = np.array(dual.manifest["closure"]["reference"])
    q = ref[dual.independent_index][None, :] + np.array([[0.0] * dual.n, [0.02] * dual.n])
    asm = chain.assemble(q)
    assert asm.assembled.all() and asm.within_limits.all()
    ip = chain.assembler.ip
    lo, hi = dual.joint_limits[ip, 0], dual.joint_limits[ip, 1]
    assert np.all((asm.joints[:, ip] >= lo - 1e-9) & (asm.joints[:, ip] <= hi + 1e-9))
    chain.check_closes(asm.joints)  # assembled joints close the loops
    spoiled = asm.joints.copy()
    spoiled[1, ip[0]] += 0.1
    with pytest.raises(AssemblyError, match=r"joints: expected a posture that closes the loops of dual_arm, got closure residual .* \(row 1\)"):
        chain.check_closes(spoiled)
    # a posture out of reach (rrr3's reference + 2.5): no assembly, NaN joints, and the message says why
    rrr = ik.load("rrr3")
    qf = np.array(rrr.manifest["closure"]["reference"])[rrr.independent_index][None, :] + 2.5
    far = rrr._chain.assemble(qf)
    assert not far.assembled[0] and np.isnan(far.joints[0]).all()
    with pytest.raises(AssemblyError, match=r"rrr3: the closure does not assemble for q = \[.*\]: no assembly reached"):
        rrr._chain.raise_unassembled(qf, far)
    # a revolute dependent joint outside its limits after wrapping counts as not assembled
    tight = ClosedChain("tight", dual.function("closure"), dual.manifest["closure"], dual.all_joint_types,
                        np.where(np.arange(dual.n_joints)[:, None] == ip[0], [[10.0, 11.0]], dual.joint_limits))
    t = tight.assemble(q)
    assert not t.within_limits.any() and not t.assembled.any()
    with pytest.raises(AssemblyError, match="puts a dependent joint outside its limits"):
        tight.raise_unassembled(q, t)
