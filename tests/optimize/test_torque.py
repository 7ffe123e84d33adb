"""Torque limits and the stroke as an optimal control problem (issue 15).

Independent checks: the torques at the knots against Pinocchio's RNEA on the same arm written
as a URDF; the impulse per knot against the profile model (Model.impulse at the knot's contact
speed); the optimum against the best constant-speed stroke found by a search over height with
the largest feasible speed (closed form, impulsekit.optimize.constant_speed).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from impulsekit.core.errors import InfeasibleError, InputError, SpecError
from impulsekit.model import load
from impulsekit.modeling.spec import parse
from impulsekit.optimize.constant_speed import best_constant_speed, constant_speed_stroke
from impulsekit.optimize.torque import ActuatorLimits, SpeedPosture
from impulsekit.optimize.trajectory import TrajectoryOptimizer

ROOT = Path(__file__).resolve().parents[2]

LINE = (0.40, 0.60)
KNOTS = 15

HUMAN_URDF = """<?xml version="1.0"?>
<robot name="human_arm">
  <link name="base"/>
  <link name="upper_arm"><inertial><origin xyz="0.165 0 0"/><mass value="2.10"/>
    <inertia ixx="0.0035" iyy="0.0208" izz="0.0208" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="forearm"><inertial><origin xyz="0.13 0 0"/><mass value="1.274"/>
    <inertia ixx="0.00136" iyy="0.00786" izz="0.00786" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="hand"><inertial><origin xyz="0.25 0 0"/><mass value="1.70"/>
    <inertia ixx="0.00056" iyy="0.0359" izz="0.0355" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper_arm"/><axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="68.6" velocity="6"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper_arm"/><child link="forearm"/><origin xyz="0.33 0 0"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="2.7925" effort="70" velocity="8"/></joint>
  <joint name="wrist" type="revolute"><parent link="forearm"/><child link="hand"/><origin xyz="0.26 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.222" upper="1.222" effort="12.2" velocity="10"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def human():
    return load("human_arm")


@pytest.fixture(scope="module")
def optimizer(human):
    return TrajectoryOptimizer(human)


@pytest.fixture(scope="module")
def stroke(optimizer):
    return optimizer.solve(x=LINE, height=-0.3, knots=KNOTS)


def test_spec_reads_effort_and_velocity_limits_from_toml_and_urdf(tmp_path):
    p = tmp_path / "arm.urdf"
    p.write_text(HUMAN_URDF)
    spec = parse.load_spec(p)
    assert spec.efforts == (68.6, 70.0, 12.2)
    assert spec.velocity_limits == (6.0, 8.0, 10.0)
    data = {"name": "a", "planar": True, "chain": [{"name": "arm", "link": [
        {"name": "l1", "joint": {"name": "j1", "type": "revolute", "effort": 5.0}, "mass": 1.0, "com": [0.1, 0, 0], "inertia": [0.01]}]}],
        "contact": {"chain": "arm", "link": "l1", "xyz": [0.2, 0, 0]}}
    s = parse.parse_spec(data)
    assert s.efforts == (5.0,) and s.velocity_limits == (math.inf,)
    data["chain"][0]["link"][0]["joint"]["velocity"] = -1.0
    with pytest.raises(SpecError, match=r"chain\[0\]\.link\[0\]\.joint\.velocity"):
        parse.parse_spec(data)


def test_bundled_human_arm_carries_the_cited_strengths(human):
    lim = ActuatorLimits.from_model(human)
    np.testing.assert_allclose(lim.effort, [68.6, 70.0, 12.2])
    np.testing.assert_allclose(ActuatorLimits.from_model(human, effort="spec*0.5").effort, [34.3, 35.0, 6.1])
    with pytest.raises(InputError, match="effort limits"):
        ActuatorLimits.from_model(human, effort=[1.0, 2.0])


def test_trajectory_torques_agree_with_pinocchio_rnea(human, stroke):
    pin = pytest.importorskip("pinocchio")
    assert stroke.status == "optimal", stroke.message
    pm = pin.buildModelFromXML(HUMAN_URDF)
    pm.gravity.linear = np.array([0.0, -9.81, 0.0])
    data = pm.createData()
    rnea = np.array([pin.rnea(pm, data, q, qd, qdd) for q, qd, qdd in zip(stroke.joints, stroke.qd, stroke.qdd)])
    np.testing.assert_allclose(stroke.tau, rnea, atol=1e-7, rtol=1e-8)


def test_trajectory_respects_every_limit_and_follows_the_line(human, stroke):
    lim = stroke.limits
    assert np.all(np.abs(stroke.tau) <= np.asarray(lim["effort"]) * (1 + 1e-7))
    assert np.all(np.abs(stroke.qd) <= np.asarray(lim["velocity"]) * (1 + 1e-7))
    lo, hi = human.limits[:, 0], human.limits[:, 1]
    assert np.all((stroke.joints >= lo - 1e-7) & (stroke.joints <= hi + 1e-7))
    x = human.contact_position(stroke.joints)
    np.testing.assert_allclose(x[:, 1], -0.3, atol=1e-7)
    np.testing.assert_allclose(x[:, 0], np.linspace(*LINE, KNOTS), atol=1e-7)
    # the transcription: q'' linear in time between knots integrates q' and q exactly
    dt = np.diff(stroke.time)[:, None]
    np.testing.assert_allclose(stroke.qd[1:], stroke.qd[:-1] + dt * (stroke.qdd[:-1] + stroke.qdd[1:]) / 2, atol=1e-7)


def test_impulse_per_knot_is_the_profile_model_at_that_speed(human, stroke):
    for k in (0, KNOTS // 2, KNOTS - 1):
        v = float(human.contact_jacobian(stroke.joints[k]) @ stroke.qd[k] @ np.array([1.0, 0.0]))
        assert v == pytest.approx(stroke.speed[k], rel=1e-9)
        assert stroke.impulse[k] == pytest.approx(human.impulse(stroke.joints[k], (1, 0), speed=v, workpiece_mass="soft"), rel=1e-9)
    assert stroke.chip_impulse.size == 201  # one chip every mm over 0.2 m
    assert stroke.total_impulse == pytest.approx(np.sum(stroke.chip_impulse))


def test_optimum_beats_the_best_feasible_constant_speed_stroke(human, stroke):
    x = np.linspace(*LINE, KNOTS)
    best = best_constant_speed(human, x, [-0.3])
    assert best is not None and best.feasible
    # the constant-speed stroke at its largest feasible speed really is at a limit, and is feasible
    lim = ActuatorLimits.from_model(human)
    assert np.max(np.r_[(np.abs(best.tau) / lim.effort).ravel(), (np.abs(best.qd) / lim.velocity).ravel()]) == pytest.approx(1.0, rel=1e-6)
    faster = constant_speed_stroke(human, x, -0.3, best.max_speed * 1.01)
    assert not faster.feasible
    assert stroke.total_impulse >= 201 * best.summary(201)["impulse_per_chip_mean"]
    assert stroke.constant_speed["max_speed"] == pytest.approx(best.max_speed)


def test_binding_torque_limits_change_the_answer(optimizer, stroke):
    tight = optimizer.solve(x=LINE, height=-0.3, knots=KNOTS, effort="spec*0.3")
    assert tight.status == "optimal", tight.message
    assert tight.total_impulse < stroke.total_impulse * 0.99
    assert any(a["kind"] == "torque" for a in tight.active_constraints)
    assert np.all(np.abs(tight.tau) <= np.asarray(tight.limits["effort"]) * (1 + 1e-7))
    # the spec's limits: only velocity limits bind here (the joint velocities set the speed)
    assert {a["kind"] for a in stroke.active_constraints} >= {"velocity"}


def test_limits_too_tight_to_hold_the_arm_are_infeasible(optimizer):
    res = optimizer.solve(x=LINE, height=-0.3, knots=KNOTS, effort="spec*0.01")
    assert res.status == "infeasible" and not res.success
    assert np.isnan(res.value)
    with pytest.raises(InfeasibleError, match="no stroke of human_arm"):
        res.raise_for_status()


def test_unlimited_joints_are_refused(optimizer):
    with pytest.raises(InputError, match="unbounded"):
        optimizer.solve(x=LINE, knots=KNOTS, effort="none", velocity="none")


def test_speed_posture_is_limited_by_torque(human):
    from impulsekit.posture import PostureSolver

    sp = SpeedPosture(human)
    q0 = PostureSolver(human).solve([[0.5, -0.3]]).q
    free = sp.solve([0.5, -0.3], (1, 0), q0)
    tight = sp.solve([0.5, -0.3], (1, 0), q0, limits=ActuatorLimits.from_model(human, effort="spec*0.2"))
    assert tight.impulse < free.impulse * 0.9
    assert free.success and tight.success
    np.testing.assert_allclose(human.contact_position(tight.q), [0.5, -0.3], atol=1e-7)
    # the torque it reports is the inverse dynamics at its (q, q', q'')
    np.testing.assert_allclose(tight.tau, human.inverse_dynamics(tight.q, tight.qd, tight.qdd), atol=1e-7)
    assert any("|T|" in a for a in tight.active_constraints)
    assert tight.impulse == pytest.approx(human.impulse(tight.q, (1, 0), speed=tight.speed, workpiece_mass="soft"), rel=1e-8)


def test_cli_trajectory_json_and_bad_line(capsys):
    import json

    from impulsekit.cli import main

    assert main(["trajectory", "human_arm", "--line", "0.4,0.6", "--knots", "10", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "optimal" and len(out["tau"]) == 10
    assert main(["trajectory", "human_arm", "--line", "0.4,0.4"]) == 2
    assert "--x: expected two different numbers X0,X1" in capsys.readouterr().err  # --line is the older spelling of --x


def test_exported_tracking_functions_agree_with_pinocchio(human):
    """cutting_dynamics = RNEA + J^T F_c n and contact_velocity = (J q', J' q') at the saw tip, from Pinocchio."""
    pin = pytest.importorskip("pinocchio")
    pm = pin.buildModelFromXML(HUMAN_URDF)
    pm.gravity.linear = np.array([0.0, -9.81, 0.0])
    hand = pm.getFrameId("hand", pin.FrameType.BODY)
    tip = pm.addFrame(pin.Frame("tip", pm.frames[hand].parentJoint, hand, pin.SE3(np.eye(3), np.array([0.5, 0, 0])), pin.FrameType.OP_FRAME))
    data = pm.createData()
    rng = np.random.default_rng(15)
    cd, cv = human.function("cutting_dynamics"), human.function("contact_velocity")
    for _ in range(5):
        q, qd, qdd = rng.uniform([-1, 0.2, -1], [1, 2.5, 1]), rng.normal(size=3) * 3, rng.normal(size=3) * 10
        n, force = np.array([np.cos(0.3), np.sin(0.3)]), 40.0
        pin.forwardKinematics(pm, data, q, qd, np.zeros(3))
        pin.updateFramePlacements(pm, data)
        J = pin.computeFrameJacobian(pm, data, q, tip, pin.LOCAL_WORLD_ALIGNED)[:2]
        drift = pin.getFrameClassicalAcceleration(pm, data, tip, pin.LOCAL_WORLD_ALIGNED).linear[:2]
        tau = pin.rnea(pm, data, q, qd, qdd) + J.T @ (force * n)
        np.testing.assert_allclose(np.asarray(cd(q=q, qd=qd, qdd=qdd, direction=n, cutting_force=force)["tau"]).ravel(), tau, atol=1e-9)
        out = cv(q=q, qd=qd)
        np.testing.assert_allclose(np.asarray(out["contact_velocity"]).ravel(), J @ qd, atol=1e-10)
        np.testing.assert_allclose(np.asarray(out["drift"]).ravel(), drift, atol=1e-9)


def test_joint_limits_is_renamed_actuator_limits_and_the_old_name_warns():
    """impulsekit.optimize.JointLimits held effort and velocity limits, not joint (position) limits."""
    import impulsekit.optimize as opt
    from impulsekit.optimize import torque

    for mod in (opt, torque):
        with pytest.warns(DeprecationWarning, match="JointLimits is renamed ActuatorLimits"):
            assert mod.JointLimits is ActuatorLimits
    assert "JointLimits" not in opt.__all__ and "ActuatorLimits" in opt.__all__
    with pytest.raises(AttributeError):
        opt.NoSuchName  # noqa: B018


def test_active_constraints_is_one_name_in_results_and_json(stroke):
    """The optimiser's result had res.active and its JSON active_constraints; the trajectory's JSON 'active'."""
    d = stroke.to_dict()
    assert "active" not in d and d["active_constraints"] == stroke.active_constraints and stroke.active_constraints
    with pytest.warns(DeprecationWarning, match="active is renamed active_constraints"):
        assert stroke.active == stroke.active_constraints


@pytest.fixture(scope="module")
def asymmetric(derive_spec, tmp_path_factory):
    """The human arm with asymmetric strengths: shoulder [-5, 68.6] N m, wrist [-12.2, 7.1] N m (effort = [lower, upper])."""
    text = (ROOT / "modeling" / "specs" / "human_arm.toml").read_text().replace('name = "human_arm"', 'name = "asym_arm"', 1)
    for old, new in (("effort = 68.6,", "effort = [-5.0, 68.6],"), ("effort = 12.2,", "effort = [-12.2, 7.1],")):
        assert text.count(old) == 1
        text = text.replace(old, new)
    path = tmp_path_factory.mktemp("asym") / "asym_arm.toml"
    path.write_text(text)
    return derive_spec(path)


def test_asymmetric_effort_limits_reach_the_manifest_and_bind_on_their_own_side(asymmetric, human):
    """Effort limits were symmetric only (a wrist extends with about 7.1 N m and flexes with 12.2)."""
    assert asymmetric.manifest["efforts"] == [[-5.0, 68.6], 70.0, [-12.2, 7.1]]
    lim = ActuatorLimits.from_model(asymmetric)
    np.testing.assert_array_equal(lim.effort_lower, [-5.0, -70.0, -12.2])
    np.testing.assert_array_equal(lim.effort, [68.6, 70.0, 7.1])
    np.testing.assert_allclose(ActuatorLimits.from_model(asymmetric, effort="spec*0.5").effort_lower, [-2.5, -35.0, -6.1])
    old = ActuatorLimits.from_model(human)  # a manifest of numbers (every one before pairs): symmetric
    np.testing.assert_array_equal(old.effort_lower, -old.effort)
    sym = TrajectoryOptimizer(human).solve(x=(0.4, 0.6), height=-0.3, knots=8, compare=False)
    res = TrajectoryOptimizer(asymmetric).solve(x=(0.4, 0.6), height=-0.3, knots=8)
    assert sym.success and res.success, res.message
    assert sym.tau[:, 0].min() < -5.0 and sym.tau[:, 2].max() > 7.1  # both asymmetric sides would be violated
    lo, hi = lim.effort_lower, lim.effort
    assert np.all(res.tau >= lo - 1e-6 * np.abs(lo)) and np.all(res.tau <= hi + 1e-6 * hi)
    binding = {(a["joint"], a["limit"]) for a in res.active_constraints if a["kind"] == "torque"}
    assert ("arm/shoulder", -5.0) in binding and ("arm/wrist", 7.1) in binding
    assert res.value < sym.value
    # the constant-speed comparison within the same asymmetric limits: T = A v^2 + b inside [lower, upper], one side reached
    cs = constant_speed_stroke(asymmetric, res.x, res.height, 1.0, lim, policy="straight_wrist")
    at = cs.at_speed(cs.max_speed)
    assert np.all(at.tau >= lo - 1e-9 * np.abs(lo)) and np.all(at.tau <= hi + 1e-9 * hi)
    assert np.isclose(at.tau, lo, rtol=1e-9).any() or np.isclose(at.tau, hi, rtol=1e-9).any() or "velocity" in at.binding


def test_a_manifest_effort_pair_must_straddle_zero(asymmetric, tmp_path):
    import json
    import shutil

    from impulsekit.core.artifact import read_manifest
    from impulsekit.core.errors import ArtifactError

    folder = tmp_path / "m"
    shutil.copytree(asymmetric.path, folder)
    man = json.loads((folder / "manifest.json").read_text())
    man["efforts"][2] = [1.0, 2.0]
    (folder / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(ArtifactError, match=r"efforts\[2\] \(joint 'arm/wrist'\): expected a positive effort limit or \[lower, upper\] "
                       r"with lower < 0 < upper, got \[1\.0, 2\.0\]"):
        read_manifest(folder)
