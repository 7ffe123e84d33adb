"""The shipped JSON Schemas of the commands' ``--json`` output, and the conventions the family shares.

Used by tests/cli/test_json_schemas.py (every command) and tests/studies/test_paper.py
(the paper's one run in the suite).
"""

from __future__ import annotations

import json
from importlib.resources import files
from pathlib import Path

import jsonschema
from referencing import Registry, Resource

from impulsekit.core.jsonout import DIGITS, ZERO

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE_FORCES = ROOT / "examples" / "data" / "testbed_soft_optimal.csv"
"""The bundled force recording of the testbed (soft workpiece, optimal posture)."""
SCHEMAS = files("impulsekit") / "schemas"


def schema_registry() -> Registry:
    """Every shipped schema, by its ``$id`` (they reference each other's ``$defs``)."""
    resources = []
    for f in SCHEMAS.iterdir():
        if f.name.endswith(".schema.json"):
            s = json.loads(f.read_text())
            resources.append((s["$id"], Resource.from_contents(s)))
    return Registry().with_resources(resources)


def command_schema(command: str) -> dict:
    """The schema of one command's ``--json`` document."""
    return json.loads((SCHEMAS / f"{command}.schema.json").read_text())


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
