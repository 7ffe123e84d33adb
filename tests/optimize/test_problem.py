"""What crosses the modules of impulsekit.optimize, public (the issue on private types across module boundaries).

- :class:`~impulsekit.optimize.problem.Problem` is built once per structure and reused by
  every task of it: two tasks solved on one problem give, bit for bit, what a fresh problem gives.
- :meth:`OptimizationResult.failed` is the result without a posture: NaN fields, no
  success, and ``raise_for_status`` raises the status's error; an infeasible solve is one.
- A deferred field of a solve's answer is computed only when read (all of them together,
  once) and equals the value computed eagerly from the same solve.
- The helpers made public (float_tuple, unit_vector, trapezoid_weights) refuse and compute as before.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from impulsekit.core.errors import InfeasibleError, InputError, OptimizationError, UnboundedImpulseError
from impulsekit.optimize import Box, Constraints, OptimizationResult, PostureOptimizer
from impulsekit.optimize.constant_speed import trapezoid_weights
from impulsekit.optimize.posture_optimizer import PostureOptimizer as P
from impulsekit.optimize.problem import FixedInputs, Problem, ProblemInstance
from impulsekit.optimize.regions import float_tuple
from impulsekit.optimize.settings import IPOPT_OPTIONS
from impulsekit.optimize.starts import distinct_optima
from impulsekit.optimize.task import resolve_task, unit_vector

BOX = Box((0.35, -0.4), (0.65, 0.4))
OTHER = Box((0.3, 0.1), (0.5, 0.5))
FAR = Box((2.0, 2.0), (3.0, 3.0))


def _same(a: OptimizationResult, b: OptimizationResult) -> None:
    """Bit for bit: posture, impulse, every start, every field of to_dict but the times."""
    assert a.q.tobytes() == b.q.tobytes() and a.impulse == b.impulse and a.mobility == b.mobility
    assert [(s.q.tobytes(), s.x0.tobytes(), s.status, s.iterations) for s in a.starts] == \
           [(s.q.tobytes(), s.x0.tobytes(), s.status, s.iterations) for s in b.starts]
    strip = lambda d: {k: v for k, v in d.items() if k != "seconds"}  # noqa: E731
    assert strip(a.to_dict()) == strip(b.to_dict())


def test_one_problem_serves_every_task_of_its_structure_with_the_fresh_numbers(human_arm):
    opt = PostureOptimizer(human_arm)
    a1 = opt.solve(Constraints(region=BOX), starts=3)
    b = opt.solve(Constraints(region=OTHER), direction=(0.6, 0.8), restitution=0.2, starts=3)
    opt._tasks.clear()  # task A again: a new instance on the same problem (not the remembered one)
    opt._last_task = None
    a2 = opt.solve(Constraints(region=BOX), starts=3)
    assert len(opt._nlps) == 1 and a1.success and b.success
    assert not np.array_equal(a1.q, b.q)  # another task, another answer
    _same(a2, a1)
    _same(PostureOptimizer(human_arm).solve(Constraints(region=BOX), starts=3), a1)


def test_problem_and_its_instances_directly(human_arm):
    """Problem, ProblemInstance and FixedInputs as the optimiser uses them: project a seed, then IPOPT through the buffer."""
    types = human_arm.all_joint_types

    def task_a():
        return resolve_task(human_arm, Constraints(region=BOX))

    def solve(prob: Problem, inst: ProblemInstance):
        assert inst.nlp is prob and isinstance(inst.fixed, FixedInputs)
        x0, viol = inst.project_one(inst.seeds(4, 0)[1])
        q, f, g, *_ = prob.solve_buffered(x0, *inst.fixed.inputs, None, None)
        return x0.tobytes(), q.tobytes(), f.tobytes(), g.tobytes(), prob.solve_buffered.stats()["return_status"], inst.fixed.violation(q, g)

    v_b = resolve_task(human_arm, Constraints(region=OTHER), direction=(0.6, 0.8))
    assert v_b.structure == task_a().structure
    prob = Problem(human_arm, task_a().structure, dict(IPOPT_OPTIONS))
    first = solve(prob, ProblemInstance(prob, task_a(), types))
    other = solve(prob, ProblemInstance(prob, v_b, types))
    again = solve(prob, ProblemInstance(prob, task_a(), types))
    fresh = Problem(human_arm, task_a().structure, dict(IPOPT_OPTIONS))
    assert first[4] == "Solve_Succeeded" and first[5] <= 1e-8
    assert again == first and solve(fresh, ProblemInstance(fresh, task_a(), types)) == first
    assert other[1] != first[1]
    # the instance's arrays are shared by its solves: read-only
    inst = ProblemInstance(prob, task_a(), types)
    assert not (inst.p.flags.writeable or inst.lbg.flags.writeable or inst.values.lbx.flags.writeable)
    np.testing.assert_array_equal(inst.p, prob.pack(inst.values))


def _failed(status: str) -> OptimizationResult:
    return OptimizationResult.failed(model="arm", joints=("a", "b", "c"), task_dim=2, status=status, message=f"no answer ({status})",
                                     starts=[], iterations=7, seconds=0.5, task={"speed": 0.6}, constraints={"summary": "joint limits"})


@pytest.mark.parametrize("status, error", [("infeasible", InfeasibleError), ("failed", OptimizationError)])
def test_failed_result_is_nan_without_success_and_raises_its_error(status, error):
    r = _failed(status)
    assert r.status == status and r.success is False and r.message == f"no answer ({status})"
    assert r.q.shape == (3,) and np.all(np.isnan(r.q)) and math.isnan(r.impulse)
    assert r.contact_point.shape == r.direction.shape == (2,) and np.all(np.isnan(r.contact_point)) and np.all(np.isnan(r.direction))
    assert np.all(np.isnan(r.internal_force)) and np.all(np.isnan(r.internal_moment)) and r.internal_force.shape == (3,)
    assert math.isnan(r.mobility) and math.isnan(r.arm_effective_mass) and r.orientation is None
    assert r.active_constraints == [] and r.local_optima == [] and r.best_start is None and r.iterations == 7
    r.q[0] = 1.0  # each NaN array its own
    assert np.isnan(r.internal_force[0]) and np.isnan(r.internal_moment[0])
    with pytest.raises(error) as e:
        r.raise_for_status()
    assert type(e.value) is error and not isinstance(e.value, UnboundedImpulseError)
    assert str(e.value) == f"no answer ({status})" and e.value.result is r
    d = r.to_dict()
    assert d["impulse"] is None and d["joints"] is None and d["contact_point"] is None and d["internal_impulse"] is None
    assert d["status"] == status and d["success"] is False


def test_failed_refuses_a_status_with_an_answer():
    for status in ("optimal", "unbounded", "Infeasible"):
        with pytest.raises(ValueError, match="expected status 'infeasible' or 'failed'"):
            _failed(status)


def test_an_infeasible_solve_is_the_failed_result(human_arm):
    res = PostureOptimizer(human_arm).solve(Constraints(region=FAR), starts=3)
    assert res.status == "infeasible"
    ref = OptimizationResult.failed(model=res.model, joints=res.joints, task_dim=human_arm.task_dim, status=res.status, message=res.message,
                                    starts=res.starts, iterations=res.iterations, seconds=res.seconds, task=res.task,
                                    constraints=res.constraints)
    assert ref.to_dict() == res.to_dict()
    assert res.message.startswith(f"no posture of {human_arm.name} satisfies the constraints (")
    with pytest.raises(InfeasibleError, match="no posture of"):
        res.raise_for_status()


def test_the_result_is_built_by_keyword_and_defers_through_cached_properties():
    assert "__getattr__" not in vars(OptimizationResult)
    for name in OptimizationResult.DEFERRED:
        assert isinstance(vars(OptimizationResult)[name], functools.cached_property), name
    assert set(OptimizationResult.DEFERRED) < set(OptimizationResult.FIELDS) and len(OptimizationResult.FIELDS) == 21
    with pytest.raises(TypeError):
        OptimizationResult("arm", ("a",), "optimal", True)  # positional: refused


def test_a_deferred_field_is_computed_when_read_and_equals_the_eager_value(human_arm, monkeypatch):
    calls = {"post": 0, "active": 0, "optima": 0}
    post, active = P._post, P._active

    def counted_post(self, *a, **kw):
        calls["post"] += 1
        return post(self, *a, **kw)

    def counted_active(self, *a, **kw):
        calls["active"] += 1
        return active(self, *a, **kw)

    def counted_optima(*a, **kw):
        calls["optima"] += 1
        return distinct_optima(*a, **kw)

    import impulsekit.optimize.posture_optimizer as po

    monkeypatch.setattr(P, "_post", counted_post)
    monkeypatch.setattr(P, "_active", counted_active)
    monkeypatch.setattr(po, "distinct_optima", counted_optima)
    opt = PostureOptimizer(human_arm)
    cons = Constraints(region=BOX)
    res = opt.solve(cons, starts=3)
    # the answer, read without the analysis
    assert res.success and res.status == "optimal" and res.impulse > 0 and res.q.shape == (3,) and len(res.starts) == 3
    assert res.best_start is not None and res.iterations > 0
    assert calls == {"post": 0, "active": 0, "optima": 0}
    assert not set(OptimizationResult.DEFERRED) & set(vars(res))
    # one deferred field read: every one filled in, once
    x = res.contact_point
    assert calls == {"post": 1, "active": 1, "optima": 1}
    assert set(OptimizationResult.DEFERRED) <= set(vars(res)) and "_fill" not in vars(res)
    assert res.active_constraints is res.active_constraints and res.contact_point is x
    res.to_dict(), repr(res), res == res  # noqa: B018
    assert calls == {"post": 1, "active": 1, "optima": 1}
    # the eager values, from the same solve's best start
    task = opt._task(cons, "x", 0.6, "soft", 0.0)
    best = res.best_start
    mob, xe, orient, n, fint, mint = post(opt, task.nlp, best.q, task.p)
    assert xe.tobytes() == res.contact_point.tobytes() and orient == res.orientation and n.tobytes() == res.direction.tobytes()
    assert fint.tobytes() == res.internal_force.tobytes() and mint.tobytes() == res.internal_moment.tobytes()
    v = task.values
    c, den = (1 + v.restitution) * v.speed, best.objective + v.inv_mass
    eager_active = active(opt, task.nlp, v, best.q, best.g, best.lam_x, best.lam_g, task.lbg, task.ubg, c, den)
    assert eager_active == res.active_constraints and len(res.active_constraints) >= 1
    assert distinct_optima([s for s in res.starts if s.success], human_arm.all_joint_types) == res.local_optima
    assert res.message == f"F_imp = {res.impulse:.6g} N s at q = [" + ", ".join(f"{a:.4g}" for a in res.q) + \
        f"] (best of {sum(s.success for s in res.starts)} converged starts out of 3)"
    assert res.task == {"direction": [1.0, 0.0], "speed": 0.6, "restitution": 0.0, "workpiece_mass": 0.35}
    assert res.constraints["region"] == BOX.describe()
    # an answer never read: its pickle carries every field, filled in at that point (once), never the filler
    import pickle

    res2 = opt.solve(cons, starts=3)
    assert calls["post"] == 1
    back = pickle.loads(pickle.dumps(res2))
    assert calls["post"] == 2 and "_fill" not in vars(back)
    assert back.contact_point.tobytes() == res.contact_point.tobytes() and back.active_constraints == res.active_constraints


def test_public_helpers_refuse_and_compute_as_before():
    assert float_tuple([1, 2.5], "point", 2) == (1.0, 2.5) and float_tuple([1, np.inf], "c", allow_inf=True) == (1.0, math.inf)
    with pytest.raises(InputError, match=r"^box lower corner: expected numbers, got 'a'$"):
        float_tuple("a", "box lower corner")
    with pytest.raises(InputError, match=r"^origin: expected 2 numbers, got 3$"):
        float_tuple([1, 2, 3], "origin", 2)
    with pytest.raises(InputError, match=r"^point: expected finite numbers, got \[1.0, inf\]$"):
        float_tuple([1, np.inf], "point")
    np.testing.assert_array_equal(unit_vector([3, 4], 2, "direction"), [0.6, 0.8])
    with pytest.raises(InputError, match=r"^axis: expected a non-zero vector, got \[0.0, 0.0\]$"):
        unit_vector([0, 0], 2, "axis")
    w = trapezoid_weights(5)
    np.testing.assert_array_equal(w, [0.125, 0.25, 0.25, 0.25, 0.125])
    assert trapezoid_weights(1).tolist() == [1.0] and math.isclose(trapezoid_weights(40).sum(), 1.0)
