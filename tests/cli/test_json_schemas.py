"""Every command's ``--json`` against its JSON Schema (impulsekit/schemas/<command>.schema.json,
shipped in the package), and the conventions the schema family shares: the workpiece as
``{"name", "mass_kg"}``, postures as joint-name-to-value objects, cleaned numbers."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import jsonschema
import pytest

from impulsekit.cli import build_parser, main
from impulsekit.core.jsonout import json_clean
from tests.support.schemas import EXAMPLE_FORCES, SCHEMAS, check_conventions, command_schema, schema_registry

DESIGN_SPEC = Path(__file__).resolve().parents[2] / "examples" / "human_arm_design.toml"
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
    "sensitivity": [str(DESIGN_SPEC), "--q", "0.3,0.8,-0.2"],
    "design": [str(DESIGN_SPEC), "--point", "0.5,-0.3", "--starts", "1", "--budget", "upper + fore <= 0.59"],
}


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


@pytest.fixture(scope="module")
def registry():
    return schema_registry()


@pytest.mark.parametrize("command", [c for c in COMMANDS if c != "paper"])  # paper: tests/studies/test_paper.py, on its one run
def test_json_output_follows_its_schema(command, tmp_path, capsys, registry):
    sweep = tmp_path / "tiny.toml"
    sweep.write_text(TINY_SWEEP)
    args = [a.format(sweep=sweep, tmp=tmp_path) for a in COMMANDS[command]]
    code = main([command, *args, "--json"])
    out = capsys.readouterr().out
    assert code == 0
    doc = json.loads(out)
    jsonschema.Draft202012Validator(command_schema(command), registry=registry).validate(doc)
    check_conventions(doc, registry)


def test_a_json_schema_rejects_the_old_shapes(registry):
    v = jsonschema.Draft202012Validator(command_schema("impulse"), registry=registry)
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
