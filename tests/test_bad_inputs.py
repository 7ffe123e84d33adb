"""The catalog of bad inputs, each beside the exact error it must produce, run through the command line.

Three folders of ``tests/data`` make the catalog:

* ``bad_specs/*.toml|*.urdf`` beside ``*.error``: ``impulsekit derive CASE --out out``;
* ``bad_forces/*.csv`` beside ``*.error``: ``impulsekit experiment testbed CASE --stroke y=-0.25``;
* ``bad_inputs/<case>/``: the input files, ``args`` (the command line, split as a shell
  would) and ``error`` (one regex per line of stderr, in order): CLI arguments, model folders
  and manifests, force files, sweep files.

Each case runs in a copy of its folder as the working directory: exit status 2, nothing on
stdout, one line per problem on stderr (each matching its pattern), no traceback, and the
folder afterwards byte for byte and file for file as it was (nothing written, nothing of the
user's touched). The cases run in-process through ``impulsekit.cli.main`` (an escaping
exception fails the test: it would be a traceback); one test runs a few of them as real
processes.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from impulsekit.cli import main

DATA = Path(__file__).resolve().parent / "data"
SPECS = sorted(p for p in (DATA / "bad_specs").iterdir() if p.suffix in (".toml", ".urdf"))
FORCES = sorted((DATA / "bad_forces").glob("*.csv"))
INPUTS = sorted(p for p in (DATA / "bad_inputs").iterdir() if p.is_dir())


def snapshot(root: Path) -> dict[str, tuple]:
    """Every path under root with its kind, content hash and modification time."""
    out = {}
    for p in sorted(root.rglob("*")):
        st = p.lstat()
        digest = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else None
        out[str(p.relative_to(root))] = (p.is_dir(), digest, st.st_mtime_ns, st.st_size if p.is_file() else 0)
    return out


def run_cli(argv: list[str], cwd: Path) -> tuple[int, str, str]:
    """(exit status, stdout, stderr) of ``impulsekit ARGV`` run in-process from ``cwd``."""
    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse
                code = exc.code
    finally:
        os.chdir(old)
    return code, out.getvalue(), err.getvalue()


def check_case(work: Path, argv: list[str], patterns: list[str], exact_count: bool) -> None:
    before = snapshot(work)
    code, out, err = run_cli(argv, work)
    lines = err.strip().splitlines()
    assert code == 2, (code, err)
    assert out == "", out
    assert "Traceback" not in err
    assert lines, "no error printed"
    if exact_count:
        assert len(lines) == len(patterns), lines
        for pat, line in zip(patterns, lines):
            assert re.search(pat, line), f"{pat!r} does not match {line!r}"
    else:
        for pat in patterns:
            assert any(re.search(pat, ln) for ln in lines), f"no line matches {pat!r}: {lines}"
        assert all(ln.startswith("impulsekit ") for ln in lines), lines
    assert snapshot(work) == before, "the command wrote or touched something"


def patterns_of(path: Path) -> list[str]:
    return [ln for ln in path.read_text().splitlines() if ln.strip()]


def test_the_catalog_holds_at_least_60_cases():
    assert len(SPECS) + len(FORCES) + len(INPUTS) >= 60
    for case in SPECS + FORCES:
        assert case.with_suffix(".error").is_file(), case
    for case in INPUTS:
        assert (case / "args").is_file() and (case / "error").is_file(), case


@pytest.fixture
def specs_copy(tmp_path: Path) -> Path:
    """The bad_specs folder copied (a TOML case refers to a URDF case beside it)."""
    work = tmp_path / "work"
    shutil.copytree(DATA / "bad_specs", work)
    return work


@pytest.mark.parametrize("case", SPECS, ids=lambda p: p.name)
def test_bad_spec(case: Path, specs_copy: Path):
    check_case(specs_copy, ["derive", case.name, "--out", "out", "--quiet"], patterns_of(case.with_suffix(".error")), exact_count=False)


@pytest.mark.parametrize("case", FORCES, ids=lambda p: p.name)
def test_bad_force_file(case: Path, tmp_path: Path):
    shutil.copy(case, tmp_path / case.name)
    # a force file has one problem: every pattern of its .error matches that one line
    pats = patterns_of(case.with_suffix(".error"))
    check_case(tmp_path, ["experiment", "testbed", case.name, "--stroke", "y=-0.25"], ["^" + "".join(f"(?=.*{p})" for p in pats)], exact_count=True)


@pytest.mark.parametrize("case", INPUTS, ids=lambda p: p.name)
def test_bad_input(case: Path, tmp_path: Path):
    work = tmp_path / "work"
    shutil.copytree(case, work)
    (work / "error").unlink()
    argv = shlex.split((work / "args").read_text())
    check_case(work, argv, patterns_of(case / "error"), exact_count=True)


@pytest.mark.parametrize("case", ["urdf_truncated.urdf", "non_utf8.toml", "huge_joint_offset.toml"])
def test_as_a_real_process(case: str, specs_copy: Path):
    """The same through ``python -m impulsekit.cli``: the exit status and stderr a shell sees."""
    before = snapshot(specs_copy)
    proc = subprocess.run([sys.executable, "-m", "impulsekit.cli", "derive", case, "--out", "out", "--quiet"],
                          capture_output=True, text=True, cwd=specs_copy)
    assert proc.returncode == 2 and proc.stdout == "" and "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"impulsekit derive: {case}: "), lines
    assert snapshot(specs_copy) == before


# ----------------------------------------------------------------------------- the library side (issue 11, defect 6)


def test_complex_posture_is_refused_not_cut_to_its_real_part(human_arm):
    import numpy as np

    from impulsekit.core.errors import InputError

    with pytest.raises(InputError, match=r"q: expected real numbers, got complex"):
        human_arm.inertia(np.array([0.3 + 1e-3j, 0.5, 0.0]))


def test_empty_batch_says_what_is_wrong(human_arm):
    import numpy as np

    from impulsekit.core.errors import InputError

    with pytest.raises(InputError, match=r"q: expected at least one posture, got an empty batch \(shape \(0, 3\)\)"):
        human_arm.impulse(np.zeros((0, 3)), (1, 0))
    with pytest.raises(InputError, match=r"input 'q': expected at least one case, got an empty batch"):
        human_arm.evaluate("inertia", q=np.zeros((0, 3)))


def test_huge_direction_normalises_to_the_same_impulse(human_arm):
    q = [0.3, 0.5, 0.0]
    huge = human_arm.impulse(q, (1e308, 1e308))
    assert huge == pytest.approx(human_arm.impulse(q, (1.0, 1.0)), rel=1e-12)
    rep = human_arm.impulse_report(q, (1e308, -1e308))
    assert rep.impulse == pytest.approx(human_arm.impulse(q, (1.0, -1.0)), rel=1e-12) and not rep.singular


def test_impulse_vector_agrees_with_the_report_at_a_singular_wall_posture(human_arm):
    """Arm straight along x, pushed along x against a rigid wall: unbounded along n, 0 across it."""
    import numpy as np

    q, n = [0.0, 0.0, 0.0], (1.0, 0.0)
    rep = human_arm.impulse_report(q, n, speed=0.6, workpiece_mass="wall")
    fvec, jump = human_arm.impulse_vector(q, n, velocity=(0.6, 0.0), workpiece_mass="wall")
    assert rep.singular and rep.impulse == np.inf
    np.testing.assert_array_equal(rep.impulse_vector, [-np.inf, 0.0])
    np.testing.assert_array_equal(fvec, rep.impulse_vector)
    assert np.all(np.isnan(jump)) and np.all(np.isnan(rep.velocity_jump))
    # a batch mixing a singular and a regular posture: only the singular row is unbounded
    F, _ = human_arm.impulse_vector([q, [0.3, 0.5, 0.0]], n, velocity=(0.6, 0.0), workpiece_mass="wall")
    assert np.all(np.isfinite(F[1])) and F[0, 0] == -np.inf


def test_speeds_above_the_bound_are_refused(human_arm):
    from impulsekit.core.errors import InputError

    with pytest.raises(InputError, match=r"speed: expected at most 1000 m/s \(the bound MAX_SPEED\)"):
        human_arm.impulse([0.3, 0.5, 0.0], (1, 0), speed=1e4)
    with pytest.raises(InputError, match=r"velocity: expected velocity components in m/s within \+-1000"):
        human_arm.impulse_vector([0.3, 0.5, 0.0], (1, 0), velocity=(1e300, 0.0))


def test_force_finite_in_its_unit_but_not_in_newtons(tmp_path):
    from impulsekit.core.errors import ForceDataError
    from impulsekit.experiment import read_forces

    p = tmp_path / "f.csv"
    p.write_text("time [s],Fx [kN],Fy [kN]\n0,0.1,0\n0.001,1e306,0\n0.002,0.2,0\n")
    with pytest.raises(ForceDataError, match=r"row 3, column 2 \"Fx \[kN\]\": expected a force within \+-1e\+09 N"):
        read_forces(p)


def test_spec_bounds_are_documented_constants():
    from impulsekit.modeling.spec import checks

    assert (checks.MAX_LENGTH, checks.MAX_MASS, checks.MAX_INERTIA, checks.MAX_GRAVITY) == (100.0, 1e5, 1e9, 1e3)
