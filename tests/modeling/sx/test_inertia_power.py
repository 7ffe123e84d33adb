"""P* and the velocity terms built in casadi (impulsekit.modeling.sx.inertia_power) against independent formulations.

* The documented body sum (DESIGN.md section 3, non-symmetric part included) evaluated from
  Pinocchio: per URDF link, frame Jacobians at its centre of mass and their derivatives
  (``getFrameJacobianTimeVariation`` with unit joint velocities), the description's inertias.
* The same body sum in casadi with the second-order KICs taken by automatic differentiation
  of the translated first-order ones (no identity ``H = z x G`` used), on serial and two-chain
  (dual_arm) models.
* The velocity terms of the generated dynamics against ``qd^T P* qd`` and Pinocchio's RNEA, and
  closed chains (bundled dual_arm, five_bar, rrr3) against Christoffel symbols of the reduced
  inertia by differences along the closure's tangent.
* The symbolic model no longer grows as n^3 (the old body sums named O(n^3) vectors).
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import impulsekit as ik
from impulsekit.assembly import Assembler
from impulsekit.modeling.spec import load_spec
from impulsekit.modeling.sx.inertia_power import inertia_power_sx, translate_terms, velocity_terms_sx
from impulsekit.modeling.sx.translate import Translator
from impulsekit.modeling.symbolic.kic import SymbolicArm
from tests.support import randomarms as ra
from tests.support.numerics import assert_close, christoffel, stencil

SPECS = Path(__file__).resolve().parents[3] / "modeling" / "specs"
CASES = dict(ra.SPATIAL_CASES, spatial8=dict(seed=104, n=8, prismatic=1, fixed=True, massless=True, tool=True))


def documented_power(ref: ra.PinocchioArm, q) -> np.ndarray:
    """P*_jkl = sum_i m_i Gc_j . Hc_kl + Gw_j . (Iw Hw_kl + Gw_k x Iw Gw_l), everything from Pinocchio and the URDF data."""
    pin, arm = ref.pin, ref.arm
    model = ref.model.copy()
    links = []
    for lk in arm.massive_links():
        body = model.getFrameId(lk.name, pin.BODY)
        fr = model.frames[body]
        at_com = fr.placement * pin.SE3(np.eye(3), np.array(lk.com, dtype=float))
        links.append((lk, body, model.addFrame(pin.Frame(f"com_{lk.name}", fr.parentJoint, body, at_com, pin.OP_FRAME))))
    data = model.createData()
    n, q = arm.n, np.asarray(q, dtype=float)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    J = {f: pin.getFrameJacobian(model, data, f, pin.LOCAL_WORLD_ALIGNED).copy() for _, _, f in links}
    H = {f: np.zeros((6, n, n)) for _, _, f in links}  # H[:, k, l] = dJ_k / dq_l
    for l in range(n):
        pin.computeJointJacobiansTimeVariation(model, data, q, np.eye(n)[l])
        for _, _, f in links:
            H[f][:, :, l] = pin.getFrameJacobianTimeVariation(model, data, f, pin.LOCAL_WORLD_ALIGNED)
    P = np.zeros((n, n, n))
    for lk, body, f in links:
        R = data.oMf[body].rotation
        Iw = R @ lk.inertia_in_link() @ R.T
        Gc, Gw, Hc, Hw = J[f][:3], J[f][3:], H[f][:3], H[f][3:]
        assert_close(Hc, np.transpose(Hc, (0, 2, 1)), 1e-12, f"reference: Hc of {lk.name} is a Hessian", atol=1e-14)
        ang = np.einsum("ab,bkl->akl", Iw, Hw) + np.cross(Gw[:, :, None], (Iw @ Gw)[:, None, :], axis=0)
        P += lk.mass * np.einsum("aj,akl->jkl", Gc, Hc) + np.einsum("aj,akl->jkl", Gw, ang)
    return P


@pytest.fixture(scope="module", params=sorted(CASES))
def spatial(request, derive_spec):
    arm = ra.spatial_arm(**CASES[request.param])
    return request.param, arm, derive_spec(arm.urdf_path(), **arm.derive_kwargs()), ra.PinocchioArm(arm)


def test_inertia_power_entries_equal_the_documented_body_sum(spatial):
    """Every entry, the part antisymmetric in (k, l) included, to 1e-10 of the largest."""
    name, arm, model, ref = spatial
    rng = np.random.default_rng(arm.seed)
    for q in arm.random_q(rng, 3):
        want = documented_power(ref, q)
        assert np.max(np.abs(want - np.transpose(want, (0, 2, 1)))) > 1e-6, "the case should exercise the non-symmetric part"
        assert_close(model.inertia_power(q), want, 1e-10, f"{name} P* (q={q})", atol=1e-14)


def test_velocity_terms_equal_rnea_and_the_contraction_of_p(spatial):
    """inverse_dynamics(q, qd, 0) - gravity = qd^T P* qd = rnea(q, qd, 0) - g(q); forward dynamics = ABA."""
    name, arm, model, ref = spatial
    rng = np.random.default_rng([arm.seed, 7])
    for q in arm.random_q(rng, 3):
        qd, qdd, tau = rng.normal(size=(3, arm.n))
        vt = model.inverse_dynamics(q, qd, np.zeros(arm.n)) - model.gravity(q)
        assert_close(vt, np.einsum("jkl,k,l->j", model.inertia_power(q), qd, qd), 1e-10, f"{name} velocity terms vs qd^T P* qd", atol=1e-13)
        assert_close(model.inverse_dynamics(q, qd, qdd), ref.rnea(q, qd, qdd), 1e-10, f"{name} inverse dynamics vs RNEA")
        assert_close(model.forward_dynamics(q, qd, tau), ref.aba(q, qd, tau), 1e-9, f"{name} forward dynamics vs ABA")


def _autodiff_power(arm: SymbolicArm, phi: ca.SX, tr: Translator) -> ca.SX:
    """The documented body sum with H^c and H^w by casadi jacobians of the translated G^c and z (brute force, O(n^4))."""
    bodies, axes = translate_terms(arm, tr)
    n = arm.n
    P = [[[0] * n for _ in range(n)] for _ in range(n)]
    for b in bodies:
        Gc = {k: b.Gc[k] for k in b.path}
        Gw = {k: axes.z[k] for k in b.path if axes.revolute[k]}
        Hc = {k: ca.jacobian(Gc[k], phi) for k in b.path}  # 3 x n: column l = dGc_k/dphi_l
        Hw = {k: ca.jacobian(Gw[k], phi) for k in Gw}
        for j in b.path:
            for k in b.path:
                for l in b.path:
                    t = b.mass * ca.dot(Gc[j], Hc[k][:, l])
                    if j in Gw and k in Gw:
                        t += ca.dot(Gw[j], b.inertia @ Hw[k][:, l] + (ca.cross(Gw[k], b.inertia @ Gw[l]) if l in Gw else 0))
                    P[j][k][l] += t
    return ca.vertcat(*[ca.horzcat(*[P[j][k][l] for k in range(n) for l in range(n)]) for j in range(n)])


@pytest.mark.parametrize("case", ["dual_arm", "spatial7", "planar4"])
def test_inertia_power_sx_equals_the_autodiff_body_sum(case):
    """Full-coordinate P* of a two-chain model (dual_arm without its reduction), a spatial and a planar arm."""
    if case in ra.SPATIAL_CASES:
        a = ra.spatial_arm(**ra.SPATIAL_CASES[case])
        spec = load_spec(a.urdf_path(), **a.derive_kwargs())
    elif case in ra.PLANAR_CASES:
        spec = load_spec(ra.planar_arm(**ra.PLANAR_CASES[case]).toml_path())
    else:
        spec = load_spec(SPECS / f"{case}.toml")
    arm = SymbolicArm(spec)
    phi, qd = ca.SX.sym("phi", arm.n), ca.SX.sym("qd", arm.n)
    tr = Translator({arm.q[i]: phi[i] for i in range(arm.n)}, arm.ladder.defs)
    bodies, axes = translate_terms(arm, tr)
    f = ca.Function("f", [phi, qd], [inertia_power_sx(bodies, axes), _autodiff_power(arm, phi, tr), velocity_terms_sx(bodies, axes, qd)])
    rng = np.random.default_rng(11)
    for _ in range(4):
        x, v = rng.uniform(-2, 2, arm.n), rng.normal(size=arm.n)
        ours, want, vt = (np.array(y) for y in f(x, v))
        assert_close(ours, want, 1e-12, f"{case}: P* vs the autodiff body sum", atol=1e-14)
        assert_close(vt.ravel(), ours.reshape(arm.n, arm.n, arm.n) @ v @ v, 1e-12, f"{case}: velocity terms vs qd^T P* qd", atol=1e-14)


@pytest.mark.parametrize("name", ["dual_arm", "five_bar", "rrr3"])
def test_closed_chain_inertia_power_and_velocity_terms(name):
    """Bundled closed chains: symmetric part of P*_aaa = Christoffel symbols of I*_aa (differences along G_a^phi); bias = qd^T P* qd."""
    m = ik.load(name)
    c = m.manifest["closure"]
    ia, ip = c["independent_index"], c["dependent_index"]
    asm = Assembler(m.function("closure"), ia, ip, c["reference"])
    rng = np.random.default_rng(3)
    qa = np.array(c["reference"])[ia] + rng.normal(scale=0.05, size=(6, len(ia)))
    a = asm.assemble(qa)
    postures = a.joints[a.assembled & ~a.singular][:3]
    assert len(postures) >= 2
    inertia, kic, power = m.function("inertia"), m.function("joint_kic"), m.function("inertia_power")
    inv, grav = m.function("inverse_dynamics"), m.function("gravity")
    na = len(ia)
    for phi in postures:
        G = np.array(kic(phi)[0])
        dm = np.stack([stencil(lambda x: np.array(inertia(x)), phi, G[:, l], 1e-4) for l in range(na)], axis=-1)
        P = np.array(power(phi)).reshape(na, na, na)
        assert_close(0.5 * (P + np.transpose(P, (0, 2, 1))), christoffel(dm), 1e-7, f"{name}: P*_aaa vs Christoffel (phi={phi})", atol=1e-9)
        qd = rng.normal(size=na)
        vt = np.array(inv(phi, qd, np.zeros(na))).ravel() - np.array(grav(phi)).ravel()
        assert_close(vt, P @ qd @ qd, 1e-10, f"{name}: reduced velocity terms vs qd^T P*_aaa qd", atol=1e-13)


def test_symbolic_model_grows_at_most_quadratically():
    """The sympy model names O(n^2) definitions: the old body sums named each body's H and P* vectors (O(n^3))."""
    sizes = {}
    for n in (4, 8):
        a = ra.spatial_arm(7, n=n)
        sizes[n] = len(SymbolicArm(load_spec(a.urdf_path(), **a.derive_kwargs())).ladder.defs)
    assert sizes[8] / sizes[4] < 3.0, f"ladder definitions {sizes}: grew as n^{np.log2(sizes[8] / sizes[4]):.2f}"
