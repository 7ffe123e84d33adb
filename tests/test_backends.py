"""impulsekit.backends: the casadi and compiled backends behind the same methods."""

from __future__ import annotations

import inspect
import shutil

import numpy as np
import pytest

import impulsekit as ik
from impulsekit.backends import Backend, CasadiBackend, CompiledBackend
from impulsekit.core.errors import InputError
from tests.support import randomarms as ra


def _public(cls) -> set[str]:
    return {n for n in dir(cls) if not n.startswith("_") and callable(getattr(cls, n))}


def test_both_backends_have_the_same_methods_and_signatures():
    assert _public(CasadiBackend) == _public(CompiledBackend) == _public(Backend) == {"evaluate", "impulse_point"}
    for name in ("evaluate", "impulse_point"):
        sigs = {inspect.signature(getattr(c, name)) for c in (Backend, CasadiBackend, CompiledBackend)}
        assert len(sigs) == 1, sigs
        assert getattr(CompiledBackend, name).__doc__ == getattr(Backend, name).__doc__  # one documented interface


def test_casadi_backend_is_the_ordinary_call_for_one_case_and_a_batch():
    m = ik.load("human_arm")
    b = m._backend
    assert isinstance(b, CasadiBackend) and not b.compiled and b.fast_impulse and not m.compiled
    f = m.function("inertia")
    Q = np.array([[0.3, 1.2, 0.0], [0.1, 0.5, -0.3], [0.2, 0.9, 0.4]])
    one = b.evaluate("inertia", {"q": Q[:1]}, 1)["inertia"]  # through the buffer
    assert one.shape == (1, 3, 3) and np.array_equal(one[0], np.asarray(f(Q[0]).full()))
    many = b.evaluate("inertia", {"q": Q}, 3)["inertia"]
    for k in range(3):
        assert np.array_equal(many[k], np.asarray(f(Q[k]).full()))
    imp, mob = b.impulse_point([0.3, 1.2, 0.0], [0.6, 0.8], 0.6, 0.1, 2.0)
    want = m.function("impulse")(q=[0.3, 1.2, 0.0], direction=[0.6, 0.8], speed=0.6, restitution=0.1, workpiece_inverse_mass=2.0)
    assert (imp, mob) == (float(want["impulse"]), float(want["mobility"]))  # bit for bit the ordinary call


def test_closed_chain_has_no_fast_impulse():
    b = ik.load("dual_arm")._backend  # its impulse takes every joint
    assert not b.fast_impulse and b.impulse_point([0.0] * 3, [1.0, 0.0], 0.6, 0.0, 2.0) is None


@pytest.mark.parametrize("name", ["human_arm", "spatial4"])
def test_one_posture_fast_impulse_is_the_general_path_bit_for_bit(name, derive_spec):
    """m.impulse at one posture (the buffer, checked once) against impulse_report (numpy validators, DM call)."""
    if name == "spatial4":
        arm = ra.spatial_arm(**ra.SPATIAL_CASES[name])
        m = derive_spec(arm.urdf_path(), **arm.derive_kwargs())
    else:
        m = ik.load(name)
    rng = np.random.default_rng(5)
    lo, hi = m.limits[:, 0], m.limits[:, 1]
    mid, half = np.where(np.isfinite(lo + hi), (lo + hi) / 2, 0.0), np.where(np.isfinite(hi - lo), (hi - lo) / 2, 3.0)
    m_dim = m.task_dim
    for k in range(40):
        q = mid + half * rng.uniform(-0.99, 0.99, m.n)
        d = rng.standard_normal(m_dim) * 10.0 ** rng.uniform(-3, 3)
        speed, mass, e = float(rng.uniform(0, 2)), [0.35, "hard", "wall", float(rng.uniform(0.1, 5))][k % 4], float(rng.uniform(0, 1))
        given = [q, q.tolist(), tuple(q.tolist())][k % 3]
        dd = [d.tolist(), tuple(d.tolist())][k % 2]
        fast = m.impulse(given, dd, speed, mass, e)
        general = m.impulse_report(q, d, speed, mass, e, vector=False).impulse
        assert type(fast) is float and fast == general, (k, fast, general)
        assert m.impulse(given, dd, speed, mass, e) == general  # a tuple's unit vector, remembered
    # singular along n (the arm stretched out, pushed along itself): the flag's figures, as the general path's
    zero = np.clip(np.zeros(m.n), lo, hi)
    for mass in ("wall", 0.35):
        along = m.contact_position(zero)
        fast = m.impulse(zero, along.tolist(), 0.6, mass)
        assert fast == m.impulse_report(zero, along, 0.6, mass, vector=False).impulse


def test_fast_impulse_refuses_what_the_general_path_refuses_with_its_message():
    m = ik.load("human_arm")
    q = [0.3, 1.2, -0.2]
    bad = [
        ([0.3, 1.2], (1, 0), 0.6, 0.35, 0.0), ([0.3, np.nan, 0], (1, 0), 0.6, 0.35, 0.0), (q, (0, 0), 0.6, 0.35, 0.0),
        (q, (1, 0), -1.0, 0.35, 0.0), (q, (1, 0), 0.6, "clay", 0.0), (q, (1, 0), 0.6, 0.35, 1.5), (q, (1, 0, 0), 0.6, 0.35, 0.0),
        ([0.3, 1.2, np.inf], (1, 0), 0.6, 0.35, 0.0), ([0.3, 5.0, 0.0], (1, 0), 0.6, 0.35, 0.0), ([0.3, 1.2, 2e6], (1, 0), 0.6, 0.35, 0.0),
        ([0.3 + 1j, 1.2, 0.0], (1, 0), 0.6, 0.35, 0.0),
    ]  # fmt: skip
    for args in bad:
        with pytest.raises(InputError) as ea:
            m.impulse(*args)
        with pytest.raises(InputError) as eb:
            m.impulse_report(*args, vector=False)
        assert str(ea.value) == str(eb.value)
    assert m.impulse([0.3, 5.0, 0.0], (1, 0), check_limits=False) == m.impulse_report([0.3, 5.0, 0.0], (1, 0), vector=False, check_limits=False).impulse


@pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler")
def test_compiled_backend_agrees_and_has_the_fast_impulse(tmp_path, monkeypatch):
    monkeypatch.setenv("IMPULSEKIT_CACHE", str(tmp_path))
    monkeypatch.delenv("CC", raising=False)
    vm, c = ik.load("testbed"), ik.load("testbed", compiled=True)
    b = c._backend
    assert isinstance(b, CompiledBackend) and b.compiled and b.fast_impulse
    q, d = [0.3, 1.2, -0.2], [0.6, 0.8]
    imp, mob = b.impulse_point(q, d, 0.6, 0.1, 2.0)
    want = vm.evaluate("impulse", q=q, direction=d, speed=0.6, restitution=0.1, workpiece_inverse_mass=2.0)
    np.testing.assert_allclose([imp, mob], [want["impulse"].item(), want["mobility"].item()], rtol=1e-12)
    Q = np.array([q, [0.1, 0.5, -0.3]])
    np.testing.assert_allclose(b.evaluate("inertia", {"q": Q}, 2)["inertia"], vm.evaluate("inertia", q=Q)["inertia"], rtol=1e-12)


def test_batch_maps_over_threads_with_the_serial_maps_numbers():
    m = ik.load("human_arm")
    b = m._backend
    rng = np.random.default_rng(2)
    Q = rng.uniform(m.limits[:, 0], m.limits[:, 1], size=(700, m.n))
    b._batches.threads = 1
    serial = m.impulse(Q, (1, 0), 0.6, 0.35)
    assert m.last_engine == "casadi map, 1 threads"
    b._batches.threads = 2
    threaded = m.impulse(Q, (1, 0), 0.6, 0.35)
    assert m.last_engine == "casadi map, 2 threads"
    assert np.array_equal(threaded, serial)
    assert np.array_equal(threaded[:3], [m.impulse(q, (1, 0), 0.6, 0.35) for q in Q[:3]])  # and the one-case buffer's
    assert m.last_engine == "casadi VM"


@pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler")
def test_batch_runs_through_a_fresh_cached_library_and_refuses_a_damaged_one(tmp_path, monkeypatch):
    monkeypatch.setenv("IMPULSEKIT_CACHE", str(tmp_path))
    monkeypatch.delenv("CC", raising=False)
    rng = np.random.default_rng(4)
    vm = ik.load("testbed")
    Q = rng.uniform(vm.limits[:, 0], vm.limits[:, 1], size=(500, vm.n))
    want = vm.impulse(Q, (0.6, 0.8), 0.6, "hard", 0.2)  # nothing compiled yet: the virtual machine
    assert vm.last_engine.startswith("casadi map")
    ik.load("testbed", compiled=True)  # builds the impulse's library into the cache
    m = ik.load("testbed")
    assert not m.compiled
    got = m.impulse(Q, (0.6, 0.8), 0.6, "hard", 0.2)
    assert m.last_engine.startswith("compiled C (cached library)")
    assert np.max(np.abs(got - want)) <= 1e-14 * np.max(np.abs(want))
    m.inertia(Q)  # a function never compiled: the virtual machine
    assert m.last_engine.startswith("casadi map")
    (entry,) = tmp_path.iterdir()
    lib = entry / "libtestbed_runtime.so"
    data = lib.read_bytes()
    lib.unlink()
    lib.write_bytes(data[: len(data) // 2])  # damaged: refused before it is loaded
    m2 = ik.load("testbed")
    assert np.array_equal(m2.impulse(Q, (0.6, 0.8), 0.6, "hard", 0.2), want) and m2.last_engine.startswith("casadi map")
