"""A manifest that lies is refused on load: function names, argument names and shapes, limits.

The sha256 of each file only proves that the file is the one the manifest lists. These cases
each keep every hash true (or rewrite it to the file's true hash) so that only the checks of
:func:`impulsekit.core.artifact.check_functions`, :func:`~impulsekit.core.artifact.check_declared_shapes`
and :func:`~impulsekit.core.artifact.check_limits` can catch them; each is one
:class:`ArtifactError` line naming the file and the field.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import re
import shutil
from pathlib import Path

import casadi as ca
import pytest

import impulsekit as ik
from impulsekit.cli import main
from impulsekit.core.artifact import check_declared_shapes, check_functions, check_limits, load_functions, read_manifest
from impulsekit.core.errors import ArtifactError

ROOT = Path(__file__).resolve().parents[2]
BUNDLED = sorted(p.name for p in (ROOT / "generated").iterdir() if (p / "manifest.json").is_file())


@pytest.fixture()
def arm(tmp_path) -> Path:
    """A copy of the bundled human_arm folder (3 revolute joints, planar)."""
    dst = tmp_path / "human_arm"
    shutil.copytree(ROOT / "generated" / "human_arm", dst)
    return dst


def _edit(folder: Path, change) -> None:
    path = folder / "manifest.json"
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data, indent=2))


def _refused(folder: Path, pattern: str) -> str:
    with pytest.raises(ArtifactError, match=pattern) as info:
        ik.load(folder)
    text = str(info.value)
    assert "\n" not in text and str(folder) in text, text
    return text


def _write_function(folder: Path, f: ca.Function, entry: str) -> None:
    """Write ``f`` as casadi's text record into ``entry``'s file and give the manifest its true sha256."""
    text = f.serialize()
    (folder / f"{entry}.casadi").write_text(text, encoding="ascii")
    digest = hashlib.sha256(text.encode()).hexdigest()
    _edit(folder, lambda m: m["functions"][entry].update(sha256=digest))


def _gravity_like(rows: int, out_name: str = "gravity", name: str = "gravity") -> ca.Function:
    q = ca.SX.sym("q", 3)
    out = ca.vertcat(*[ca.sin(q[i % 3]) * (i + 1) for i in range(rows)])
    return ca.Function(name, [q], [out], ["q"], [out_name], {"cse": True})


# ----------------------------------------------------------------------------- the bundled models


@pytest.mark.parametrize("name", BUNDLED)
def test_every_bundled_model_passes_the_checks(name):
    folder = ROOT / "generated" / name
    manifest = read_manifest(folder)
    check_limits(manifest, folder / "manifest.json")
    check_declared_shapes(manifest, folder / "manifest.json")
    check_functions(folder, manifest, load_functions(folder, manifest))


# ----------------------------------------------------------------------------- functions


def test_swapped_entries_are_refused(arm):
    """gravity's entry (file and sha256) swapped with contact_position's: every hash is true."""

    def swap(m):
        g, c = m["functions"]["gravity"], m["functions"]["contact_position"]
        for key in ("file", "sha256"):
            g[key], c[key] = c[key], g[key]

    _edit(arm, swap)
    # contact_position is checked first (the manifest's order): its entry now names gravity.casadi
    _refused(arm, r"/gravity\.casadi: name: expected 'contact_position' \(the manifest's functions\.contact_position\), got 'gravity'$")


def test_swapped_entries_with_their_signatures_are_refused(arm):
    """The swap with the signatures swapped too: the file's name still tells."""

    def swap(m):
        f = m["functions"]
        f["gravity"], f["contact_position"] = f["contact_position"], f["gravity"]

    _edit(arm, swap)
    _refused(arm, r"\.casadi: name: expected '(gravity|contact_position)'")


def test_an_output_shape_that_disagrees_with_the_manifest_is_refused(arm):
    """A real gravity function with 5 outputs for 3 joints, its sha256 true; the manifest says [3, 1]."""
    _write_function(arm, _gravity_like(5), "gravity")
    _refused(arm, r"gravity\.casadi: outputs\[0\] 'gravity' shape: expected \[3, 1\] from the manifest, got \[5, 1\]$")


def test_a_declared_shape_that_disagrees_with_the_joint_count_is_refused(arm):
    """The same file with the manifest declaring its true [5, 1]: 3 joints give a [3, 1] gravity."""
    _write_function(arm, _gravity_like(5), "gravity")
    _edit(arm, lambda m: m["functions"]["gravity"]["outputs"][0].update(shape=[5, 1]))
    _refused(arm, r"manifest\.json: functions\.gravity\.outputs\[0\]\.shape: expected \[3, 1\] \(gravity: independent joints x 1\), got \[5, 1\]$")


def test_a_posture_input_of_the_wrong_size_is_refused(arm):
    _edit(arm, lambda m: m["functions"]["inertia"]["inputs"][0].update(shape=[2, 1]))
    _refused(arm, r"manifest\.json: functions\.inertia\.inputs\[0\]\.shape: expected \[3, 1\] \(q: joints x 1\), got \[2, 1\]$")


def test_an_input_shape_that_disagrees_with_the_file_is_refused(arm):
    """A file whose posture input has 2 rows where the manifest (consistently with the joints) says 3."""
    q = ca.SX.sym("q", 2)
    _write_function(arm, ca.Function("gravity", [q], [ca.vertcat(q, q[0])], ["q"], ["gravity"], {"cse": True}), "gravity")
    _refused(arm, r"gravity\.casadi: inputs\[0\] 'q' shape: expected \[3, 1\] from the manifest, got \[2, 1\]$")


def test_a_renamed_output_is_refused(arm):
    _write_function(arm, _gravity_like(3, out_name="g"), "gravity")
    _refused(arm, r"gravity\.casadi: outputs: expected \['gravity'\] from the manifest, got \['g'\]$")


def test_a_missing_output_is_refused(arm):
    _edit(arm, lambda m: m["functions"]["effective_mass"]["outputs"].pop())
    _refused(arm, r"effective_mass\.casadi: outputs: expected \['effective_mass'\] from the manifest, got \['effective_mass', 'mobility'\]$")


def test_the_function_of_the_right_name_and_shape_loads(arm):
    """A rewritten gravity of the declared name and shapes is not refused by these checks (its numbers are its own)."""
    _write_function(arm, _gravity_like(3), "gravity")
    m = ik.load(arm)
    assert m.gravity([0.1, 0.2, 0.3]).shape == (3,)


# ----------------------------------------------------------------------------- limits


@pytest.mark.parametrize(
    "key, index, value, pattern",
    [
        ("limits", 0, ["nan", "nan"], r"limits\[0\] \(joint 'arm/shoulder'\): expected \[lower, upper\] with lower <= upper, not NaN .*got \[NaN, NaN\]$"),
        ("limits", 1, [3, -3], r"limits\[1\] \(joint 'arm/elbow'\): expected \[lower, upper\] with lower <= upper.*got \[3\.0, -3\.0\]$"),
        ("limits", 2, [0, "nan"], r"limits\[2\] \(joint 'arm/wrist'\): .*got \[0\.0, NaN\]$"),
        ("limits", 2, [None, 1], r"limits\[2\] \(joint 'arm/wrist'\): .*got \[NaN, 1\.0\]$"),
        ("limits", 0, ["inf", "inf"], r"limits\[0\] \(joint 'arm/shoulder'\): .*got \[inf, inf\]$"),
        ("limits", 0, ["-inf", "-inf"], r"limits\[0\] \(joint 'arm/shoulder'\): .*got \[-inf, -inf\]$"),
    ],
)
def test_bad_joint_limits_are_refused(arm, key, index, value, pattern):
    _edit(arm, lambda m: m[key].__setitem__(index, value))
    _refused(arm, r"manifest\.json: " + pattern)


def test_bad_efforts_are_refused(arm):
    _edit(arm, lambda m: m.update(efforts=["nan", -5, 12.2]))
    _refused(arm, r"manifest\.json: efforts\[0\] \(joint 'arm/shoulder'\): expected a positive effort limit \('inf' when unlimited\), got NaN$")
    _edit(arm, lambda m: m.update(efforts=[68.6, -5, 12.2]))
    _refused(arm, r"manifest\.json: efforts\[1\] \(joint 'arm/elbow'\): expected a positive effort limit .*got -5\.0$")
    _edit(arm, lambda m: m.update(efforts=["nan", -5]))
    _refused(arm, r"manifest\.json: efforts: expected 3 values \(one per joint\), got 2$")


@pytest.mark.parametrize("value, shown", [(0, "0.0"), ("-inf", "-inf"), (None, "NaN"), ("nan", "NaN")])
def test_bad_velocity_limits_are_refused(arm, value, shown):
    _edit(arm, lambda m: m["velocity_limits"].__setitem__(2, value))
    _refused(arm, rf"manifest\.json: velocity_limits\[2\] \(joint 'arm/wrist'\): expected a positive velocity limit \('inf' when unlimited\), got {shown}$")


def test_unlimited_and_fixed_ranges_still_load(arm):
    """Open sides ('-inf'/'inf'), a one-point range and unlimited efforts and velocities are sane."""

    def change(m):
        m["limits"][0] = ["-inf", "inf"]
        m["limits"][1] = [0.5, 0.5]
        m["limits"][2] = ["-inf", 1.0]
        m["efforts"] = ["inf", 70.0, 12.2]
        m["velocity_limits"] = ["inf"] * 3

    _edit(arm, change)
    m = ik.load(arm)
    assert m.joint_limits[0].tolist() == [float("-inf"), float("inf")]


# ----------------------------------------------------------------------------- the command line


@pytest.mark.parametrize(
    "change, pattern",
    [
        (lambda m: m["limits"].__setitem__(0, ["nan", "nan"]), r"limits\[0\] \(joint 'arm/shoulder'\)"),
        (lambda m: m["limits"].__setitem__(1, [3, -3]), r"limits\[1\] \(joint 'arm/elbow'\)"),
        (lambda m: m.update(efforts=["nan", -5, 12.2]), r"efforts\[0\] \(joint 'arm/shoulder'\)"),
    ],
    ids=["limits_nan", "limits_crossed", "efforts_nan"],
)
def test_optimize_refuses_bad_limits_in_one_line(arm, change, pattern):
    """The model folder complete (every function file), only the limits wrong: exit 2, one line, no IPOPT traceback."""
    _edit(arm, change)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["optimize", str(arm), "--point", "0.5,-0.3", "--starts", "2", "--no-figure"])
    lines = err.getvalue().strip().splitlines()
    assert code == 2 and out.getvalue() == "", (code, err.getvalue())
    assert len(lines) == 1 and lines[0].startswith("impulsekit optimize: ") and "manifest.json: " in lines[0], lines
    assert re.search(pattern, lines[0]), lines


# ----------------------------------------------------------------------------- the spec side (derive)


def _chain(name: str, masses: list[float], types: list[str] | None = None, base: tuple[str, str] = ("", "")):
    from impulsekit.modeling.spec.types import Chain, Joint, Link

    types = types or ["revolute"] * len(masses)
    links = tuple(
        Link(f"l{k}", Joint(f"j{k}", t, (0.0, 0.0, 1.0), (0.3 * (k > 0), 0.0, 0.0), (0.0, 0.0, 0.0)), m,
             (0.15 if m else 0.0, 0.0, 0.0), ((0.0,) * 3, (0.0,) * 3, (0.0, 0.0, 0.01 if m else 0.0)))
        for k, (m, t) in enumerate(zip(masses, types))
    )  # fmt: skip
    return Chain(name, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), links, *base)


def _moved_problems(chains) -> list[str]:
    from impulsekit.modeling.spec.checks import Collector, check_moved_mass

    col = Collector("spec.toml")
    check_moved_mass(col, chains)
    return [str(p) for p in col.problems]


def test_the_mass_floor_is_a_microgram():
    from impulsekit.modeling.spec.checks import MIN_MASS, Collector, check_mass

    col = Collector("spec.toml")
    assert check_mass(col, "m", MIN_MASS) and not col.problems
    assert not check_mass(col, "m", 1e-320)
    assert [str(p) for p in col.problems] == ["spec.toml: m: expected a mass of at least 1e-09 kg (the plausibility bound MIN_MASS), got 1e-320"]


def test_a_joint_that_moves_only_massless_links_is_named():
    assert _moved_problems([_chain("arm", [2.0, 0.0, 0.0])]) == [
        "spec.toml: joint 'j1': expected some mass or inertia moved by it (a link with mass outboard of it), "
        "got none: only massless links outboard (its inertia matrix would be singular)"
    ]
    # a fixed massless tip is fine: no joint moves it alone
    assert _moved_problems([_chain("arm", [2.0, 1.0, 0.0], ["revolute", "revolute", "fixed"])]) == []


def test_a_massless_link_carrying_a_branch_with_mass_is_not_refused():
    trunk = _chain("trunk", [2.0, 0.0])
    branch = _chain("branch", [1.0], base=("trunk", "l1"))
    assert _moved_problems([trunk, branch]) == []
    assert _moved_problems([trunk, _chain("branch", [0.0], base=("trunk", "l1"))])[0].startswith("spec.toml: joint 'trunk/j1': expected some mass")
