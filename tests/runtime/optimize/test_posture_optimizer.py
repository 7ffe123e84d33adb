"""Constrained posture and stroke optimisation against dense brute force, on the human arm and the testbed.

The references are independent of the NLP: they evaluate eq. (19) from the generated G and I*
at every posture of a dense grid and keep the best one satisfying the same constraints.

* Box / polygon regions (:func:`grid_optimum`): a planar arm whose first joint turns about z
  at the origin is the same arm, rotated, for every value of that joint; so G I*^-1 G^T is
  computed once per *shape* (q2, q3) and the first joint is swept by rotating the contact
  point and the direction instead (the internal-impulse magnitudes are rotation-invariant too).
* A pinned contact point (:func:`pinned_optimum`): the wrist angle is swept finely and the
  shoulder and elbow follow in closed form (both branches of the two-link sub-problem).

"Within its resolution": the optimum may exceed the grid's best by at most the largest change
of F_imp between the grid's best posture and its grid neighbours (doubled, for a bound lying
between grid points).
"""

from __future__ import annotations

import json
import math
from functools import lru_cache

import numpy as np
import pytest

import impulsekit as ik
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

SPEED = 0.6


def wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def rot(t):
    c, s = np.cos(t), np.sin(t)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


# ----------------------------------------------------------------------------- references


def _check_base_invariance(model):
    assert model.planar and model.n == 3 and all(t == "revolute" for t in model.joint_types)
    origins, _ = model.body_positions(np.zeros(3))
    np.testing.assert_allclose(origins[:, 1], 0.0, atol=1e-15)  # the first joint turns about the origin
    q = np.array([0.3, 0.7, -0.4])
    a = 0.9
    np.testing.assert_allclose(model.contact_position(q + [a, 0, 0]), rot(a) @ model.contact_position(q), atol=1e-14)
    np.testing.assert_allclose(model.inertia(q + [a, 0, 0]), model.inertia(q), atol=1e-14)


@lru_cache(maxsize=8)
def _shapes(model_name: str, lim2: tuple, lim3: tuple, n2: int, n3: int, internal: tuple):
    model = ik.load(model_name)
    _check_base_invariance(model)
    q2, q3 = np.linspace(*lim2, n2), np.linspace(*lim3, n3)
    Q2, Q3 = np.meshgrid(q2, q3, indexing="ij")
    Q = np.c_[np.zeros(Q2.size), Q2.ravel(), Q3.ravel()]
    G = model.contact_jacobian(Q)
    lam_inv = G @ np.linalg.solve(model.inertia(Q), np.swapaxes(G, 1, 2))  # G I*^-1 G^T, (S, 2, 2)
    out = {"Q": Q, "lam_inv": lam_inv, "c0": model.contact_position(Q), "theta0": Q[:, 1] + Q[:, 2], "T": {}}
    for j in internal:
        # the internal impulse is linear in the external one: F_int_j = T_j F~ (T_j from two directions)
        cols = []
        for e in np.eye(2):
            fi = model.evaluate("internal_impulse", q=Q, direction=e, velocity=SPEED * e, object_velocity=np.zeros(2), restitution=0.0,
                                workpiece_inverse_mass=0.0)["internal_force"][:, :, j]
            F = model.impulse(Q, e, speed=SPEED, workpiece_mass=math.inf)
            cols.append(-fi / F[:, None])
        out["T"][j] = np.stack(cols, axis=-1)
    return out


def grid_optimum(model, direction="x", mass=0.35, box=None, polygon=None, limits=None, tool=None, internal=(), n=(360, 100, 90)):
    """Best F_imp over a dense posture grid under the same constraints; (F, q, resolution)."""
    lim = np.array(model.limits if limits is None else limits, float)
    n1, n2, n3 = n
    ints = tuple(j for j, _ in internal)
    sh = _shapes(model.name, tuple(lim[1]), tuple(lim[2]), n2, n3, ints)
    inv = 0.0 if math.isinf(mass) else 1.0 / mass
    full = lim[0, 1] - lim[0, 0] >= 2 * math.pi - 1e-9
    q1s = np.linspace(-math.pi, math.pi, n1, endpoint=False) if full else np.linspace(lim[0, 0], lim[0, 1], n1)
    tied = direction == "tool"
    nvec = None if tied else np.asarray(direction if not isinstance(direction, str) else (1.0, 0.0), float)
    nvec = None if tied else nvec / np.linalg.norm(nvec)
    best = (-np.inf, None, None)
    vals = np.full((n1, len(sh["Q"])), np.nan)
    for a0 in range(0, n1, 60):
        q1 = q1s[a0:a0 + 60]
        R = rot(q1)  # (b, 2, 2)
        c = np.einsum("bij,sj->bsi", R, sh["c0"])
        if tied:  # n = the tool axis: in the shape's frame it does not depend on q1
            nn = np.broadcast_to(np.stack([np.cos(sh["theta0"]), np.sin(sh["theta0"])], -1), (len(q1), len(sh["Q"]), 2))
        else:
            nn = np.broadcast_to(np.einsum("bji,j->bi", R, nvec)[:, None, :], (len(q1), len(sh["Q"]), 2))
        mob = np.einsum("bsi,sij,bsj->bs", nn, sh["lam_inv"], nn)
        F = SPEED / (mob + inv)
        ok = np.ones(F.shape, dtype=bool)
        if box is not None:
            ok &= (c[..., 0] >= box[0]) & (c[..., 0] <= box[1]) & (c[..., 1] >= box[2]) & (c[..., 1] <= box[3])
        if polygon is not None:
            ok &= polygon.contains(c.reshape(-1, 2)).reshape(ok.shape)
        if tool is not None:
            th = wrap(q1[:, None] + sh["theta0"][None, :] - 0.5 * (tool[0] + tool[1]))
            ok &= np.abs(th) <= 0.5 * (tool[1] - tool[0])
        for j, L in internal:
            ok &= F * np.linalg.norm(np.einsum("sij,bsj->bsi", sh["T"][j], nn), axis=-1) <= L
        Fm = np.where(ok, F, np.nan)
        vals[a0:a0 + len(q1)] = Fm
        if np.isfinite(Fm).any():
            b, s = np.unravel_index(np.nanargmax(Fm), Fm.shape)
            if Fm[b, s] > best[0]:
                best = (float(Fm[b, s]), np.r_[q1[b], sh["Q"][s, 1:]], (a0 + b, s))
    if best[1] is None:
        return -np.inf, None, 0.0
    # resolution: the largest change of F_imp to a grid neighbour of the best posture
    b, s = best[2]
    i2, i3 = np.unravel_index(s, (n2, n3))
    q0 = best[1]
    h = np.array([q1s[1] - q1s[0], (lim[1, 1] - lim[1, 0]) / (n2 - 1), (lim[2, 1] - lim[2, 0]) / (n3 - 1)])
    nb = np.array([q0 + h * np.array(d) for d in np.ndindex(3, 3, 3)]) - h
    d = "tool" if tied else nvec
    # the neighbours of a best posture at a limit lie past it: the physics there is what counts
    if tied:
        th = nb.sum(axis=1)
        Fn = np.array([model.impulse(qq, (math.cos(t), math.sin(t)), speed=SPEED, workpiece_mass=mass, check_limits=False) for qq, t in zip(nb, th)])
    else:
        Fn = model.impulse(nb, d, speed=SPEED, workpiece_mass=mass, check_limits=False)
    return best[0], best[1], float(np.max(np.abs(Fn - best[0])))


def pinned_optimum(model, p, direction=(1.0, 0.0), mass=0.35, limits=None, samples=4001):
    """Best F_imp with the contact at p: the wrist swept, shoulder and elbow in closed form.

    Returns (F, q, resolution): resolution is the largest change of F_imp from the best sample
    to its neighbours along the sweep (the optimum may lie between samples, or beyond the last
    feasible one where a joint reaches its limit).
    """
    lim = np.array(model.limits if limits is None else limits, float)
    q3 = np.linspace(lim[2, 0], lim[2, 1], samples)
    origins, _ = model.body_positions(np.zeros(3))
    j2 = origins[:, 2]
    d = model.contact_position(np.c_[np.zeros(samples), np.zeros(samples), q3]) - j2
    a, b = np.linalg.norm(j2), np.linalg.norm(d, axis=1)
    K = (p @ p - a * a - b * b) / (2 * a * b)
    best = (-np.inf, None, 0.0)
    for sgn in (1, -1):
        q2 = sgn * np.arccos(np.clip(K, -1, 1)) - np.arctan2(d[:, 1], d[:, 0]) + math.atan2(j2[1], j2[0])
        c0 = j2 + np.einsum("sij,sj->si", rot(q2), d)
        q1 = math.atan2(p[1], p[0]) - np.arctan2(c0[:, 1], c0[:, 0])
        Q = np.c_[q1, q2, q3]
        for j in range(3):  # into the limits (a full-turn joint: its representative there)
            lo, hi = lim[j]
            col = wrap(Q[:, j])
            if hi - lo >= 2 * math.pi - 1e-9:
                col = lo + np.mod(col - lo, 2 * math.pi)
            Q[:, j] = np.where((col >= lo - 1e-12) & (col <= hi + 1e-12), col, np.nan)
        ok = (np.abs(K) <= 1) & np.all(np.isfinite(Q), axis=1)
        if not ok.any():
            continue
        np.testing.assert_allclose(model.contact_position(Q[ok]), np.broadcast_to(p, (ok.sum(), 2)), atol=1e-9)
        F = np.full(samples, np.nan)
        F[ok] = model.impulse(Q[ok], direction, speed=SPEED, workpiece_mass=mass)
        k = int(np.nanargmax(F))
        if F[k] > best[0]:
            nb = [F[i] for i in (k - 1, k + 1) if 0 <= i < samples and np.isfinite(F[i])]
            best = (float(F[k]), Q[k], max((abs(F[k] - f) for f in nb), default=0.0))
    return best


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
    act = [a for a in res.active if a.kind == "internal_force"]
    assert len(act) == 1 and act[0].value == pytest.approx(L, rel=1e-6) and act[0].impulse_sensitivity > 0
    Fg, _, resolution = grid_optimum(human_arm, "x", 0.35, box=PAPER, internal=[(2, L)])
    assert Fg - 1e-9 <= res.impulse <= Fg + 2 * resolution + 1e-9
    # a bound looser than what the free optimum carries changes nothing
    loose = opt_human.solve(cons.replace(internal=(InternalBound("wrist", force=2 * wrist_free),)))
    assert loose.impulse == pytest.approx(free.impulse, rel=1e-9)
    assert not [a for a in loose.active if a.kind == "internal_force"]


def test_sensitivities_match_finite_differences(opt_human):
    base = Constraints(region=Box((0.35, -0.4), (0.65, 0.4)), internal=(InternalBound("wrist", force=0.1),))
    res = opt_human.solve(base)
    act = {a.kind: a for a in res.active}
    assert {"internal_force", "region"} <= set(act)
    h = 1e-4
    up = opt_human.solve(base.replace(internal=(InternalBound("wrist", force=0.1 + h),)), starts=0, initial=res.q)
    assert (up.impulse - res.impulse) / h == pytest.approx(act["internal_force"].impulse_sensitivity, rel=2e-2)
    reg = [a for a in res.active if a.kind == "region"][0]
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
    assert any(a.kind == "posture_change" for a in res.active)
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
    names = sorted(p.name for p in tmp_path.iterdir())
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
    assert sorted(p.name for p in tmp_path.iterdir()) == ["human_arm_stroke.csv", "human_arm_stroke.json", "human_arm_stroke.png"]
