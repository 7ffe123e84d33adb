"""``ik.load(..., params=...)``: a parametric model evaluated at chosen parameters, against a closed-form two-link arm."""

from __future__ import annotations

import numpy as np
import pytest

import impulsekit as ik
from impulsekit.core.errors import InputError
from impulsekit.modeling import derive
from impulsekit.modeling.spec import parse_spec

SPEC = {
    "name": "par2", "planar": True,
    "parameters": {"upper": {"value": 0.33, "bounds": [0.2, 0.45], "unit": "m"}, "fore": {"value": 0.26, "bounds": [0.15, 0.4], "unit": "m"},
                   "m1": "2.10 * upper / 0.33", "m2": "1.274 * fore / 0.26"},
    "chain": [{"name": "arm", "link": [
        {"name": "upper", "joint": {"name": "shoulder", "type": "revolute", "limits": [-3, 3]}, "mass": "m1", "com": ["upper / 2", 0, 0],
         "inertia": ["m1 * upper**2 / 12"]},
        {"name": "fore", "joint": {"name": "elbow", "type": "revolute", "xyz": ["upper", 0, 0], "limits": [-3, 3]}, "mass": "m2",
         "com": ["fore / 2", 0, 0], "inertia": ["m2 * fore**2 / 12"]}]}],
    "contact": {"chain": "arm", "link": "fore", "xyz": ["fore", 0, 0]},
}


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return derive.derive(parse_spec(SPEC), tmp_path_factory.mktemp("par") / "par2")


def _closed_form(q, a, b, speed=0.6):
    """Two uniform rods (masses scaled with length), tip contact, a rigid wall along x: F = v / (n^T J M^-1 J^T n)."""
    m1, m2 = 2.10 * a / 0.33, 1.274 * b / 0.26
    i1, i2 = m1 * a * a / 12, m2 * b * b / 12
    c2 = np.cos(q[1])
    # the textbook two-link inertia matrix (centres of mass at mid-link)
    m11 = i1 + i2 + m1 * (a / 2) ** 2 + m2 * (a * a + (b / 2) ** 2 + a * b * c2)
    m12 = i2 + m2 * ((b / 2) ** 2 + a * b / 2 * c2)
    M = np.array([[m11, m12], [m12, i2 + m2 * (b / 2) ** 2]])
    s1, s12, c1, c12 = np.sin(q[0]), np.sin(q[0] + q[1]), np.cos(q[0]), np.cos(q[0] + q[1])
    J = np.array([[-a * s1 - b * s12, -b * s12], [a * c1 + b * c12, b * c12]])
    n = np.array([1.0, 0.0])
    return speed / (n @ J @ np.linalg.solve(M, J.T) @ n)


def test_defaults_and_chosen_params_match_the_closed_form(folder):
    q = np.array([0.4, 0.9])
    m = ik.load(folder)
    assert m.parameters.names == ("upper", "fore") and m.parameters.units == ("m", "m")
    np.testing.assert_array_equal(m.params, [0.33, 0.26])
    assert m.impulse(q, direction=(1, 0), speed=0.6, workpiece_mass=np.inf) == pytest.approx(_closed_form(q, 0.33, 0.26), rel=1e-12)
    for a, b in [(0.41, 0.2), (0.22, 0.37)]:
        mp = ik.load(folder, params={"upper": a, "fore": b})
        assert mp.impulse(q, direction=(1, 0), speed=0.6, workpiece_mass=np.inf) == pytest.approx(_closed_form(q, a, b), rel=1e-12)
    # only one given: the other keeps its default
    assert ik.load(folder, params={"fore": 0.3}).params.tolist() == [0.33, 0.3]
    # the function as derived still takes p
    f = m.parametric_function("impulse")
    assert f.name_in(f.n_in() - 1) == "p" and "p" not in [m.function("impulse").name_in(i) for i in range(m.function("impulse").n_in())]


@pytest.mark.parametrize("params, message", [
    ({"elbow": 0.3}, "unknown parameter 'elbow'; the model's are upper, fore"),
    ({"upper": 0.9}, r"upper = 0.9 outside its bounds \[0.2, 0.45\]"),
    ({"upper": float("nan")}, "upper: expected a finite number"),
    ({"upper": "long"}, "upper: expected a number"),
])
def test_bad_params_are_one_typed_error(folder, params, message):
    with pytest.raises(InputError, match=message):
        ik.load(folder, params=params)


def test_a_model_without_parameters_refuses_params():
    with pytest.raises(InputError, match="has no parameters"):
        ik.load("testbed", params={"upper": 0.3})
