"""A parametric model at p equals the model derived with those numbers written in (serial, closed chain, tree).

Every generated function of the parametric model, given ``p``, is compared with the same function
of a spec whose numbers were computed by the test's own Python arithmetic
(:mod:`tests.support.parametric`) and derived without parameters, at random inputs, for the
defaults and one or two other points within the bounds (each derive of a numeric spec costs half a second).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from impulsekit.modeling import derive
from impulsekit.modeling.spec import parse_spec
from impulsekit.modeling.sx.functions import build_functions
from tests.support.parametric import closed_spec, serial_spec, tree_spec, written_in


def _functions(spec_dict: dict) -> dict[str, ca.Function]:
    spec = parse_spec(spec_dict)
    arm = derive.symbolic(spec)
    return {k: f for k, (f, _) in build_functions(arm, closure=derive.closure(spec, arm), inertia_power=True).items()}


def _points(spec_dict: dict, rng, count: int) -> list[dict[str, float]]:
    base = {k: v for k, v in spec_dict["parameters"].items() if isinstance(v, dict)}
    out = [{}]  # the defaults
    for _ in range(count - 1):
        out.append({k: float(rng.uniform(*v["bounds"])) for k, v in base.items()})
    return out


def _inputs(f: ca.Function, rng) -> dict[str, np.ndarray]:
    args = {}
    for i in range(f.n_in()):
        name, shape = f.name_in(i), f.size_in(i)
        if name == "p":
            continue
        x = rng.uniform(-1.5, 1.5, shape)
        if name == "direction":
            x /= np.linalg.norm(x)
        if name in ("workpiece_inverse_mass", "speed", "restitution"):
            x = np.abs(x) / 2
        args[name] = x
    return args


@pytest.mark.parametrize("make, count", [(serial_spec, 3), (closed_spec, 2), (tree_spec, 2)], ids=["serial", "closed_chain", "tree"])
def test_parametric_model_equals_the_numbers_written_in(make, count):
    spec = make()
    par = _functions(spec)
    rng = np.random.default_rng(30)
    names = [k for k, v in spec["parameters"].items() if isinstance(v, dict)]
    for given in _points(spec, rng, count):
        num = _functions(written_in(spec, given))
        assert sorted(num) == sorted(par)
        p = np.array([given.get(k, spec["parameters"][k]["value"]) for k in names])
        for name, f in num.items():
            g = par[name]
            assert [g.name_in(i) for i in range(g.n_in())] == [f.name_in(i) for i in range(f.n_in())] + ["p"], name
            args = _inputs(f, rng)
            want, got = f(**args), g(**args, p=p)
            for key, w in want.items():
                w, x = np.asarray(w), np.asarray(got[key])
                scale = max(1.0, float(np.abs(w).max()))
                assert np.abs(x - w).max() <= 1e-12 * scale, (name, key, given, np.abs(x - w).max())
