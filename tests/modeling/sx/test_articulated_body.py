"""The body-frame recursion (impulsekit.modeling.sx.articulated_body) against Pinocchio and the world-axes recursion.

* Pinocchio's ``n^T J M^-1 J^T n`` (crba, contact frame Jacobian) on seeded random spatial
  chains of 3 to 20 joints (random origins, rpy and axes, prismatic and fixed joints, a
  massless link, a contact on a middle link), on an axis-aligned arm whose rpy are multiples
  of pi/2 (the UR5-like case: the placement's zeros and ones taken exactly) and on a tree
  (a torso with two arms).
* The world-axes recursion of :mod:`impulsekit.modeling.sx.articulated_world` (the former form) on the
  same chains, and a brute-force 6x6 transform ``X^T I X`` (numpy) for every constant step.
* The instruction count: the body frames must stay well below the world-axes form.
"""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest

from impulsekit.modeling.spec import load_spec
from impulsekit.modeling.sx import articulated_body as articulated_local
from impulsekit.modeling.sx import articulated_world as articulated
from impulsekit.modeling.sx import spatial_algebra
from impulsekit.modeling.sx.translate import Translator
from impulsekit.modeling.symbolic.kinematics import ArmKinematics
from tests.support import randomarms as ra
from tests.support import treearms

pin = pytest.importorskip("pinocchio")
TOL = 1e-10


def _functions(kin: ArmKinematics) -> tuple[ca.Function, ca.Function]:
    q, d = ca.SX.sym("q", kin.n), ca.SX.sym("d", 3)
    tr = Translator({kin.q[i]: q[i] for i in range(kin.n)}, kin.ladder.defs)
    local = ca.Function("local", [q, d], [articulated_local.local_mobility(kin, tr, d)], {"cse": True})
    world = ca.Function("world", [q, d], [articulated.articulated_impulse(kin, tr, d, response=False).mobility], {"cse": True})
    return local, world


def _pin_mobility(model, fid, q, d) -> float:
    data = model.createData()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
    return float(d @ J @ np.linalg.solve(M, J.T @ d)) / float(d @ d)


def _aligned(arm: ra.SpatialArm, rng: np.random.Generator) -> ra.SpatialArm:
    """The arm with every rpy a multiple of pi/2 and every axis +-x, +-y or +-z (as UR-type URDFs write them)."""
    joints = []
    for j in arm.joints:
        rpy = tuple(float(v) for v in rng.integers(-2, 3, size=3) * (math.pi / 2))
        axis = tuple(float(v) for v in np.eye(3)[rng.integers(0, 3)] * rng.choice([-1.0, 1.0]))
        joints.append(dataclasses.replace(j, rpy=rpy, axis=axis if j.type != "fixed" else j.axis))
    return dataclasses.replace(arm, joints=joints)


SPATIAL = {
    # id: (spatial_arm keywords, contact link override or None, postures)
    "n3": (dict(seed=551, n=3, prismatic=1, fixed=True, massless=True, tool=True), None, 3),
    "n6": (dict(seed=552, n=6, prismatic=1, fixed=True, massless=True, tool=True), None, 3),
    "n7_mid_contact": (dict(seed=553, n=7, prismatic=2, fixed=True, massless=True, tool=True), "link4", 2),
    "n12": (dict(seed=554, n=12, prismatic=3, fixed=True, massless=True, tool=False), None, 2),
    "n20": (dict(seed=555, n=20, prismatic=4, fixed=True, massless=True, tool=True), None, 1),
    "n6_aligned": (dict(seed=556, n=6, prismatic=1, fixed=True, massless=False, tool=True), None, 3),
}


@pytest.mark.parametrize("case", sorted(SPATIAL))
def test_mobility_matches_pinocchio_and_the_world_axes_recursion(case):
    """Random spatial chains, 3 to 20 joints (and an axis-aligned one): the body-frame mobility against Pinocchio and the former form, 1e-10."""
    kw, contact_link, count = SPATIAL[case]
    arm = ra.spatial_arm(**kw)
    rng = np.random.default_rng(kw["seed"])
    if case.endswith("aligned"):
        arm = _aligned(arm, rng)
    spec = load_spec(arm.urdf_path(), **arm.derive_kwargs())
    if contact_link is not None:  # the whole chain, the contact on a middle link: bodies outboard add inertia, no force
        arm = dataclasses.replace(arm, contact_link=contact_link)
        spec = dataclasses.replace(spec, contact=dataclasses.replace(spec.contact, link=contact_link))
    kin = ArmKinematics(spec)
    assert articulated_local.local_applies(kin)
    local, world = _functions(kin)
    model, fid = arm.pinocchio()
    for q in arm.random_q(rng, count):
        d = rng.normal(size=3)
        want = _pin_mobility(model, fid, q, d)
        got, former = float(local(q, d)), float(world(q, d))
        assert abs(got - want) <= TOL * abs(want), f"{case}: {got!r} vs Pinocchio {want!r}"
        assert abs(got - former) <= TOL * abs(former), f"{case}: {got!r} vs the world-axes recursion {former!r}"


def test_axis_aligned_placements_take_exact_zeros():
    """An arm of pi/2 rpy and coordinate axes: between bodies every rotation step has exact 0 and +-1 entries."""
    arm = _aligned(ra.spatial_arm(seed=556, n=6, prismatic=1, fixed=True, massless=False, tool=True), np.random.default_rng(556))
    kin = ArmKinematics(load_spec(arm.urdf_path(), **arm.derive_kwargs()))
    bodies, _, _ = articulated_local._layout(kin, 0)
    for body in bodies.values():
        for kind, v in body.steps if body.anchor is not None else ():  # the base's step is world -> joint
            if kind == "rot":
                assert all(x in (0.0, 1.0, -1.0) for row in v for x in row), v


def test_tree_mobility_matches_pinocchio():
    """A torso with two arms on its chest (the contact on one arm, the other arm's inertia on the shared joints): against Pinocchio."""
    arms = treearms.torso_arms(3)
    spec = load_spec(arms.toml_path())
    kin = ArmKinematics(spec)
    local, world = _functions(kin)
    model, order = arms.pinocchio()
    fid = model.getFrameId("contact")
    rng = np.random.default_rng(31)
    for _ in range(3):
        q = rng.uniform(-2.0, 2.0, kin.n)
        qp = np.zeros(model.nq)
        qp[order] = q
        d = rng.normal(size=3)
        want = _pin_mobility(model, fid, qp, d)
        got = float(local(q, d))
        assert abs(got - want) <= TOL * abs(want)
        assert abs(got - float(world(q, d))) <= TOL * abs(want)


def _spatial_transform(rot: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Featherstone's motion transform from parent to child coordinates (child axes ``rot`` in the parent, origin r)."""
    e = rot.T
    rx = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
    x = np.zeros((6, 6))
    x[:3, :3] = e
    x[3:, 3:] = e
    x[3:, :3] = -e @ rx
    return x


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_constant_steps_are_the_spatial_transform(seed):
    """A random child joint frame: the steps (DH form or general) applied to a random inertia and force equal X^T I X and X^-T f."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(6, 6))
    inertia = a @ a.T
    force = rng.normal(size=6)
    alpha, theta0, dx, dz = rng.uniform(-3, 3, size=4)
    ca_, sa, ct, st = math.cos(alpha), math.sin(alpha), math.cos(theta0), math.sin(theta0)
    rot = np.array([[1, 0, 0], [0, ca_, -sa], [0, sa, ca_]]) @ np.array([[ct, -st, 0], [st, ct, 0], [0, 0, 1]])
    shift = dx * np.eye(3)[0] + dz * rot[:, 2]
    for general in (False, True):
        if general:  # off the DH form: a general rotation and shift
            rot = ra.random_rotation(rng)
            shift = rng.normal(size=3)
        t = np.eye(4)
        t[:3, :3], t[:3, 3] = rot, shift
        for revolute in (True, False):
            th, steps = articulated_local._steps(t, revolute)
            # the DH form: rotations about x (and z), one shift with no y component; otherwise a general rotation
            assert any(kind == "rot" for kind, _ in steps) == general, steps
            if not general:
                assert all(v[1] == 0.0 for kind, v in steps if kind == "shift"), steps
            # the child frame as the steps see it: revolute joints carry theta0 in their angle
            c, s = math.cos(th), math.sin(th)
            child = rot @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]]) if revolute else rot
            x = _spatial_transform(child, shift)
            ia, fa = inertia.tolist(), force.tolist()
            for step in steps:
                ia, fa = spatial_algebra._apply(ia, fa, step)
            np.testing.assert_allclose(np.array(ia, dtype=float), x.T @ inertia @ x, rtol=0, atol=1e-12)
            np.testing.assert_allclose(np.array(fa, dtype=float), x.T @ force, rtol=0, atol=1e-12)


def test_body_frames_cut_the_instructions_at_six_and_seven_joints():
    """The mobility's casadi instructions (cse, its own sine and cosine included) are at most 0.7 times the world-axes form's at 6 and 7 joints."""
    for n in (6, 7):
        arm = ra.spatial_arm(seed=1400 + n, n=n)
        kin = ArmKinematics(load_spec(arm.urdf_path(), **arm.derive_kwargs()))
        local, world = _functions(kin)
        assert local.n_instructions() <= 0.7 * world.n_instructions(), (n, local.n_instructions(), world.n_instructions())
        assert not any(local.instruction_id(k) in (ca.OP_SIN, ca.OP_COS) for k in range(local.n_instructions()))


def test_sincos_matches_libm():
    """The branch-free sine and cosine against numpy's (libm) on a fine grid, wide random angles and the reduction's edges, 1e-15 absolute."""
    x = ca.SX.sym("x")
    c, s = spatial_algebra.sincos(x)
    f = ca.Function("sincos", [x], [c, s])
    k = np.arange(-40, 41)
    xs = np.concatenate([
        np.linspace(-20.0, 20.0, 40001),
        np.random.default_rng(5).uniform(-1e5, 1e5, 20000),
        k * (np.pi / 2), (2 * k + 1) * np.pi, np.nextafter((2 * k + 1) * np.pi, np.inf), [0.0, -0.0, 1e-300, 6e6, -6e6],
    ])  # fmt: skip
    got_c, got_s = (np.array(v).ravel() for v in f.map(xs.size)(xs))
    assert np.max(np.abs(got_c - np.cos(xs))) <= 1e-15
    assert np.max(np.abs(got_s - np.sin(xs))) <= 1e-15
    assert np.all(np.isnan(np.array(f.map(3)(np.array([np.inf, -np.inf, np.nan]))).ravel()))  # as libm: no number for no angle


def test_sincos_derivatives_are_cosine_and_sine():
    """casadi's derivatives of the pair are (-sin, cos) and (-cos, -sin) to 1e-15: the reduction's integer must not be differentiated.

    (A rounding by adding and subtracting 1.5 2^52 was differentiated as x / pi: the reduced
    angle then had a zero derivative and IPOPT, given the impulse's gradient, stopped elsewhere.)
    """
    x = ca.SX.sym("x")
    c, s = spatial_algebra.sincos(x)
    jac = ca.Function("derivatives", [x], [ca.jacobian(ca.vertcat(c, s), x), ca.hessian(s, x)[0]])
    xs = np.concatenate([np.linspace(-20.0, 20.0, 4001), np.random.default_rng(6).uniform(-1e4, 1e4, 2000)])
    d1, d2 = (np.array(v) for v in jac.map(xs.size)(xs))
    np.testing.assert_allclose(d1[0], -np.sin(xs), rtol=0, atol=1e-15)
    np.testing.assert_allclose(d1[1], np.cos(xs), rtol=0, atol=1e-15)
    np.testing.assert_allclose(d2.ravel(), -np.sin(xs), rtol=0, atol=1e-14)


def test_three_part_pi():
    """PI_1 + PI_2 + PI_3 is pi to 1e-30, and PI_1, PI_2 have at most 33 significant bits (k * PI_i exact for |k| < 2^20)."""
    import mpmath

    mpmath.mp.prec = 200
    total = mpmath.mpf(spatial_algebra.PI_1) + mpmath.mpf(spatial_algebra.PI_2) + mpmath.mpf(spatial_algebra.PI_3)
    assert abs(total - mpmath.pi) < 1e-30
    for part in (spatial_algebra.PI_1, spatial_algebra.PI_2):
        mantissa = int(math.frexp(part)[0] * 2**53)
        assert mantissa % 2**20 == 0, part


def test_not_for_planar_or_mimic_models():
    """Planar models keep their own recursion; the body-frame form refuses them."""
    arm = ra.planar_arm(622, n=4, prismatic=1, fixed=True)
    kin = ArmKinematics(load_spec(arm.toml_path()))
    assert not articulated_local.local_applies(kin)
    q, d = ca.SX.sym("q", kin.n), ca.SX.sym("d", 2)
    tr = Translator({kin.q[i]: q[i] for i in range(kin.n)}, kin.ladder.defs)
    with pytest.raises(ValueError, match="spatial"):
        articulated_local.local_mobility(kin, tr, d)


def test_derive_chooses_it_and_is_deterministic():
    """build_functions of a spatial arm: impulse and effective_mass take the body-frame form, byte-identical on a second build."""
    from impulsekit.modeling.sx.functions import build_functions
    from impulsekit.modeling.symbolic.kic import SymbolicArm

    arm = ra.spatial_arm(seed=557, n=4, prismatic=1, fixed=True, massless=True, tool=True)
    spec = load_spec(arm.urdf_path(), **arm.derive_kwargs())
    first, second = build_functions(SymbolicArm(spec)), build_functions(SymbolicArm(spec))
    for name in articulated.LOCAL_FUNCTIONS:
        assert first[name][1]["form"] == articulated_local.FORM_LOCAL, name
        assert first[name][0].serialize() == second[name][0].serialize(), name
    model, fid = arm.pinocchio()
    q, d = arm.random_q(np.random.default_rng(7)), np.array([0.3, -0.5, 0.8])
    want = _pin_mobility(model, fid, q, d)
    mob = float(first["effective_mass"][0](q, d)[1])
    assert abs(mob - want) <= TOL * want
