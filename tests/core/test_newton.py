"""The batched damped Newton / Levenberg-Marquardt solver of impulsekit.core.newton."""

import numpy as np
import pytest

from impulsekit.core.newton import solve


def circle_line(x, index, targets):
    """r = [x0^2 + x1^2 - t^2, x0 - x1]: roots at +-(t, t)/sqrt(2)."""
    t = targets[index]
    r = np.c_[x[:, 0] ** 2 + x[:, 1] ** 2 - t**2, x[:, 0] - x[:, 1]]
    J = np.zeros((len(x), 2, 2))
    J[:, 0] = 2 * x
    J[:, 1] = [1.0, -1.0]
    return r, J


def test_newton_converges_on_a_known_root_for_every_problem_of_the_batch():
    targets = np.array([1.0, 2.0, 0.5])
    res = solve(lambda x, i: circle_line(x, i, targets), None, np.tile([1.0, 0.3], (3, 1)), tol=1e-12, max_iterations=30)
    assert res.converged.all()
    np.testing.assert_allclose(res.x, np.outer(targets, [1, 1]) / np.sqrt(2), rtol=0, atol=1e-12)
    assert np.all(res.residual < 1e-12) and np.all(res.iterations < 30)


def test_lm_with_separate_jacobian_and_bounds_converges_and_stays_inside():
    targets = np.array([1.0, 1.0])
    r = lambda x, i: circle_line(x, i, targets)[0]  # noqa: E731
    J = lambda x, i: circle_line(x, i, targets)[1]  # noqa: E731
    res = solve(r, J, [[0.2, 0.9], [1.9, 0.1]], damping=1e-3, adaptive=True, lower=[0, 0], upper=[2, 2], tol=1e-12, max_iterations=100)
    assert res.converged.all()
    np.testing.assert_allclose(res.x, np.full((2, 2), 1 / np.sqrt(2)), atol=1e-10)


def test_singular_jacobian_stops_undamped_newton_but_damping_steps_through():
    # r = [x0 + x1 - 2, x0 + x1 - 2]: J singular everywhere; least squares still reduces |r|
    def f(x, i):
        s = x[:, 0] + x[:, 1] - 2
        return np.c_[s, s], np.tile([[1.0, 1.0], [1.0, 1.0]], (len(x), 1, 1))

    x0 = np.array([[0.0, 0.0], [0.0, 0.0]])
    res = solve(f, None, x0, damping=np.array([0.0, 1e-6]), tol=1e-9, max_iterations=20)
    assert not res.converged[0] and res.iterations[0] == 0
    np.testing.assert_array_equal(res.x[0], [0.0, 0.0])  # the singular problem did not move
    assert res.converged[1] and np.all(np.isfinite(res.x[1]))
    assert abs(res.x[1].sum() - 2) < 1e-9


def test_converged_problems_leave_the_batch_and_masks_are_per_problem():
    seen = []
    targets = np.array([1.0, 1.0, 1.0])

    def f(x, i):
        seen.append(np.array(i))
        return circle_line(x, i, targets)

    root = np.full(2, 1 / np.sqrt(2))
    x0 = np.array([root, [3.0, 1.0], [np.nan, 0.0]])
    res = solve(f, None, x0, tol=1e-12, max_iterations=25)
    assert res.converged.tolist() == [True, True, False]
    assert res.iterations[0] == 0 and res.iterations[2] == 0 and res.iterations[1] > 0
    np.testing.assert_array_equal(res.x[0], root)
    assert all(0 not in s for s in seen[1:]) and all(2 not in s for s in seen[1:])


def test_max_step_limits_every_step():
    # r = x - 10 from 0: a unit step cap needs ten steps
    res = solve(lambda x, i: (x - 10.0, np.ones((len(x), 1, 1))), None, [[0.0]], max_step=1.0, tol=1e-12, max_iterations=50)
    assert res.converged[0] and res.iterations[0] == 10


def test_rejects_a_bad_start_shape():
    with pytest.raises(ValueError):
        solve(lambda x, i: (x, None), None, np.zeros(3))


def test_every_problem_singular_stops_without_evaluating_an_empty_batch():
    """All problems stopped by a singular Jacobian at once: the solver returns (the IK of `impulsekit map` crashed
    evaluating a residual on zero problems, e.g. a floating base with a policy that leaves parallel joint axes)."""
    calls = []

    def f(x, i):
        calls.append(len(i))
        if len(i) == 0:
            raise AssertionError("evaluated an empty batch")
        s = x[:, 0] + x[:, 1] - 2
        return np.c_[s, s], np.tile([[1.0, 1.0], [1.0, 1.0]], (len(x), 1, 1))

    res = solve(f, None, np.zeros((3, 2)), tol=1e-9, max_iterations=20)
    assert not res.converged.any() and np.all(res.iterations == 0) and calls == [3]
    np.testing.assert_array_equal(res.residual, np.full(3, 2 * np.sqrt(2)))
