"""Posture policies and inverse kinematics, against the closed-form two-link solution."""

from __future__ import annotations

import math

import numpy as np
import pytest

from impulsekit.core.errors import InputError, UnreachableError
from impulsekit.posture import Policy, PostureSolver, parse_policy

L1, L2, L3 = 0.33, 0.26, 0.5  # Table 1


def two_link_ik(x, y, a, b):
    """Closed form, elbow angle >= 0 branch (textbook)."""
    c = (x * x + y * y - a * a - b * b) / (2 * a * b)
    if abs(c) > 1:
        return None
    t2 = math.acos(c)
    t1 = math.atan2(y, x) - math.atan2(b * math.sin(t2), a + b * math.cos(t2))
    return t1, t2


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def test_straight_wrist_matches_closed_form(human_arm):
    rng = np.random.default_rng(0)
    pts = np.c_[rng.uniform(0.35, 0.65, 300), rng.uniform(-0.4, 0.4, 300)]
    res = PostureSolver(human_arm, "straight_wrist").solve(pts)
    lim = human_arm.limits
    n_checked = 0
    for (x, y), q, ok in zip(pts, res.q, res.reachable):
        cf = two_link_ik(x, y, L1, L2 + L3)
        feasible = cf is not None and cf[1] <= lim[1, 1] and lim[0, 0] <= wrap(cf[0]) <= lim[0, 1]
        assert ok == feasible, (x, y, q, cf)
        if ok:
            n_checked += 1
            assert q[2] == 0.0
            assert wrap(q[0] - cf[0]) == pytest.approx(0, abs=1e-9)
            assert q[1] == pytest.approx(cf[1], abs=1e-9)
    assert n_checked > 150


def test_solutions_reach_the_target_within_limits_and_branch(human_arm):
    rng = np.random.default_rng(1)
    pts = np.c_[rng.uniform(0.3, 0.9, 200), rng.uniform(-0.6, 0.6, 200)]
    for name in ("straight_wrist", "horizontal_tool"):
        res = PostureSolver(human_arm, name).solve(pts)
        assert res.reachable.any()
        q = res.q[res.reachable]
        np.testing.assert_allclose(human_arm.contact_position(q), pts[res.reachable], atol=1e-9)
        assert np.all(q >= human_arm.limits[:, 0] - 1e-9) and np.all(q <= human_arm.limits[:, 1] + 1e-9)
        assert np.all(q[:, 1] >= 0)
        assert np.all(np.isnan(res.q[~res.reachable]))
        if name == "horizontal_tool":
            ang = np.mod(human_arm.contact_orientation(q) + math.pi, 2 * math.pi) - math.pi  # the same direction
            np.testing.assert_allclose(ang, 0.0, atol=1e-9)


def test_unreachable_point_is_an_error_naming_the_reason(human_arm):
    solver = PostureSolver(human_arm, "straight_wrist")
    with pytest.raises(UnreachableError, match=r"point \(2, 0\) m is not reachable by human_arm under policy straight_wrist: outside the reach"):
        solver.posture([2.0, 0.0])
    # within reach of the folded arm only with the elbow beyond its 160 deg limit
    with pytest.raises(UnreachableError, match="joint limits of arm/elbow"):
        solver.posture([0.44, 0.0])


def test_policy_parsing(human_arm):
    p = parse_policy(human_arm, "fix:wrist=0.2,branch:arm/elbow>=0")
    assert p.fixed == ((2, 0.2),) and p.branch == ((1, 1),)
    q = PostureSolver(human_arm, p).posture([0.6, -0.2])
    assert q[2] == pytest.approx(0.2) and q[1] >= 0
    assert parse_policy(human_arm, "tool:0.1").tool_angle == pytest.approx(0.1)
    for bad, msg in [
        ("fix:knee=0", "expected a joint of human_arm"),
        ("wobble", "expected a preset"),
        ("fix:wrist=abc", "expected a number"),
        ("branch:elbow>0", "expected branch:JOINT>=0"),
    ]:
        with pytest.raises(InputError, match=msg):
            parse_policy(human_arm, bad)
    with pytest.raises(InputError, match="fix 1 more joint"):
        PostureSolver(human_arm, Policy("free"))
    with pytest.raises(InputError, match="cannot meet"):
        PostureSolver(human_arm, parse_policy(human_arm, "fix:shoulder=0,fix:wrist=0"))


def test_posture_never_imports_optimize():
    """The impulse-optimal policy is solved a layer up (impulsekit.optimize.policy); no import back, not even in a function."""
    import ast
    import pathlib

    import impulsekit.posture

    for path in pathlib.Path(impulsekit.posture.__file__).parent.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            assert not any(n.startswith("impulsekit.optimize") for n in names), f"{path.name} imports {names}"
            assert not (isinstance(node, ast.Name) and node.id == "importlib"), path.name


def test_impulse_optimal_is_solved_a_layer_up(human_arm):
    """PostureSolver refuses the impulse-optimal policy, naming the function that solves it; that
    function gives the optimiser for it and inverse kinematics for the others, and both check
    their targets the same way and answer one point alike."""
    from impulsekit.optimize.policy import ImpulseOptimalPostures, posture_solver

    with pytest.raises(InputError, match=r"posture_solver\(model, policy\)"):
        PostureSolver(human_arm, "impulse_optimal")
    opt, ik_ = posture_solver(human_arm, "impulse_optimal,fix:wrist=0"), posture_solver(human_arm, "straight_wrist")
    assert isinstance(opt, ImpulseOptimalPostures) and type(ik_) is PostureSolver
    for solver in (opt, ik_):
        with pytest.raises(InputError, match="expected finite points with 2 coordinates"):
            solver.solve([[0.5, np.nan]])
        with pytest.raises(InputError, match="expected finite points with 2 coordinates"):
            solver.posture([0.5, -0.3, 0.0])
    # with the wrist fixed the pinned point leaves one posture: the optimiser finds inverse kinematics' one
    q_opt, q_ik = opt.posture([0.5, -0.3]), ik_.posture([0.5, -0.3])
    assert np.allclose(human_arm.contact_position(q_opt), [0.5, -0.3], atol=1e-8) and abs(q_opt[2]) < 1e-9
    np.testing.assert_allclose(q_opt, q_ik, atol=1e-8)
    with pytest.raises(UnreachableError, match="not reachable"):
        opt.posture([5.0, 0.0])


def test_batched_system_across_chunks_matches_forward_kinematics_and_finite_differences(human_arm):
    """The IK system fed to casadi chunk by chunk (zero-copy buffers): the residual is the contact
    position from the model's forward kinematics minus the target, the Jacobian its central finite
    difference, for a batch spanning several chunks and a partial last one."""
    from impulsekit.posture.ik import CHUNK

    solver = PostureSolver(human_arm, "straight_wrist")
    nw = solver.newton
    rng = np.random.default_rng(3)
    K = 2 * CHUNK + 37
    u = rng.uniform(-1.5, 1.5, (K, len(nw.free)))
    t = rng.uniform(-0.5, 0.5, (K, 2))
    r, J = nw.evaluate(u, t)
    assert r.shape == (K, nw.rows) and J.shape == (K, nw.rows, len(nw.free))
    pos = np.array([human_arm.contact_position(q, check_limits=False) for q in nw.q(u)[:, human_arm.independent_index]])
    assert np.allclose(r, pos - t, atol=1e-12)
    h = 1e-6
    for c in range(len(nw.free)):
        e = np.zeros_like(u)
        e[:, c] = h
        fd = (nw.evaluate(u + e, t)[0] - nw.evaluate(u - e, t)[0]) / (2 * h)
        assert np.allclose(J[:, :, c], fd, atol=1e-7)


def test_a_target_gets_the_same_posture_alone_and_inside_a_large_batch(human_arm):
    """Problems of one batch are independent: chunk boundaries and the batch's other targets change nothing."""
    solver = PostureSolver(human_arm, "horizontal_tool")
    rng = np.random.default_rng(5)
    T = np.c_[rng.uniform(0.3, 0.7, 700), rng.uniform(-0.5, 0.3, 700)]
    big = solver.solve(T)
    assert 0 < big.reachable.sum() < len(T)  # both kinds in the batch
    for k in (0, 63, 64, 65, 511, 512, 699):
        one = solver.solve(T[k])
        assert one.reachable[0] == big.reachable[k] and one.reason[0] == big.reason[k]
        assert np.array_equal(one.q[0], big.q[k], equal_nan=True)


def test_a_target_beyond_any_reach_is_refused_before_it_overflows(human_arm):
    """1e308 m squared is inf: refused up front (no numpy RuntimeWarning, which the suite turns into an error)."""
    with pytest.raises(InputError, match=r"target: expected coordinates within \+-1e\+06 m \(the bound MAX_TARGET\), got 1e\+308"):
        PostureSolver(human_arm, "straight_wrist").solve([[1e308, 1e308]])
