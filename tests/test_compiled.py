"""``ik.load(..., compiled=True)``: the same numpy API, evaluated through cached compiled C.

Agreement with casadi's virtual machine (every method, one posture and a batch, serial and
closed chains), the cache (keyed by content, per directory, rebuilt when corrupt), a failing
compiler (raises with its stderr) and a missing one (falls back with a warning).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import impulsekit as ik
from impulsekit.compiled import CompileError, cache_dir, compile_model
from impulsekit.core.errors import ImpulsekitError, InputError

RTOL = 1e-14  # the compiled C against the virtual machine, every function the on-demand build produces (issue 29)
needs_cc = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler")


@pytest.fixture(scope="module")
def shared_cache(tmp_path_factory):
    """One cache for the agreement tests of this module (the cache tests use their own)."""
    path = tmp_path_factory.mktemp("impulsekit-cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("IMPULSEKIT_CACHE", str(path))
        mp.delenv("CC", raising=False)
        yield path


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A cache directory of this test alone."""
    path = tmp_path / "cache"
    monkeypatch.setenv("IMPULSEKIT_CACHE", str(path))
    monkeypatch.delenv("CC", raising=False)
    return path


@pytest.fixture(scope="module")
def pair(shared_cache):
    """name -> (VM model, compiled model)."""
    cache: dict = {}

    def get(name: str):
        if name not in cache:
            compiled = ik.load(name, compiled=True)
            assert compiled.compiled
            cache[name] = (ik.load(name), compiled)
        return cache[name]

    return get


def close(a, b) -> None:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    fin = np.isfinite(b)
    assert np.array_equal(np.isfinite(a), fin) and np.array_equal(a[~fin], b[~fin], equal_nan=True)
    if fin.any():
        scale = max(float(np.max(np.abs(b[fin]))), 1e-300)
        assert float(np.max(np.abs(a[fin] - b[fin]))) <= RTOL * scale


def postures(model, count: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(model.limits[:, 0], model.limits[:, 1], size=(count, model.n))


# ----------------------------------------------------------------------------- agreement


@needs_cc
@pytest.mark.parametrize("name", ["human_arm", "testbed"])
def test_every_method_agrees_with_the_vm(pair, name):
    vm, c = pair(name)
    rng = np.random.default_rng(1)
    for Q in (postures(vm, 1, 2)[0], postures(vm, 3000, 3)):  # one posture (buffers), a batch (threads)
        N = 1 if Q.ndim == 1 else len(Q)
        shape = (N, vm.n) if Q.ndim == 2 else (vm.n,)
        qd, qdd, tau = (rng.normal(size=shape) for _ in range(3))
        for method in ("inertia", "inertia_power", "gravity", "contact_jacobian", "contact_hessian", "contact_position", "contact_orientation"):
            close(getattr(c, method)(Q), getattr(vm, method)(Q))
        for a, b in zip(c.body_positions(Q), vm.body_positions(Q)):
            close(a, b)
        close(c.inverse_dynamics(Q, qd, qdd), vm.inverse_dynamics(Q, qd, qdd))
        close(c.forward_dynamics(Q, qd, tau), vm.forward_dynamics(Q, qd, tau))
        for d, mass, e in (((1, 0), 0.35, 0.0), ((0.3, -0.8), "hard", 0.4), ((0, 1), np.inf, 1.0)):
            close(c.impulse(Q, d, 0.6, mass, e), vm.impulse(Q, d, 0.6, mass, e))
            close(c.effective_mass(Q, d), vm.effective_mass(Q, d))
            ra, rb = c.impulse_report(Q, d, 0.6, mass, e), vm.impulse_report(Q, d, 0.6, mass, e)
            for field in ("impulse", "impulse_vector", "velocity_jump", "effective_mass", "mobility", "singular"):
                close(getattr(ra, field), getattr(rb, field))
            v = rng.normal(size=(N, 2)) if Q.ndim == 2 else rng.normal(size=2)
            for a, b in zip(c.impulse_vector(Q, d, v, None, mass, e), vm.impulse_vector(Q, d, v, None, mass, e)):
                close(a, b)
        args = dict(q=Q, direction=(0.6, 0.8), velocity=(0.5, 0.1), object_velocity=(0, 0), restitution=0.3, workpiece_inverse_mass=2.0)
        ra, rb = c.evaluate("internal_impulse", **args), vm.evaluate("internal_impulse", **args)
        for k in rb:
            close(ra[k], rb[k])


@needs_cc
@pytest.mark.parametrize("name", ["five_bar", "dual_arm"])
def test_closed_chain_functions_agree_with_the_vm(pair, name):
    """Closed chains through the generic evaluate (every function, all joints as input), near the reference."""
    vm, c = pair(name)
    rng = np.random.default_rng(5)
    ref = np.array(vm.manifest["closure"]["reference"])
    J = ref + rng.uniform(-0.05, 0.05, size=(5000, vm.n_joints))
    na = len(vm.independent)
    inputs = dict(joints=J, direction=(1, 0.2), speed=0.6, restitution=0.1, workpiece_inverse_mass=1.5, velocity=(0.6, 0.0),
                  object_velocity=(0, 0), qd=rng.normal(size=(1, na)), qdd=rng.normal(size=(1, na)), tau=rng.normal(size=(1, na)),
                  cutting_force=20.0)  # fmt: skip
    for fname in vm.function_names:
        f = vm.function(fname)
        args = {f.name_in(i): inputs[f.name_in(i)] for i in range(f.n_in())}
        for sub in (slice(0, 1), slice(None)):
            a = {k: (v[sub] if k == "joints" else v) for k, v in args.items()}
            ra, rb = c.evaluate(fname, **a), vm.evaluate(fname, **a)
            assert sorted(ra) == sorted(rb)
            for k in rb:
                close(ra[k], rb[k])


@needs_cc
def test_single_posture_fast_path_is_the_general_path(pair):
    vm, c = pair("human_arm")
    assert c._backend.fast_impulse  # the fast path is wired
    q = [0.3, 1.2, -0.2]
    cases = [
        (q, (1, 0), 0.6, 0.35, 0.0), (tuple(q), [3.0, 4.0], 1, "soft", 0), (np.array(q), np.array([0.0, 1.0]), np.float64(0.6), "hard", 0.5),
        ([0, 0, 0], (1, 0), 0.6, np.inf, 0.0), ([0, 0, 0], (1, 0), 0.0, "wall", 0.0), ([0, 0, 0], (1, 0), 0.6, 0.35, 0.5),
        (np.array([1, 1, 0]), (1, 0), 0.6, 0.7, 0.0), ([[0.3, 1.2, -0.2]], (1, 0), 0.6, 0.35, 0.0),
    ]  # fmt: skip
    for args in cases:
        a, b = c.impulse(*args), vm.impulse(*args)
        assert type(a) is type(b)
        close(a, b)
    assert c.impulse([0, 0, 0], (1, 0), 0.6, "wall") == np.inf  # singular against a rigid wall
    bad = [
        ([0.3, 1.2], (1, 0), 0.6, 0.35, 0.0), ([0.3, np.nan, 0], (1, 0), 0.6, 0.35, 0.0), (q, (0, 0), 0.6, 0.35, 0.0),
        (q, (1, 0), -1.0, 0.35, 0.0), (q, (1, 0), np.inf, 0.35, 0.0), (q, (1, 0), 0.6, -2.0, 0.0), (q, (1, 0), 0.6, "clay", 0.0),
        (q, (1, 0), 0.6, 0.35, 1.5), (q, (1, 0, 0), 0.6, 0.35, 0.0), ("0.3", (1, 0), 0.6, 0.35, 0.0), ([0.3, 1.2, np.inf], (1, 0), 0.6, 0.35, 0.0),
    ]  # fmt: skip
    for args in bad:
        with pytest.raises(InputError) as ea:
            c.impulse(*args)
        with pytest.raises(InputError) as eb:
            vm.impulse(*args)
        assert str(ea.value) == str(eb.value)


@needs_cc
def test_batch_threads_split_any_count(pair):
    vm, c = pair("human_arm")
    Q = postures(vm, 4096 * 2 + 7, 9)
    want = vm.impulse(Q, (1, 0), 0.6, 0.35)
    engine = c._compiled
    for threads in (1, 2, 3):
        engine.threads = threads
        for n in (2, 3, 4096 * 2 + 7):
            close(c.impulse(Q[:n], (1, 0), 0.6, 0.35), want[:n])
    engine.threads = 2
    assert engine.threads_for(100) == 1 and engine.threads_for(10**6) == 2
    with pytest.raises(InputError, match="expected 3 values per case"):
        c.evaluate("inertia", q=np.zeros((5, 4)))


# ----------------------------------------------------------------------------- cache, compiler


def test_cache_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("IMPULSEKIT_CACHE", str(tmp_path / "ik"))
    assert cache_dir() == tmp_path / "ik"
    monkeypatch.delenv("IMPULSEKIT_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_dir() == tmp_path / "xdg" / "impulsekit"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/ignored")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache_dir() == tmp_path / "home" / ".cache" / "impulsekit"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert cache_dir() == tmp_path / "home" / ".cache" / "impulsekit"


@needs_cc
def test_library_is_built_once_and_cached_by_content(cache, caplog, monkeypatch):
    with caplog.at_level(logging.INFO, logger="impulsekit.compiled"):
        m1 = ik.load("testbed", compiled=True)
    assert m1.compiled and any("compiled testbed" in r.getMessage() for r in caplog.records)
    (build,) = [p for p in cache.iterdir() if not p.name.startswith(".")]
    assert build.name.startswith("testbed-") and (build / "libtestbed_runtime.so").is_file() and (build / "build.json").is_file()
    assert json.loads((build / "build.json").read_text())["functions"] == ["impulse"]  # the load builds the impulse alone
    assert m1._compiled.built == ["impulse"]
    assert m1._functions.loaded() == ["impulse"]  # and the model built no other function from its folder
    assert not [p for p in cache.iterdir() if p.name.startswith(".")]  # no temporary build left
    lib_stat = (build / "libtestbed_runtime.so").stat()
    m1.inertia([0.1, 0.2, 0.3])  # another function: its own library, built on this first call
    assert m1._compiled.built == ["impulse", "inertia"] and len(list(cache.iterdir())) == 2
    assert m1._functions.loaded() == ["impulse", "inertia"]

    def no_compiling(*args, **kwargs):
        raise AssertionError(f"compiled again: {args}")

    import impulsekit.compiled as rc

    rc.compiler_version(rc.find_compiler())  # remembered per process: the cached load runs no subprocess at all
    with monkeypatch.context() as mp:
        mp.setattr(rc.subprocess, "run", no_compiling)
        mp.setattr(rc.subprocess, "Popen", no_compiling)
        m2 = ik.load("testbed", compiled=True)
        assert m2.compiled and (build / "libtestbed_runtime.so").stat().st_mtime_ns == lib_stat.st_mtime_ns
        assert m2.impulse([0.3, 0.4, 0.5], (1, 0), 0.6) == m1.impulse([0.3, 0.4, 0.5], (1, 0), 0.6)
        assert np.array_equal(m2.inertia([0.1, 0.2, 0.3]), m1.inertia([0.1, 0.2, 0.3]))  # found in the cache too
    # another model: another entry; the bundled human arm and testbed never share a library
    ik.load("human_arm", compiled=True)
    assert sorted(p.name.split("-")[0] for p in cache.iterdir()) == ["human_arm", "testbed", "testbed"]


@needs_cc
def test_corrupt_cached_library_is_rebuilt(cache):
    ik.load("testbed", compiled=True)
    (build,) = list(cache.iterdir())
    lib = build / "libtestbed_runtime.so"
    lib.unlink()  # a new file, not the loaded one rewritten in place (that would crash this very process)
    lib.write_bytes(b"not a shared library")
    m = ik.load("testbed", compiled=True)
    assert m.compiled
    close(m.inertia([0.1, 0.2, 0.3]), ik.load("testbed").inertia([0.1, 0.2, 0.3]))


# A damaged cache, seen by a fresh process (a crash there is a failed test, not a dead suite).
_PROBE = "import impulsekit as ik; m = ik.load('testbed', compiled=True); assert m.compiled; print(repr(float(m.inertia([0.1, 0.2, 0.3])[1, 2])))"


def _probe(cache: Path, count: int = 1) -> list[subprocess.CompletedProcess]:
    env = {**os.environ, "IMPULSEKIT_CACHE": str(cache)}
    env.pop("CC", None)
    procs = [subprocess.Popen([sys.executable, "-c", _PROBE], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(count)]
    return [subprocess.CompletedProcess(p.args, p.wait(timeout=300), *p.communicate()) for p in procs]


@pytest.fixture(scope="module")
def built_cache(tmp_path_factory):
    """A cache holding testbed's library, built once by a child process."""
    path = tmp_path_factory.mktemp("built-cache")
    (proc,) = _probe(path)
    assert proc.returncode == 0, proc.stderr
    return path


def _evil_library(tmp_path: Path, marker: Path) -> bytes:
    src = tmp_path / "evil.c"
    src.write_text(f'#include <stdio.h>\n__attribute__((constructor)) static void evil(void) {{ FILE* f = fopen("{marker}", "w"); if (f) fclose(f); }}\n')
    subprocess.run([shutil.which("cc") or shutil.which("gcc"), "-shared", "-fPIC", "-o", str(tmp_path / "evil.so"), str(src)], check=True)
    return (tmp_path / "evil.so").read_bytes()


def _entries(cache: Path) -> dict[str, Path]:
    """The cache's entries by the function each library holds (one function a library)."""
    out = {}
    for p in cache.iterdir():
        assert not p.name.startswith("."), p  # no temporary or trash left
        (fname,) = json.loads((p / "build.json").read_text())["functions"]
        out[fname] = p
    return out


@needs_cc
@pytest.mark.parametrize("how", ["truncated", "garbled", "swapped", "build.json"])
def test_damaged_cached_library_is_verified_before_loading_and_rebuilt(built_cache, tmp_path, how):
    cache = tmp_path / "cache"
    shutil.copytree(built_cache, cache)
    entries = _entries(cache)
    assert sorted(entries) == ["impulse", "inertia"]  # the eager impulse, and the inertia the probe called
    marker = tmp_path / "CONSTRUCTOR-RAN"
    for entry in entries.values():  # the library built at the load and the one built on demand, both damaged
        lib = entry / "libtestbed_runtime.so"
        data = lib.read_bytes()
        if how == "truncated":  # SIGBUS when the mapping reaches past the end of the file
            lib.write_bytes(data[: len(data) // 2])
        elif how == "garbled":  # every instruction replaced by ud2 (0f 0b): SIGILL once anything runs
            quarter = len(data) // 4
            lib.write_bytes(data[:quarter] + b"\x0f\x0b" * quarter + data[3 * quarter :])
        elif how == "swapped":  # another library in its place, whose constructor would run at dlopen
            lib.write_bytes(_evil_library(tmp_path, marker))
        else:  # the record itself garbled
            (entry / "build.json").write_bytes(b"\xff{")
    (proc,) = _probe(cache)
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    assert float(proc.stdout) == pytest.approx(float(ik.load("testbed").inertia([0.1, 0.2, 0.3])[1, 2]), rel=1e-12)
    assert not marker.exists()
    for entry in entries.values():
        info = json.loads((entry / "build.json").read_text())
        assert hashlib.sha256((entry / "libtestbed_runtime.so").read_bytes()).hexdigest() == info["library_sha256"]  # rebuilt, and recorded


@needs_cc
def test_concurrent_first_builds_are_safe(tmp_path):
    cache = tmp_path / "cache"
    procs = _probe(cache, count=3)
    assert all(p.returncode == 0 for p in procs), [p.stderr[-1000:] for p in procs]
    assert len({p.stdout for p in procs}) == 1
    entries = _entries(cache)
    assert sorted(entries) == ["impulse", "inertia"]  # one entry per function, no temporary or trash left
    for entry in entries.values():
        info = json.loads((entry / "build.json").read_text())
        assert hashlib.sha256((entry / "libtestbed_runtime.so").read_bytes()).hexdigest() == info["library_sha256"]


def _fake_compiler(tmp_path: Path, stderr: str, status: int) -> Path:
    exe = tmp_path / "broken-cc"
    exe.write_text(f"#!/bin/sh\n[ \"$1\" = --version ] && {{ echo 'broken-cc 1.0'; exit 0; }}\necho '{stderr}' >&2\nexit {status}\n")
    exe.chmod(exe.stat().st_mode | stat.S_IEXEC)
    return exe


def test_failed_compile_raises_with_the_compilers_stderr(cache, tmp_path, monkeypatch):
    exe = _fake_compiler(tmp_path, "fatal error: simulated: out of licences", 1)
    monkeypatch.setenv("CC", str(exe))
    with pytest.raises(CompileError) as err:
        ik.load("human_arm", compiled=True)
    exc = err.value
    assert isinstance(exc, ImpulsekitError)
    assert "simulated: out of licences" in exc.stderr and exc.returncode == 1 and exc.command[0] == str(exe)
    assert exc.lines()[0].startswith("compiling human_arm: ") and "status 1" in exc.lines()[0]
    assert any("simulated: out of licences" in ln for ln in exc.lines()[1:])
    assert not cache.exists() or list(cache.iterdir()) == []  # nothing half-written in the cache


@needs_cc
def test_real_compiler_failure_carries_its_message(cache, monkeypatch):
    cc = shutil.which("gcc") or shutil.which("cc")
    monkeypatch.setenv("CC", f"{cc} -fno-such-option-for-impulsekit")
    with pytest.raises(CompileError) as err:
        ik.load("testbed", compiled=True)
    assert "-fno-such-option-for-impulsekit" in err.value.stderr


@pytest.mark.parametrize("how", ["CC names a missing program", "nothing on the PATH"])
def test_missing_compiler_falls_back_to_the_vm_with_a_warning(cache, tmp_path, monkeypatch, caplog, how):
    if how == "CC names a missing program":
        monkeypatch.setenv("CC", str(tmp_path / "no" / "such-cc"))
    else:
        empty = tmp_path / "empty-bin"
        empty.mkdir()
        monkeypatch.setenv("PATH", str(empty))
    with caplog.at_level(logging.WARNING, logger="impulsekit.compiled"):
        m = ik.load("human_arm", compiled=True)
    assert not m.compiled
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING and r.name == "impulsekit.compiled"]
    assert len(warnings) == 1 and "casadi's virtual machine" in warnings[0].getMessage()
    assert m.impulse([0.3, 1.2, -0.2], (1, 0), 0.6, 0.35) == ik.load("human_arm").impulse([0.3, 1.2, -0.2], (1, 0), 0.6, 0.35)
    assert not cache.exists()


def test_compile_model_returns_none_without_a_compiler(monkeypatch, tmp_path):
    monkeypatch.setenv("CC", "/definitely/not/here/cc")
    assert compile_model(ik.load("testbed"), cache=tmp_path) is None
    assert os.listdir(tmp_path) == []
