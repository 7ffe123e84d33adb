"""Property-based tests (hypothesis), derandomized so that CI sees the same examples every run.

* Random valid specs derive and agree with an independent model: small spatial serial arms
  (URDF, :func:`tests.support.randomarms.spatial_arm`) against Pinocchio, small planar arms (TOML,
  :func:`tests.support.randomarms.planar_arm`) against their sympy Lagrangian. Deriving takes about a
  second per arm, so these draw few examples (``max_examples=3`` each, ``deadline=None``).
* Random invalid specs and random byte-level mutations of valid TOML and URDF files end in a
  :class:`SpecError` (or, for a mutation that happens to stay valid, a spec): never another
  exception.
* Random postures (NaN, inf, huge, complex, wrong shape, empty, text) through every public
  evaluation method of a loaded model give finite values (``inf`` only where the method
  documents it: an impulse at a posture flagged singular against a rigid wall) or an
  :class:`InputError`.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from impulsekit.core.errors import InputError, SingularPostureError, SpecError
from impulsekit.modeling.spec import load_spec, parse_spec
from tests.support.randomarms import PinocchioArm, planar_arm, spatial_arm

FEW = settings(max_examples=3, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
MANY = settings(max_examples=60, deadline=None, derandomize=True)
DATA = Path(__file__).resolve().parent / "data" / "bad_specs"
GOOD_TOML = b'''name = "ok"
planar = true
gravity = [0, -9.81, 0]

[[chain]]
name = "arm"

[[chain.link]]
name = "l1"
joint = { name = "j1", type = "revolute", axis = [0, 0, 1], limits = [-3, 3] }
mass = 1.0
com = [0.1, 0, 0]
inertia = [0.001, 0.01, 0.01]

[[chain.link]]
name = "l2"
joint = { name = "j2", type = "prismatic", axis = [1, 0, 0], xyz = [0.2, 0, 0] }
mass = 0.5
com = [0.1, 0, 0]
inertia = [0.002]

[contact]
chain = "arm"
link = "l2"
xyz = [0.2, 0, 0]
'''
GOOD_URDF = (DATA / "urdf_unclosed_tag.urdf").read_bytes().replace(b'<axis xyz="0 1 0">', b'<axis xyz="0 1 0"/>')


# ----------------------------------------------------------------------------- valid specs agree


@FEW
@given(seed=st.integers(0, 10_000), n=st.integers(2, 3))
def test_random_spatial_arm_agrees_with_pinocchio(derive_spec, seed, n):
    arm = spatial_arm(seed, n=n, prismatic=1, fixed=bool(seed % 2), massless=False, tool=True)
    model = derive_spec(arm.urdf_path(), **arm.derive_kwargs())
    ref = PinocchioArm(arm)
    q = arm.random_q(np.random.default_rng(seed))
    np.testing.assert_allclose(model.inertia(q), ref.inertia(q), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(model.contact_position(q), ref.contact_position(q), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(model.contact_jacobian(q), ref.contact_jacobian(q), rtol=1e-9, atol=1e-12)


@FEW
@given(seed=st.integers(0, 10_000), n=st.integers(2, 3))
def test_random_planar_arm_agrees_with_its_lagrangian(derive_spec, seed, n):
    arm = planar_arm(seed, n=n, prismatic=1, fixed=False)
    model = derive_spec(arm.toml_path())
    ref = arm.lagrangian()
    q = arm.random_q(np.random.default_rng(seed))
    np.testing.assert_allclose(model.inertia(q), ref.inertia(q), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(model.gravity(q), ref.gravity(q), rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(model.contact_position(q), ref.contact_position(q), rtol=1e-9, atol=1e-12)


# ----------------------------------------------------------------------------- invalid specs, mutated files


def _load_bytes(data: bytes, suffix: str) -> None:
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / f"case{suffix}"
        p.write_bytes(data)
        try:
            load_spec(p)
        except SpecError as exc:
            assert exc.lines() and all(line.startswith(str(p)) for line in exc.lines())


mutation = st.tuples(st.sampled_from(["replace", "delete", "insert", "truncate"]), st.floats(0, 1), st.binary(min_size=1, max_size=4))


def _mutate(data: bytes, edits) -> bytes:
    for kind, where, chunk in edits:
        i = int(where * len(data))
        if kind == "replace":
            data = data[:i] + chunk + data[i + len(chunk):]
        elif kind == "delete":
            data = data[:i] + data[i + len(chunk):]
        elif kind == "insert":
            data = data[:i] + chunk + data[i:]
        else:
            data = data[:i]
    return data


@MANY
@given(edits=st.lists(mutation, min_size=1, max_size=4))
def test_mutated_toml_spec_ends_in_spec_error(edits):
    _load_bytes(_mutate(GOOD_TOML, edits), ".toml")


@MANY
@given(edits=st.lists(mutation, min_size=1, max_size=4))
def test_mutated_urdf_ends_in_spec_error(edits):
    _load_bytes(_mutate(GOOD_URDF, edits), ".urdf")


junk = st.recursive(
    st.none() | st.booleans() | st.integers(-(2**70), 2**70) | st.floats() | st.text(max_size=6),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
    max_leaves=8,
)
PATHS = [
    ("name",), ("planar",), ("gravity",), ("independent",), ("contact",), ("contact", "xyz"), ("contact", "link"), ("chain",),
    ("chain", 0), ("chain", 0, "name"), ("chain", 0, "base"), ("chain", 0, "limits"), ("chain", 0, "link"),
    ("chain", 0, "link", 0), ("chain", 0, "link", 0, "mass"), ("chain", 0, "link", 0, "com"), ("chain", 0, "link", 0, "inertia"),
    ("chain", 0, "link", 0, "joint"), ("chain", 0, "link", 0, "joint", "axis"), ("chain", 0, "link", 0, "joint", "xyz"),
    ("chain", 0, "link", 0, "joint", "type"), ("chain", 0, "link", 0, "joint", "limits"), ("closure",), ("unknown",),
]


@MANY
@given(changes=st.lists(st.tuples(st.sampled_from(PATHS), junk), min_size=1, max_size=3))
def test_random_invalid_spec_ends_in_spec_error(changes):
    import tomllib

    data = tomllib.loads(GOOD_TOML.decode())
    for path, value in changes:
        node = data
        for key in path[:-1]:
            if isinstance(node, dict) and key in node:
                node = node[key]
            elif isinstance(node, list) and isinstance(key, int) and key < len(node):
                node = node[key]
            else:
                break
        else:
            if isinstance(node, dict):
                node[path[-1]] = value
            elif isinstance(node, list) and isinstance(path[-1], int) and path[-1] < len(node):
                node[path[-1]] = value
    try:
        parse_spec(data, "random.toml")
    except SpecError as exc:
        assert all(line.startswith("random.toml: ") for line in exc.lines())


# ----------------------------------------------------------------------------- random postures


def _postures(n: int):
    value = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from([0.0, 1e300, -1e300, 1e7, 5e-324])
    good = st.lists(st.floats(-3.0, 3.0), min_size=n, max_size=n)
    return st.one_of(
        good,
        st.lists(value, min_size=n, max_size=n),
        st.lists(value, min_size=0, max_size=n + 2),
        st.lists(st.lists(st.floats(-3.0, 3.0), min_size=n, max_size=n), min_size=0, max_size=3),
        st.lists(st.complex_numbers(max_magnitude=3.0), min_size=n, max_size=n),
        st.just(np.zeros((0, n))),
        st.just([["a"] * n]),
        st.just([[0.0] * n, [0.0]]),
        st.just(np.zeros((2, 1, n))),
    )


def _directions(m: int):
    value = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from([0.0, 1e308, -1e308, 5e-324])
    return st.one_of(st.lists(value, min_size=m, max_size=m), st.lists(value, min_size=0, max_size=m + 1),
                     st.just([1e308] * m), st.lists(st.complex_numbers(max_magnitude=2.0), min_size=m, max_size=m))


def _shape(x):
    try:
        return np.shape(x)
    except ValueError:  # ragged
        return None


def _calls(model, q, d, v):
    n = model.n
    zeros = np.zeros(n) if len(_shape(q) or ()) < 2 else np.zeros((len(q), n))
    return {
        "inertia": lambda: model.inertia(q),
        "inertia_power": lambda: model.inertia_power(q),
        "gravity": lambda: model.gravity(q),
        "contact_jacobian": lambda: model.contact_jacobian(q),
        "contact_hessian": lambda: model.contact_hessian(q),
        "contact_position": lambda: model.contact_position(q),
        "contact_orientation": lambda: model.contact_orientation(q),
        "body_positions": lambda: model.body_positions(q),
        "inverse_dynamics": lambda: model.inverse_dynamics(q, v if _shape(v) == _shape(q) else zeros, zeros),
        "forward_dynamics": lambda: model.forward_dynamics(q, zeros, zeros),
        "effective_mass": lambda: model.effective_mass(q, d),
        "impulse": lambda: model.impulse(q, d, speed=0.6, workpiece_mass="hard"),
        "impulse_wall": lambda: model.impulse(q, d),
        "impulse_report": lambda: model.impulse_report(q, d, speed=0.6, workpiece_mass=0.35, restitution=0.5),
        "impulse_vector": lambda: model.impulse_vector(q, d, velocity=np.ones(model.task_dim), workpiece_mass="soft"),
        "evaluate": lambda: model.evaluate("inertia", q=q),
    }


def _finite(x) -> bool:
    if isinstance(x, tuple):
        return all(_finite(v) for v in x)
    if hasattr(x, "__dataclass_fields__"):
        return all(_finite(getattr(x, f)) for f in ("impulse", "impulse_vector", "velocity_jump", "mobility"))
    if isinstance(x, dict):
        return all(_finite(v) for v in x.values())
    return bool(np.all(np.isfinite(np.asarray(x, dtype=float))))


@settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_random_postures_give_finite_values_or_input_error(human_arm, data):
    model = human_arm
    q = data.draw(_postures(model.n), label="q")
    d = data.draw(_directions(model.task_dim), label="direction")
    v = data.draw(_postures(model.n), label="qd")
    for name, call in _calls(model, q, d, v).items():
        try:
            out = call()
        except (InputError, SingularPostureError) as exc:
            assert str(exc) and "\n" not in str(exc), name
            continue
        if name == "effective_mass" or name == "impulse_wall":
            # documented: inf at a posture singular along n (rigid wall / effective mass)
            assert not np.any(np.isnan(np.asarray(out, dtype=float))), (name, q, d, out)
            continue
        assert _finite(out), (name, q, d, out)
    assert math.isfinite(model.total_mass)
