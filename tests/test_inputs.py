"""impulsekit.inputs: one validator per quantity, its messages, and the one-posture twins of the fast impulse path."""

from __future__ import annotations

import math

import numpy as np
import pytest

import impulsekit.model
from impulsekit import inputs, limits
from impulsekit.core.errors import InputError, JointLimitError
from impulsekit.limits import LIMIT_TOLERANCE

NAMES = ("a", "b", "c")


def test_joint_values_shape_finiteness_and_bounds():
    a = inputs.joint_values([0.1, 0.2, 0.3], 3, NAMES)
    assert a.shape == (1, 3) and a.dtype == np.float64
    assert inputs.joint_values(np.zeros((4, 3)), 3, NAMES).shape == (4, 3)
    cases = [
        ([0.1, 0.2], "q: expected 3 joint values (a, b, c), got shape (1, 2)"),
        (np.zeros((0, 3)), "q: expected at least one posture, got an empty batch (shape (0, 3))"),
        ([0.1, np.nan, 0.0], "q: expected finite joint values, got [0.1, nan, 0.0]"),
        ([0.0, 2e6, 0.0], "q: expected joint values within +-1e+06 (the bound MAX_JOINT_VALUE), got 2e+06"),
        ([1j, 0, 0], "q: expected real numbers, got complex values [1j, 0j, 0j]"),
    ]
    for value, message in cases:
        with pytest.raises(InputError) as err:
            inputs.joint_values(value, 3, NAMES)
        assert str(err.value) == message
    assert inputs.joint_values([0.0, 2e6, 0.0], 3, NAMES, "tau")[0, 1] == 2e6  # loads have their own bound
    with pytest.raises(InputError, match=r"tau: expected joint loads in N m or N within \+-1e\+12 \(the bound MAX_JOINT_LOAD\)"):
        inputs.joint_values([0.0, 2e12, 0.0], 3, NAMES, "tau")


def test_every_joint_and_vectors():
    a, batch = inputs.every_joint([0.0, 1.0, 2.0], NAMES)
    assert a.shape == (1, 3) and not batch
    assert inputs.every_joint(np.zeros((2, 3)), NAMES)[1]
    with pytest.raises(InputError, match=r"joints: expected 3 finite values \(a, b, c\), got shape \(1, 2\)"):
        inputs.every_joint([0.0, 1.0], NAMES)
    assert inputs.vectors([1.0, 2.0], 5, 2, "velocity").shape == (1, 2)
    assert inputs.vectors(np.ones((5, 2)), 5, 2, "velocity").shape == (5, 2)
    with pytest.raises(InputError, match=r"velocity: expected 2 components \(or one row per posture\), got shape \(3, 2\)"):
        inputs.vectors(np.ones((3, 2)), 5, 2, "velocity")
    with pytest.raises(InputError, match=r"velocity: expected velocity components in m/s within \+-1000"):
        inputs.vectors([2e3, 0.0], 1, 2, "velocity", speed=True)
    assert inputs.vectors([2e3, 0.0], 1, 2, "offset")[0, 0] == 2e3  # not a speed: no speed bound


def test_direction_normalises_even_huge_vectors_and_refuses_zero():
    np.testing.assert_array_equal(inputs.direction([3.0, 4.0], 1, 2), [[0.6, 0.8]])
    np.testing.assert_allclose(inputs.direction([1e308, 1e308], 1, 2), [[math.sqrt(0.5)] * 2], rtol=1e-15)
    for zero in ([0.0, 0.0], [1e-300, 0.0]):
        with pytest.raises(InputError, match="direction: expected a non-zero vector, got"):
            inputs.direction(zero, 1, 2)


def test_contact_speed_restitution_and_workpiece_mass_messages():
    assert inputs.contact_speed(0.6) == 0.6 and inputs.contact_speed(0) == 0.0 and inputs.contact_speed(np.float64(2.0)) == 2.0
    for bad, message in ((-1.0, "speed: expected a non-negative finite speed in m/s, got -1.0"),
                         (math.inf, "speed: expected a non-negative finite speed in m/s, got inf"),
                         (1e4, "speed: expected at most 1000 m/s (the bound MAX_SPEED), got 10000"),
                         (True, "speed: expected a number, got True")):
        with pytest.raises(InputError) as err:
            inputs.contact_speed(bad)
        assert str(err.value) == message
    with pytest.raises(InputError, match="^--speed: expected at most"):
        inputs.contact_speed(5e3, "--speed")
    assert inputs.restitution(0.5) == 0.5
    for bad in (1.5, -0.1, math.nan):
        with pytest.raises(InputError, match=r"^restitution: expected a coefficient in \[0, 1\], got"):
            inputs.restitution(bad)
    with pytest.raises(InputError) as err:
        inputs.restitution(2.0, "--restitution")
    assert str(err.value) == "--restitution: expected a coefficient in [0, 1], got 2.0"
    assert inputs.workpiece_inverse_mass("soft") == 1 / 0.35 and inputs.workpiece_inverse_mass("wall") == 0.0
    assert inputs.workpiece_inverse_mass(math.inf) == 0.0 and inputs.workpiece_inverse_mass(" Hard ") == 1 / 0.7
    for bad, message in ((-2.0, "workpiece mass: expected a positive mass in kg (inf for a rigid wall), got -2.0"),
                         (1e-12, "workpiece mass: expected at least 1e-09 kg (the bound MIN_WORKPIECE_MASS), got 1e-12"),
                         ("clay", "workpiece mass: expected a mass in kg, soft, hard or wall, got 'clay'"),
                         (math.nan, "workpiece mass: expected a positive mass in kg (inf for a rigid wall), got nan")):
        with pytest.raises(InputError) as err:
            inputs.workpiece_inverse_mass(bad)
        assert str(err.value) == message
    assert inputs.workpiece(0.7) == {"name": "hard", "mass_kg": 0.7} and inputs.workpiece("wall")["name"] == "wall"


def test_the_float_shortcuts_give_the_general_paths_values():
    rng = np.random.default_rng(0)
    for x in rng.normal(scale=10.0, size=50):
        x = float(x)
        assert inputs.scalar(x, "x") == float(np.asarray(x).reshape(())) and type(inputs.scalar(x, "x")) is float
        if x > 0:
            assert inputs.workpiece_inverse_mass(x) == inputs.workpiece_inverse_mass(np.float64(x))  # shortcut vs numpy path
    assert inputs.workpiece_inverse_mass(1e-9) == inputs.workpiece_inverse_mass(np.float64(1e-9))


def test_one_posture_accepts_exactly_what_the_validators_accept():
    """one_posture: None where joint_values or the limit check raises, joint_values' row where both accept."""
    table = [(1, "arm/elbow", 0.0, 2.0, "rad")]  # one binding limit, on column 1
    lo, hi = inputs.posture_range(3, table, LIMIT_TOLERANCE)
    good = [[0.1, 0.2, 0.3], (1, 2, 3), np.array([0.5, 0.5, 0.5]), list(np.array([0.1, 0.2, 0.3])), [1e6, 0.0, -1e6], [0.0, 2.0 + LIMIT_TOLERANCE, 0.0], [0.0, -LIMIT_TOLERANCE, 0.0]]
    bad = [[0.1, 0.2], [0.1, math.nan, 0.0], [0.0, math.inf, 0.0], [1.1e6, 0.0, 0.0], ["x", 0, 0], [1e308, 1e308, 0.0]]
    outside = [[0.0, 2.0 + 2 * LIMIT_TOLERANCE, 0.0], [0.0, -0.1, 0.0]]
    for q in good:
        a = inputs.one_posture(q, lo, hi)
        assert a == inputs.joint_values(q, 3, NAMES)[0].tolist() and all(type(v) is float for v in a)
        limits.check("arm", table, a)  # and the limit check passes it
    for q in bad:
        assert inputs.one_posture(q, lo, hi) is None
        with pytest.raises(InputError):
            inputs.joint_values(q, 3, NAMES)
    for q in outside:
        assert inputs.one_posture(q, lo, hi) is None
        with pytest.raises(JointLimitError):
            limits.check("arm", table, inputs.joint_values(q, 3, NAMES))
    # without the limits: the bound alone
    lo0, hi0 = inputs.posture_range(3, [], LIMIT_TOLERANCE)
    assert all(inputs.one_posture(q, lo0, hi0) is not None for q in outside)
    # not plain: left to the general path, which may well accept them
    for q in (np.zeros((1, 3)), [[0.1, 0.2, 0.3]], np.array([1, 2, 3]), 0.0, [True, False, True], np.array([0.1, 0.2, 0.3], dtype=np.float32)):
        assert inputs.one_posture(q, lo, hi) is None
    # a complex scalar in a list is refused by the general path, never cut to its real part here
    assert inputs.one_posture([np.complex128(0.1 + 1j), 0.1, 0.1], lo, hi) is None


def test_direction_floats_is_bit_for_bit_the_validators_row():
    rng = np.random.default_rng(3)
    for size in (2, 3):
        for _ in range(2000):
            d = rng.standard_normal(size) * 10.0 ** rng.uniform(-6, 6)
            if rng.random() < 0.1:
                d[rng.integers(size)] = 0.0
            for given in (d, d.tolist(), tuple(d.tolist())):
                assert inputs.direction_floats(given, size) == inputs.direction(d, 1, size)[0].tolist()
    for d in ([3.0, 4.0], (1, 0), np.array([0.0, -2.0]), [1e-3, 1e-3], [1e200, 1.0], [1e308, -1e308]):
        assert inputs.direction_floats(d, 2) == inputs.direction(d, 1, 2)[0].tolist()
    for d in ([0.0, 0.0], [math.nan, 1.0], [1.0], [1e-13, 0.0], [math.inf, 1.0], [np.complex128(1 + 1j), 0.0]):
        assert inputs.direction_floats(d, 2) is None
        with pytest.raises(InputError):
            inputs.direction(d, 1, 2)


def test_moved_names_are_still_the_models():
    for name in ("MATERIALS", "workpiece", "workpiece_inverse_mass", "MAX_SPEED", "MIN_WORKPIECE_MASS", "real_array", "scalar"):
        assert getattr(impulsekit.model, name) is getattr(inputs, name)
    import impulsekit as ik

    assert ik.workpiece_inverse_mass is inputs.workpiece_inverse_mass and ik.MATERIALS is inputs.MATERIALS


def test_the_optimiser_checks_the_contact_speed_and_restitution_by_the_models_rules(human_arm):
    """One validator per quantity: the posture optimiser refuses what the model's impulse refuses, with the same line."""
    from impulsekit.optimize import Constraints, PostureOptimizer
    from impulsekit.optimize.regions import Point

    opt = PostureOptimizer(human_arm)
    for kwargs in ({"speed": 2e3}, {"speed": True}, {"restitution": 1.5}):
        with pytest.raises(InputError) as by_model:
            human_arm.impulse([0.3, 1.2, 0.0], (1, 0), **kwargs)
        with pytest.raises(InputError) as by_optimiser:
            opt.solve(Constraints(region=Point((0.5, -0.3))), starts=1, **kwargs)
        assert str(by_optimiser.value) == str(by_model.value), kwargs
