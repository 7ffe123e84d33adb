"""Constrained posture and stroke optimisation against dense brute force, on the human arm and the testbed.

The references are independent of the NLP: they evaluate eq. (19) from the generated G and I*
at every posture of a dense grid and keep the best one satisfying the same constraints.

(:mod:`tests.support.brute_force`: a grid over box and polygon regions, and a closed-form
sweep with the contact pinned).

"Within its resolution": the optimum may exceed the grid's best by at most the largest change
of F_imp between the grid's best posture and its grid neighbours (doubled, for a bound lying
between grid points).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from impulsekit.core.destination import RECORD
from impulsekit.optimize import (
    Box,
    Constraints,
    InfeasibleError,
    InternalBound,
    Point,
    Polytope,
    PostureOptimizer,
    StrokeOptimizer,
    UnboundedImpulseError,
)
from impulsekit.optimize.policy import posture_solver
from impulsekit.posture import PostureSolver
from tests.support.brute_force import SPEED, grid_optimum, pinned_optimum, wrap

# ----------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def opt_human(human_arm):
    return PostureOptimizer(human_arm)


@pytest.fixture(scope="module")
def opt_testbed(testbed):
    return PostureOptimizer(testbed)


def assert_feasible(model, res, box=None, polygon=None, limits=None, tool=None, internal=()):
    lim = np.array(model.limits if limits is None else limits)
    q = res.q
    assert np.all(q >= lim[:, 0] - 1e-9) and np.all(q <= lim[:, 1] + 1e-9), q
    x = model.contact_position(q)
    np.testing.assert_allclose(x, res.contact_point, atol=1e-12)
    if box is not None:
        assert box[0] - 1e-7 <= x[0] <= box[1] + 1e-7 and box[2] - 1e-7 <= x[1] <= box[3] + 1e-7, x
    if polygon is not None:
        assert polygon.contains(x, 1e-7)[0], x
    if tool is not None:
        th = wrap(model.contact_orientation(q) - 0.5 * (tool[0] + tool[1]))
        assert abs(th) <= 0.5 * (tool[1] - tool[0]) + 1e-7
    n = res.direction
    F = model.impulse(q, n, speed=SPEED, workpiece_mass=res.task["workpiece_mass"])
    assert res.impulse == pytest.approx(F, rel=1e-10)
    out = model.evaluate("internal_impulse", q=q, direction=n, velocity=SPEED * n, object_velocity=np.zeros(2), restitution=0.0,
                         workpiece_inverse_mass=1 / res.task["workpiece_mass"])["internal_force"][0]
    np.testing.assert_allclose(np.linalg.norm(out, axis=0), res.internal_force, rtol=1e-10)
    for j, L in internal:
        assert np.linalg.norm(out[:, j]) <= L * (1 + 1e-6)


PAPER = (0.35, 0.65, -0.4, 0.4)
PROBLEMS = [
    # (model, box, direction, mass, limits override, tool angle bounds, internal (joint, limit))
    ("human_arm", PAPER, "x", 0.35, None, None, ()),
    ("human_arm", (0.35, 0.65, 0.0, 0.4), (0.8, -0.6), 0.7, None, None, ()),
    ("human_arm", (0.35, 0.65, -0.4, 0.0), "x", 0.35, {"wrist": (-0.3, 0.3), "shoulder": (-2.0, 1.0)}, None, ()),
    ("human_arm", PAPER, "tool", 0.35, None, (-0.4, 0.2), ()),
    ("testbed", (0.30, 0.40, -0.35, -0.2), "x", 0.35, None, None, ()),
    ("testbed", (0.2, 0.5, -0.3, 0.3), (0.0, -1.0), 0.7, None, (-1.0, 0.5), ()),
]


@pytest.mark.parametrize("problem", PROBLEMS, ids=lambda p: f"{p[0]}-{p[2]}-{p[3]}")
def test_optimum_at_least_as_good_as_the_brute_force_grid(problem, opt_human, opt_testbed):
    name, box, d, mass, lim_over, tool, internal = problem
    opt = opt_human if name == "human_arm" else opt_testbed
    model = opt.model
    cons = Constraints(limits=lim_over, region=Box(box[0::2], box[1::2]), tool_angle=tool)
    res = opt.solve(cons, direction=d, workpiece_mass=mass, starts=16)
    assert res.success and res.status == "optimal", res.message
    from impulsekit.optimize import resolve_limits

    lim = resolve_limits(model, lim_over)
    assert_feasible(model, res, box=box, limits=lim, tool=tool)
    Fg, qg, resolution = grid_optimum(model, d, mass, box=box, limits=lim, tool=tool)
    assert res.impulse >= Fg - 1e-9, (res.impulse, Fg, qg)
    assert res.impulse - Fg <= 2 * resolution + 1e-9, (res.impulse, Fg, resolution)
    # the answer is stationary: every start that converged ends no better than the best
    assert all(s.impulse <= res.impulse + 1e-12 for s in res.starts if s.success)
    assert res.iterations == sum(s.iterations for s in res.starts) and res.seconds > 0


def test_polygon_region_against_the_grid(opt_human, human_arm):
    poly = Polytope.from_vertices([(0.35, -0.4), (0.65, -0.4), (0.65, 0.1), (0.4, 0.3)])
    res = opt_human.solve(Constraints(region=poly), workpiece_mass="hard")
    assert res.success
    assert_feasible(human_arm, res, polygon=poly)
    Fg, _, resolution = grid_optimum(human_arm, "x", 0.7, polygon=poly)
    assert Fg - 1e-9 <= res.impulse <= Fg + 2 * resolution + 1e-9
    # the same region written in the other winding order is the same region
    res2 = opt_human.solve(Constraints(region=Polytope.from_vertices(poly.vertices[::-1])), workpiece_mass="hard")
    assert res2.impulse == pytest.approx(res.impulse, rel=1e-9)


def test_pinned_points_match_the_closed_form_sweep(opt_human, opt_testbed):
    rng = np.random.default_rng(5)
    for opt, n_pts in ((opt_human, 30), (opt_testbed, 15)):
        model = opt.model
        pts = np.c_[rng.uniform(0.3, 0.65, n_pts), rng.uniform(-0.45, 0.4, n_pts)] if model.name == "human_arm" else \
            np.c_[rng.uniform(0.25, 0.45, n_pts), rng.uniform(-0.4, 0.0, n_pts)]
        pr = opt.solve_points(pts, direction=(1, 0), workpiece_mass=0.35)
        for k, p in enumerate(pts):
            Fb, qb, resolution = pinned_optimum(model, p)
            if qb is None:
                assert not pr.success[k]
                continue
            assert pr.success[k], pr.reason[k]
            np.testing.assert_allclose(model.contact_position(pr.q[k]), p, atol=1e-8)
            assert pr.impulse[k] >= Fb - 1e-9, (model.name, p, pr.impulse[k], Fb)
            assert pr.impulse[k] <= Fb + 2 * resolution + 1e-9, (model.name, p, pr.impulse[k], Fb, resolution)
        # a single pinned solve agrees with the batch
        one = opt.solve(Constraints(region=Point(pts[0])), direction=(1, 0), workpiece_mass=0.35)
        assert one.impulse == pytest.approx(pr.impulse[0], rel=1e-8)


def test_internal_impulse_bound_binds_changes_the_answer_and_holds(opt_human, human_arm):
    cons = Constraints(region=Box(PAPER[0::2], PAPER[1::2]))
    free = opt_human.solve(cons)
    wrist_free = free.internal_force[2]
    L = 0.5 * wrist_free
    bound = (InternalBound("wrist", force=L),)
    res = opt_human.solve(cons.replace(internal=bound))
    assert res.success
    assert res.impulse < free.impulse - 1e-4
    assert np.max(np.abs(res.q - free.q)) > 1e-2
    assert_feasible(human_arm, res, box=PAPER, internal=[(2, L)])
    act = [a for a in res.active_constraints if a.kind == "internal_force"]
    assert len(act) == 1 and act[0].value == pytest.approx(L, rel=1e-6) and act[0].impulse_sensitivity > 0
    Fg, _, resolution = grid_optimum(human_arm, "x", 0.35, box=PAPER, internal=[(2, L)])
    assert Fg - 1e-9 <= res.impulse <= Fg + 2 * resolution + 1e-9
    # a bound looser than what the free optimum carries changes nothing
    loose = opt_human.solve(cons.replace(internal=(InternalBound("wrist", force=2 * wrist_free),)))
    assert loose.impulse == pytest.approx(free.impulse, rel=1e-9)
    assert not [a for a in loose.active_constraints if a.kind == "internal_force"]


def test_sensitivities_match_finite_differences(opt_human):
    base = Constraints(region=Box((0.35, -0.4), (0.65, 0.4)), internal=(InternalBound("wrist", force=0.1),))
    res = opt_human.solve(base)
    act = {a.kind: a for a in res.active_constraints}
    assert {"internal_force", "region"} <= set(act)
    h = 1e-4
    up = opt_human.solve(base.replace(internal=(InternalBound("wrist", force=0.1 + h),)), starts=0, initial=res.q)
    assert (up.impulse - res.impulse) / h == pytest.approx(act["internal_force"].impulse_sensitivity, rel=2e-2)
    reg = [a for a in res.active_constraints if a.kind == "region"][0]
    lo = np.array([0.35, -0.4])
    hi = np.array([0.65, 0.4])
    axis = "xy".index(reg.name.split()[1])
    (lo if reg.side == "lower" else hi)[axis] += h
    moved = opt_human.solve(base.replace(region=Box(tuple(lo), tuple(hi))), starts=0, initial=res.q)
    assert (moved.impulse - res.impulse) / h == pytest.approx(reg.impulse_sensitivity, rel=5e-2, abs=1e-6)


def test_infeasible_region_is_reported_not_answered(opt_human):
    res = opt_human.solve(Constraints(region=Box((1.5, -0.1), (1.6, 0.1))))
    assert res.status == "infeasible" and not res.success
    assert "no posture of human_arm satisfies the constraints" in res.message and "box [1.5, 1.6]" in res.message
    assert math.isnan(res.impulse) and np.all(np.isnan(res.q))
    d = res.to_dict()
    assert d["impulse"] is None and d["joints"] is None and d["success"] is False
    with pytest.raises(InfeasibleError, match="no posture"):
        res.raise_for_status()
    # an internal bound nothing can meet in the region is infeasible too
    tiny = opt_human.solve(Constraints(region=Point((0.5, -0.3)), internal=(InternalBound("shoulder", force=1e-6),)))
    assert tiny.status == "infeasible"


def test_rigid_wall_singular_posture_is_unbounded(opt_human):
    region = Box((0.9, -0.2), (1.2, 0.2))  # contains the fully stretched arm (reach 1.09 m along +x)
    res = opt_human.solve(Constraints(region=region), workpiece_mass="wall")
    assert res.status == "unbounded" and not res.success and math.isinf(res.impulse)
    assert "unbounded" in res.message
    with pytest.raises(UnboundedImpulseError):
        res.raise_for_status()
    # with a workpiece the same region has a finite answer: the workpiece alone takes the blow, (1+e) |v| M_c
    soft = opt_human.solve(Constraints(region=region), workpiece_mass=0.35)
    assert soft.success and soft.impulse == pytest.approx(SPEED * 0.35, rel=1e-6)


def test_problem_is_built_once_and_reused(human_arm):
    opt = PostureOptimizer(human_arm)
    box = Constraints(region=Box((0.35, -0.4), (0.65, 0.4)))
    a = opt.solve(box, direction=(1, 0), workpiece_mass="soft")
    b = opt.solve(box.replace(region=Box((0.3, -0.2), (0.5, 0.1)), limits={"wrist": (-0.5, 0.5)}), direction=(0.6, -0.8),
                  workpiece_mass="hard", speed=1.0)
    assert len(opt._nlps) == 1  # new values, same structure
    fresh = PostureOptimizer(human_arm).solve(box.replace(region=Box((0.3, -0.2), (0.5, 0.1)), limits={"wrist": (-0.5, 0.5)}),
                                              direction=(0.6, -0.8), workpiece_mass="hard", speed=1.0)
    assert b.impulse == pytest.approx(fresh.impulse, rel=1e-12) and a.success
    # without internal bounds the maximiser does not depend on the workpiece mass or the speed (eq. 19 scales)
    c = opt.solve(box, direction=(1, 0), workpiece_mass="hard", speed=0.2)
    np.testing.assert_allclose(c.q, a.q, atol=1e-6)


def test_result_serialises(opt_human, tmp_path):
    res = opt_human.solve(Constraints(region=Box((0.35, -0.4), (0.65, 0.4)), internal=(InternalBound("wrist", force=0.1),)))
    d = json.loads(json.dumps(res.to_dict()))
    for key in ("impulse", "joints", "contact_point", "status", "success", "active_constraints", "iterations", "seconds"):
        assert key in d
    assert d["joints"] == dict(zip(res.joints, res.q.tolist()))
    res.to_csv(tmp_path / "starts.csv")
    rows = (tmp_path / "starts.csv").read_text().splitlines()
    assert rows[0].startswith("# posture optimisation") and len(rows) == 2 + len(res.starts)
    assert sum(r.split(",")[4] == "1" for r in rows[2:]) == 1  # the answer is flagged once


def test_bad_input_is_an_input_error(opt_human):
    from impulsekit.core.errors import InputError

    for kw, msg in [
        (dict(constraints=Constraints(limits=[[0, 1]])), "limits: expected 3"),
        (dict(constraints=Constraints(limits={"knee": (0, 1)})), "expected a joint of human_arm"),
        (dict(constraints=Constraints(limits={"wrist": (1, 0)})), "expected lo <= hi"),
        (dict(constraints=Constraints(tool_angle=(0, 7))), "hi - lo < 2 pi"),
        (dict(direction=(0, 0)), "non-zero"),
        (dict(workpiece_mass=-1), "positive mass"),
        (dict(constraints=Constraints(region=Point((1, 2, 3)))), "expected 2 coordinates"),
    ]:
        with pytest.raises(InputError, match=msg):
            opt_human.solve(**kw)
    with pytest.raises(InputError, match="min < max"):
        Box((0.5, 0), (0.4, 1))
    with pytest.raises(InputError, match="convex polygon"):
        Polytope.from_vertices([(0, 0), (1, 1), (1, 0), (0, 1)])


# ----------------------------------------------------------------------------- the posture policy


def test_impulse_optimal_policy_dominates_every_other_policy(human_arm):
    from impulsekit.analysis import grid, impulse_map

    x, y = grid(0.35, 0.65, 0.05), grid(-0.4, 0.4, 0.05)
    best = impulse_map(human_arm, x, y, "impulse_optimal", workpiece_mass="soft")
    assert best.policy.optimize == (1.0, 0.0) and best.reachable.all()
    for other in ("straight_wrist", "horizontal_tool"):
        mp = impulse_map(human_arm, x, y, other, workpiece_mass="soft")
        sel = mp.reachable
        assert np.all(best.impulse[sel] >= mp.impulse[sel] - 1e-9), other
    # and it is the pinned optimum of the optimiser and of the closed-form sweep
    for (i, j) in [(0, 0), (5, 3), (16, 6)]:
        Fb, _, resolution = pinned_optimum(human_arm, np.array([x[j], y[i]]))
        assert Fb - 1e-9 <= best.impulse[i, j] <= Fb + 2 * resolution + 1e-9
    # combined with other terms: a fixed wrist leaves the straight-wrist posture
    q = posture_solver(human_arm, "impulse_optimal,fix:wrist=0").posture([0.5, -0.3])
    np.testing.assert_allclose(q, PostureSolver(human_arm, "straight_wrist").posture([0.5, -0.3]), atol=1e-8)


# ----------------------------------------------------------------------------- strokes


@pytest.fixture(scope="module")
def stroke_human(human_arm):
    return StrokeOptimizer(human_arm)


def _stroke_reference(model, xs, heights, objective, limits=None):
    best = (-np.inf, None)
    for h in heights:
        F = [pinned_optimum(model, np.array([x, h]), limits=limits, samples=1201)[0] for x in xs]  # noqa: E501
        v = np.mean(F) if objective == "mean" else np.min(F)
        if v > best[0]:
            best = (v, h)
    return best


@pytest.mark.parametrize("objective", ["mean", "min"])
def test_stroke_height_against_a_height_scan(stroke_human, human_arm, objective):
    xs = np.linspace(0.35, 0.65, 7)
    res = stroke_human.solve((0.35, 0.65), 7, (-0.4, 0.4), objective=objective)
    assert res.success, res.message
    np.testing.assert_allclose(human_arm.contact_position(res.q), res.points, atol=1e-8)
    np.testing.assert_allclose(res.points[:, 1], res.height)
    F = human_arm.impulse(res.q, (1, 0), speed=SPEED, workpiece_mass=0.35)
    np.testing.assert_allclose(res.impulse, F, rtol=1e-10)
    assert res.value == pytest.approx(np.mean(F) if objective == "mean" else np.min(F), rel=1e-9)
    ref, h_ref = _stroke_reference(human_arm, xs, np.arange(-0.4, 0.4001, 0.02), objective)
    assert res.value >= ref - 1e-7, (res.value, ref, res.height, h_ref)
    # within the scan's resolution: its best neighbour heights bracket the optimum's value
    ref_fine, _ = _stroke_reference(human_arm, xs, np.arange(res.height - 0.004, res.height + 0.0041, 0.002), objective)
    assert res.value <= ref_fine + 1e-5


def test_straight_wrist_stroke_agrees_with_the_map(stroke_human, human_arm):
    """Finding (c) by optimisation: the best straight-wrist stroke height, against the map's best row."""
    from impulsekit.analysis import grid, impulse_map

    res = stroke_human.solve((0.35, 0.65), 31, (-0.4, 0.4), Constraints(limits={"wrist": (0.0, 0.0)}))
    assert res.success
    np.testing.assert_allclose(res.q[:, 2], 0.0, atol=1e-12)
    mp = impulse_map(human_arm, grid(0.35, 0.65, 0.01), grid(-0.4, 0.4, 0.01), "straight_wrist", workpiece_mass="soft")
    y_map, mean_map = mp.best_stroke()
    assert abs(res.height - y_map) <= 0.01 + 1e-9
    assert res.mean >= mean_map - 1e-9


def test_posture_change_limit_binds_and_holds(stroke_human):
    free = stroke_human.solve((0.35, 0.65), 11, (-0.4, 0.4))
    step = 0.5 * float(np.max(np.abs(free.posture_change)))
    res = stroke_human.solve((0.35, 0.65), 11, (-0.4, 0.4), max_step=step)
    assert res.success
    assert np.all(np.abs(res.posture_change) <= step * (1 + 1e-6) + 1e-9)
    assert res.value <= free.value + 1e-9
    assert any(a.kind == "posture_change" for a in res.active_constraints)
    loose = stroke_human.solve((0.35, 0.65), 11, (-0.4, 0.4), max_step=10.0)
    assert loose.value == pytest.approx(free.value, rel=1e-7)


def test_infeasible_stroke(stroke_human):
    res = stroke_human.solve((0.35, 0.65), 5, (1.5, 1.6), starts=2)
    assert res.status == "infeasible" and not res.success and "no stroke of human_arm" in res.message
    assert res.to_dict()["impulse"] is None


# ----------------------------------------------------------------------------- command line


def cli(capsys, *args):
    from impulsekit.cli import main

    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_optimize_json_and_files(capsys, tmp_path, opt_human):
    code, out, err = cli(capsys, "optimize", "human_arm", "--box", "0.35,0.65,-0.4,0.4", "--limits", "*,0:2.5,-0.5:0.5", "--mass", "hard",
                         "--starts", "8", "--json", "--out", str(tmp_path), "--map-step", "0.05")
    assert code == 0, err
    d = json.loads(out)
    for key in ("impulse", "joints", "contact_point", "status", "success"):
        assert key in d
    assert d["success"] is True and d["status"] == "optimal"
    q = np.array(list(d["joints"].values()))
    assert 0 <= q[1] <= 2.5 + 1e-9 and -0.5 - 1e-9 <= q[2] <= 0.5 + 1e-9
    lib = opt_human.solve(Constraints(region=Box((0.35, -0.4), (0.65, 0.4)), limits={"elbow": (0, 2.5), "wrist": (-0.5, 0.5)}),
                          workpiece_mass="hard", starts=8)
    assert d["impulse"] == pytest.approx(lib.impulse, rel=1e-9)
    names = sorted(p.name for p in tmp_path.iterdir() if p.name != RECORD)
    assert names == ["human_arm_optimum.json", "human_arm_optimum.png", "human_arm_optimum_starts.csv"]
    assert (tmp_path / "human_arm_optimum.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_infeasible_exits_1_with_a_message(capsys):
    code, out, err = cli(capsys, "optimize", "human_arm", "--box", "1.5,1.6,-0.1,0.1", "--json", "--starts", "4")
    assert code == 1
    d = json.loads(out)
    assert d["success"] is False and d["status"] == "infeasible" and d["impulse"] is None
    assert err.strip().startswith("impulsekit optimize: infeasible: no posture of human_arm")


@pytest.mark.parametrize("args, message", [
    (["--box", "0.35,0.65,-0.4"], "--box: expected 4 numbers"),
    (["--box", "0.65,0.35,-0.4,0.4"], "--box: expected XMIN < XMAX, got 0.65 and 0.35"),
    (["--limits", "0:1,0:1"], "--limits: expected 3 LO:HI pairs"),
    (["--limits", "0:1,2:1,0:1"], "--limits: expected LO < HI for arm/elbow, got 2:1"),
    (["--limits", "0:1,a:1,0:1"], "--limits: expected LO:HI (or *) for arm/elbow"),
    (["--box", "0,1,0,1", "--point", "0.5,0.5"], "region: expected one of --box, --polygon, --point"),
    (["--direction", "0,0"], "--direction: expected a non-zero vector"),
    (["--max-force", "knee=1"], "expected a joint of human_arm"),
    (["--polygon", "0,0,1,1,1,0,0,1"], "convex polygon"),
    (["--starts", "0"], "--starts: expected at least 1"),
    (["--fix", "wrist=abc"], "--fix: expected JOINT=VALUE"),
])
def test_cli_bad_input_exits_2_with_one_line(capsys, tmp_path, args, message):
    out_dir = tmp_path / "out"
    code, out, err = cli(capsys, "optimize", "human_arm", *args, "--out", str(out_dir))
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], err
    assert not out_dir.exists() or not any(out_dir.iterdir())


def test_cli_unknown_model(capsys):
    code, _, err = cli(capsys, "optimize", "no_such_model")
    assert code == 2 and "unknown model 'no_such_model'" in err and len(err.strip().splitlines()) == 1


def test_cli_stroke(capsys, tmp_path):
    code, out, err = cli(capsys, "stroke", "human_arm", "--points", "7", "--max-step", "0.2", "--json", "--out", str(tmp_path),
                         "--map-step", "0.05", "--starts", "4")
    assert code == 0, err
    d = json.loads(out)
    assert d["success"] and len(d["points"]) == 7 and -0.4 <= d["height"] <= 0.4
    assert max(d["max_posture_change"].values()) <= 0.2 + 1e-6
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != RECORD) == ["human_arm_stroke.csv", "human_arm_stroke.json", "human_arm_stroke.png"]
