"""Benchmarks of the exported C and the compiled runtime, measured side by side in one run.

    .venv/bin/python bench/bench_c.py            # full run (a few minutes the first time), writes bench/reports/c.md
    .venv/bin/python bench/bench_c.py --quick    # fewer repeats, also writes it

1. A C loop over the exported impulse function (`impulsekit export-c`, its static library, one
   call per posture) against Pinocchio's C++ for the same quantity (crba + frame Jacobian +
   Cholesky, then the same formula), on the same postures: the planar human arm and the
   UR5-like arm (bench/urdf/ur5_like.urdf, derived for this run).
2. From Python: one posture through ``ik.load(..., compiled=True).impulse`` against the
   casadi virtual machine and Pinocchio's Python call; a batch through the compiled runtime
   (C loop over both cores) against a Python loop over Pinocchio.

Every comparison first checks that the contenders compute the same numbers (and the C against
the runtime's virtual machine). A missed target is reported as MISSED and the exit status
stays 0; a disagreement exits with status 1. The Pinocchio benchmark program takes a minute
or two to compile (Pinocchio's headers); it is cached under the impulsekit cache directory
(``$IMPULSEKIT_CACHE``, else ``$XDG_CACHE_HOME/impulsekit``, else ``~/.cache/impulsekit``).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import sysconfig
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
CSRC = BENCH / "c"
URDF = BENCH / "urdf"
for p in (str(ROOT), str(BENCH)):
    if p not in sys.path:
        sys.path.insert(0, p)

from harness import machine, mark  # noqa: E402,F401  (bench/harness.py; mark and machine are re-exported to the scripts that import this one)

import impulsekit as ik  # noqa: E402
from impulsekit.compiled import cache_dir, export_c  # noqa: E402

SPEED, MASS, RESTITUTION = 0.6, 0.35, 0.0
C_FLAGS = ["-O3", "-std=c99", "-pedantic", "-Wall", "-Wextra"]
C_FLAGS_DEFAULT = ["-O2", "-std=c99", "-pedantic", "-Wall", "-Wextra"]  # the exported Makefile's default
CXX_FLAGS = ["-O3", "-DNDEBUG", "-std=c++17"]
PIN_DEFINES = ["-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30", "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS"]
"""Pinocchio's own interface definitions. PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION is left out on purpose:
the algorithms are then compiled in the benchmark's translation unit at -O3, which measured faster
(about 300 against 515 ns for the human arm) than calling the wheel's pre-instantiated library."""


@dataclass(frozen=True)
class Arm:
    key: str
    label: str
    urdf: Path  # what Pinocchio reads
    frame: str  # Pinocchio frame of the contact point (added for the URDF arms)
    direction: tuple[float, ...]
    target_ns: float
    target_ratio: float
    spec: Path | None = None  # to derive (None: the bundled model)
    contact_link: str | None = None
    contact_xyz: tuple[float, float, float] | None = None


ARMS = [
    Arm("human_arm", "planar human arm (3 DOF)", URDF / "human_arm.urdf", "saw_tip", (1.0, 0.0), 60.0, 5.0),
    Arm("ur5_like", "UR5-like (6 DOF)", URDF / "ur5_like.urdf", "impulsekit_contact", (0.48, 0.6, 0.64), 250.0, 3.0,
        URDF / "ur5_like.urdf", "wrist_3_link", (0.0, 0.0823, 0.0)),
]  # fmt: skip


@dataclass
class Report:
    c_loop: list[dict] = field(default_factory=list)
    single: dict = field(default_factory=dict)
    batch: dict = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def run(cmd: list[str], **kw) -> subprocess.CompletedProcess:
    proc = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc


def first_line(cmd: list[str]) -> str:
    try:
        return subprocess.run(cmd, capture_output=True, text=True).stdout.splitlines()[0]
    except (OSError, IndexError):
        return "unknown"


# ----------------------------------------------------------------------------- models and programs


def load_arm(arm: Arm, tmp: Path):
    if arm.spec is None:
        return ik.load(arm.key)
    from impulsekit.modeling.derive import derive
    from impulsekit.modeling.spec import load_spec

    spec = load_spec(arm.spec, contact_link=arm.contact_link, contact_xyz=arm.contact_xyz)
    return ik.load(derive(spec, tmp / "derived" / arm.key))


def pinocchio_model(arm: Arm, out: Path):
    """The arm as Pinocchio reads its URDF, with the contact frame; saved for the C++ program."""
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(arm.urdf))
    if arm.contact_link is not None:
        fid = model.getFrameId(arm.contact_link)
        body = model.frames[fid]
        placement = body.placement * pin.SE3(np.eye(3), np.array(arm.contact_xyz))
        model.addFrame(pin.Frame(arm.frame, body.parentJoint, fid, placement, pin.FrameType.OP_FRAME))
    model.saveToBinary(str(out))
    return model


def pinocchio_paths() -> tuple[Path, Path]:
    import pinocchio  # noqa: F401  (the wheel's prefix sits beside the package)

    prefix = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix"
    if not (prefix / "include" / "pinocchio").is_dir():
        raise RuntimeError(f"Pinocchio headers not found under {prefix}/include (the `pin` wheel)")
    return prefix / "include", prefix / "lib"


def eigen_include() -> Path:
    import casadi

    for cand in (Path(casadi.__file__).parent / "include" / "eigen3", Path("/usr/include/eigen3")):
        if (cand / "Eigen" / "Core").is_file():
            return cand
    raise RuntimeError("no Eigen headers (casadi's include/eigen3 or /usr/include/eigen3)")


def _site_relative(path) -> str:
    """A path inside the venv's site-packages as ``site-packages/...`` (a report names no machine path)."""
    parts = Path(path).parts
    return "/".join(parts[parts.index("site-packages"):]) if "site-packages" in parts else Path(path).name


def build_pinocchio_program() -> tuple[Path, str]:
    """g++ the C++ benchmark once per (source, flags, Pinocchio, compiler); cached."""
    import pinocchio as pin

    cxx = shutil.which(os.environ.get("CXX", "g++")) or shutil.which("c++")
    if cxx is None:
        raise RuntimeError("no C++ compiler (g++)")
    inc, lib = pinocchio_paths()
    eigen = eigen_include()
    src = CSRC / "pinocchio_impulse.cpp"
    cmd = [cxx, *CXX_FLAGS, *PIN_DEFINES, f"-I{inc}", f"-I{eigen}", str(src), "-o", "OUT",
           f"-L{lib}", f"-Wl,-rpath,{lib}", "-lpinocchio_default", "-lboost_serialization"]  # fmt: skip
    key = hashlib.sha256(json.dumps([src.read_text(), cmd, pin.__version__, first_line([cxx, "--version"])]).encode()).hexdigest()[:20]
    exe = cache_dir() / "bench" / f"pinocchio_impulse-{key}"
    desc = f"{Path(cxx).name} {' '.join(CXX_FLAGS)}, Pinocchio {pin.__version__} headers, Eigen from {_site_relative(eigen)}"
    if exe.is_file():
        return exe, desc
    exe.parent.mkdir(parents=True, exist_ok=True)
    log(f"  compiling the Pinocchio benchmark (once; about 1.5 minutes): {exe.name}")
    t0 = time.perf_counter()
    tmp = exe.with_name(exe.name + f".tmp{os.getpid()}")
    run([c if c != "OUT" else str(tmp) for c in cmd])
    tmp.rename(exe)
    log(f"  ... {time.perf_counter() - t0:.0f} s")
    return exe, desc


def build_c_loop(model, prefix: str, task: int, pkg_root: Path, flags: list[str], tag: str) -> Path:
    """The exported package's static library (its own Makefile) and the loop linked against it."""
    pkg = export_c(model, pkg_root / f"{prefix}_{tag}", prefix=prefix, functions=["impulse"])
    cc = shutil.which(os.environ.get("CC", "cc")) or "cc"
    run(["make", "-C", str(pkg), f"CC={cc}", f"CFLAGS={' '.join(flags)}", f"lib{prefix}.a"])
    exe = pkg / "impulse_loop"
    run([cc, *flags, f"-DIK_HEADER=\"{prefix}.h\"", f"-DIK_IMPULSE={prefix}_impulse", f"-DIK_WORK={prefix.upper()}_IMPULSE_WORK", f"-DIK_NQ={model.n}", f"-DIK_TASK={task}",
         f"-I{pkg}", str(CSRC / "impulse_loop.c"), "-o", str(exe), str(pkg / f"lib{prefix}.a"), "-lm"])  # fmt: skip
    return exe


def build_c_loop_without_trig(model, prefix: str, task: int, pkg_root: Path) -> Path:
    """Diagnostic: the -O3 package with every ``sin``/``cos`` replaced by an affine stand-in (wrong numbers, same arithmetic)."""
    src = pkg_root / f"{prefix}_O3"
    dst = pkg_root / f"{prefix}_notrig"
    dst.mkdir()
    shutil.copy(src / f"{prefix}.h", dst)
    count, sources = 0, []
    for path in sorted(src.glob(f"{prefix}*.c")):  # the common unit and one per function (the impulse only here)
        text, k = re.subn(r"=(sin|cos)\((a\d+)\);", lambda m: f"=({m.group(2)}*{0.3 if m.group(1) == 'sin' else 0.5}+0.1);", path.read_text())
        (dst / path.name).write_text(text)
        count, sources = count + k, sources + [str(dst / path.name)]
    cc = shutil.which(os.environ.get("CC", "cc")) or "cc"
    exe = dst / "impulse_loop"
    run([cc, *C_FLAGS, f"-DIK_HEADER=\"{prefix}.h\"", f"-DIK_IMPULSE={prefix}_impulse", f"-DIK_WORK={prefix.upper()}_IMPULSE_WORK", f"-DIK_NQ={model.n}",
         f"-DIK_TASK={task}", f"-I{dst}", str(CSRC / "impulse_loop.c"), *sources, "-o", str(exe), "-lm"])  # fmt: skip
    return exe, count


def random_postures(model, count: int, rng: np.random.Generator) -> np.ndarray:
    lim = np.where(np.isfinite(model.limits), model.limits, np.array([-math.pi, math.pi]))
    return rng.uniform(lim[:, 0], lim[:, 1], size=(count, model.n))


# ----------------------------------------------------------------------------- 1. C loops


def bench_c_loops(rep: Report, tmp: Path, repeats: int, rounds: int, postures: int) -> None:
    pin_exe, pin_desc = build_pinocchio_program()
    rep.notes.append(f"Pinocchio program: {pin_desc}")
    cc = shutil.which(os.environ.get("CC", "cc")) or "cc"
    rep.notes.append(f"C: {first_line([cc, '--version'])}")
    rng = np.random.default_rng(20261212)
    for arm in ARMS:
        bench_arm(rep, arm, tmp, pin_exe, repeats, rounds, postures, rng)


def bench_arm(rep: Report, arm: Arm, tmp: Path, pin_exe: Path, repeats: int, rounds: int, postures: int, rng: np.random.Generator) -> None:
    """Our C loop (-O3 and the Makefile's -O2) and Pinocchio (standard and lean) on one arm, interleaved."""
    log(f"  {arm.key}: model, export, build")
    model = load_arm(arm, tmp)
    task = len(arm.direction)
    Q = random_postures(model, postures, rng)
    qfile = tmp / f"{arm.key}_postures.bin"
    np.ascontiguousarray(Q).tofile(qfile)
    pin_file = tmp / f"{arm.key}.pinocchio.bin"
    pinocchio_model(arm, pin_file)
    want = model.impulse(Q, arm.direction, speed=SPEED, workpiece_mass=MASS, restitution=RESTITUTION)
    contenders = {
        "ours": [str(build_c_loop(model, arm.key, task, tmp / "pkg", C_FLAGS, "O3"))],
        "ours_O2": [str(build_c_loop(model, arm.key, task, tmp / "pkg", C_FLAGS_DEFAULT, "O2"))],
        "pin": [str(pin_exe), str(pin_file), arm.frame],
        "pin_lean": [str(pin_exe), str(pin_file), arm.frame],
    }
    notrig, n_trig = build_c_loop_without_trig(model, arm.key, task, tmp / "pkg")
    contenders["ours_notrig"] = [str(notrig)]
    tail = {k: [str(SPEED), str(RESTITUTION), str(1.0 / MASS), *map(str, arm.direction)] for k in contenders}
    variant = {"pin": ["standard"], "pin_lean": ["lean"]}

    def call(name: str, n_rounds: int) -> tuple[dict, np.ndarray]:
        out = tmp / f"{arm.key}_{name}.out"
        base = contenders[name]
        if name.startswith("pin"):
            cmd = [*base, str(qfile), str(out), str(n_rounds), *variant[name], *tail[name]]
        else:
            cmd = [*base, str(qfile), str(out), str(n_rounds), *tail[name]]
        res = json.loads(run(cmd).stdout)
        return res, np.fromfile(out)

    # the same numbers first: each contender against the runtime's virtual machine
    worst = {}
    for name in contenders:
        if name == "ours_notrig":  # computes nonsense on purpose
            continue
        _, got = call(name, 1)
        worst[name] = float(np.max(np.abs(got - want) / np.abs(want)))
    tol = {"ours": 1e-12, "ours_O2": 1e-12, "pin": 1e-9, "pin_lean": 1e-9}
    for name, w in worst.items():
        if not w <= tol[name]:
            rep.errors.append(f"{arm.key}: {name} and the runtime disagree (max relative difference {w:.2e} > {tol[name]:g})")
    times: dict[str, list[dict]] = {k: [] for k in contenders}
    for _ in range(repeats):  # interleaved: machine noise hits every contender
        for name in contenders:
            times[name].append(call(name, rounds)[0])
    best = {k: min(t["best_ns"] for t in v) for k, v in times.items()}
    median = {k: statistics.median(t["median_ns"] for t in v) for k, v in times.items()}
    agree = all(worst[k] <= tol[k] for k in worst)
    row = dict(
        arm=arm, n=model.n, instructions=int(model.function("impulse").n_instructions()), best=best, median=median,
        ratio=best["pin"] / best["ours"], ratio_lean=best["pin_lean"] / best["ours"], worst=worst, postures=postures, rounds=rounds,
        repeats=repeats, n_trig=n_trig,
    )  # fmt: skip
    row["ok_ns"] = best["ours"] <= arm.target_ns
    row["ok_ratio"] = row["ratio"] >= arm.target_ratio and agree
    row["ok_ratio_lean"] = row["ratio_lean"] >= arm.target_ratio and agree
    rep.c_loop.append(row)
    log(f"  {arm.key}: ours {best['ours']:.1f} ns (-O2 {best['ours_O2']:.1f}), Pinocchio {best['pin']:.1f} / lean {best['pin_lean']:.1f} ns, "
        f"ratio {row['ratio']:.1f}x / {row['ratio_lean']:.1f}x")  # fmt: skip


# ----------------------------------------------------------------------------- 2. Python


def bench_python(rep: Report, repeats: int, n_batch: int, n_loop: int, n_single: int) -> None:
    from run import pinocchio_impulse  # bench/run.py: the Python Pinocchio contender, as benchmarked there

    vm = ik.load("human_arm")
    c = ik.load("human_arm", compiled=True)
    if not c.compiled:
        rep.errors.append("runtime.load('human_arm', compiled=True) fell back to the VM (no C compiler?)")
        return
    pin_imp, pin_version = pinocchio_impulse(URDF / "human_arm.urdf")
    rng = np.random.default_rng(7)
    Q = random_postures(vm, n_batch, rng)
    direction, n = (1.0, 0.0), np.array([1.0, 0.0])
    # the same numbers: compiled, VM and Pinocchio on the first postures
    worst = 0.0
    for qv in Q[:16]:
        a = c.impulse(list(qv), direction, SPEED, MASS)
        b = vm.impulse(qv, direction, SPEED, MASS)
        p = pin_imp(qv, n, SPEED, 1.0 / MASS)
        worst = max(worst, abs(a - b) / b, abs(a - p) / p)
    if not worst <= 1e-9:
        rep.errors.append(f"human_arm: compiled, VM and Pinocchio single-posture impulses disagree ({worst:.2e})")

    # one posture per call: a Python list (what a control loop in Python holds), different each call
    qs = [list(map(float, qv)) for qv in Q[:n_single]]
    qa = [np.array(qv) for qv in qs]

    def per_call(fn, items, rounds) -> tuple[float, float]:
        ts = []
        for _ in range(rounds):
            t0 = time.perf_counter()
            for it in items:
                fn(it)
            ts.append((time.perf_counter() - t0) / len(items))
        return min(ts), statistics.median(ts)

    point = c._compiled.point("impulse").floats
    single = {
        "compiled": per_call(lambda q: c.impulse(q, direction, SPEED, MASS), qs, repeats),
        "compiled_ndarray": per_call(lambda q: c.impulse(q, direction, SPEED, MASS), qa, repeats),
        "buffer_only": per_call(lambda q: point(*q, 1.0, 0.0, SPEED, 0.0, 1.0 / MASS), qs, repeats),
        "pinocchio": per_call(lambda q: pin_imp(q, n, SPEED, 1.0 / MASS), qa, repeats),
        "vm": per_call(lambda q: vm.impulse(q, direction, SPEED, MASS), qs[: max(200, n_single // 20)], max(3, repeats // 2)),
        "casadi_call": per_call(lambda q: vm.function("impulse")(q, n, SPEED, 0.0, 1.0 / MASS), qa[: max(200, n_single // 20)], max(3, repeats // 2)),
    }
    rep.single = {k: {"best_us": v[0] * 1e6, "median_us": v[1] * 1e6} for k, v in single.items()}
    rep.single["n"] = n_single
    rep.single["worst"] = worst
    rep.single["ok"] = rep.single["compiled"]["best_us"] <= 5.0 and worst <= 1e-9
    log(f"  single: compiled {rep.single['compiled']['best_us']:.2f} us, Pinocchio {rep.single['pinocchio']['best_us']:.2f} us, "
        f"VM {rep.single['vm']['best_us']:.1f} us")  # fmt: skip

    # batch: compiled (both cores) against a Python loop over Pinocchio, interleaved
    c.impulse(Q[:20000], direction, SPEED, MASS)
    [pin_imp(qv, n, SPEED, 1 / MASS) for qv in Q[:200]]
    Ql = Q[:n_loop]
    t_ours, t_pin, t_one = [], [], []
    engine = c._compiled
    threads = engine.threads
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = c.impulse(Q, direction, SPEED, MASS)
        t_ours.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        ref = [pin_imp(qv, n, SPEED, 1 / MASS) for qv in Ql]
        t_pin.append(time.perf_counter() - t0)
        engine.threads = 1
        t0 = time.perf_counter()
        c.impulse(Q, direction, SPEED, MASS)
        t_one.append(time.perf_counter() - t0)
        engine.threads = threads
    batch_worst = float(np.max(np.abs(out[:n_loop] - np.array(ref)) / np.array(ref)))
    vm_worst = float(np.max(np.abs(out - vm.impulse(Q, direction, SPEED, MASS)) / out))
    ours_rate, pin_rate = n_batch / min(t_ours), n_loop / min(t_pin)
    rep.batch = dict(
        n_batch=n_batch, n_loop=n_loop, repeats=repeats, threads=threads, ours_rate=ours_rate, ours_median=n_batch / statistics.median(t_ours),
        one_thread_rate=n_batch / min(t_one), pin_rate=pin_rate, pin_median=n_loop / statistics.median(t_pin), ratio=ours_rate / pin_rate,
        worst=batch_worst, vm_worst=vm_worst, pin_version=pin_version,
    )  # fmt: skip
    if not (batch_worst <= 1e-9 and vm_worst <= 1e-12):
        rep.errors.append(f"human_arm batch: compiled vs Pinocchio {batch_worst:.2e}, vs VM {vm_worst:.2e}")
    rep.batch["ok_rate"] = ours_rate >= 5e6
    rep.batch["ok_ratio"] = ours_rate >= 15 * pin_rate and batch_worst <= 1e-9
    log(f"  batch: compiled {ours_rate:,.0f}/s ({threads} threads; 1 thread {rep.batch['one_thread_rate']:,.0f}/s), "
        f"Pinocchio loop {pin_rate:,.0f}/s, ratio {rep.batch['ratio']:.1f}x")  # fmt: skip


# ----------------------------------------------------------------------------- report






def render(rep: Report, args, mach: str, elapsed: float) -> str:
    import casadi as ca

    cmd = ".venv/bin/python bench/bench_c.py" + (" --quick" if args.quick else "")
    L = [
        "# Benchmarks of the exported C and the compiled runtime",
        "",
        "Generated by `bench/bench_c.py` (do not edit by hand; `bench/reports/pipeline.md` is `bench/run.py`'s). Reproduce from the repository root with",
        "",
        "```",
        ".venv/bin/python bench/bench_c.py          # full run, rewrites this file",
        ".venv/bin/python bench/bench_c.py --quick  # short run (fewer repeats)",
        "```",
        "",
        f"This file: `{cmd}`, {time.strftime('%Y-%m-%d %H:%M:%S')}, whole run {elapsed:.0f} s.",
        "",
        f"- Machine: {mach}.",
        f"- Software: Python {platform.python_version()}, casadi {ca.__version__}, numpy {np.__version__}, pinocchio {rep.batch.get('pin_version', 'n/a')}.",
    ]
    L += [f"- {n}." for n in rep.notes]
    L.append("")
    if rep.errors:
        L += ["**Benchmark errors (the comparison is not valid where listed):**", ""] + [f"- {e}" for e in rep.errors] + [""]
    L += ["## Summary", "", "| # | benchmark | measured | target | result |", "|---|---|---|---|---|"]
    for r in rep.c_loop:
        a = r["arm"]
        L.append(f"| 1 | C loop over the exported `impulse`, {a.label} | {r['best']['ours']:.1f} ns per evaluation | <= {a.target_ns:g} ns | {mark(r['ok_ns'])} |")
        L.append(f"| 1 | ... versus Pinocchio's C++, crba + computeFrameJacobian + Cholesky | {r['ratio']:.1f}x ({r['best']['pin']:.0f} ns) "
                 f"| >= {a.target_ratio:g}x | {mark(r['ok_ratio'])} |")
        L.append(f"| 1' | ... versus Pinocchio at its leanest, crba (WORLD) + getFrameJacobian + Cholesky | {r['ratio_lean']:.1f}x "
                 f"({r['best']['pin_lean']:.0f} ns) | (>= {a.target_ratio:g}x) | {mark(r['ok_ratio_lean'])} |")
    s, b = rep.single, rep.batch
    if s:
        L.append(f"| 2 | one posture from Python, `load(\"human_arm\", compiled=True).impulse(q, ...)` | {s['compiled']['best_us']:.2f} us per call | <= 5 us | {mark(s['ok'])} |")
    if b:
        L.append(f"| 2 | batch from Python, compiled, N = {b['n_batch']:,} | {b['ours_rate']:,.0f} postures/s | >= 5,000,000 /s | {mark(b['ok_rate'])} |")
        L.append(f"| 2 | ... versus a Python loop over Pinocchio | {b['ratio']:.1f}x ({b['pin_rate']:,.0f} /s) | >= 15x | {mark(b['ok_ratio'])} |")
    L.append("")
    if rep.c_loop:
        r0 = rep.c_loop[0]
        L += [
            "## 1. A C loop over the exported impulse function versus Pinocchio's C++",
            "",
            "`impulsekit export-c MODEL --functions impulse`, the package's static library built by its own Makefile",
            f"(`CFLAGS=\"{' '.join(C_FLAGS)}\"`, and the Makefile's default `{' '.join(C_FLAGS_DEFAULT)}`), and `bench/c/impulse_loop.c`",
            "linked against it: one call of `<prefix>_impulse(q, n, speed, e, 1/M_c, &impulse, &mobility, work)` per posture, a",
            "separate translation unit as in a controller. Pinocchio: `bench/c/pinocchio_impulse.cpp`, the model read by Pinocchio",
            "from the same URDF (Python `buildModelFromUrdf`, the contact frame added, `saveToBinary`), per posture `crba`,",
            "the contact frame's Jacobian in `LOCAL_WORLD_ALIGNED` (linear rows), `cholesky::decompose` / `cholesky::solve`, then",
            "`(1+e) speed / (n^T G I*^-1 G^T n + 1/M_c)`. Standard variant: `computeFrameJacobian` (its own forward",
            "kinematics), the combination `bench/run.py` times from Python and the target refers to; lean variant: `crba` in the",
            "WORLD convention, whose byproducts (placements, joint Jacobians) `getFrameJacobian` reuses: Pinocchio at its fastest for",
            "this quantity (row 1' of the summary). Pinocchio's algorithms are compiled in the benchmark's translation unit",
            "(no `PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION`): measured faster than calling the wheel's pre-instantiated library.",
            "",
            f"{r0['postures']:,} random postures within the joint limits (the same file for every contender), speed {SPEED} m/s, e = {RESTITUTION},",
            f"M_c = {MASS} kg; direction +x (human arm) and (0.48, 0.6, 0.64) (UR5-like). Each program runs {r0['rounds']} rounds over the",
            f"postures after 3 warm-up rounds; the programs are run {r0['repeats']} times, interleaved. Best round (median of the runs' medians",
            "in parentheses), ns per evaluation. Before timing, every contender's impulses are checked against the Python runtime",
            "(casadi's virtual machine): largest relative difference listed.",
            "",
            "| arm | DOF | `impulse` instructions | exported C, -O3 | exported C, -O2 | Pinocchio standard | Pinocchio lean | ratio (lean) | target | result |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in rep.c_loop:
            a = r["arm"]

            def cell(k: str, r=r) -> str:
                return f"{r['best'][k]:.1f} ({r['median'][k]:.1f})"

            L.append(
                f"| {a.label} | {r['n']} | {r['instructions']} | {cell('ours')} | {cell('ours_O2')} | {cell('pin')} | {cell('pin_lean')} "
                f"| {r['ratio']:.1f}x ({r['ratio_lean']:.1f}x) | <= {a.target_ns:g} ns, >= {a.target_ratio:g}x | {mark(r['ok_ns'] and r['ok_ratio'])} |"
            )
        L += ["", "Agreement with the runtime before timing (max relative difference over all postures):", "",
              "| arm | exported C -O3 | exported C -O2 | Pinocchio standard | Pinocchio lean |", "|---|---|---|---|---|"]  # fmt: skip
        for r in rep.c_loop:
            w = r["worst"]
            L.append(f"| {r['arm'].label} | {w['ours']:.1e} | {w['ours_O2']:.1e} | {w['pin']:.1e} | {w['pin_lean']:.1e} |")
        L += ["", "Where the exported C's time goes (diagnostic, no target): the same -O3 code with each of its `sin`/`cos` calls",
              "replaced by an affine stand-in (same arithmetic, wrong numbers); the difference is libm's sine and cosine",
              "(gcc pairs them into `sincos`). Arguments: the joint angles over their full ranges (human arm: the cumulative",
              "link angles, up to about 7 rad).", "",
              "| arm | sin/cos calls | whole function | without sin/cos | sin/cos |", "|---|---|---|---|---|"]  # fmt: skip
        for r in rep.c_loop:
            full, rest = r["best"]["ours"], r["best"]["ours_notrig"]
            L.append(f"| {r['arm'].label} | {r['n_trig']} | {full:.1f} ns | {rest:.1f} ns | {full - rest:.1f} ns ({(full - rest) / full:.0%}) |")
        L.append("")
    if s:
        L += [
            "## 2. From Python: one posture, and a batch",
            "",
            f"One posture per call, {s['n']:,} different postures held as Python lists (numpy rows where noted), best of",
            f"{rep.batch.get('repeats', '?')} rounds (median in parentheses), microseconds per call:",
            "",
            "| call | us per call |",
            "|---|---|",
            f"| `ik.load(\"human_arm\", compiled=True).impulse(q, (1, 0), 0.6, 0.35)` | {s['compiled']['best_us']:.2f} ({s['compiled']['median_us']:.2f}) |",
            f"| the same with `q` a numpy array | {s['compiled_ndarray']['best_us']:.2f} ({s['compiled_ndarray']['median_us']:.2f}) |",
            f"| (inside it) casadi `Function.buffer()` on the library: pack, trigger, unpack | {s['buffer_only']['best_us']:.2f} ({s['buffer_only']['median_us']:.2f}) |",
            f"| Pinocchio's Python call for the same quantity (bench/run.py's `pinocchio_impulse`) | {s['pinocchio']['best_us']:.2f} ({s['pinocchio']['median_us']:.2f}) |",
            f"| `ik.load(\"human_arm\").impulse(q, ...)`, casadi's virtual machine | {s['vm']['best_us']:.1f} ({s['vm']['median_us']:.1f}) |",
            f"| the bare casadi `Function` call `f(q, n, 0.6, 0, 1/0.35)` | {s['casadi_call']['best_us']:.1f} ({s['casadi_call']['median_us']:.1f}) |",
            "",
            f"Compiled, VM and Pinocchio agree to {s['worst']:.1e} (relative) on the first 16 postures.",
            "",
        ]
    if b:
        L += [
            f"Batch: `impulse(Q, (1, 0), 0.6, 0.35)` with Q of shape ({b['n_batch']:,}, 3) through the compiled runtime (the C batch loop",
            f"splits the postures over {b['threads']} threads; the GIL is released) versus a Python loop over Pinocchio on the first {b['n_loop']:,}",
            f"postures; {b['repeats']} interleaved rounds, best (median). Agreement: {b['worst']:.1e} against Pinocchio, {b['vm_worst']:.1e} against the VM.",
            "",
            "| contender | postures/s | (median) | target | result |",
            "|---|---|---|---|---|",
            f"| compiled `Model.impulse`, {b['threads']} threads | {b['ours_rate']:,.0f} | ({b['ours_median']:,.0f}) | >= 5,000,000 /s | {mark(b['ok_rate'])} |",
            f"| compiled `Model.impulse`, 1 thread (diagnostic) | {b['one_thread_rate']:,.0f} | | | |",
            f"| Python loop over Pinocchio {b['pin_version']} | {b['pin_rate']:,.0f} | ({b['pin_median']:,.0f}) | | |",
            f"| ratio | {b['ratio']:.1f}x | | >= 15x | {mark(b['ok_ratio'])} |",
            "",
        ]
    return "\n".join(L)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="fewer repeats")
    p.add_argument("--readme", default=str(BENCH / "reports" / "c.md"), help="where to write the results (default bench/reports/c.md)")
    p.add_argument("--no-readme", action="store_true", help="print the summary only")
    args = p.parse_args(argv)
    repeats, rounds, n_batch, n_loop, n_single = (3, 60, 400_000, 5_000, 5_000) if args.quick else (7, 200, 400_000, 20_000, 20_000)
    t_start = time.perf_counter()
    mach = machine()
    rep = Report()
    with tempfile.TemporaryDirectory(prefix="impulsekit-bench-c-") as tmp:
        log("1. C loops: exported impulse versus Pinocchio's C++")
        try:
            bench_c_loops(rep, Path(tmp), repeats, rounds, 4096)
        except RuntimeError as exc:
            rep.errors.append(f"C loop benchmark not run: {str(exc).splitlines()[0]}")
            log(str(exc))
    log("2. Python: one posture and a batch, compiled")
    bench_python(rep, repeats, n_batch, n_loop, n_single)
    elapsed = time.perf_counter() - t_start
    text = render(rep, args, mach, elapsed)
    summary = text[text.index("## Summary") :].split("\n## ")[0]
    print(summary)
    for e in rep.errors:
        print(f"ERROR: {e}")
    if not args.no_readme:
        Path(args.readme).write_text(text + "\n")
        log(f"wrote {args.readme}")
    return 1 if rep.errors else 0


if __name__ == "__main__":
    sys.exit(main())
