"""What the optimiser remembers between solves, and the cheaper polishes of solve_points (issue 14).

- The resolved task is remembered per optimiser, keyed by value: a repeated task gives the
  same answer as a fresh optimiser, a changed one (also an array or a dict changed in place)
  is resolved again, never served stale; an answer's arrays are the caller's own.
- The polishes of ``solve_points`` start IPOPT's barrier low (their starts are screened and
  feasible): fewer iterations than from the default barrier, the same optima, and those are
  the brute-force optima of the pinned 1-DOF problem.
"""

from __future__ import annotations

import numpy as np

from impulsekit.optimize import Box, Constraints, PostureOptimizer
from impulsekit.optimize import settings as S
from tests.support.brute_force import pinned_optimum

BOX = Box((0.35, -0.4), (0.65, 0.4))


def test_task_key_is_by_value_and_refuses_what_it_cannot_see_into():
    from impulsekit.optimize.task_keys import immutable, task_key

    a = task_key(Constraints(region=Box((0.35, -0.4), (0.65, 0.4))), "x", 0.6, "soft", 0.0)
    b = task_key(Constraints(region=Box([0.35, -0.4], np.array([0.65, 0.4]))), "x", 0.6, "soft", 0.0)
    assert a is not None and a == b and hash(a) == hash(b)
    assert a != task_key(Constraints(region=Box((0.35, -0.4), (0.66, 0.4))), "x", 0.6, "soft", 0.0)
    assert a != task_key(Constraints(region=Box((0.35, -0.4), (0.65, 0.4))), "x", 0.6, "hard", 0.0)
    lim = np.zeros((3, 2))
    k1 = task_key(Constraints(limits=lim), "x", 0.6, "soft", 0.0)
    lim[0, 1] = 1.0
    assert k1 != task_key(Constraints(limits=lim), "x", 0.6, "soft", 0.0)  # an array is keyed by its values
    assert task_key(Constraints(), object(), 0.6, "soft", 0.0) is None  # an object it cannot see into
    assert immutable((Constraints(region=BOX), "x", 0.6, "soft", 0.0))
    assert not immutable((Constraints(limits=lim), "x", 0.6, "soft", 0.0))
    assert not immutable((Constraints(limits={"shoulder": [0, 1]}), "x", 0.6, "soft", 0.0))


def test_remembered_task_gives_the_fresh_answer_and_follows_changes(human_arm):
    opt = PostureOptimizer(human_arm)
    cons = Constraints(region=BOX)
    first = opt.solve(cons, starts=2)
    again = opt.solve(cons, starts=2)
    fresh = PostureOptimizer(human_arm).solve(Constraints(region=Box((0.35, -0.4), (0.65, 0.4))), starts=2)
    for r in (again, fresh):
        np.testing.assert_array_equal(r.q, first.q)
        assert r.impulse == first.impulse and r.constraints == first.constraints and r.task == first.task
    # each result owns its arrays and descriptions
    again.constraints["summary"] = "changed"
    again.starts[0].q0[:] = 0.0
    third = opt.solve(cons, starts=2)
    assert third.constraints == first.constraints
    np.testing.assert_array_equal(third.starts[0].q0, first.starts[0].q0)
    # limits given as an array and changed in place between solves: resolved again
    lim = np.array(human_arm.joint_limits, dtype=float)
    c2 = Constraints(region=BOX, limits=lim)
    r1 = opt.solve(c2, starts=2)
    lim[0] = (r1.q[0] + 0.3, r1.q[0] + 0.6)  # the first answer is now outside the shoulder's range
    r2 = opt.solve(c2, starts=2)
    assert r2.success
    assert lim[0, 0] - 1e-7 <= r2.q[0] <= lim[0, 1] + 1e-7
    assert r2.impulse < r1.impulse
    assert r2.impulse == PostureOptimizer(human_arm).solve(Constraints(region=BOX, limits=lim.copy()), starts=2).impulse
    # another direction with the very same constraints object is another task
    up = opt.solve(cons, direction="y", starts=2)
    assert up.task["direction"] == [0.0, 1.0]
    assert up.impulse == PostureOptimizer(human_arm).solve(cons, direction="y", starts=2).impulse


def _points_counting_polishes(model, pts, monkeypatch):
    """solve_points at pts, and the IPOPT iterations of each polish."""
    from impulsekit.optimize.posture_optimizer import PostureOptimizer as P

    its, run = [], P._run

    def counted(self, *a, **kw):
        r = run(self, *a, **kw)
        its.append(r.iterations)
        return r

    monkeypatch.setattr(P, "_run", counted)
    pr = P(model).solve_points(pts, direction=(1, 0), workpiece_mass=0.35)
    monkeypatch.setattr(P, "_run", run)
    return pr, np.array(its)


PTS = np.c_[np.random.default_rng(14).uniform(0.3, 0.65, 24), np.random.default_rng(15).uniform(-0.45, 0.4, 24)]


def test_polishes_take_few_iterations_to_the_brute_force_optima(human_arm, monkeypatch):
    pr, its = _points_counting_polishes(human_arm, PTS, monkeypatch)
    assert its.size >= pr.success.sum() > 10
    # from the default barrier (mu_init 1e-2) a polish took 5.2 IPOPT iterations on average (the paper's
    # maps: 26,692 over 4,786 polishes); its start is screened and feasible, the barrier starts low
    assert its.mean() <= 4.0, (its.mean(), np.bincount(its))
    for k in np.flatnonzero(pr.success):
        Fb, qb, resolution = pinned_optimum(human_arm, PTS[k])  # brute force along the 1-DOF set of postures
        assert qb is not None
        np.testing.assert_allclose(human_arm.contact_position(pr.q[k]), PTS[k], atol=1e-8)
        assert Fb - 1e-9 <= pr.impulse[k] <= Fb + 2 * resolution + 1e-9


def test_polishes_end_where_the_default_barrier_does(human_arm, monkeypatch):
    new, its_new = _points_counting_polishes(human_arm, PTS, monkeypatch)
    import impulsekit.optimize.problem as problem_module

    monkeypatch.setattr(problem_module, "POLISH_OPTIONS", {})  # the polishes as before: the barrier from IPOPT_OPTIONS' mu_init
    old, its_old = _points_counting_polishes(human_arm, PTS, monkeypatch)
    np.testing.assert_array_equal(new.success, old.success)
    np.testing.assert_allclose(new.impulse[new.success], old.impulse[old.success], rtol=1e-9)
    np.testing.assert_allclose(new.q[new.success], old.q[old.success], atol=1e-6)
    assert its_new.sum() <= 0.8 * its_old.sum(), (its_new.sum(), its_old.sum())


def test_polish_options_keep_what_the_caller_set(human_arm):
    target = np.array([[0.5, -0.2]])
    default = PostureOptimizer(human_arm)
    default.solve_points(target, direction=(1, 0), workpiece_mass=0.35)
    nlp = next(iter(default._nlps.values()))
    assert nlp.polish_buffered is nlp.polish_buffered  # built once
    assert nlp.polish_buffered.stats()["iterations"]["mu"][0] == S.POLISH_OPTIONS["ipopt.mu_init"]
    own = PostureOptimizer(human_arm, {"ipopt.mu_init": 1e-3, "ipopt.max_iter": 1})
    pr = own.solve_points(target, direction=(1, 0), workpiece_mass=0.35)
    st = next(iter(own._nlps.values())).polish_buffered.stats()
    assert st["iterations"]["mu"][0] == 1e-3  # the caller's barrier, not the polishes' default
    assert st["iter_count"] <= 1 and st["return_status"] == "Maximum_Iterations_Exceeded"
    assert pr.iterations[0] >= 1


def test_buffered_call_skips_only_unchangeable_inputs():
    import casadi as ca

    from impulsekit.core.buffers import BufferedFunction

    x, y = ca.SX.sym("x", 2), ca.SX.sym("y", 2)
    B = BufferedFunction(ca.Function("f", [x, y], [2 * x + y]))
    ro = np.array([1.0, 2.0])
    ro.flags.writeable = False
    w = np.array([10.0, 20.0])
    np.testing.assert_array_equal(B(ro, w)[0], [12.0, 24.0])
    w[0] = 30.0  # a writable input changed in place is copied again
    np.testing.assert_array_equal(B(ro, w)[0], [32.0, 24.0])
    np.testing.assert_array_equal(B(w, ro)[0], [61.0, 42.0])  # the read-only one in the other slot
    np.testing.assert_array_equal(B(ro, None)[0], [2.0, 4.0])  # and back, with zeros for None
    view = np.array([5.0, 6.0, 7.0])[:2]
    view.flags.writeable = False  # a read-only view: its base may still change, so it is copied every time
    np.testing.assert_array_equal(B(view, ro)[0], [11.0, 14.0])
    view.base[0] = 0.0
    np.testing.assert_array_equal(B(view, ro)[0], [1.0, 14.0])


def test_wrap_of_one_posture_is_the_array_path_bit_for_bit(human_arm):
    """The plain-float wrap of one posture against wrap_into_range on the same joints (a batch of one)."""
    from impulsekit.core.angles import wrap_into_range
    from impulsekit.optimize.task import resolve_task

    lim = np.array(human_arm.limits, dtype=float)
    lim[0] = (-4.0, -4.0 + 2 * np.pi)  # a full turn from a finite start
    lim[2] = (-np.inf, np.inf)  # unlimited: into [-pi, pi)
    v = resolve_task(human_arm, Constraints(limits=lim))
    assert v.continuous.tolist() == [True, False, True]
    rng = np.random.default_rng(7)
    qs = np.concatenate((rng.uniform(-40, 40, (200, 3)), [[np.nan, 0.1, np.inf], [-4.0, 0.0, -np.pi], [2 * np.pi - 4.0, 0.0, np.pi]]))
    with np.errstate(invalid="ignore"):
        for q in qs:
            got = v.wrap(q)
            want = q.copy()
            want[[0, 2]] = wrap_into_range(q[[0, 2]], lim[[0, 2], 0], lim[[0, 2], 1])
            assert got.tobytes() == want.tobytes(), (q, got, want)
            assert v.wrap(q[None, :])[0].tobytes() == want.tobytes()


def test_one_start_defers_the_analysis_and_fills_it_once(human_arm, monkeypatch):
    """solve() returns the answer at once; contact point, active constraints, ... are computed on the first read, once."""
    import copy
    import pickle
    import threading

    from impulsekit.optimize.posture_optimizer import PostureOptimizer as P

    calls = []
    post = P._post

    def counted(self, *a, **kw):
        calls.append(1)
        return post(self, *a, **kw)

    monkeypatch.setattr(P, "_post", counted)
    opt = PostureOptimizer(human_arm)
    cons = Constraints(region=BOX)
    res = opt.solve(cons, starts=1)
    assert res.success and calls == []  # the answer without the analysis
    best = res.best_start
    assert res.impulse == best.impulse and res.mobility == best.objective and res.arm_effective_mass == 1.0 / best.objective
    np.testing.assert_array_equal(res.q, best.q)
    # every reader sees the same analysis, computed once
    seen = []
    threads = [threading.Thread(target=lambda: seen.append(res.active_constraints)) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(seen) == 4 and all(s is seen[0] for s in seen) and calls == [1]
    np.testing.assert_allclose(res.contact_point, human_arm.contact_position(res.q), atol=1e-12)
    assert res.message.startswith("F_imp = ") and res.task["direction"] == [1.0, 0.0] and calls == [1]
    # pickled, copied and compared: every field, never the filler
    res2 = opt.solve(cons, starts=1)
    back = pickle.loads(pickle.dumps(res2))
    assert "_fill" not in vars(back) and "_fill" not in vars(res2)
    assert back.to_dict() == res2.to_dict() and copy.deepcopy(res).to_dict() == res.to_dict()
    assert {k: v for k, v in res2.to_dict().items() if k != "seconds"} == {k: v for k, v in res.to_dict().items() if k != "seconds"}
    assert res.to_dict()["active_constraints"] == [a.to_dict() for a in res.active_constraints]
    with np.testing.assert_raises(AttributeError):
        res.no_such_field  # noqa: B018


def test_buffered_outputs_are_the_callers_own(human_arm):
    """Each evaluation's outputs survive the next one (one copy of the output buffer per call)."""
    opt = PostureOptimizer(human_arm)
    opt.solve(Constraints(region=BOX), starts=1)
    nlp = next(iter(opt._nlps.values()))
    p = opt._task(Constraints(region=BOX), "x", 0.6, "soft", 0.0).p
    a = nlp.post_buffered(np.array([0.1, 0.5, 0.2]), p)
    kept = [x.copy() for x in a]
    b = nlp.post_buffered(np.array([-0.3, 1.0, 0.4]), p)
    for x, y in zip(a, kept):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[2], b[2])  # another posture, another contact point
    a[2][:] = 7.0  # the caller's own arrays: writing to one touches no other output nor the next call
    np.testing.assert_array_equal(a[0], kept[0])
    np.testing.assert_array_equal(nlp.post_buffered(np.array([-0.3, 1.0, 0.4]), p)[2], b[2])


def test_empty_initial_postures_are_no_warm_start(human_arm):
    """``initial=[]`` (no posture) is as if none were given; it was taken for one posture of no joints and crashed."""
    opt = PostureOptimizer(human_arm)
    cons = Constraints(region=BOX)
    a, b = opt.solve(cons, starts=2, initial=[]), opt.solve(cons, starts=2)
    np.testing.assert_array_equal(a.q, b.q)
    assert [s.origin for s in a.starts] == ["seed", "seed"]


def test_fixed_violation_is_the_reference_violation(human_arm):
    """FixedInputs.violation (plain floats, one pass) gives bound_violation's number, non-finite entries and infinite bounds included."""
    from impulsekit.optimize.bounds import bound_violation

    opt = PostureOptimizer(human_arm)
    task = opt._task(Constraints(region=BOX), "x", 0.6, "soft", 0.0)
    fx = task.fixed
    rng = np.random.default_rng(3)
    lbx, ubx = np.array(fx.lbx), np.array(fx.ubx)
    for k in range(300):
        q = rng.uniform(-4, 4, lbx.size) * (10.0 if k % 7 == 0 else 1.0)
        g = rng.uniform(-1, 1, len(fx.lbg))
        if k % 11 == 0:
            (q if k % 2 else g)[rng.integers(0, 2)] = [np.nan, np.inf, -np.inf][k % 3]
        assert fx.violation(q, g) == bound_violation(q, lbx, ubx, g, fx.lbg, fx.ubg)


def test_one_start_takes_the_pool_point_the_batched_projection_takes(human_arm):
    """starts=1 projects the pool's points one by one; it starts IPOPT where projecting the whole pool at once would.

    The reference: all SEED_POOL points projected in one mapped call, then the first within
    SCREEN_TOL in Halton order, else the least violating. A small box far out makes the first
    point miss often (and some skips miss every point).
    """
    opt = PostureOptimizer(human_arm)
    for box in (BOX, Box((0.6, 0.35), (0.7, 0.45))):
        cons = Constraints(region=box)
        task = opt._task(cons, "x", 0.6, "soft", 0.0)
        fallbacks = 0
        for skip in range(40):
            pool = task.seeds(S.SEED_POOL, skip)
            X, viol = task.nlp.project(pool, task.p, task.lo_f, task.hi_f, task.values.lbx, task.values.ubx)
            near = np.flatnonzero(viol <= S.SCREEN_TOL)
            k = int(near[0]) if near.size else int(np.argmin(viol))
            fallbacks += k > 0 or not near.size
            s0 = opt.solve(cons, starts=1, skip=skip).starts[0]
            np.testing.assert_array_equal(s0.q0, pool[k])
            np.testing.assert_array_equal(s0.x0, X[k])
        assert fallbacks >= 3  # the fallback was exercised


def test_buffered_inputs_none_is_zeros_after_any_array():
    """BufferedFunction keeps an input in place only when it cannot have changed: None after an array (read-only or not) is zeros again."""
    import casadi as ca

    from impulsekit.core.buffers import BufferedFunction

    x, y = ca.SX.sym("x", 2), ca.SX.sym("y", 2)
    fb = BufferedFunction(ca.Function("f", [x, y], [x + 10 * y]))
    ro = np.array([1.0, 2.0])
    ro.flags.writeable = False
    rw = np.array([3.0, 4.0])
    for a in (rw, ro):
        np.testing.assert_array_equal(fb(a, a)[0], 11 * a)
        np.testing.assert_array_equal(fb(a, None)[0], a)  # y = 0 here, not the array given before
        np.testing.assert_array_equal(fb(None, None)[0], [0.0, 0.0])
    rw[:] = (5.0, 6.0)  # a writeable array changed in place is copied in again
    np.testing.assert_array_equal(fb(rw, rw)[0], [55.0, 66.0])
    rw[:] = (7.0, 8.0)
    np.testing.assert_array_equal(fb(rw, rw)[0], [77.0, 88.0])
