"""The KIC model against independent formulations, on seeded random serial arms.

Nothing here reuses ``modeling/symbolic/`` (kinematics, dynamics, impulse) to produce a reference value:

* spatial arms (URDF, 4 to 7 joints, revolute and prismatic, fixed joints, a massless link)
  against Pinocchio's CRBA, frame kinematics, generalized gravity, RNEA and ABA;
* planar arms (inline TOML) against a Lagrangian written directly in sympy
  (``tests/support/randomarms.py``: T = sum 1/2 m |c'|^2 + 1/2 Izz w^2, M = d^2 T / dqd^2);
* P* against the Christoffel symbols of M (exact derivatives from Pinocchio's RNEA
  derivatives or from sympy, and finite differences of the generated ``inertia``);
* the second-order KIC against finite differences and Pinocchio's classical acceleration;
* the kinetic-energy identity 1/2 qd^T I* qd = sum over bodies;
* the generated casadi functions against direct sympy evaluation of the derivation.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from tests.support import randomarms as ra
from tests.support.numerics import assert_close, christoffel, stencil

N_POSTURES = 4


# ----------------------------------------------------------------------------- fixtures


_CASES: dict[str, SimpleNamespace] = {}


def _case(case_id: str, derive_spec) -> SimpleNamespace:
    """Arm, loaded model, reference model and postures; built once per module and case."""
    if case_id not in _CASES:
        if case_id in ra.SPATIAL_CASES:
            arm = ra.spatial_arm(**ra.SPATIAL_CASES[case_id])
            model = derive_spec(arm.urdf_path(), **arm.derive_kwargs())
            ref = ra.PinocchioArm(arm)
            assert not model.planar
        else:
            arm = ra.planar_arm(**ra.PLANAR_CASES[case_id])
            model = derive_spec(arm.toml_path())
            ref = arm.lagrangian()
            assert model.planar
        assert model.n == arm.n and model.joint_types == tuple(arm.joint_types)
        qs = arm.random_q(np.random.default_rng(1000 + arm.seed), N_POSTURES)
        _CASES[case_id] = SimpleNamespace(id=case_id, arm=arm, model=model, ref=ref, qs=qs)
    return _CASES[case_id]


def _fresh(case_id: str, derive_spec, salt: int) -> SimpleNamespace:
    c = _case(case_id, derive_spec)
    return SimpleNamespace(**vars(c), rng=np.random.default_rng([c.arm.seed, salt]))


@pytest.fixture(params=sorted(ra.SPATIAL_CASES))
def spatial(request, derive_spec):
    return _fresh(request.param, derive_spec, 1)


@pytest.fixture(params=sorted(ra.PLANAR_CASES))
def planar(request, derive_spec):
    return _fresh(request.param, derive_spec, 2)


@pytest.fixture(params=sorted(ra.SPATIAL_CASES) + sorted(ra.PLANAR_CASES))
def any_arm(request, derive_spec):
    return _fresh(request.param, derive_spec, 3)


# ----------------------------------------------------------------------------- spatial arms vs Pinocchio


def test_spatial_random_arm_has_what_it_should(spatial):
    """The random URDF really exercises prismatic joints (and the model reads them as such)."""
    assert "prismatic" in spatial.model.joint_types
    assert 4 <= spatial.model.n <= 7


def test_spatial_inertia_vs_pinocchio_crba(spatial):
    for q in spatial.qs:
        assert_close(spatial.model.inertia(q), spatial.ref.inertia(q), 1e-10, f"{spatial.id} I*(q={q})")


def test_spatial_contact_position_and_jacobian_vs_pinocchio(spatial):
    for q in spatial.qs:
        assert_close(spatial.model.contact_position(q), spatial.ref.contact_position(q), 1e-10, f"{spatial.id} contact position (q={q})")
        assert_close(spatial.model.contact_jacobian(q), spatial.ref.contact_jacobian(q), 1e-10, f"{spatial.id} G (q={q})")
        assert_close(spatial.model.contact_orientation(q), spatial.ref.contact_rotation(q), 1e-10, f"{spatial.id} contact link rotation (q={q})")


def test_spatial_gravity_vs_pinocchio(spatial):
    """Our gravity is the load holding the arm still: the same sign as Pinocchio's g(q)."""
    for q in spatial.qs:
        assert_close(spatial.model.gravity(q), spatial.ref.gravity(q), 1e-10, f"{spatial.id} gravity (q={q})")


def test_spatial_inverse_dynamics_vs_rnea(spatial):
    for q in spatial.qs:
        qd, qdd = spatial.rng.normal(size=(2, spatial.arm.n))
        assert_close(spatial.model.inverse_dynamics(q, qd, qdd), spatial.ref.rnea(q, qd, qdd), 1e-10, f"{spatial.id} T (q={q}, qd={qd}, qdd={qdd})")


def test_spatial_forward_dynamics_vs_aba(spatial):
    for q in spatial.qs:
        qd, tau = spatial.rng.normal(size=(2, spatial.arm.n))
        assert_close(spatial.model.forward_dynamics(q, qd, tau), spatial.ref.aba(q, qd, tau), 1e-10, f"{spatial.id} qdd (q={q}, qd={qd}, tau={tau})")


# ----------------------------------------------------------------------------- planar arms vs a sympy Lagrangian


def test_planar_inertia_vs_lagrangian(planar):
    for q in planar.qs:
        assert_close(planar.model.inertia(q), planar.ref.inertia(q), 1e-10, f"{planar.id} I*(q={q})")


def test_planar_kinematics_gravity_dynamics_vs_lagrangian(planar):
    m, ref = planar.model, planar.ref
    for q in planar.qs:
        assert_close(m.contact_position(q), ref.contact_position(q), 1e-10, f"{planar.id} contact position (q={q})")
        assert_close(m.contact_jacobian(q), ref.contact_jacobian(q), 1e-10, f"{planar.id} G (q={q})")
        assert_close(m.body_positions(q)[1], ref.com_positions(q), 1e-10, f"{planar.id} centres of mass (q={q})")
        assert_close(m.contact_orientation(q), planar.arm.link_angles(q)[-1], 1e-12, f"{planar.id} contact link angle (q={q})")
        assert_close(m.gravity(q), ref.gravity(q), 1e-10, f"{planar.id} gravity = dV/dq (q={q})")
        qd, qdd = planar.rng.normal(size=(2, planar.arm.n))
        assert_close(m.inverse_dynamics(q, qd, qdd), ref.inverse_dynamics(q, qd, qdd), 1e-10, f"{planar.id} Euler-Lagrange T (q={q})")


# ----------------------------------------------------------------------------- P* vs Christoffel symbols


def _check_power_against(P: np.ndarray, gamma: np.ndarray, rng, what: str, rtol: float) -> None:
    n = P.shape[0]
    sym = 0.5 * (P + np.transpose(P, (0, 2, 1)))
    assert_close(sym, gamma, rtol, f"{what}: symmetric part of P* in (k, l) vs Christoffel symbols", atol=1e-14)
    for _ in range(3):
        qd = rng.normal(size=n)
        assert_close(np.einsum("jkl,k,l->j", P, qd, qd), np.einsum("jkl,k,l->j", gamma, qd, qd), rtol, f"{what}: qd^T P*_j qd (qd={qd})", atol=1e-14)


def test_inertia_power_vs_christoffel_exact(any_arm):
    """Exact dM: Pinocchio's RNEA derivatives (spatial) or sympy's derivative of the Lagrangian's M (planar)."""
    for q in any_arm.qs:
        gamma = christoffel(any_arm.ref.inertia_derivative(q))
        _check_power_against(any_arm.model.inertia_power(q), gamma, any_arm.rng, f"{any_arm.id} (q={q})", 1e-10)


def test_inertia_power_vs_christoffel_finite_differences(any_arm):
    """dM by 4th-order central differences of the generated inertia (h = 1e-3: error ~1e-11)."""
    m, n = any_arm.model, any_arm.arm.n
    for q in any_arm.qs[:2]:
        dm = np.stack([stencil(m.inertia, q, np.eye(n)[l], 1e-3) for l in range(n)], axis=-1)  # dm[j, k, l]
        _check_power_against(m.inertia_power(q), christoffel(dm), any_arm.rng, f"{any_arm.id} (q={q}, FD)", 1e-8)


def test_spatial_coriolis_vs_rnea(spatial):
    """qd^T P* qd is the velocity-product torque: rnea(q, qd, 0) - g(q)."""
    for q in spatial.qs:
        qd = spatial.rng.normal(size=spatial.arm.n)
        c = spatial.ref.rnea(q, qd, np.zeros_like(qd)) - spatial.ref.gravity(q)
        assert_close(np.einsum("jkl,k,l->j", spatial.model.inertia_power(q), qd, qd), c, 1e-10, f"{spatial.id} qd^T P* qd (q={q})")


# ----------------------------------------------------------------------------- kinetic energy identity


def test_kinetic_energy_spatial_sum_over_bodies(spatial):
    """1/2 qd^T I* qd = sum_i 1/2 m_i |v_ci|^2 + 1/2 w_i^T R_i I_i R_i^T w_i, velocities from Pinocchio frames."""
    for q in spatial.qs:
        qd = spatial.rng.normal(size=spatial.arm.n)
        ours = 0.5 * qd @ spatial.model.inertia(q) @ qd
        bodies = spatial.ref.kinetic_energy_bodies(q, qd)
        assert_close(ours, bodies, 1e-10, f"{spatial.id} kinetic energy (q={q}, qd={qd})")
        assert_close(bodies, spatial.ref.kinetic_energy(q, qd), 1e-10, f"{spatial.id} reference self-check vs computeKineticEnergy")


def test_kinetic_energy_planar_from_body_positions(planar):
    """Body velocities by differentiating the generated com positions and the link angles along qd."""
    arm, m = planar.arm, planar.model
    for q in planar.qs:
        qd = planar.rng.normal(size=arm.n)
        vc = stencil(lambda x: m.body_positions(x)[1], q, qd, 1e-3)  # (2, links)
        w = stencil(arm.link_angles, q, qd, 1e-3)  # (links,)
        bodies = sum(0.5 * lk.mass * vc[:, i] @ vc[:, i] + 0.5 * arm.izz(lk) * w[i] ** 2 for i, lk in enumerate(arm.links))
        assert_close(0.5 * qd @ m.inertia(q) @ qd, bodies, 1e-9, f"{planar.id} kinetic energy (q={q}, qd={qd})")
        assert_close(planar.ref.kinetic_energy(q, qd), bodies, 1e-9, f"{planar.id} Lagrangian self-check")


# ----------------------------------------------------------------------------- second-order KIC


def test_contact_hessian_vs_finite_differences(any_arm):
    m, n = any_arm.model, any_arm.arm.n
    for q in any_arm.qs[:2]:
        H = m.contact_hessian(q)
        assert H.shape == (m.task_dim, n, n)
        fd = np.stack([stencil(m.contact_jacobian, q, np.eye(n)[l], 1e-3) for l in range(n)], axis=-1)  # [:, k, l] = dG[:, k]/dq_l
        assert_close(H, fd, 1e-8, f"{any_arm.id} H^(v_I) vs FD of G (q={q})", atol=1e-12)
        assert_close(H, np.transpose(H, (0, 2, 1)), 1e-13, f"{any_arm.id} H^(v_I) symmetric in (k, l) (q={q})", atol=1e-15)


def test_spatial_contact_hessian_vs_pinocchio_acceleration(spatial):
    """With qdd = 0 the contact point's classical acceleration is qd^T H qd (exact, Pinocchio)."""
    for q in spatial.qs:
        qd = spatial.rng.normal(size=spatial.arm.n)
        acc = spatial.ref.contact_acceleration(q, qd, np.zeros_like(qd))
        assert_close(np.einsum("ikl,k,l->i", spatial.model.contact_hessian(q), qd, qd), acc, 1e-10, f"{spatial.id} qd^T H qd (q={q})")


# ----------------------------------------------------------------------------- I* symmetric positive definite


def test_inertia_symmetric_positive_definite(any_arm):
    m = any_arm.model
    qs = any_arm.arm.random_q(np.random.default_rng(3000 + any_arm.arm.seed), 25)
    for q in qs:
        M = m.inertia(q)
        assert_close(M, M.T, 1e-14, f"{any_arm.id} I* symmetric (q={q})")
        ev = np.linalg.eigvalsh(0.5 * (M + M.T))
        assert ev[0] > 1e-9 * ev[-1], f"{any_arm.id}: I*(q={q}) not positive definite: eigenvalues {ev}"
        np.linalg.cholesky(M)


# ----------------------------------------------------------------------------- generated casadi vs sympy


SYMPY_CASES = {
    # id: (arm, spatial?, impulse outputs by explicit substitution?); the explicit impulse of
    # a spatial arm with two revolute joints takes tens of seconds, so there the impulse
    # outputs are evaluated definition by definition instead (sympy too, 30 digits)
    "planar3": (lambda: ra.planar_arm(seed=301, n=3, prismatic=1, fixed=True), False, True),
    "spatial3_1r2p": (lambda: ra.spatial_arm(seed=302, n=3, prismatic=2, fixed=False, massless=False, tool=True), True, True),
    "spatial3_2r1p": (lambda: ra.spatial_arm(seed=303, n=3, prismatic=1, fixed=False, massless=False, tool=False), True, False),
}


def _f30(x):
    """A double as a 30-digit sympy Float (exactly the double's value)."""
    import sympy as sp

    return sp.Float(repr(float(x)), 30)


@pytest.mark.parametrize("case", sorted(SYMPY_CASES))
def test_generated_functions_vs_direct_sympy(case, derive_spec):
    """The loaded casadi functions equal the derivation's sympy expressions evaluated by sympy itself (30 digits)."""
    import sympy as sp

    from impulsekit.modeling.spec import load_spec
    from impulsekit.modeling.symbolic.kic import SymbolicArm

    make, spatial, explicit_impulse = SYMPY_CASES[case]
    arm = make()
    path, kw = (arm.urdf_path(), arm.derive_kwargs()) if spatial else (arm.toml_path(), {})
    model = derive_spec(path, **kw)
    sym = SymbolicArm(load_spec(path, **kw))
    L = sym.ladder
    exprs = {
        "inertia": L.explicit(sym.inertia_matrix()),
        "contact_jacobian": L.explicit(sym.contact_jacobian()),
        "contact_position": L.explicit(sym.contact_position()),
        "gravity": L.explicit(sym.gravity_vector()),
    }
    assert all(s in sym.q for e in exprs.values() for s in e.free_symbols), "explicit() left named definitions behind"
    imp = sym.impulse_model()
    outs = {
        "impulse": sp.Matrix([imp["impulse"]]),
        "impulse_vector": sp.Matrix(imp["impulse_vector"]),
        "velocity_jump": sp.Matrix(imp["velocity_jump"]),
    }
    if explicit_impulse:
        outs = {k: L.explicit(v) for k, v in outs.items()}
    rng = np.random.default_rng(4000 + arm.seed)
    m = model.task_dim

    ladder_values: dict = {}  # the definitions at one set of inputs, evaluated once for every output

    def ev(e, subs):
        if not explicit_impulse and any(s in L.defs for s in e.free_symbols):
            key = frozenset(subs.items())
            if key not in ladder_values:
                vals = dict(subs)  # each definition in order, in the inputs and earlier definitions only
                for s, d in L.defs.items():
                    vals[s] = d.xreplace(vals).evalf(30)
                ladder_values[key] = vals
            subs = ladder_values[key]
        out = e.xreplace(subs).evalf(30)
        return np.array(out.tolist() if isinstance(out, sp.MatrixBase) else out, dtype=float)

    for q in arm.random_q(rng, 2):
        subs = {s: _f30(v) for s, v in zip(sym.q, q)}
        assert_close(model.inertia(q), ev(exprs["inertia"], subs), 1e-12, f"{case} inertia (q={q})")
        assert_close(model.contact_jacobian(q), ev(exprs["contact_jacobian"], subs), 1e-12, f"{case} contact_jacobian (q={q})")
        assert_close(model.contact_position(q), ev(exprs["contact_position"], subs).reshape(-1), 1e-12, f"{case} contact_position (q={q})")
        assert_close(model.gravity(q), ev(exprs["gravity"], subs).reshape(-1), 1e-12, f"{case} gravity (q={q})")

        d = ra.random_unit(rng, m) * 1.3  # not unit: the model normalises the direction
        speed, e, mc = 0.7, 0.3, 1.7
        v, vc = rng.normal(size=(2, m))
        isubs = dict(subs)
        isubs.update({s: _f30(x) for s, x in zip(imp["d"], d)})
        isubs.update({s: _f30(x) for s, x in zip(imp["v"], v)})
        isubs.update({s: _f30(x) for s, x in zip(imp["vc"], vc)})
        isubs.update({imp["speed"]: _f30(speed), imp["restitution"]: _f30(e), imp["inv_mc"]: 1 / _f30(mc)})
        want = float(ev(outs["impulse"], isubs)[0, 0])
        assert math.isfinite(want) and want > 0
        got = model.impulse(q, direction=d, speed=speed, workpiece_mass=mc, restitution=e)
        assert_close(got, want, 1e-12, f"{case} impulse (q={q}, d={d})")
        fvec, dqd = model.impulse_vector(q, direction=d, velocity=v, object_velocity=vc, workpiece_mass=mc, restitution=e)
        assert_close(fvec, ev(outs["impulse_vector"], isubs).reshape(-1), 1e-12, f"{case} impulse_vector (q={q}, d={d})")
        assert_close(dqd, ev(outs["velocity_jump"], isubs).reshape(-1), 1e-12, f"{case} velocity_jump (q={q}, d={d})")
