"""impulsekit.backends: the casadi and compiled backends behind the same methods."""

from __future__ import annotations

import inspect
import shutil

import numpy as np
import pytest

import impulsekit as ik
from impulsekit.backends import Backend, CasadiBackend, CompiledBackend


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
    assert isinstance(b, CasadiBackend) and not b.compiled and not b.fast_impulse and not m.compiled
    assert b.impulse_point([0.3, 1.2, 0.0], [1.0, 0.0], 0.6, 0.0, 2.0) is None
    f = m.function("inertia")
    Q = np.array([[0.3, 1.2, 0.0], [0.1, 0.5, -0.3], [0.2, 0.9, 0.4]])
    one = b.evaluate("inertia", {"q": Q[:1]}, 1)["inertia"]
    assert one.shape == (1, 3, 3) and np.array_equal(one[0], np.asarray(f(Q[0]).full()))
    many = b.evaluate("inertia", {"q": Q}, 3)["inertia"]
    for k in range(3):
        assert np.array_equal(many[k], np.asarray(f(Q[k]).full()))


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
