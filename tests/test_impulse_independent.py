"""The runtime impulse against independent formulations, on seeded random arms.

* A direct Lagrange-multiplier impact solve (a KKT system in numpy) with I* and G taken from
  Pinocchio (spatial arms) or from the sympy Lagrangian (planar arms), never from the model:
  the arm's joint velocities, the workpiece as an extra 1-DOF body of mass M_c moving along n
  (none for a rigid wall), the impulse magnitude lambda along n, and Newton's impact law
  n^T (v_arm+ - v_chip+) = -e n^T (v_arm- - v_chip-).
* Invariance: rotating and shifting the whole problem (the chain's base and the direction)
  leaves the impulse unchanged.
* The rigid-wall singular posture of the human arm, and batch == loop evaluation.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from tests.support import randomarms as ra
from tests.support.numerics import assert_close

RESTITUTIONS = (0.0, 0.4, 1.0)
WORKPIECE_MASSES = (0.35, 2.0, math.inf)


def kkt_impact(inertia, jac, n, qd, object_speed, workpiece_mass, restitution):
    """Solve the frictionless rigid impact by Lagrange multipliers.

    Unknowns: joint velocity jump dqd (n_q), workpiece velocity jump dg (along n; absent for
    a wall) and lambda, the impulse on the arm along n (the workpiece receives -lambda n).

        I* dqd            - G^T n lambda = 0          (arm momentum)
              M_c dg      +       lambda = 0          (workpiece momentum)
        n^T G dqd - dg                   = -(1+e) n^T (G qd - v_c)   (impact law)

    Returns (lambda, dqd, dg).
    """
    nq = inertia.shape[0]
    w = jac.T @ n
    approach = n @ (jac @ qd) - object_speed
    if math.isinf(workpiece_mass):
        A = np.zeros((nq + 1, nq + 1))
        A[:nq, :nq] = inertia
        A[:nq, nq] = -w
        A[nq, :nq] = w
        b = np.zeros(nq + 1)
        b[nq] = -(1 + restitution) * approach
        x = np.linalg.solve(A, b)
        return x[nq], x[:nq], 0.0
    A = np.zeros((nq + 2, nq + 2))
    A[:nq, :nq] = inertia
    A[:nq, nq + 1] = -w
    A[nq, nq] = workpiece_mass
    A[nq, nq + 1] = 1.0
    A[nq + 1, :nq] = w
    A[nq + 1, nq] = -1.0
    b = np.zeros(nq + 2)
    b[nq + 1] = -(1 + restitution) * approach
    x = np.linalg.solve(A, b)
    return x[nq + 1], x[:nq], x[nq]


# ----------------------------------------------------------------------------- cases

IMPACT_CASES = ["spatial4", "spatial6", "planar4", "planar5"]
_CASES: dict[str, SimpleNamespace] = {}


@pytest.fixture(params=IMPACT_CASES)
def case(request, derive_spec):
    cid = request.param
    if cid not in _CASES:
        if cid in ra.SPATIAL_CASES:
            arm = ra.spatial_arm(**ra.SPATIAL_CASES[cid])
            model = derive_spec(arm.urdf_path(), **arm.derive_kwargs())
            pinarm = ra.PinocchioArm(arm)
            ref = SimpleNamespace(inertia=pinarm.inertia, contact_jacobian=pinarm.contact_jacobian)
        else:
            arm = ra.planar_arm(**ra.PLANAR_CASES[cid])
            model = derive_spec(arm.toml_path())
            ref = arm.lagrangian()
        _CASES[cid] = SimpleNamespace(id=cid, arm=arm, model=model, ref=ref)
    c = _CASES[cid]
    return SimpleNamespace(**vars(c), rng=np.random.default_rng([c.arm.seed, 7]))


# ----------------------------------------------------------------------------- impulse vs KKT


def test_reference_agrees_with_model_inputs(case):
    """Sanity: the independent I* and G (from Pinocchio or the Lagrangian) are the model's, to 1e-10."""
    for q in case.arm.random_q(case.rng, 2):
        assert_close(case.model.inertia(q), case.ref.inertia(q), 1e-10, f"{case.id} I*")
        assert_close(case.model.contact_jacobian(q), case.ref.contact_jacobian(q), 1e-10, f"{case.id} G")


@pytest.mark.parametrize("restitution", RESTITUTIONS)
@pytest.mark.parametrize("workpiece_mass", WORKPIECE_MASSES)
def test_impulse_magnitude_vs_kkt(case, workpiece_mass, restitution):
    """model.impulse (v_I = speed n, workpiece at rest) equals |lambda| of the impact solve."""
    m = case.model
    for q in case.arm.random_q(case.rng, 3):
        n = ra.random_unit(case.rng, m.task_dim)
        I, G = case.ref.inertia(q), case.ref.contact_jacobian(q)
        speed = float(case.rng.uniform(0.1, 1.5))
        # any joint velocity whose contact velocity has normal component `speed`
        qd = np.linalg.lstsq(G, speed * n, rcond=None)[0]
        lam, dqd, dg = kkt_impact(I, G, n, qd, 0.0, workpiece_mass, restitution)
        assert lam < 0, "the arm is pushed back (against n) when it strikes along n"
        got = m.impulse(q, direction=n, speed=speed, workpiece_mass=workpiece_mass, restitution=restitution)
        assert_close(got, abs(lam), 1e-9, f"{case.id} F_imp (q={q}, n={n}, M_c={workpiece_mass}, e={restitution})")
        rep = m.impulse_report(q, direction=n, speed=speed, workpiece_mass=workpiece_mass, restitution=restitution)
        assert not rep.singular
        assert_close(rep.impulse_vector, lam * n, 1e-9, f"{case.id} report impulse vector F~_I = lambda n", atol=1e-14)
        assert_close(rep.velocity_jump, dqd, 1e-9, f"{case.id} report velocity jump", atol=1e-14)
        # effective mass along n from the KKT's own I*, G
        meff = 1.0 / (n @ G @ np.linalg.solve(I, G.T @ n))
        assert_close(rep.effective_mass, meff, 1e-9, f"{case.id} effective mass")


@pytest.mark.parametrize("restitution", RESTITUTIONS)
@pytest.mark.parametrize("workpiece_mass", WORKPIECE_MASSES)
def test_impulse_vector_and_velocity_jump_vs_kkt(case, workpiece_mass, restitution):
    """model.impulse_vector for a general contact velocity and a moving workpiece."""
    m = case.model
    for q in case.arm.random_q(case.rng, 3):
        n = ra.random_unit(case.rng, m.task_dim)
        I, G = case.ref.inertia(q), case.ref.contact_jacobian(q)
        qd = case.rng.normal(size=case.arm.n)
        v = G @ qd
        vc = case.rng.normal(scale=0.3, size=m.task_dim)
        lam, dqd, dg = kkt_impact(I, G, n, qd, n @ vc, workpiece_mass, restitution)
        fvec, jump = m.impulse_vector(q, direction=2.5 * n, velocity=v, object_velocity=vc, workpiece_mass=workpiece_mass, restitution=restitution)
        what = f"{case.id} (q={q}, n={n}, M_c={workpiece_mass}, e={restitution})"
        assert_close(fvec, lam * n, 1e-9, f"{what}: F~_I", atol=1e-14)
        assert_close(jump, dqd, 1e-9, f"{what}: joint velocity jump", atol=1e-14)
        # the restitution law holds with the model's own jump, and momentum balances
        rel_before = n @ v - n @ vc
        rel_after = n @ (G @ (qd + jump)) - (n @ vc + (0.0 if math.isinf(workpiece_mass) else -(fvec @ n) / workpiece_mass))
        assert_close(rel_after, -restitution * rel_before, 1e-9, f"{what}: n^T(v+ - vc+) = -e n^T(v- - vc-)", atol=1e-12)
        if restitution == 1.0 and not math.isinf(workpiece_mass):
            # elastic impact: kinetic energy of arm + workpiece is conserved
            gamma = n @ vc
            before = 0.5 * qd @ I @ qd + 0.5 * workpiece_mass * gamma**2
            after = 0.5 * (qd + jump) @ I @ (qd + jump) + 0.5 * workpiece_mass * (gamma + dg) ** 2
            assert_close(after, before, 1e-9, f"{what}: elastic impact conserves energy")


# ----------------------------------------------------------------------------- invariance under a rigid motion


def _placed_spec(arm: ra.SpatialArm, name: str, xyz, rpy) -> str:
    urdf = arm.urdf_path()
    vec = lambda v: "[" + ", ".join(repr(float(x)) for x in v) + "]"  # noqa: E731
    text = "\n".join([
        f'name = "{name}"',
        "",
        "[[chain]]",
        'name = "arm"',
        f'urdf = "{urdf.name}"',
        f"base = {{ xyz = {vec(xyz)}, rpy = {vec(rpy)} }}",
        "",
        "[contact]",
        'chain = "arm"',
        f'link = "{arm.contact_link}"',
        f"xyz = {vec(arm.contact_xyz)}",
        "",
    ])
    return str(ra.write(text, ".toml", stem=name))  # beside the URDF: the path is relative


def test_impulse_invariant_under_rotating_the_whole_problem(derive_spec):
    arm = ra.spatial_arm(**ra.SPATIAL_CASES["spatial4"])
    rng = np.random.default_rng(55)
    xyz_a, rpy_a = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    xyz_b, rpy_b = rng.uniform(-1, 1, 3), rng.uniform(-math.pi, math.pi, 3)
    a = derive_spec(_placed_spec(arm, "placed_a", xyz_a, rpy_a))
    b = derive_spec(_placed_spec(arm, "placed_b", xyz_b, rpy_b))
    R = ra.rpy_matrix(rpy_b)  # base b relative to base a (= the world of the URDF spec)
    for q in arm.random_q(rng, 4):
        # the rotation really moves the problem: the contact point and G change
        xa, xb = a.contact_position(q), b.contact_position(q)
        assert_close(xb, R @ xa + xyz_b, 1e-10, "contact position of the moved chain")
        assert_close(b.contact_jacobian(q), R @ a.contact_jacobian(q), 1e-10, "G of the moved chain")
        assert np.linalg.norm(b.contact_jacobian(q) - a.contact_jacobian(q)) > 1e-3
        assert_close(b.inertia(q), a.inertia(q), 1e-10, "I* is independent of the base placement")
        for mc, e in ((math.inf, 0.0), (0.35, 0.5), (3.0, 1.0)):
            n = ra.random_unit(rng)
            fa = a.impulse(q, direction=n, speed=0.6, workpiece_mass=mc, restitution=e)
            fb = b.impulse(q, direction=R @ n, speed=0.6, workpiece_mass=mc, restitution=e)
            assert_close(fb, fa, 1e-10, f"impulse under rotation (q={q}, n={n}, M_c={mc}, e={e})")
            # a direction that is not rotated along gives a different impulse: the test can tell
            fwrong = b.impulse(q, direction=n, speed=0.6, workpiece_mass=mc, restitution=e)
            assert abs(fwrong - fa) > 1e-6 * fa
            va, vc = rng.normal(size=(2, 3))
            Fa, ja = a.impulse_vector(q, direction=n, velocity=va, object_velocity=vc, workpiece_mass=mc, restitution=e)
            Fb, jb = b.impulse_vector(q, direction=R @ n, velocity=R @ va, object_velocity=R @ vc, workpiece_mass=mc, restitution=e)
            assert_close(Fb, R @ Fa, 1e-10, "impulse vector rotates with the problem", atol=1e-14)
            assert_close(jb, ja, 1e-10, "joint velocity jump is invariant", atol=1e-14)


# ----------------------------------------------------------------------------- the wall at a singular posture


@pytest.mark.parametrize("restitution", (0.0, 0.5))
def test_wall_at_singular_posture_human_arm(human_arm, restitution):
    """Arm stretched along x (q = 0) striking along x: it cannot move along n.

    Against a rigid wall the rigid model has no finite answer (inf plus a flag); with a
    workpiece of 0.35 kg the arm is immovable along n, so the workpiece alone takes the
    blow: (1 + e) * speed * M_c.
    """
    q, n, speed = [0.0, 0.0, 0.0], (1.0, 0.0), 0.6
    G = human_arm.contact_jacobian(q)
    assert np.allclose(G[0], 0.0, atol=1e-12), "q = 0 must be the stretched (singular along x) posture"
    rep = human_arm.impulse_report(q, direction=n, speed=speed, workpiece_mass=math.inf, restitution=restitution)
    assert rep.singular is True
    assert rep.impulse == math.inf
    assert human_arm.impulse(q, direction=n, speed=speed, workpiece_mass=math.inf, restitution=restitution) == math.inf
    assert rep.effective_mass == math.inf
    soft = human_arm.impulse_report(q, direction=n, speed=speed, workpiece_mass=0.35, restitution=restitution)
    assert bool(soft.singular)
    assert math.isfinite(soft.impulse)
    assert soft.impulse == pytest.approx((1 + restitution) * speed * 0.35, rel=1e-12)
    assert human_arm.impulse(q, direction=n, speed=speed, workpiece_mass=0.35, restitution=restitution) == pytest.approx(
        (1 + restitution) * speed * 0.35, rel=1e-12
    )
    # the same posture along y is not singular: the arm can swing up
    up = human_arm.impulse_report(q, direction=(0.0, 1.0), speed=speed, workpiece_mass=math.inf, restitution=restitution)
    assert not bool(up.singular) and math.isfinite(up.impulse) and up.impulse > 0


# ----------------------------------------------------------------------------- batch == loop


@pytest.fixture(params=["human_arm", "spatial6", "planar5"])
def batch_model(request, derive_spec, human_arm):
    if request.param == "human_arm":
        rng = np.random.default_rng(9)
        return human_arm, rng.uniform(human_arm.limits[:, 0], human_arm.limits[:, 1], size=(11, 3))
    if request.param in ra.SPATIAL_CASES:
        arm = ra.spatial_arm(**ra.SPATIAL_CASES[request.param])
        model = derive_spec(arm.urdf_path(), **arm.derive_kwargs())
    else:
        arm = ra.planar_arm(**ra.PLANAR_CASES[request.param])
        model = derive_spec(arm.toml_path())
    return model, arm.random_q(np.random.default_rng(10), 11)


BATCH_QUANTITIES = ["inertia", "contact_jacobian", "inertia_power", "contact_hessian", "gravity", "contact_position"]


@pytest.mark.parametrize("quantity", BATCH_QUANTITIES)
def test_batch_quantity_equals_loop(batch_model, quantity):
    """An (N, n) batch gives, row by row, what N single-posture calls give."""
    model, qs = batch_model
    f = getattr(model, quantity)
    batch = f(qs)
    single = [f(q) for q in qs]
    assert batch.shape == (len(qs),) + single[0].shape, f"batch {quantity}: shape {batch.shape}"
    bad = [i for i in range(len(qs)) if not np.allclose(batch[i], single[i], rtol=1e-14, atol=1e-14 * np.max(np.abs(single[i])))]
    assert not bad, (
        f"batch {quantity} differs from the single-posture values at rows {bad} of {len(qs)};"
        f" row {bad[0]}:\nbatch\n{batch[bad[0]]}\nsingle\n{single[bad[0]]}"
    )
    # the rows really differ (a batch repeating one posture would pass the loop only by luck)
    assert np.ptp(batch.reshape(len(qs), -1), axis=0).max() > 0


def test_batch_impulse_equals_loop(batch_model):
    model, qs = batch_model
    rng = np.random.default_rng(11)
    dirs = rng.normal(size=(len(qs), model.task_dim))
    one = dirs[0]
    imp_rows = model.impulse(qs, direction=dirs, speed=0.6, workpiece_mass=0.7, restitution=0.2)
    imp_one = model.impulse(qs, direction=one, speed=0.6, workpiece_mass=math.inf)
    assert np.shape(imp_rows) == (len(qs),) and np.shape(imp_one) == (len(qs),)
    for i, q in enumerate(qs):
        assert_close(imp_rows[i], model.impulse(q, direction=dirs[i], speed=0.6, workpiece_mass=0.7, restitution=0.2), 1e-14, f"batch impulse row {i}")
        assert_close(imp_one[i], model.impulse(q, direction=one, speed=0.6, workpiece_mass=math.inf), 1e-14, f"batch impulse (broadcast direction) row {i}")
    assert np.ptp(imp_rows) > 0
    # the vector outputs of a batch report, too
    rep = model.impulse_report(qs, direction=dirs, speed=0.6, workpiece_mass=0.7, restitution=0.2)
    for i, q in enumerate(qs):
        one_rep = model.impulse_report(q, direction=dirs[i], speed=0.6, workpiece_mass=0.7, restitution=0.2)
        assert_close(rep.impulse_vector[i], one_rep.impulse_vector, 1e-14, f"batch impulse vector row {i}", atol=1e-300)
        assert_close(rep.velocity_jump[i], one_rep.velocity_jump, 1e-14, f"batch velocity jump row {i}", atol=1e-300)


def test_batch_larger_than_one_chunk(human_arm):
    """A batch spanning two mapped chunks (the last one padded) still matches posture by posture."""
    from impulsekit.batch import CHUNK

    rng = np.random.default_rng(12)
    N = CHUNK + 5
    qs = rng.uniform(human_arm.limits[:, 0], human_arm.limits[:, 1], size=(N, 3))
    dirs = rng.normal(size=(N, 2))
    imp = human_arm.impulse(qs, direction=dirs, speed=0.6, workpiece_mass=0.35)
    assert imp.shape == (N,)
    rows = [0, 1, CHUNK - 1, CHUNK, CHUNK + 1, N - 1]
    for i in rows:
        assert_close(imp[i], human_arm.impulse(qs[i], direction=dirs[i], speed=0.6, workpiece_mass=0.35), 1e-14, f"impulse row {i}")
    jac = human_arm.contact_jacobian(qs)
    assert jac.shape == (N, 2, 3)
    for i in rows:
        assert_close(jac[i], human_arm.contact_jacobian(qs[i]), 1e-14, f"contact_jacobian row {i} of a {N}-posture batch")
