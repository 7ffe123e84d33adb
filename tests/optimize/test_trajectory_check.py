"""The dense check of a stroke between its knots (issue 26 item 2).

Independent checks: the spline it samples against numerical derivatives of itself and the
transcription's own rows; its figures against Pinocchio's forward kinematics, frame Jacobian and
RNEA on the human arm written as a URDF, at the same instants.
"""

from __future__ import annotations

import numpy as np
import pytest

from impulsekit.model import load
from impulsekit.optimize.trajectory import TrajectoryOptimizer
from impulsekit.optimize.trajectory_check import POINTS, check_result, describe, spline
from tests.optimize.test_torque import HUMAN_URDF

LINE, KNOTS = (0.40, 0.60), 8


@pytest.fixture(scope="module")
def human():
    return load("human_arm")


@pytest.fixture(scope="module")
def stroke(human):
    res = TrajectoryOptimizer(human).solve(x=LINE, height=-0.3, knots=KNOTS, compare=False)
    assert res.status == "optimal", res.message
    return res


def test_spline_is_the_transcription_integrated():
    """At a segment's end the spline lands on the next knot (the transcription's rows); q' and q'' are q's derivatives."""
    rng = np.random.default_rng(26)
    K, n = 4, 3
    dt = rng.uniform(0.01, 0.05, K - 1)
    qdd = rng.normal(size=(K, n)) * 50
    q, qd = np.zeros((K, n)), np.zeros((K, n))
    q[0], qd[0] = rng.normal(size=n), rng.normal(size=n)
    for k in range(K - 1):  # the rows of impulsekit.optimize.trajectory's segment function
        qd[k + 1] = qd[k] + dt[k] * (qdd[k] + qdd[k + 1]) / 2
        q[k + 1] = q[k] + dt[k] * qd[k] + dt[k] ** 2 * (2 * qdd[k] + qdd[k + 1]) / 6
    t = np.r_[0.0, np.cumsum(dt)]
    fr = np.linspace(0, 1, 2001)
    pos, vel, acc = (a.reshape(K - 1, fr.size, n) for a in spline(t, q, qd, qdd, fr))
    for k in range(K - 1):
        np.testing.assert_allclose(pos[k, -1], q[k + 1], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(vel[k, -1], qd[k + 1], rtol=1e-12, atol=1e-10)
        np.testing.assert_allclose(acc[k, -1], qdd[k + 1], rtol=1e-12, atol=1e-9)
        ts = fr * dt[k]
        np.testing.assert_allclose(np.gradient(pos[k], ts, axis=0)[1:-1], vel[k, 1:-1], rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(np.gradient(vel[k], ts, axis=0)[1:-1], acc[k, 1:-1], rtol=1e-5, atol=1e-4)


def test_figures_agree_with_pinocchio(human, stroke):
    """Distance from the line, speed across it, joint speed and torque ratios recomputed in Pinocchio at the same instants."""
    pin = pytest.importorskip("pinocchio")
    got = check_result(human, stroke)
    assert got.points == POINTS >= 20
    pm = pin.buildModelFromXML(HUMAN_URDF)
    pm.gravity.linear = np.array([0.0, -9.81, 0.0])
    hand = pm.getFrameId("hand", pin.FrameType.BODY)
    tip = pm.addFrame(pin.Frame("tip", pm.frames[hand].parentJoint, hand, pin.SE3(np.eye(3), np.array([0.5, 0, 0])), pin.FrameType.OP_FRAME))
    data = pm.createData()
    fr = np.linspace(0, 1, POINTS + 2)
    q, qd, qdd = spline(stroke.time, stroke.joints, stroke.qd, stroke.qdd, fr)
    dist, cross, along, vr, tr = [], [], [], [], []
    eff, vel = np.asarray(stroke.limits["effort"]), np.asarray(stroke.limits["velocity"])
    for a, b, c in zip(q, qd, qdd):
        pin.forwardKinematics(pm, data, a, b)
        pin.updateFramePlacements(pm, data)
        x = data.oMf[tip].translation[:2]
        v = (pin.computeFrameJacobian(pm, data, a, tip, pin.LOCAL_WORLD_ALIGNED)[:2] @ b)
        dist.append(abs(x[1] + 0.3))
        cross.append(abs(v[1]))
        along.append(v[0])
        vr.append(np.max(np.abs(b) / vel))
        tr.append(np.max(np.abs(pin.rnea(pm, data, a, b, c)) / eff))
    assert got.line_distance == pytest.approx(max(dist), rel=1e-9, abs=1e-13)
    assert got.cross_speed == pytest.approx(max(cross), rel=1e-9)
    assert got.min_forward_speed == pytest.approx(min(along), rel=1e-9)
    assert got.velocity_ratio == pytest.approx(max(vr), rel=1e-12)
    assert got.torque_ratio == pytest.approx(max(tr), rel=1e-8)
    # the result carries the same figures, and the command line's text shows them
    assert stroke.between_knots == got.to_dict()
    assert f"{got.line_distance:.2g} m off the line" in describe(stroke.between_knots)


def test_the_human_arm_stroke_holds_between_knots(human, stroke):
    assert check_result(human, stroke).holds(1e-6, 1e-6), stroke.between_knots

