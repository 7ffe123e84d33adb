"""Each bad spec in tests/data/bad_specs/ sits beside the error it must produce (drake's *.error_regex)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from impulsekit.core.errors import SpecError
from impulsekit.modeling.spec import load_spec, parse_spec

BAD = Path(__file__).resolve().parents[1] / "data" / "bad_specs"
CASES = sorted(p for p in BAD.iterdir() if p.suffix in (".toml", ".urdf"))


def test_every_bad_spec_has_its_expected_error():
    assert CASES, "no bad specs found"
    for case in CASES:
        assert case.with_suffix(".error").is_file(), f"{case.name} has no .error file beside it"


@pytest.mark.parametrize("case", CASES, ids=lambda p: p.name)
def test_bad_spec_reports_each_expected_problem(case: Path):
    with pytest.raises(SpecError) as info:
        load_spec(case)
    lines = info.value.lines()
    for pattern in case.with_suffix(".error").read_text().splitlines():
        if pattern.strip():
            assert any(re.search(pattern, line) for line in lines), f"{case.name}: no problem matches {pattern!r} in {lines}"
    # every line names the file and has the field / expected / got shape
    for line in lines:
        assert line.startswith(str(case)), line
        assert ": expected " in line and ", got " in line, line


# On the command line (exit status 2, one line per problem, nothing written): tests/test_bad_inputs.py.


def load_problems(case: Path) -> list[str]:
    try:
        load_spec(case)
    except SpecError as exc:
        return exc.lines()
    raise AssertionError(f"{case} did not fail")


def test_all_problems_reported_at_once():
    lines = load_problems(BAD / "many_problems.toml")
    assert len(lines) >= 3


def _good() -> dict:
    return {
        "name": "ok",
        "planar": True,
        "chain": [{"name": "arm", "link": [
            {"name": "l1", "joint": {"name": "j1", "type": "revolute", "axis": [0, 0, 1]}, "mass": 1.0, "com": [0.1, 0, 0], "inertia": [0.001, 0.01, 0.01]},
        ]}],
        "contact": {"chain": "arm", "link": "l1", "xyz": [0.2, 0, 0]},
    }


def test_good_spec_parses_and_hash_is_content_based():
    a = parse_spec(_good(), "a.toml")
    b = parse_spec(_good(), "b.toml")
    assert a.joints == ("arm/j1",)
    assert a.spec_hash() == b.spec_hash()  # the source path is not content
    d = _good()
    d["chain"][0]["link"][0]["mass"] = 1.0000001
    assert parse_spec(d).spec_hash() != a.spec_hash()


@pytest.mark.parametrize(
    "mutate, pattern",
    [
        (lambda d: d["chain"][0]["link"][0]["joint"].update(limits=[1.0, -1.0]), r"limits: expected \[lower, upper\] with lower < upper"),
        (lambda d: d.update(independent=["arm/nope"]), r"independent: expected moving joints named chain/joint"),
        (lambda d: d.update(gravity=[0, 0, -9.81]), r"gravity: expected an in-plane gravity"),
        (lambda d: d["chain"][0]["link"][0].update(com=[0, 0]), r"com: expected a list of 3 numbers"),
        (lambda d: d["chain"][0]["link"][0].update(inertia=[[1, 0, 0], [0.5, 1, 0], [0, 0, 1]]), r"inertia: expected a symmetric 3x3 matrix"),
        (lambda d: d["chain"][0]["link"][0]["joint"].update(type="prismatic", axis=[0, 0, 1]), r"axis: expected an in-plane axis"),
        (lambda d: d["chain"].append(dict(d["chain"][0])), r"chain\[1\]\.name: expected a chain name used once"),
        (lambda d: d.update(contact={"chain": "other", "link": "l1"}), r"contact\.chain: expected one of the chains: arm"),
        (lambda d: d.pop("contact"), r"contact: expected a \[contact\] table"),
    ],
)
def test_field_problems(mutate, pattern):
    d = _good()
    mutate(d)
    with pytest.raises(SpecError) as info:
        parse_spec(d, "t.toml")
    assert any(re.search(pattern, line) for line in info.value.lines()), info.value.lines()
