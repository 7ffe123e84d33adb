"""The exported C package, as a controller builds and links it.

The package is built with its own Makefile under ``-std=c99 -pedantic -Wall -Wextra -Werror``
(gcc, and clang when installed); every exported function is called through the built shared
library and compared with the Python runtime (casadi's virtual machine) on random postures;
two models are linked into one program; the library's symbols are checked for prefixes, global
state and dependencies; the example runs (under valgrind memcheck in a slow test).
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import impulsekit as ik
from impulsekit.assembly import Assembler
from impulsekit.codegen.package import EXPORT_JSON
from impulsekit.codegen.plan import plan_export
from impulsekit.codegen.usage import example_inputs
from impulsekit.compiled import export_c, model_artifact
from impulsekit.core.errors import ExportError

ROOT = Path(__file__).resolve().parents[2]
STRICT = "-O2 -std=c99 -pedantic -Wall -Wextra -Werror"
SERIAL = ["human_arm", "testbed"]
CLOSED = ["five_bar", "dual_arm", "rrr3"]
RTOL = 1e-14  # the double build against casadi's VM (issue 31: equal to 1e-14)
LIBM = {
    "sin", "cos", "tan", "sincos", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh", "acosh", "atanh",
    "exp", "expm1", "log", "log1p", "log10", "pow", "sqrt", "cbrt", "hypot", "fabs", "floor", "ceil", "fmod", "fmin", "fmax",
    "erf", "erfc", "round", "trunc", "copysign",
}  # fmt: skip

needs_cc = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler")
needs_make = pytest.mark.skipif(shutil.which("make") is None, reason="no make")


EXTRA = " -Wshadow -Wmissing-prototypes -Wstrict-prototypes -Wconversion -Wdouble-promotion -Wcast-qual -Wundef"


def builds() -> list[tuple[str, str]]:
    """(compiler, CFLAGS): the strict flags with gcc and clang when installed (and any in $IMPULSEKIT_TEST_CC), plus gcc with more warnings."""
    found = [c for c in ("gcc", "clang") if shutil.which(c)] or ["cc"]
    found += os.environ.get("IMPULSEKIT_TEST_CC", "").split()
    # gcc with more warnings is gcc with the strict flags and more (-Werror): the plain strict gcc build adds nothing
    out = [(c, STRICT) for c in found if not (c == "gcc" and shutil.which("gcc"))]
    if shutil.which("gcc"):
        out.append(("gcc", STRICT + EXTRA))
    return out


def make(pkg: Path, *targets: str, cc: str = "cc", cflags: str = STRICT) -> subprocess.CompletedProcess:
    proc = subprocess.run(["make", "-C", str(pkg), f"CC={cc}", f"CFLAGS={cflags}", *targets], capture_output=True, text=True)
    assert proc.returncode == 0, f"make failed:\n{proc.stdout}\n{proc.stderr}"
    return proc


# ----------------------------------------------------------------------------- exported packages, built once


@pytest.fixture(scope="module")
def packages(tmp_path_factory):
    """model name -> (exported package directory, its lib<prefix>.so built with the strict flags)."""
    root = tmp_path_factory.mktemp("cexport")
    out = {}
    for name in SERIAL + CLOSED:
        pkg = export_c(name, root / name)
        make(pkg, f"lib{name}.so")
        out[name] = pkg
    return out


def random_inputs(model, rng: np.random.Generator, count: int) -> list[dict[str, np.ndarray]]:
    """Random cases for every input name a function may take; postures within the limits (assembled for closed chains)."""
    mf = model.manifest
    m = model.task_dim
    na = len(model.independent)
    if mf.get("closed"):
        c = mf["closure"]
        ref = np.array(c["reference"])
        asm = Assembler(model.function("closure"), c["independent_index"], c["dependent_index"], ref)
        qa = ref[c["independent_index"]] + rng.uniform(-0.15, 0.15, size=(4 * count, na))
        got = asm.assemble(qa)
        postures = got.joints[got.assembled & ~got.singular][:count]
        assert len(postures) == count, "could not assemble enough random postures near the reference"
    else:
        lim = model.limits
        postures = rng.uniform(lim[:, 0], lim[:, 1], size=(count, model.n))
    cases = []
    for k in range(count):
        d = rng.normal(size=m)
        cases.append({
            "q": postures[k], "joints": postures[k], "direction": d / np.linalg.norm(d) * rng.uniform(0.5, 2.0),
            "speed": np.array([rng.uniform(0.05, 2.0)]), "restitution": np.array([rng.uniform(0, 1)]),
            "workpiece_inverse_mass": np.array([rng.choice([0.0, rng.uniform(0.1, 4.0)])]),
            "velocity": rng.normal(size=m), "object_velocity": 0.1 * rng.normal(size=m),
            "qd": rng.normal(size=na), "qdd": rng.normal(size=na), "tau": rng.normal(size=na) * 5,
            "cutting_force": np.array([rng.uniform(0, 50)]),
        })  # fmt: skip
    return cases


def call_typed(lib: ctypes.CDLL, entry: dict, case: dict[str, np.ndarray], null_output: int | None = None, null_input: str | None = None) -> dict[str, np.ndarray]:
    """Call ``<prefix>_<function>`` of the package's typed API through ctypes; outputs as (rows, cols)."""
    fn = getattr(lib, entry["symbol"])
    argtypes, args, keep = [], [], []
    for a in entry["inputs"]:
        size = a["shape"][0] * a["shape"][1]
        v = np.ascontiguousarray(case[a["name"]], dtype=float).reshape(-1)
        assert v.size == size, (a["name"], v.size, size)
        if size == 1:
            argtypes.append(ctypes.c_double)
            args.append(float(v[0]))
        else:
            argtypes.append(ctypes.c_void_p)
            keep.append(v)
            args.append(None if a["name"] == null_input else v.ctypes.data)
    outs = {}
    for k, a in enumerate(entry["outputs"]):
        r, c = a["shape"]
        o = np.full(r * c, np.nan)
        outs[a["name"]] = o
        argtypes.append(ctypes.c_void_p)
        args.append(None if k == null_output else o.ctypes.data)
    work = np.zeros(max(1, entry["work"]))
    argtypes.append(ctypes.c_void_p)
    args.append(work.ctypes.data)
    fn.argtypes, fn.restype = argtypes, ctypes.c_int
    assert fn(*args) == 0
    return {name: o.reshape(a["shape"][1], a["shape"][0]).T for (name, o), a in zip(outs.items(), entry["outputs"])}


def relative_difference(got: np.ndarray, want: np.ndarray) -> float:
    """max |got - want| over the output, relative to the output's largest entry."""
    scale = max(float(np.max(np.abs(want))), 1e-300)
    return float(np.max(np.abs(got - want))) / scale


# ----------------------------------------------------------------------------- build and agreement


@needs_cc
@needs_make
@pytest.mark.parametrize("cc, cflags", builds(), ids=lambda v: v if "-" not in v else ("extra" if "-Wshadow" in v else "strict"))
@pytest.mark.parametrize("name", ["human_arm", "five_bar"])
def test_package_builds_strict_and_example_agrees(tmp_path, cc, cflags, name):
    pkg = export_c(name, tmp_path / name)
    proc = make(pkg, cc=cc, cflags=cflags)
    assert "warning" not in proc.stderr.lower(), proc.stderr
    for f in (f"lib{name}.a", f"lib{name}.so", "example"):
        assert (pkg / f).is_file()
    run = subprocess.run([str(pkg / "example")], capture_output=True, text=True, timeout=30)
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert lines[1].startswith("impulse F_imp = ") and "N s" in lines[1]
    # every printed output agrees with the runtime at the example's posture and inputs
    model = ik.load(name)
    plan = plan_export(model_artifact(model))

    printed = {}
    for ln in lines[2:]:
        m = re.match(r"^(\w+)\.(\w+) = (.*?)  \[.*\]$", ln)
        assert m, ln
        printed[(m.group(1), m.group(2))] = np.array([float(x) for x in m.group(3).split()])
    for cf in plan.functions:
        ins = {a.name: np.array(v) for a, v in example_inputs(plan, cf)}
        want = model.evaluate(cf.name, **ins)
        for a in cf.outputs:
            got = printed[(cf.name, a.name)]
            assert relative_difference(got, want[a.name][0].reshape(-1, order="F")) <= RTOL, (cf.name, a.name)


@needs_cc
@needs_make
def test_make_j2_compiles_each_unit_once_and_builds_everything(tmp_path):
    """One unit per function plus the common one, each compiled exactly once (with -fPIC, for both libraries) by make -j2."""
    pkg = export_c("testbed", tmp_path / "tb")
    info = json.loads((pkg / EXPORT_JSON).read_text())
    proc = make(pkg, "-j2")
    compiles = [ln for ln in proc.stdout.splitlines() if " -c " in ln]
    sources = [re.search(r" -c (\S+\.c) ", ln).group(1) for ln in compiles]
    assert sorted(sources) == sorted([*info["sources"], "example.c"]), sources  # each once: the old Makefile compiled testbed.c twice
    assert all("-fPIC" in ln for ln in compiles if "example.c" not in ln)
    assert len(info["sources"]) == len(info["functions"]) + 1
    for f in ("libtestbed.a", "libtestbed.so", "example"):
        assert (pkg / f).is_file(), f
    members = subprocess.run(["ar", "t", str(pkg / "libtestbed.a")], capture_output=True, text=True, check=True).stdout.split()
    assert sorted(members) == sorted(s[:-2] + ".o" for s in info["sources"])
    run = subprocess.run([str(pkg / "example")], capture_output=True, text=True, timeout=30)
    assert run.returncode == 0 and run.stdout.splitlines()[1].startswith("impulse F_imp = "), run.stderr


BARE_METAL_CC = """#!/bin/sh
# a stand-in for arm-none-eabi-gcc: names a bare-metal target and, like newlib without an OS, cannot link a program
case " $* " in *" -dumpmachine "*) echo arm-none-eabi; exit 0;; esac
case " $* " in *" -c "*) exec cc "$@";; esac
echo "ld: undefined reference to _getpid" >&2; exit 1
"""


@needs_cc
@needs_make
def test_a_bare_metal_compiler_builds_the_static_library_alone(packages, tmp_path):
    """``make CC=arm-none-eabi-gcc`` built the example too and failed linking it (undefined _getpid): a bare-metal
    target now gets lib<prefix>.a alone, with no target named; a real arm-none-eabi-gcc, when installed, too."""
    pkg = tmp_path / "pkg"
    shutil.copytree(packages["human_arm"], pkg, ignore=shutil.ignore_patterns("*.o", "*.a", "*.so", "example"))
    fake = tmp_path / "arm-none-eabi-gcc"
    fake.write_text(BARE_METAL_CC)
    fake.chmod(0o755)
    make(pkg, cc=str(fake))
    assert (pkg / "libhuman_arm.a").is_file()
    assert not (pkg / "libhuman_arm.so").exists() and not (pkg / "example").exists()
    # (the host compiler building everything with the same Makefile: test_make_j2_compiles_each_unit_once_and_builds_everything)
    arm = shutil.which("arm-none-eabi-gcc")
    if arm is not None:
        make(pkg, "clean")
        subprocess.run(["make", "-C", str(pkg), f"CC={arm}", "AR=arm-none-eabi-ar",
                        "CFLAGS=-O2 -std=c99 -mthumb -mcpu=cortex-m4 -mfloat-abi=hard -mfpu=fpv4-sp-d16"],
                       capture_output=True, text=True, check=True)
        assert (pkg / "libhuman_arm.a").is_file() and not (pkg / "example").exists()


@needs_cc
@needs_make
def test_one_function_builds_alone_and_agrees_with_casadi_and_pinocchio(derive_spec, tmp_path):
    """`make impulse` compiles the common unit and the impulse's only; a program linked against
    lib<prefix>_impulse.a alone gives casadi's and Pinocchio's impulse on a random spatial chain."""
    from tests.support import randomarms as ra

    arm = ra.spatial_arm(**ra.SPATIAL_CASES["spatial4"])
    model = derive_spec(arm.urdf_path(), **arm.derive_kwargs())
    p = model.name
    pkg = export_c(model, tmp_path / "pkg")
    make(pkg, "impulse")
    assert sorted(f.name for f in pkg.glob("*.o")) == [f"{p}.o", f"{p}_impulse.o"]  # nothing else compiled
    assert (pkg / f"lib{p}_impulse.a").is_file() and not (pkg / f"lib{p}.a").exists()
    rng = np.random.default_rng(1414)
    cases = [(arm.random_q(rng), ra.random_unit(rng), rng.uniform(0.1, 2.0), rng.uniform(0, 1), rng.choice([0.0, rng.uniform(0.2, 3.0)]))
             for _ in range(6)]  # fmt: skip
    rows = ",\n".join("{" + ", ".join(repr(float(x)) for x in [*q, *d, v, e, w]) + "}" for q, d, v, e, w in cases)
    n = arm.n
    (tmp_path / "controller.c").write_text(
        f'#include <stdio.h>\n#include "{p}.h"\n'
        f"static const double cases[{len(cases)}][{n + 6}] = {{{rows}}};\n"
        "int main(void) {\n  int k;\n  double imp, mob;\n"
        f"  for (k = 0; k < {len(cases)}; ++k) {{\n"
        f"    const double *c = cases[k];\n"
        f"    if ({p}_impulse(c, c + {n}, c[{n + 3}], c[{n + 4}], c[{n + 5}], &imp, &mob, 0)) return 1;\n"
        '    printf("%.17g\\n", imp);\n  }\n  return 0;\n}\n'
    )
    exe = tmp_path / "controller"
    cmd = ["cc", *STRICT.split(), f"-I{pkg}", str(tmp_path / "controller.c"), "-o", str(exe), str(pkg / f"lib{p}_impulse.a"), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    got = [float(x) for x in subprocess.run([str(exe)], capture_output=True, text=True, check=True, timeout=30).stdout.split()]
    pin = ra.PinocchioArm(arm)
    for (q, d, v, e, w), c in zip(cases, got, strict=True):
        want = model.impulse(q, direction=d, speed=v, workpiece_mass=math.inf if w == 0 else 1 / w, restitution=e)
        assert c == pytest.approx(want, rel=RTOL)  # the same casadi code as the virtual machine runs
        jac = pin.contact_jacobian(q)
        mobility = d @ jac @ np.linalg.solve(pin.inertia(q), jac.T) @ d
        assert c == pytest.approx((1 + e) * v / (mobility + w), rel=1e-10)  # an independent formulation


@needs_cc
@needs_make
def test_example_takes_a_posture_and_rejects_junk(packages, tmp_path):
    pkg = packages["human_arm"]
    make(pkg, "example")
    q = [0.3, 1.2, -0.2]
    run = subprocess.run([str(pkg / "example"), *map(str, q)], capture_output=True, text=True, timeout=30)
    assert run.returncode == 0, run.stderr
    got = float(re.search(r"^impulse\.impulse = (\S+)", run.stdout, re.M).group(1))
    assert got == pytest.approx(ik.load("human_arm").impulse(q, (1, 0), 0.6, 0.35), rel=RTOL)
    for bad in (["1", "2"], ["0.3", "x", "0"]):
        run = subprocess.run([str(pkg / "example"), *bad], capture_output=True, text=True, timeout=30)
        assert run.returncode == 2 and run.stdout == "" and len(run.stderr.splitlines()) == 1


@needs_cc
@needs_make
@pytest.mark.parametrize("name", SERIAL + CLOSED)
def test_every_function_agrees_with_the_runtime(packages, name):
    """Typed C API through the built shared library versus casadi's VM, 25 random cases per function."""
    pkg = packages[name]
    info = json.loads((pkg / EXPORT_JSON).read_text())
    model = ik.load(name)
    assert sorted(info["functions"]) == model.function_names  # the default export is everything
    lib = ctypes.CDLL(str(pkg / f"lib{name}.so"))
    rng = np.random.default_rng([ord(ch) for ch in name])
    cases = random_inputs(model, rng, 25)
    for fname, entry in info["functions"].items():
        names = [a["name"] for a in entry["inputs"]]
        batch = {nm: np.array([c[nm].reshape(-1) for c in cases]) for nm in names}
        want = model.evaluate(fname, **batch)
        for k, case in enumerate(cases):
            got = call_typed(lib, entry, case)
            for out, val in got.items():
                diff = relative_difference(val, want[out][k])
                assert diff <= RTOL, f"{name}.{fname}.{out} case {k}: relative difference {diff:.2e}"


@needs_cc
@needs_make
def test_null_outputs_casadi_abi_and_metadata(packages):
    import casadi as ca

    pkg = packages["human_arm"]
    info = json.loads((pkg / EXPORT_JSON).read_text())
    lib = ctypes.CDLL(str(pkg / "libhuman_arm.so"))
    model = ik.load("human_arm")
    case = random_inputs(model, np.random.default_rng(3), 1)[0]
    entry = info["functions"]["impulse"]
    full = call_typed(lib, entry, case)
    partial = call_typed(lib, entry, case, null_output=0)  # impulse not wanted: NULL
    assert np.isnan(partial["impulse"]).all() and np.array_equal(partial["mobility"], full["mobility"])
    # a NULL vector input reads as zeros, as in casadi
    vec = info["functions"]["impulse_vector"]
    at_rest = call_typed(lib, vec, {**case, "object_velocity": np.zeros(2)})
    null = call_typed(lib, vec, case, null_input="object_velocity")
    assert all(np.array_equal(at_rest[k], null[k]) for k in at_rest)
    # the casadi calling convention of the same code, loaded by casadi itself
    ext = ca.external(entry["casadi_symbol"], str(pkg / "libhuman_arm.so"))
    res = ext(q=case["q"], direction=case["direction"], speed=case["speed"], restitution=case["restitution"],
              workpiece_inverse_mass=case["workpiece_inverse_mass"])  # fmt: skip
    assert float(res["impulse"]) == full["impulse"][0, 0]
    lib.human_arm_joint_name.restype = ctypes.c_char_p
    lib.human_arm_joint_name.argtypes = [ctypes.c_int]
    assert [lib.human_arm_joint_name(i).decode() for i in range(3)] == list(model.joints)
    assert lib.human_arm_joint_name(3) is None and lib.human_arm_joint_name(-1) is None
    lib.human_arm_spec_sha256.restype = ctypes.c_char_p
    assert lib.human_arm_spec_sha256().decode() == model.manifest["spec_sha256"]


@needs_cc
@needs_make
@pytest.mark.skipif(shutil.which("nm") is None, reason="no nm")
def test_library_is_prefixed_stateless_and_needs_libm_only(packages):
    """Every external symbol carries the prefix; no writable data (re-entrant); nothing but libm is called (no heap)."""
    pkg = packages["human_arm"]
    make(pkg, "libhuman_arm.a")
    proc = subprocess.run(["nm", str(pkg / "libhuman_arm.a")], capture_output=True, text=True, check=True)
    defined, undefined, writable = [], [], []
    for ln in proc.stdout.splitlines():
        parts = ln.split()
        if len(parts) == 2 and parts[0] in ("U", "w"):
            undefined.append(parts[1])
        elif len(parts) == 3:
            kind, sym = parts[1], parts[2]
            if kind in "bBdDgGsScCvV":
                writable.append(ln)
            if kind.isupper():
                defined.append(sym)
    assert defined and all(s.startswith("human_arm_") for s in defined), [s for s in defined if not s.startswith("human_arm_")]
    assert writable == [], writable
    assert set(undefined) <= LIBM, set(undefined) - LIBM


@needs_cc
@needs_make
def test_two_models_and_two_prefixes_link_into_one_program(tmp_path):
    """human_arm twice (as a left and a right arm) and testbed, static libraries, one program."""
    pkgs = {
        "left": export_c("human_arm", tmp_path / "left", prefix="left"),
        "right": export_c("human_arm", tmp_path / "right", prefix="right"),
        "testbed": export_c("testbed", tmp_path / "testbed"),
    }
    for prefix, pkg in pkgs.items():
        make(pkg, f"lib{prefix}.a")
    main = tmp_path / "controller.c"
    main.write_text(
        '#include <stdio.h>\n#include "left.h"\n#include "right.h"\n#include "testbed.h"\n'
        "int main(void) {\n"
        "  double q[3] = {0.3, 1.2, -0.2}, n[2] = {1.0, 0.0}, a, b, c, mob;\n"
        "  double w[LEFT_WORK_MAX + RIGHT_WORK_MAX + TESTBED_WORK_MAX + 1];\n"
        "  if (left_impulse(q, n, 0.6, 0.0, 1.0 / 0.35, &a, &mob, w)) return 1;\n"
        "  if (right_impulse(q, n, 0.6, 0.0, 1.0 / 0.35, &b, &mob, w)) return 1;\n"
        "  if (testbed_impulse(q, n, 0.6, 0.0, 1.0 / 0.35, &c, &mob, w)) return 1;\n"
        '  printf("%.17g %.17g %.17g %s %s\\n", a, b, c, left_spec_sha256(), testbed_spec_sha256());\n'
        "  return 0;\n}\n"
    )
    exe = tmp_path / "controller"
    cmd = ["cc", *STRICT.split(), f"-I{pkgs['left']}", f"-I{pkgs['right']}", f"-I{pkgs['testbed']}", str(main), "-o", str(exe),
           str(pkgs["left"] / "libleft.a"), str(pkgs["right"] / "libright.a"), str(pkgs["testbed"] / "libtestbed.a"), "-lm"]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()
    ha, tb = ik.load("human_arm"), ik.load("testbed")
    q = [0.3, 1.2, -0.2]
    assert float(out[0]) == float(out[1]) == pytest.approx(ha.impulse(q, (1, 0), 0.6, 0.35), rel=RTOL)
    assert float(out[2]) == pytest.approx(tb.impulse(q, (1, 0), 0.6, 0.35), rel=RTOL)
    assert out[3] == ha.manifest["spec_sha256"] and out[4] == tb.manifest["spec_sha256"]


@needs_cc
@needs_make
def test_concurrent_calls_from_threads_agree(packages, tmp_path):
    """Re-entrancy in practice: 4 threads hammer the same functions; each result equals the sequential one."""
    pkg = packages["human_arm"]
    make(pkg, "libhuman_arm.a")
    src = tmp_path / "threads.c"
    src.write_text(
        "#define _POSIX_C_SOURCE 200809L\n#include <pthread.h>\n#include <stdio.h>\n#include <math.h>\n"
        '#include "human_arm.h"\n'
        "#define N 20000\nstatic double expect[N];\n"
        "static void posture(int k, double *q) { q[0] = -1.0 + 2e-4 * k; q[1] = 0.2 + 1e-4 * k; q[2] = 0.5 - 5e-5 * k; }\n"
        "static void *run(void *arg) {\n  int k, bad = 0; double q[3], n[2] = {0.6, 0.8}, imp, mob, m[9];\n  (void)arg;\n"
        "  for (k = 0; k < N; ++k) { posture(k, q); human_arm_impulse(q, n, 0.6, 0.2, 2.0, &imp, &mob, 0);\n"
        "    human_arm_inertia(q, m, 0); if (imp != expect[k]) ++bad; }\n  return bad ? (void *)1 : 0;\n}\n"
        "int main(void) {\n  pthread_t t[4]; int k, bad = 0; double q[3], n[2] = {0.6, 0.8}, mob; void *r;\n"
        "  for (k = 0; k < N; ++k) { posture(k, q); human_arm_impulse(q, n, 0.6, 0.2, 2.0, &expect[k], &mob, 0); }\n"
        "  for (k = 0; k < 4; ++k) if (pthread_create(&t[k], 0, run, 0)) return 3;\n"
        "  for (k = 0; k < 4; ++k) { pthread_join(t[k], &r); if (r) ++bad; }\n"
        '  printf("%d\\n", bad);\n  return bad != 0;\n}\n'
    )
    exe = tmp_path / "threads"
    proc = subprocess.run(["cc", *STRICT.split(), "-pthread", f"-I{pkg}", str(src), "-o", str(exe), str(pkg / "libhuman_arm.a"), "-lm"],
                          capture_output=True, text=True)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0 and run.stdout.strip() == "0", run.stdout + run.stderr


@pytest.mark.slow
@needs_cc
@needs_make
@pytest.mark.skipif(shutil.which("valgrind") is None, reason="no valgrind")
@pytest.mark.parametrize("name", ["human_arm", "dual_arm"])
def test_example_under_valgrind_memcheck(tmp_path, name):
    pkg = export_c(name, tmp_path / name)
    make(pkg, "example", cflags=STRICT.replace("-O2", "-O1 -g"))
    cmd = ["valgrind", "--tool=memcheck", "--leak-check=full", "--show-leak-kinds=all", "--errors-for-leak-kinds=all",
           "--track-origins=yes", "--error-exitcode=3", str(pkg / "example")]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "ERROR SUMMARY: 0 errors from 0 contexts" in proc.stderr, proc.stderr
    assert "All heap blocks were freed -- no leaks are possible" in proc.stderr or "in use at exit: 0 bytes" in proc.stderr, proc.stderr
    assert proc.stdout.splitlines()[1].startswith("impulse F_imp = ")


# ----------------------------------------------------------------------------- the files


def test_export_is_deterministic_and_labelled(tmp_path):
    a = export_c("human_arm", tmp_path / "a")
    b = export_c(ik.load("human_arm"), tmp_path / "deeper" / "b")
    files = sorted(p.name for p in a.iterdir())
    units = [f"human_arm_{f}.c" for f in ik.load("human_arm").function_names]  # one translation unit per function
    assert files == sorted(p.name for p in b.iterdir()) == sorted(["Makefile", "README.md", "example.c", "export.json", "human_arm.c", "human_arm.h", *units])
    spec = ik.load("human_arm").manifest["spec_sha256"]
    info = json.loads((a / EXPORT_JSON).read_text())
    assert sorted(info["sources"]) == sorted(["human_arm.c", *units]) and info["sources"][0] == "human_arm.c"
    for f in files:
        data = (a / f).read_bytes()
        assert data == (b / f).read_bytes(), f"{f} differs between two exports"
        if f != EXPORT_JSON:
            assert hashlib.sha256(data).hexdigest() == info["files"][f]
            head = data.decode()[:600].lower()
            assert ("generated by impulsekit" in head and "do not edit" in head) or f == "README.md", f
            assert spec in data.decode(), f"{f} does not carry the spec hash"
    assert "do not edit" in (a / "README.md").read_text()
    for f in files:  # the banner names the command that made the file
        head = "\n".join((a / f).read_text().splitlines()[:6])
        assert ("impulsekit export-c human_arm" in head and "impulsekit derive" not in head) or f == EXPORT_JSON, f
    assert info["generated_by"].startswith("impulsekit export-c")
    assert str(tmp_path) not in "".join((a / f).read_text() for f in files)  # no paths baked in


def test_in_memory_artifact_renders_the_bundled_package():
    """The derive-time artifact (functions in memory) and a loaded model give the same package as the bundled c/."""
    from impulsekit.codegen.package import render
    from impulsekit.core.artifact import load_artifact

    bundled = ROOT / "generated" / "human_arm"
    files = render(plan_export(load_artifact(bundled), origin="derive"))
    assert files == {p.name: p.read_text() for p in (bundled / "c").iterdir()}
    assert render(plan_export(model_artifact(ik.load("human_arm")), origin="derive")) == files


# ----------------------------------------------------------------------------- casadi's C text, rewritten in one place


def _casadi_text(functions=("impulse", "gravity")):
    from impulsekit.codegen import ctext

    plan = plan_export(model_artifact("human_arm"), functions=list(functions))
    return ctext, plan, ctext.casadi_code(plan)


def test_casadi_text_rewrites_apply_to_the_pinned_casadi():
    ctext, plan, text = _casadi_text()
    c, sizes, protos = ctext.rewrite(plan, text)
    assert "human_arm_casadi_zeros" in c and "arg[0]? arg[0]" not in c
    assert not [ln for ln in c.splitlines() if ctext.GLOBAL_HELPER.match(ln)]
    assert set(sizes) == {cf.casadi_symbol for cf in plan.functions}
    assert any(" human_arm_impulse_casadi(" in p and "casadi_real" not in p for p in protos)


@pytest.mark.parametrize(
    "old, new, pattern",
    [
        ("if (sz_w) *sz_w = ", "if (sz_w) { *sz_w = ", "WORK"),
        ("  return casadi_f0(arg, res, iw, w, mem);\n}", "  return (casadi_f0)(arg, res, iw, w, mem);\n}", "FORWARD"),
        ("static int casadi_f0(const casadi_real** arg", "static int casadi_f0(const casadi_real* * arg", "INTERNAL_DEFINITION"),
        ("arg[0]? arg[0][0] : 0", "arg[0] ? arg[0][0] : 0", "GUARDED_READ"),
        ("static int casadi_f1(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {",
         "static int casadi_f1(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem)\n{", "DEFINITION"),
        ("casadi_real casadi_sq(casadi_real x)", "inline casadi_real casadi_sq(casadi_real x)", "GLOBAL_HELPER"),
    ],
    ids=["work", "forward", "internal", "guarded", "definition", "helper"],
)  # fmt: skip
def test_casadi_text_without_an_expected_pattern_fails_naming_it(old, new, pattern):
    """A casadi upgrade that changes the text a rewrite relies on fails loudly, naming the pattern."""
    ctext, plan, text = _casadi_text()
    assert old in text, f"the test's own anchor {old!r} is not in casadi's text"
    with pytest.raises(ExportError, match=rf"casadi .*pattern {pattern} .*update impulsekit/codegen/ctext.py"):
        ctext.rewrite(plan, text.replace(old, new))


def test_casadi_units_define_the_configuration_once_and_fail_loudly_without_it():
    """casadi's configuration functions are external symbols: the common unit defines them, no function unit does."""
    ctext, plan, _ = _casadi_text()
    units = ctext.casadi_units(plan)
    assert units.common.count("human_arm_casadi_casadi_version(") == 1
    assert not any("casadi_casadi_version" in text for text in units.functions.values())
    assert sum(" human_arm_casadi_casadi_version(" in p for p in units.prototypes) == 1
    config = ctext.config_code(plan)
    with pytest.raises(ExportError, match=r"casadi .*pattern CONFIG_HEAD .*update impulsekit/codegen/ctext.py"):
        ctext.function_code(plan, plan.functions[0], config.replace("*patch = ", "*patch = 1 + "))


def test_casadi_text_without_exported_definitions_fails_naming_the_pattern():
    ctext, plan, text = _casadi_text()
    lines = [ln.replace("CASADI_SYMBOL_EXPORT ", "CASADI_EXPORT ") for ln in text.splitlines()]
    with pytest.raises(ExportError, match=r"pattern EXPORTED .*'declare casadi's functions in the header'"):
        ctext.prototypes(plan, lines)


def test_codegen_imports_only_core_and_casadi():
    """impulsekit.codegen renders from the in-memory artifact: no import of the evaluation side or modeling,
    counting imports inside functions."""
    import ast

    for path in sorted((ROOT / "runtime" / "codegen").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            for name in names:
                if name.startswith("impulsekit"):
                    assert name.startswith(("impulsekit.core", "impulsekit.codegen")), f"{path.name} imports {name}"
                else:
                    allowed = {"__future__", "casadi", "dataclasses", "hashlib", "json", "logging", "math", "os", "pathlib", "re", "struct"}
                    if path.name == "measure.py":  # compiles and calls the package at export (--precision float, --measure)
                        allowed |= {"ctypes", "random", "shlex", "shutil", "subprocess", "tempfile"}
                    assert name.split(".")[0] in allowed, (
                        f"{path.name} imports {name}"
                    )


def test_header_documents_every_function(tmp_path):
    pkg = export_c("human_arm", tmp_path / "pkg")
    header = (pkg / "human_arm.h").read_text()
    model = ik.load("human_arm")
    assert "column-major" in header and "thread-safe" in header and "libm" in header
    for fname in model.function_names:
        entry = model.manifest["functions"][fname]
        block = header[header.index(f" * human_arm_{fname}: {fname}\n") :]
        block = block[: block.index(f"int human_arm_{fname}_work_size(void);")]
        assert entry["description"].split()[0] in block
        for a in entry["inputs"] + entry["outputs"]:
            assert re.search(rf"^ \*   {a['name']}\s+(\[|scalar)", block, re.M), (fname, a["name"])
        assert f"#define HUMAN_ARM_{fname.upper()}_WORK " in block
        assert re.search(rf"^int human_arm_{fname}\(.*double \*work\);$", block, re.M)


def test_function_subset_and_prefix(tmp_path):
    pkg = export_c("human_arm", tmp_path / "sub", prefix="ha", functions=["inverse_dynamics", "impulse", "impulse"])
    info = json.loads((pkg / EXPORT_JSON).read_text())
    assert info["prefix"] == "ha" and sorted(info["functions"]) == ["impulse", "inverse_dynamics"]
    header = (pkg / "ha.h").read_text()
    assert "int ha_impulse(" in header and "ha_inertia(" not in header
    assert "--functions impulse inverse_dynamics" in header  # the regenerate command reproduces the subset
    assert header.index("int ha_impulse(") < header.index("int ha_inverse_dynamics(")


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"prefix": "9lives"}, "--prefix: expected a C identifier"),
        ({"prefix": "has-dash"}, "--prefix: expected a C identifier"),
        ({"prefix": "static"}, "not a C keyword"),
        ({"prefix": "casadi_x"}, "does not start with 'casadi'"),
        ({"prefix": "example"}, "a prefix other than 'example'"),
        ({"functions": ["impulse", "no_such"]}, "--functions: expected names from the manifest of human_arm"),
        ({"functions": []}, "--functions: expected at least one function name"),
    ],
)
def test_bad_requests_raise_and_write_nothing(tmp_path, kwargs, message):
    with pytest.raises(ExportError, match=re.escape(message)):
        export_c("human_arm", tmp_path / "out", **kwargs)
    assert list(tmp_path.iterdir()) == []


def test_out_dir_rules(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("x")
    with pytest.raises(ExportError, match="expected a directory, got a file"):
        export_c("human_arm", afile)
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    with pytest.raises(ExportError, match="not overwritten"):
        export_c("human_arm", foreign)
    assert [p.name for p in foreign.iterdir()] == ["notes.txt"]
    # a previous export (with build products) is replaced whole
    pkg = export_c("human_arm", tmp_path / "pkg")
    (pkg / "human_arm.o").write_text("stale build product")
    export_c("human_arm", pkg, functions=["impulse"])
    assert not (pkg / "human_arm.o").exists()
    assert list(json.loads((pkg / EXPORT_JSON).read_text())["functions"]) == ["impulse"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "foreign", "pkg"]  # no temporary leftovers


# ----------------------------------------------------------------------------- the command line


def cli(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "impulsekit.cli", *args], capture_output=True, text=True, cwd=cwd)


def test_cli_export_c(tmp_path):
    proc = cli("export-c", "testbed", "--out", str(tmp_path / "tb"), "--functions", "impulse,inertia", "contact_jacobian")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("testbed: 3 functions (impulse, inertia, contact_jacobian) as C with prefix testbed")
    assert sorted(json.loads((tmp_path / "tb" / EXPORT_JSON).read_text())["functions"]) == ["contact_jacobian", "impulse", "inertia"]
    helptext = cli("export-c", "--help")
    assert helptext.returncode == 0 and "usage: impulsekit export-c" in helptext.stdout and "--prefix" in helptext.stdout
    assert "export-c" in cli("--help").stdout


@pytest.mark.parametrize(
    "args, message",
    [
        (["no_such_model"], "unknown model 'no_such_model'"),
        (["human_arm", "--functions", "impulse", "bogus"], "--functions: expected names from the manifest of human_arm"),
        (["human_arm", "--prefix", "2fast"], "--prefix: expected a C identifier"),
        (["human_arm", "--prefix", "int"], "not a C keyword"),
        (["human_arm", "--out-is-a-file"], "expected a directory, got a file"),
        (["human_arm", "--out-is-foreign"], "not overwritten"),
    ],
)
def test_cli_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, args, message):
    (tmp_path / "afile").write_text("x")
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "keep.txt").write_text("x")
    out = str(tmp_path / "out")
    if "--out-is-a-file" in args:
        args, out = args[:1], str(tmp_path / "afile")
    elif "--out-is-foreign" in args:
        args, out = args[:1], str(tmp_path / "foreign")
    before = sorted(str(p) for p in tmp_path.rglob("*"))
    proc = cli("export-c", *args, "--out", out)
    assert proc.returncode == 2 and proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and lines[0].startswith("impulsekit export-c: "), proc.stderr
    assert sorted(str(p) for p in tmp_path.rglob("*")) == before


def test_runtime_side_never_imports_sympy():
    code = (
        "import sys\nimport impulsekit as ik\nimport impulsekit.codegen, impulsekit.compiled, impulsekit.cli.export\n"
        "import tempfile\n"
        "impulsekit.compiled.export_c('human_arm', tempfile.mkdtemp() + '/pkg')\n"
        "assert 'sympy' not in sys.modules, 'sympy imported'\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, env={**os.environ, "PYTHONWARNINGS": "error"})
    assert proc.returncode == 0, proc.stderr
