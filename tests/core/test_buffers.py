"""impulsekit.core.buffers.BufferedFunction against casadi's ordinary call."""

from __future__ import annotations

import threading

import casadi as ca
import numpy as np
import pytest

from impulsekit.core.buffers import BufferedFunction


def _matrix_function() -> ca.Function:
    """Matrix inputs and outputs (2 x 3, a scalar, 3 x 1) -> (3 x 3, 2 x 1, a scalar)."""
    x = ca.SX.sym("x", 2, 3)
    s = ca.SX.sym("s")
    v = ca.SX.sym("v", 3)
    a = ca.mtimes(x.T, x) * s + ca.diag(v)
    b = ca.mtimes(x, ca.sin(v))
    return ca.Function("f", [x, s, v], [a, b, ca.dot(v, v) - s], ["x", "s", "v"], ["a", "b", "c"])


def _reference(f: ca.Function, *args) -> list[np.ndarray]:
    return [np.asarray(r.full()) for r in f.call([ca.DM(a) for a in args])]


def _case(rng):
    return rng.normal(size=(2, 3)), float(rng.normal()), rng.normal(size=(3, 1))


def test_every_call_form_is_casadis_ordinary_call_bit_for_bit():
    f = _matrix_function()
    b = BufferedFunction(f)
    assert b.dense and b.nnz_in == [6, 1, 3] and b.nnz_out == [9, 2, 1] and b.names_out == ["a", "b", "c"]
    rng = np.random.default_rng(1)
    for _ in range(5):
        x, s, v = _case(rng)
        want = _reference(f, x, s, v)
        flat = [x.ravel(order="F"), s, v.ravel(order="F")]
        got = b(*flat)
        for g, w in zip(got, want):
            assert np.array_equal(g, w.ravel(order="F"))
        floats = b.floats(*flat[0], s, *flat[2])
        assert np.array_equal(np.array(floats), np.concatenate([w.ravel(order="F") for w in want]))
        named = b.arrays({"x": flat[0], "s": s, "v": flat[2]})
        for name, w in zip(("a", "b", "c"), want):
            assert named[name].shape == w.shape and np.array_equal(named[name], w)


def test_outputs_are_copies_and_none_is_zeros():
    f = _matrix_function()
    b = BufferedFunction(f)
    x, s, v = _case(np.random.default_rng(2))
    first = b(x.ravel(order="F"), s, v.ravel(order="F"))
    kept = [a.copy() for a in first]
    b(None, None, None)  # all zeros
    for k, a in zip(kept, first):
        assert np.array_equal(k, a)  # the first result was not overwritten by the second call
    zeros = b(None, 0.0, None)
    assert all(np.all(a == 0.0) for a in zeros)
    # zeros after a non-zero input: the held zeros are written again
    b(x.ravel(order="F"), s, v.ravel(order="F"))
    assert np.array_equal(b(None, s, None)[0], _reference(f, np.zeros((2, 3)), s, np.zeros((3, 1)))[0].ravel(order="F"))


def test_a_writeable_array_changed_in_place_is_copied_again_a_read_only_one_is_held():
    f = _matrix_function()
    b = BufferedFunction(f)
    x, s, v = _case(np.random.default_rng(3))
    xf = x.ravel(order="F").copy()
    vf = v.ravel(order="F").copy()
    b(xf, s, vf)
    xf[0] += 1.0  # the same array object, new values
    got = b(xf, s, vf)[0]
    assert np.array_equal(got, _reference(f, xf.reshape(2, 3, order="F"), s, v)[0].ravel(order="F"))
    ro = np.array(xf)
    ro.flags.writeable = False
    b(ro, s, vf)
    b.inputs[0][:] = -7.0  # only a held read-only input is skipped: prove it by spoiling the slot
    spoiled = b(ro, s, vf)[0]
    assert not np.array_equal(spoiled, got)
    b.floats(*xf, s, *vf)  # another call form forgets what is held
    assert np.array_equal(b(ro, s, vf)[0], got)


def test_call_into_reads_and_writes_the_callers_arrays_and_rebinds():
    f = _matrix_function()
    fm = f.map(4, "serial")
    b = BufferedFunction(fm)
    rng = np.random.default_rng(4)
    X, S, V = rng.normal(size=(2, 12)), rng.normal(size=(1, 4)), rng.normal(size=(3, 4))
    want = _reference(fm, X, S, V)
    args = [X.ravel(order="F").copy(), S.ravel(order="F").copy(), V.ravel(order="F").copy()]
    results = [np.full(n, np.nan) for n in b.nnz_out]
    b.call_into(args, results)
    for r, w in zip(results, want):
        assert np.array_equal(r, w.ravel(order="F"))
    # the buffer points at its own arrays again: a later call leaves the caller's arrays alone
    snapshot = [r.copy() for r in results]
    b(None, None, None)
    assert all(np.array_equal(r, s) for r, s in zip(results, snapshot))
    with pytest.raises(ValueError, match="input 0: expected a C-contiguous float64 array of 24 entries"):
        b.call_into([args[0][:-1], args[1], args[2]], results)
    with pytest.raises(ValueError, match="output 1"):
        b.call_into(args, [results[0], results[1].astype(np.float32), results[2]])
    with pytest.raises(ValueError, match="expected 3 inputs and 3 outputs"):
        b.call_into(args[:2], results)


def test_trigger_evaluates_the_inputs_filled_in_place():
    f = _matrix_function()
    b = BufferedFunction(f)
    x, s, v = _case(np.random.default_rng(5))
    b.inputs[0][:] = x.ravel(order="F")
    b.inputs[1][:] = s
    b.inputs[2][:] = v.ravel(order="F")
    b.trigger()
    assert np.array_equal(b.outputs[0].reshape(3, 3, order="F"), _reference(f, x, s, v)[0])
    assert isinstance(b.stats(), dict)


def test_a_sparse_function_gives_the_dense_values():
    x = ca.SX.sym("x", 3)
    out = ca.SX(3, 3)
    out[0, 0] = x[0] * x[1]
    out[2, 1] = ca.cos(x[2])
    f = ca.Function("sp", [x], [out, x[0] + 1], ["x"], ["m", "y"])
    b = BufferedFunction(f)
    assert not b.dense and b.nnz_out == [2, 1]
    xv = np.array([0.5, -2.0, 0.3])
    want = np.asarray(f(xv)[0].full())
    assert np.array_equal(b(xv)[0].reshape(3, 3, order="F"), want)  # the ordinary call, densified
    assert np.array_equal(b.arrays({"x": xv})["m"], want)  # nonzeros scattered into place
    assert b.floats(*xv) == (want[0, 0], want[2, 1], 1.5)  # the structural nonzeros in order


def test_a_shared_instance_is_safe_across_threads():
    f = _matrix_function()
    b = BufferedFunction(f)
    rng = np.random.default_rng(6)
    cases = [_case(rng) for _ in range(16)]
    wants = [_reference(f, *c) for c in cases]
    errors: list[str] = []
    barrier = threading.Barrier(8)

    def work(k: int) -> None:
        barrier.wait()
        for rep in range(400):
            i = (k + rep) % len(cases)
            x, s, v = cases[i]
            form = rep % 3
            if form == 0:
                got = b(x.ravel(order="F"), s, v.ravel(order="F"))[0]
            elif form == 1:
                got = np.array(b.floats(*x.ravel(order="F"), s, *v.ravel(order="F"))[:9])
            else:
                got = b.arrays({"x": x.ravel(order="F"), "s": s, "v": v.ravel(order="F")})["a"].ravel(order="F")
            if not np.array_equal(got, wants[i][0].ravel(order="F")):
                errors.append(f"thread {k}, case {i}, form {form}")
                return

    threads = [threading.Thread(target=work, args=(k,)) for k in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors[:3]
