"""Closed chains' internal impulses (issue 13) against a Lagrange-multiplier impact solve on Pinocchio's full model.

The reference is written here from Pinocchio's full-coordinate model of the spec's chains
(tests/support/pinspec.py): the joint-space inertia M, the contact Jacobian J and the closure
Jacobian A = J_a - J_b of the frames each closure joins; the impact solve
``[M -A^T -J^T n; A 0 0; n^T J 0 1/M_c] [dphi'; Lambda; f] = [0; 0; -(1+e) v.n]`` gives the
closure impulses Lambda (on frame a; frame b receives -Lambda) and the contact impulse f n;
Pinocchio's Newton-Euler pass with a = dphi', v = 0, no gravity and those impulses as
external forces gives in data.f[j] the impulse joint j transmits to the bodies outboard.
"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

import impulsekit as ik
from tests.support.numerics import impact_solve
from tests.support.pinspec import SpecModel

pin = pytest.importorskip("pinocchio")

SPECS = __import__("pathlib").Path(__file__).resolve().parents[2] / "modeling" / "specs"


def closure_jacobian(sm: SpecModel, data: dict, trans: list[int], rot: list[int]) -> np.ndarray:
    rows = []
    for i, cl in enumerate(data.get("closure", [])):
        d = sm.jacobian(f"closure{i}a") - sm.jacobian(f"closure{i}b")
        rows += [d[r] for r in trans] + ([d[3 + r] for r in rot] if cl["type"] == "weld" else [])
    return np.array(rows)


def lifted(v: np.ndarray, rows: list[int]) -> np.ndarray:
    out = np.zeros(3)
    out[rows] = v
    return out


@pytest.mark.parametrize("name", ["five_bar", "dual_arm", "rrr3"])
def test_internal_impulses_equal_the_lagrange_multiplier_solve(name):
    """Every joint's reaction and the closure impulses, to 1e-9; then Newton's third law across the closure."""
    model = ik.load(name)
    data = tomllib.loads((SPECS / f"{name}.toml").read_text())
    sm = SpecModel(data)
    assert sm.joints == list(model.joints)
    sm.model.gravity.linear[:] = 0.0
    trans, rot = [0, 1], [2]
    ref = np.array(model.manifest["closure"]["reference"])
    rng = np.random.default_rng(21)
    chains = [c["name"] for c in data["chain"]]
    first = [model.joints.index(f"{c['name']}/{c['link'][0]['joint']['name']}") for c in data["chain"]]
    checked = 0
    for _ in range(6):
        a = model.assemble(ref[model.independent_index] + rng.normal(scale=0.05, size=model.n), guess=ref)
        if not a.assembled[0]:
            continue
        phi = a.joints[0]
        sm.kinematics(phi)
        M, J = sm.inertia(phi), sm.jacobian("contact")[trans]
        A = closure_jacobian(sm, data, trans, rot)
        np.testing.assert_allclose(A, model.evaluate("closure", joints=phi)["jacobian"][0], atol=1e-12)
        n = rng.normal(size=2)
        n /= np.linalg.norm(n)
        e, mc, speed = float(rng.uniform(0, 1)), float(rng.uniform(0.2, 2.0)), 0.6
        dq, lam, f = impact_solve(M, A, J, n, speed, e, mc)
        out = model.evaluate("internal_impulse", joints=phi, direction=n, velocity=speed * n, object_velocity=np.zeros(2),
                             restitution=e, workpiece_inverse_mass=1 / mc)
        np.testing.assert_allclose(out["closure_impulse"][0].ravel(), lam, rtol=0, atol=1e-9 * max(1.0, np.abs(lam).max()))
        # the external impulses at their frames, in each frame's joint: contact, +Lambda on a, -Lambda on b
        fext = [pin.Force.Zero() for _ in range(sm.model.njoints)]
        loads = [("contact", lifted(f * n, trans), np.zeros(3))]
        i = 0
        for c, cl in enumerate(data["closure"]):
            fl, ml = lifted(lam[i:i + 2], trans), np.zeros(3)
            i += 2
            if cl["type"] == "weld":
                ml, i = lifted(lam[i:i + 1], rot), i + 1
            loads += [(f"closure{c}a", fl, ml), (f"closure{c}b", -fl, -ml)]
        for frame, force, moment in loads:
            jid, fo = sm.local_force(frame, force, moment)
            fext[jid] = fext[jid] + fo
        tau = pin.rnea(sm.model, sm.data, phi, np.zeros(len(phi)), dq, fext)
        np.testing.assert_allclose(tau, 0.0, atol=1e-12)  # no joint is actuated impulsively
        force, moment = out["internal_force"][0], out["internal_moment"][0]
        scale = max(1.0, abs(f))
        for k in range(len(phi)):
            R = sm.data.oMi[k + 1].rotation
            np.testing.assert_allclose(force[:, k], (R @ sm.data.f[k + 1].linear)[trans], rtol=0, atol=1e-9 * scale)
            np.testing.assert_allclose(moment[:, k], (R @ sm.data.f[k + 1].angular)[rot], rtol=0, atol=1e-9 * scale)
        # Newton's third law: each chain's momentum change (Pinocchio, no external force) is its base
        # reaction plus the impulses on it; what crosses the closure from b to a equals minus what crosses
        # from a to b, and the closure's share on each chain is +Lambda on a's and -Lambda on b's
        pin.rnea(sm.model, sm.data, phi, np.zeros(len(phi)), dq, [pin.Force.Zero() for _ in range(sm.model.njoints)])
        across = []
        for c, k in zip(chains, first):
            dp = (sm.data.oMi[k + 1].rotation @ sm.data.f[k + 1].linear)[trans]
            across.append(dp - force[:, k] - (f * n if c == data["contact"]["chain"] else 0.0))
        shares = {c: np.zeros(2) for c in chains}
        i = 0
        for cl in data["closure"]:
            shares[cl["a"]["chain"]] += lam[i:i + 2]
            shares[cl["b"]["chain"]] -= lam[i:i + 2]
            i += 3 if cl["type"] == "weld" else 2
        for c, got in zip(chains, across):
            np.testing.assert_allclose(got, shares[c], rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(np.sum(across, axis=0), 0.0, atol=1e-9 * scale)
        checked += 1
    assert checked >= 4


def test_posture_optimisation_bounds_a_closed_chains_internal_impulse():
    """The NLP takes the first two outputs (the closure impulses are a third) and the bound holds at the answer."""
    from impulsekit.optimize import Box, InternalBound, optimize

    model = ik.load("dual_arm")
    region = Box((0.35, -0.4), (0.65, 0.0))
    free = optimize(model, region=region, starts=4)
    j = model.joints.index("right/wrist")
    limit = 0.6 * free.internal_force[j]
    res = optimize(model, region=region, internal=[InternalBound("right/wrist", force=limit)], starts=4)
    assert res.success and "internal_force" in [a.kind for a in res.active_constraints]
    out = model.evaluate("internal_impulse", joints=res.q, direction=res.direction, velocity=0.6 * res.direction,
                         object_velocity=np.zeros(2), restitution=0.0, workpiece_inverse_mass=1 / 0.35)
    got = np.linalg.norm(out["internal_force"][0], axis=0)
    np.testing.assert_allclose(got, res.internal_force, rtol=1e-9)
    assert got[j] <= limit * (1 + 1e-6) and res.impulse <= free.impulse * (1 + 1e-9)


def test_internal_impulses_do_not_depend_on_the_independent_set(tmp_path):
    """Lambda is unique (A has full row rank): the dual arm driven from its right arm gives the same reactions."""
    from impulsekit.modeling.derive import derive
    from impulsekit.modeling.spec import parse_spec

    a = ik.load("dual_arm")
    data = tomllib.loads((SPECS / "dual_arm.toml").read_text())
    data["independent"] = ["right/shoulder", "right/elbow", "right/wrist"]
    b = ik.load(derive(parse_spec(data, "dual_right.toml"), tmp_path / "dual_right"))
    ref = np.array(a.manifest["closure"]["reference"])
    phi = a.assemble(ref[a.independent_index] + 0.03, guess=ref).joints[0]
    kw = dict(joints=phi, direction=np.array([0.8, -0.6]), velocity=np.array([0.48, -0.36]), object_velocity=np.zeros(2),
              restitution=0.2, workpiece_inverse_mass=1 / 0.7)
    oa, ob = a.evaluate("internal_impulse", **kw), b.evaluate("internal_impulse", **kw)
    for key in ("internal_force", "internal_moment", "closure_impulse"):
        np.testing.assert_allclose(ob[key], oa[key], rtol=0, atol=1e-10 * max(1.0, np.abs(oa[key]).max()), err_msg=key)
