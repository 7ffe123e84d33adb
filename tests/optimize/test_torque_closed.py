"""The stroke OCP on a closed chain (issue 15): the dual arm, two arms welded to one saw.

Independent check: Pinocchio on the two arms as separate URDFs. At every knot the weld (the left
hand's grip point on the right hand, equal link angles) is checked in Pinocchio's kinematics; the
dependent (right arm) velocities and accelerations follow from Pinocchio's frame Jacobians and
drift accelerations of the weld, A phi' = 0 and A phi'' + A' phi' = 0; the torques from the
Lagrange-multiplier form M phi'' + c + g = [T_a; 0] + A^T lambda (the right arm passive, the left
arm's joints carrying the load), with M phi'' + c + g from RNEA on each arm.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from impulsekit.model import load
from impulsekit.optimize.trajectory import TrajectoryOptimizer

LINE, KNOTS = (0.40, 0.60), 10

ARM = """<?xml version="1.0"?>
<robot name="{name}">
  <link name="base"/>
  <link name="upper_arm"><inertial><origin xyz="0.165 0 0"/><mass value="2.10"/>
    <inertia ixx="0.0035" iyy="0.0208" izz="0.0208" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="forearm"><inertial><origin xyz="0.13 0 0"/><mass value="1.274"/>
    <inertia ixx="0.00136" iyy="0.00786" izz="0.00786" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="hand"><inertial><origin xyz="{com} 0 0"/><mass value="{mass}"/>
    <inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="grip"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper_arm"/><axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="68.6" velocity="6"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper_arm"/><child link="forearm"/><origin xyz="0.33 0 0"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="2.7925" effort="70" velocity="8"/></joint>
  <joint name="wrist" type="revolute"><parent link="forearm"/><child link="hand"/><origin xyz="0.26 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.222" upper="1.222" effort="12.2" velocity="10"/></joint>
  <joint name="grip_weld" type="fixed"><parent link="hand"/><child link="grip"/><origin xyz="{grip} 0 0"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def dual():
    return load("dual_arm")


@pytest.fixture(scope="module")
def stroke(dual):
    return TrajectoryOptimizer(dual).solve(x=LINE, height=-0.3, knots=KNOTS)


def _arms(pin):
    """The left arm (hand plus saw, grip 0.10 m along it) and the right arm (hand alone, grip at the wrist)."""
    out = []
    for kw in ({"name": "left", "com": 0.25, "mass": 1.70, "ixx": 0.00056, "iyy": 0.0359, "izz": 0.0355, "grip": 0.10},
               {"name": "right", "com": 0.04, "mass": 0.45, "ixx": 0.00012, "iyy": 0.0003, "izz": 0.0003, "grip": 0.0}):
        m = pin.buildModelFromXML(ARM.format(**kw))
        m.gravity.linear = np.array([0.0, -9.81, 0.0])
        out.append((m, m.createData(), m.getFrameId("grip")))
    return out


def _weld(pin, arm, q, v):
    """Planar weld point of one arm: position (x, y), angle, Jacobian rows (x, y, wz) (3, 3), drift A' phi' (3,)."""
    m, d, f = arm
    pin.forwardKinematics(m, d, q, v, np.zeros(3))
    pin.updateFramePlacements(m, d)
    J = pin.computeFrameJacobian(m, d, q, f, pin.LOCAL_WORLD_ALIGNED)[[0, 1, 5]]
    acc = pin.getFrameClassicalAcceleration(m, d, f, pin.LOCAL_WORLD_ALIGNED)
    drift = np.r_[acc.linear[:2], acc.angular[2]]
    return d.oMf[f].translation[:2], float(np.sum(q)), J, drift


def test_dual_arm_stroke_torques_are_the_lagrange_multiplier_solve_in_pinocchio(dual, stroke):
    pin = pytest.importorskip("pinocchio")
    assert stroke.status == "optimal", stroke.message
    left, right = _arms(pin)
    for phi, qd, qdd, tau in zip(stroke.joints, stroke.qd, stroke.qdd, stroke.tau):
        qL, qR = phi[:3], phi[3:]
        pL, aL, JL, _ = _weld(pin, left, qL, qd)
        pR, aR, JR, _ = _weld(pin, right, qR, np.zeros(3))
        # the closure holds at the knot: grip points coincide, hands at the same angle
        np.testing.assert_allclose(pL, pR, atol=1e-7)
        assert abs((aL - aR + np.pi) % (2 * np.pi) - np.pi) < 1e-7
        # A = [J_left, -J_right]: A_a q' + A_p phi'_p = 0, then the drift with the full velocities
        vR = np.linalg.solve(JR, JL @ qd)
        _, _, _, dL = _weld(pin, left, qL, qd)
        _, _, _, dR = _weld(pin, right, qR, vR)
        aR_ = np.linalg.solve(JR, JL @ qdd + dL - dR)
        bL = pin.rnea(left[0], left[1], qL, qd, qdd)
        bR = pin.rnea(right[0], right[1], qR, vR, aR_)
        # M phi'' + c + g = [T_a; 0] + A^T lambda: the right rows give lambda, the left rows T_a
        lam = np.linalg.solve(-JR.T, bR)
        np.testing.assert_allclose(tau, bL - JL.T @ lam, atol=1e-7, rtol=1e-7)
        # every joint within its limits, the dependent ones too
        np.testing.assert_array_less(np.abs(vR), np.array([6.0, 8.0, 10.0]) * (1 + 1e-7))
    lim = stroke.limits
    assert np.all(np.abs(stroke.tau) <= np.asarray(lim["effort"]) * (1 + 1e-7))
    assert np.all(np.abs(stroke.qd) <= np.asarray(lim["velocity"]) * (1 + 1e-7))
    lo, hi = dual.joint_limits[:, 0], dual.joint_limits[:, 1]
    assert np.all((stroke.joints >= lo - 1e-7) & (stroke.joints <= hi + 1e-7))
    np.testing.assert_allclose(dual.contact_position(joints=stroke.joints)[:, 1], -0.3, atol=1e-7)


def test_dual_arm_dependent_joint_velocity_limits_bind_and_are_reported(dual, stroke):
    # the right shoulder (dependent) runs at its 6 rad/s limit somewhere along this stroke
    kic = dual.function("joint_kic")
    vd = np.array([np.asarray(kic(joints=j)["joint_jacobian"])[3:] @ v for j, v in zip(stroke.joints, stroke.qd)])
    assert np.max(np.abs(vd) / np.array([6.0, 8.0, 10.0])) == pytest.approx(1.0, abs=1e-6)
    assert any(a["kind"] == "velocity" and a["joint"].startswith("right/") for a in stroke.active_constraints)
    # no segment loops away between knots: the stroke lasts about its length over its speed
    mean_speed = (LINE[1] - LINE[0]) / stroke.time[-1]
    assert 0.5 * stroke.speed.min() < mean_speed < 1.5 * stroke.speed.max()


def test_cli_trajectory_dual_arm(capsys):
    from impulsekit.cli import main

    assert main(["trajectory", "dual_arm", "--line", "0.4,0.6", "--knots", "8", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "optimal" and len(out["joints"]) == 6 and np.asarray(out["tau"]).shape == (8, 3)


def test_dual_arm_stroke_holds_between_knots(dual, stroke):
    from impulsekit.optimize.trajectory_check import check_result

    got = check_result(dual, stroke)
    assert got.to_dict() == stroke.between_knots  # the dependent joints rebuilt from the closure between knots
    assert got.holds(1e-6, 1e-6), stroke.between_knots
