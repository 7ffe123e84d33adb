"""A closed tree (issue 13): the two arms of a torso holding one saw (a weld between the hands).

The torso joint is shared by both arms, so it moves the weld's two frames together: its
column of the closure Jacobian vanishes on assembled postures and it is always independent.
The impulse is reduced to two different independent sets (the one validation picks, and the
torso joint with another arm joint) and compared with a Lagrange-multiplier impact solve in
full coordinates built from Pinocchio's model of the whole tree (``buildModelFromUrdf``: M,
the contact Jacobian, and the weld rows from the two frames' Jacobians). Derived once, in
memory (no files, no C).
"""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest

from impulsekit.assembly import Assembler
from impulsekit.core.errors import SpecError
from impulsekit.modeling.spec import load_spec
from impulsekit.modeling.sx.closure import validate_closure
from impulsekit.modeling.sx.functions import closure_functions, function_table
from impulsekit.modeling.symbolic.kic import SymbolicArm
from tests.support import treearms

pin = pytest.importorskip("pinocchio")

NAMES = ("impulse", "closure")


def _functions(arm, info) -> dict[str, ca.Function]:
    out = {}
    for name, ins, outs, *_ in function_table(arm, info):
        if name in NAMES:
            out[name] = ca.Function(name, [x for _, x, _ in ins], [ca.SX(y) for _, y, _ in outs], [k for k, _, _ in ins], [k for k, _, _ in outs])
    return out


@pytest.fixture(scope="module")
def saw():
    """The spec, its functions under two independent sets, an assembler, and the Pinocchio tree with the weld frames."""
    arms = treearms.torso_arms(5, arm_joints=(4, 3), prismatic=False, torso_joints=1)
    q0 = np.random.default_rng(1).uniform(-1.0, 1.0, len(arms.joints))
    closed = treearms.with_saw(arms, q0)  # the weld holds at q0
    spec = load_spec(closed.toml_path("saw_tree"))
    arm = SymbolicArm(spec)
    residual, jacobian = closure_functions(arm)
    first = validate_closure(spec, residual, jacobian)
    other = next(j for j in range(1, len(spec.joints)) if j not in first.independent and j != first.independent[-1])
    spec2 = dataclasses.replace(spec, independent=(spec.joints[0], spec.joints[other]))
    second = validate_closure(spec2, residual, jacobian)
    assert second.independent == [0, other]
    model, order = closed.pinocchio()
    funcs = [_functions(arm, first), _functions(arm, second)]
    asm = Assembler(funcs[0]["closure"], first.independent, first.dependent, first.reference)
    return spec, first, second, funcs, asm, model, order, (residual, jacobian)


def test_the_shared_torso_joint_is_independent(saw):
    spec, first, second = saw[:3]
    assert spec.joints[0] == "torso/pitch"
    assert 0 in first.independent and first.rank == 6 and len(first.independent) == 2


def test_closed_tree_impulse_is_a_lagrange_multiplier_solve_for_either_independent_set(saw):
    spec, first, second, funcs, asm, model, order, _ = saw
    rng = np.random.default_rng(7)
    qa = first.reference[first.independent] + rng.normal(scale=0.1, size=(6, 2))
    a = asm.assemble(qa)
    postures = a.joints[a.assembled & ~a.singular]
    assert len(postures) >= 4
    data = model.createData()
    fc, fa, fb = (model.getFrameId(n) for n in ("contact", "weld_a", "weld_b"))
    for phi in postures:
        qp = np.zeros(model.nq)
        qp[order] = phi
        pin.framesForwardKinematics(model, data, qp)
        weld = data.oMf[fa].inverse() * data.oMf[fb]  # Pinocchio's own check that the saw is held
        assert np.abs(weld.homogeneous - np.eye(4)).max() < 1e-9
        pin.computeJointJacobians(model, data, qp)
        M = pin.crba(model, data, qp)
        M = (np.triu(M) + np.triu(M, 1).T)[np.ix_(order, order)]
        jac = lambda f: pin.getFrameJacobian(model, data, f, pin.LOCAL_WORLD_ALIGNED)[:, order]  # noqa: E731
        J = jac(fc)[:3]
        A = jac(fa) - jac(fb)  # weld rows: v_a - v_b, w_a - w_b
        N, k = len(phi), A.shape[0]
        for e, mc in ((0.0, 0.35), (0.5, 2.0), (0.0, math.inf)):
            n = rng.normal(size=3)
            n /= np.linalg.norm(n)
            # unknowns: the joint velocity jump, the weld's impulses, the contact impulse along n
            K = np.zeros((N + k + 1, N + k + 1))
            K[:N, :N], K[:N, N:N + k], K[:N, -1] = M, -A.T, -(J.T @ n)
            K[N:N + k, :N] = A
            K[-1, :N] = n @ J
            K[-1, -1] = 0.0 if math.isinf(mc) else 1.0 / mc
            rhs = np.zeros(N + k + 1)
            rhs[-1] = -(1 + e) * 0.6  # approach speed 0.6 along n reversed by (1 + e)
            want = -np.linalg.lstsq(K, rhs, rcond=None)[0][-1]
            inv_mc = 0.0 if math.isinf(mc) else 1.0 / mc
            for f in funcs:
                got = float(f["impulse"](joints=phi, direction=n, speed=0.6, restitution=e, workpiece_inverse_mass=inv_mc)["impulse"])
                assert got == pytest.approx(want, rel=1e-9)



def test_the_shared_joint_as_a_dependent_joint_is_refused_by_name(saw):
    """The weld cannot drive the torso joint (its closure column vanishes): an independent set without it is refused, naming a valid one."""
    spec = saw[0]
    arms = [j for j in spec.joints if not j.startswith("torso/")]
    bad = dataclasses.replace(spec, independent=(arms[0], arms[-1]))
    with pytest.raises(SpecError) as info:
        validate_closure(bad, *saw[-1])
    text = " ".join(info.value.lines())
    assert "independent: expected joints whose complement A_p is regular" in text and "torso/pitch" in text, text
