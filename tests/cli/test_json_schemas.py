"""Every command's ``--json`` against its JSON Schema (impulsekit/schemas/<command>.schema.json,
shipped in the package), and the conventions the schema family shares: the workpiece as
``{"name", "mass_kg"}``, postures as joint-name-to-value objects, cleaned numbers."""

from __future__ import annotations

import argparse
import json
import math
from importlib.resources import files
from pathlib import Path

import jsonschema
import pytest
from referencing import Registry, Resource

from impulsekit.cli import build_parser, main
from impulsekit.core.jsonout import DIGITS, ZERO, json_clean

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE_FORCES = ROOT / "examples" / "data" / "testbed_soft_optimal.csv"
SCHEMAS = files("impulsekit") / "schemas"

TINY_SWEEP = ('name = "tiny"\noutput = "tiny.jsonl"\nmaterials = ["soft"]\nspeeds = [0.6]\nrestitution = 0.0\ndirections = [[1, 0]]\n'
              'starts = 2\nwarm_starts = 1\nchunk = 1\n\n[[model]]\nname = "human_arm"\n\n[[region]]\nname = "p"\npoint = [0.5, -0.3]\n')

COMMANDS = {
    "impulse": ["human_arm", "--q", "0.3,1.2,-0.2"],
    "models": [],
    "map": ["human_arm", "--step", "0.1"],
    "geometry": ["human_arm", "--q", "0.3,1.2,0", "--point", "0.5,-0.3", "--samples", "36"],
    "profile": ["human_arm", "--height", "-0.3,-0.1", "--x", "0.45,0.5"],
    "optimize": ["human_arm", "--point", "0.5,-0.3", "--starts", "2"],
    "stroke": ["human_arm", "--points", "3", "--starts", "1"],
    "experiment": ["testbed", str(EXAMPLE_FORCES), "--stroke", "y=-0.25", "--mass", "soft"],
    "compare-arms": ["--step", "0.1"],
    "sweep": ["{sweep}", "--out", "{tmp}/sweep", "--workers", "1", "--no-progress"],
    "paper": ["--step", "0.1", "--out", "{tmp}/paper"],
    "trajectory": ["human_arm", "--line", "0.45,0.55", "--knots", "6"],
}


def _registry() -> Registry:
    resources = []
    for f in SCHEMAS.iterdir():
        if f.name.endswith(".schema.json"):
            s = json.loads(f.read_text())
            resources.append((s["$id"], Resource.from_contents(s)))
    return Registry().with_resources(resources)


def _schema(command: str) -> dict:
    return json.loads((SCHEMAS / f"{command}.schema.json").read_text())


def _json_commands() -> list[str]:
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return sorted(n for n, p in sub.choices.items() if any("--json" in a.option_strings for a in p._actions))


def test_every_schema_is_a_valid_schema_and_every_json_command_has_one():
    for f in SCHEMAS.iterdir():
        if f.name.endswith(".schema.json"):
            jsonschema.Draft202012Validator.check_schema(json.loads(f.read_text()))
    assert sorted(COMMANDS) == _json_commands()
    for c in _json_commands():
        assert (SCHEMAS / f"{c}.schema.json").is_file(), c


def _walk(x, path=""):
    yield path, x
    if isinstance(x, dict):
        for k, v in x.items():
            yield from _walk(v, f"{path}.{k}")
    elif isinstance(x, list):
        for i, v in enumerate(x):
            yield from _walk(v, f"{path}[{i}]")


def check_conventions(doc: dict, registry: Registry) -> None:
    """The family's shared rules, wherever the keys occur."""
    wp = jsonschema.Draft202012Validator({"$ref": "https://impulsekit.invalid/schemas/common.schema.json#/$defs/workpiece"}, registry=registry)
    for path, v in _walk(doc):
        key = path.rsplit(".", 1)[-1]
        assert key not in ("workpiece_mass", "material", "q"), f"{path}: the workpiece is 'workpiece', a posture 'joints'"
        if key == "workpiece" and v is not None:
            wp.validate(v)
        if key == "joints" and isinstance(v, dict):  # a posture (models lists joint names instead)
            assert all(isinstance(val, (int, float)) or val in ("inf", "-inf", "nan") for val in v.values()), path
        if isinstance(v, float):
            assert v == 0.0 or abs(v) >= ZERO, f"{path}: {v!r} is zero to working precision"
            assert len(repr(v).lstrip("-").replace(".", "").split("e")[0].strip("0")) <= DIGITS + 1, f"{path}: {v!r} carries float noise"


@pytest.fixture(scope="module")
def registry():
    return _registry()


@pytest.mark.parametrize("command", [c for c in COMMANDS if c != "paper"])  # paper: tests/runtime/studies/test_paper.py, on its one run
def test_json_output_follows_its_schema(command, tmp_path, capsys, registry):
    sweep = tmp_path / "tiny.toml"
    sweep.write_text(TINY_SWEEP)
    args = [a.format(sweep=sweep, tmp=tmp_path) for a in COMMANDS[command]]
    code = main([command, *args, "--json"])
    out = capsys.readouterr().out
    assert code == 0
    doc = json.loads(out)
    jsonschema.Draft202012Validator(_schema(command), registry=registry).validate(doc)
    check_conventions(doc, registry)


def test_a_json_schema_rejects_the_old_shapes(registry):
    v = jsonschema.Draft202012Validator(_schema("impulse"), registry=registry)
    good = {"model": "m", "joints": {"a": 0.1}, "limits_checked": True, "direction": [1.0, 0.0], "speed_m_s": 0.6,
            "workpiece": {"name": "soft", "mass_kg": 0.35}, "restitution": 0.0, "impulse_Ns": 0.1, "impulse_vector_Ns": [-0.1, 0.0],
            "arm_effective_mass_kg": 1.0, "velocity_jump": {"a": 0.2}, "contact_point_m": [0.5, 0.0], "singular": False, "units": {}}
    v.validate(good)
    for bad in ({"workpiece": 0.35}, {"workpiece": "soft"}, {"joints": [0.1]}, {"workpiece": {"name": "wall", "mass_kg": "infinite"}}):
        assert not v.is_valid(good | bad), bad


def test_the_cleaning_rule():
    assert json_clean({"a": 1.0688e-148, "b": -0.31000000000000005, "c": [1.0000000000000002, math.inf, math.nan], "d": True, "e": 3}) == {
        "a": 0.0, "b": -0.31, "c": [1.0, "inf", "nan"], "d": True, "e": 3}
    assert json_clean(1.23456789012345e-9) == 1.23456789012e-9  # small but meaningful: kept, 12 digits


def test_map_grid_coordinates_carry_no_float_noise():
    from impulsekit.analysis import grid

    g = grid(-0.4, 0.4, 0.01)
    assert -0.31 in g.tolist() and all(round(v, 2) == v for v in g.tolist())
    assert len(g) == 81
