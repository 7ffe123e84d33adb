"""Parametric specs for tests: a spec dict with parameter expressions, and the same spec with the numbers written in.

:func:`written_in` evaluates each expression of a spec dict (the test's own strings) with Python
arithmetic at given parameter values, independently of :mod:`impulsekit.modeling.spec.parameters`,
and drops the ``[parameters]`` table: the numeric spec a user would have written by hand.
"""

from __future__ import annotations

import math

NUMERIC_KEYS = ("xyz", "rpy", "com", "inertia", "mass")


def values_of(spec: dict, given: dict[str, float]) -> dict[str, float]:
    """Every parameter's value (base ones from ``given`` or their defaults; derived ones evaluated in order)."""
    env: dict[str, float] = {"pi": math.pi, "sqrt": math.sqrt, "sin": math.sin, "cos": math.cos}
    for name, entry in spec["parameters"].items():
        env[name] = float(eval(entry, {"__builtins__": {}}, env)) if isinstance(entry, str) else float(given.get(name, entry["value"]))
    return env


def written_in(spec: dict, given: dict[str, float]) -> dict:
    """``spec`` with every expression replaced by its value at ``given`` (numbers, as a hand-written spec)."""
    env = values_of(spec, given)

    def walk(x, numeric=False):
        if isinstance(x, dict):
            return {k: walk(v, k in NUMERIC_KEYS) for k, v in x.items() if k != "parameters"}
        if isinstance(x, list):
            return [walk(v, numeric) for v in x]
        if numeric and isinstance(x, str):
            return float(eval(x, {"__builtins__": {}}, env))
        return x

    return walk(spec)


def serial_spec() -> dict:
    """A spatial 3-joint arm: link lengths, a joint's tilt (rpy), a mass and rod inertias given by parameters."""
    rod = lambda m, length: [f"{m} * {length}**2 / 12", f"{m} * {length}**2 / 12", 0.002]  # noqa: E731
    return {
        "name": "par_serial", "gravity": [0, 0, -9.81],
        "parameters": {"a": {"value": 0.3, "bounds": [0.2, 0.5], "unit": "m"}, "b": {"value": 0.25, "bounds": [0.15, 0.4], "unit": "m"},
                       "tilt": {"value": 0.2, "bounds": [-0.5, 0.5], "unit": "rad"}, "m2": {"value": 1.5, "bounds": [0.5, 3.0], "unit": "kg"},
                       "m3": "0.8 * m2 * b / 0.25"},
        "chain": [{"name": "arm", "link": [
            {"name": "l1", "joint": {"name": "j1", "type": "revolute", "axis": [0, 0, 1]}, "mass": 2.0, "com": [0, 0, 0.1],
             "inertia": [0.02, 0.02, 0.01]},
            {"name": "l2", "joint": {"name": "j2", "type": "revolute", "axis": [0, 1, 0], "xyz": [0, 0, 0.2], "rpy": ["tilt", 0, 0]},
             "mass": "m2", "com": ["a / 2", 0, 0], "inertia": rod("m2", "a")},
            {"name": "l3", "joint": {"name": "j3", "type": "revolute", "axis": [0, 1, 0], "xyz": ["a", 0, 0]},
             "mass": "m3", "com": ["b / 2", 0, "0.1 * tilt"], "inertia": rod("m3", "b")},
        ]}],
        "contact": {"chain": "arm", "link": "l3", "xyz": ["b", 0, 0]},
    }


def closed_spec() -> dict:
    """A planar five-bar: the distal length, the base spacing and the proximal mass given by parameters."""
    def leg(base):
        return {"name": base[0], "base": {"xyz": [base[1], 0, 0]}, "link": [
            {"name": "proximal", "joint": {"name": "base", "type": "revolute", "limits": [-3.1416, 3.1416]}, "mass": "mp",
             "com": [0.1, 0, 0], "inertia": ["mp * 0.2**2 / 12"]},
            {"name": "distal", "joint": {"name": "knee", "type": "revolute", "xyz": [0.2, 0, 0], "limits": [-3.0, 3.0]}, "mass": 0.35,
             "com": ["d / 2", 0, 0], "inertia": ["0.35 * d**2 / 12"]}]}
    return {
        "name": "par_closed", "planar": True, "independent": ["left/base", "right/base"],
        "parameters": {"d": {"value": 0.25, "bounds": [0.2, 0.3], "unit": "m"}, "w": {"value": 0.15, "bounds": [0.1, 0.2], "unit": "m"},
                       "mp": {"value": 0.4, "bounds": [0.2, 0.8], "unit": "kg"}},
        "chain": [leg(("left", 0)), leg(("right", "w"))],
        "closure": [{"type": "point", "a": {"chain": "left", "link": "distal", "xyz": ["d", 0, 0]},
                     "b": {"chain": "right", "link": "distal", "xyz": ["d", 0, 0]}}],
        "contact": {"chain": "left", "link": "distal", "xyz": ["d", 0, 0]},
    }


def tree_spec() -> dict:
    """A planar torso with two 2-link arms on its chest: the shoulders' spacing, the upper arms' length and the torso mass by parameters."""
    def arm(side, y):
        return {"name": side, "base": {"chain": "torso", "link": "chest", "xyz": [0.4, y, 0]}, "link": [
            {"name": "upper", "joint": {"name": "shoulder", "type": "revolute"}, "mass": 1.2, "com": ["u / 2", 0, 0], "inertia": ["1.2 * u**2 / 12"]},
            {"name": "fore", "joint": {"name": "elbow", "type": "revolute", "xyz": ["u", 0, 0]}, "mass": 0.9, "com": [0.12, 0, 0],
             "inertia": [0.005]}]}
    return {
        "name": "par_tree", "planar": True,
        "parameters": {"s": {"value": 0.15, "bounds": [0.1, 0.25], "unit": "m"}, "u": {"value": 0.3, "bounds": [0.2, 0.4], "unit": "m"},
                       "mt": {"value": 8.0, "bounds": [4.0, 12.0], "unit": "kg"}},
        "chain": [{"name": "torso", "base": {"xyz": [0, 0.1, 0]}, "link": [
            {"name": "chest", "joint": {"name": "waist", "type": "revolute"}, "mass": "mt", "com": [0.2, 0, 0], "inertia": ["mt * 0.01"]}]},
            arm("left", "s"), arm("right", "-s")],
        "contact": {"chain": "right", "link": "fore", "xyz": [0.25, 0, 0]},
    }
