"""Impulsive joint reactions against Pinocchio's Newton-Euler pass with impulsive accelerations.

Pinocchio's RNEA with v = 0, a = dphi' (eq. 6), no gravity and the external impulse as
f_ext returns in data.f[j] the spatial impulse that joint j transmits to its subtree.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.support import randomarms as ra

pin = pytest.importorskip("pinocchio")


@pytest.mark.parametrize("seed", [3, 8])
def test_internal_impulse_matches_pinocchio(derive_spec, seed):
    arm = ra.spatial_arm(seed, n=5, prismatic=1)
    model = derive_spec(arm.urdf_path(), **arm.derive_kwargs())
    pm, fid = arm.pinocchio()
    pm.gravity.linear[:] = 0.0
    data = pm.createData()
    rng = np.random.default_rng(seed)
    for _ in range(3):
        q = arm.random_q(rng)
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        kw = dict(direction=n, velocity=0.7 * n, object_velocity=np.zeros(3), restitution=0.3, workpiece_inverse_mass=1 / 0.5)
        out = model.evaluate("internal_impulse", q=q, **kw)
        force, moment = out["internal_force"][0], out["internal_moment"][0]
        F, jump = model.impulse_vector(q, n, 0.7 * n, workpiece_mass=0.5, restitution=0.3)
        pin.forwardKinematics(pm, data, q)
        pin.updateFramePlacements(pm, data)
        jid = pm.frames[fid].parentJoint
        oMi = data.oMi[jid]
        lin = oMi.rotation.T @ F
        ang = np.cross(oMi.rotation.T @ (model.contact_position(q) - oMi.translation), lin)
        fext = [pin.Force.Zero() for _ in range(pm.njoints)]
        fext[jid] = pin.Force(lin, ang)
        tau = pin.rnea(pm, data, q, np.zeros(arm.n), jump, fext)
        # eq. (5): I* dphi' = G^T F~, so the joints' own (actuator) impulses S^T f vanish
        np.testing.assert_allclose(tau, 0.0, atol=1e-12)
        for k in range(arm.n):
            R = data.oMi[k + 1].rotation
            np.testing.assert_allclose(force[:, k], R @ data.f[k + 1].linear, atol=1e-12 * max(1.0, np.abs(force).max()))
            np.testing.assert_allclose(moment[:, k], R @ data.f[k + 1].angular, atol=1e-12 * max(1.0, np.abs(moment).max()))


def test_planar_revolute_joints_carry_no_moment(human_arm):
    q = np.array([-2.4, 2.3, 0.1])
    out = human_arm.evaluate("internal_impulse", q=q, direction=(1, 0), velocity=(0.6, 0), object_velocity=(0, 0),
                             restitution=0.0, workpiece_inverse_mass=1 / 0.35)
    F, _ = human_arm.impulse_vector(q, (1, 0), (0.6, 0), workpiece_mass=0.35)
    moment = out["internal_moment"][0]
    force = out["internal_force"][0]
    np.testing.assert_allclose(moment, 0.0, atol=1e-14)  # every joint is a revolute z joint: its moment is its actuator's
    # the shoulder carries the whole arm: its reaction plus the contact impulse is the arm's total momentum change,
    # which for a fixed base equals the base reaction; the wrist carries only the hand
    assert np.linalg.norm(force[:, 2]) < np.linalg.norm(force[:, 0]) + np.linalg.norm(F) + 1e-12
    assert np.all(np.isfinite(force))
