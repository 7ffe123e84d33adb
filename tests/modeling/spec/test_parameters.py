"""The ``[parameters]`` table and its expressions: what is accepted, and everything else refused with one line naming the field."""

from __future__ import annotations

import pytest

from impulsekit.core.errors import SpecError
from impulsekit.modeling.spec import parse_spec
from impulsekit.modeling.spec.parameters import Param


def _spec(mass="m", xyz=("l", 0, 0), parameters=None) -> dict:
    return {
        "name": "ok", "planar": True,
        "parameters": parameters if parameters is not None else {"l": {"value": 0.3, "bounds": [0.2, 0.4], "unit": "m"},
                                                                  "m": {"value": 1.0, "bounds": [0.5, 2.0], "unit": "kg"}},
        "chain": [{"name": "arm", "link": [
            {"name": "l1", "joint": {"name": "j1", "type": "revolute"}, "mass": 1.0, "com": [0.1, 0, 0], "inertia": [0.01]},
            {"name": "l2", "joint": {"name": "j2", "type": "revolute", "xyz": list(xyz)}, "mass": mass, "com": [0.1, 0, 0], "inertia": [0.01]},
        ]}],
        "contact": {"chain": "arm", "link": "l2", "xyz": [0.2, 0, 0]},
    }


def test_names_and_expressions_are_read_at_the_defaults_and_keep_their_text():
    spec = parse_spec(_spec(mass="m * (1 + l**2) / sqrt(4)", xyz=("l", "0.1 * sin(pi / 2)", 0),
                            parameters={"l": {"value": 0.3, "bounds": [0.2, 0.4], "unit": "m"}, "m": {"value": 1.0}, "m_half": "m / 2"}))
    link = spec.chains[0].links[1]
    assert isinstance(link.mass, Param) and link.mass == pytest.approx(1.09 / 2) and link.mass.text == "m * (1 + l**2) / sqrt(4)"
    assert link.joint.xyz[0] == 0.3 and link.joint.xyz[1] == pytest.approx(0.1)
    assert [(p.name, p.base) for p in spec.parameters] == [("l", True), ("m", True), ("m_half", False)]
    assert spec.parameters[2].value == 0.5
    # the hash covers the expressions: the same numbers written in hash otherwise
    assert spec.to_dict()["expressions"]["chains[0].links[1].mass"] == "m * (1 + l**2) / sqrt(4)"


REFUSED = [
    ("__import__('os')", "a call of __import__"),
    ("__import__('os').system('true')", "attribute access"),
    ("m.__class__", "attribute access"),
    ("(lambda: 1)()", "a lambda"),
    ("m.real()", "attribute access"),
    ("open('x')", "a call of open"),
    ("m[0]", "subscripting"),
    ("m if l else 1", "a conditional"),
    ("2 ** 10 ** 10", "a literal exponent"),
    ("m ** l", "a literal exponent"),
    ("sqrt(m, l)", "other than one plain argument"),
    ("undeclared * 2", "the name 'undeclared', which is not a parameter"),
    ("m +", "which is not an expression"),
    ("1" + " + m" * 200, "characters"),
    ("(" * 40 + "m" + ")" * 40, "nested more than 16 deep"),
    ("-" * 60 + "m", "nested more than 16 deep"),
    ("'text'", "only finite numbers"),
    ("1e400", "only finite numbers"),
]


@pytest.mark.parametrize("text, why", REFUSED, ids=[w for _, w in REFUSED])
def test_an_expression_outside_the_grammar_is_one_line_naming_the_field(text, why):
    with pytest.raises(SpecError) as info:
        parse_spec(_spec(mass=text), source="arm.toml")
    lines = info.value.lines()
    assert len(lines) == 1, lines
    assert lines[0].startswith("arm.toml: chain[0].link[1].mass: expected a number, or an expression over the parameters"), lines[0]
    assert __import__("re").search(why, lines[0]), lines[0]


@pytest.mark.parametrize("table, field, why", [
    ({"l": {"value": 0.5, "bounds": [0.2, 0.4]}}, "parameters.l.value", "within the bounds"),
    ({"l": {"value": 0.3, "bounds": [0.4, 0.2]}}, "parameters.l.bounds", "lower < upper"),
    ({"l": {"value": 0.3, "step": 1}}, "parameters.l.step", "an unknown key"),
    ({"l": 0.3}, "parameters.l", "an expression string"),
    ({"sqrt": {"value": 0.3}}, "parameters.sqrt", "a parameter name"),
    ({"l": {"value": 0.3}, "m": "m * 2"}, "parameters.m", "the name 'm', which is not a parameter"),
    ({"l": {"value": 0.3}, "m": "l.real"}, "parameters.m", "attribute access"),
])
def test_a_bad_parameters_table_is_one_line_naming_the_entry(table, field, why):
    with pytest.raises(SpecError) as info:
        parse_spec(_spec(mass=1.0, xyz=(0.3, 0, 0), parameters=table), source="arm.toml")
    lines = info.value.lines()
    assert len(lines) == 1 and lines[0].startswith(f"arm.toml: {field}: expected ") and why in lines[0], lines


def test_without_a_parameters_table_a_string_stays_a_bad_number():
    spec = _spec()
    del spec["parameters"]
    with pytest.raises(SpecError, match=r"chain\[0\]\.link\[1\]\.mass: expected a positive finite mass in kg"):
        parse_spec(spec)
