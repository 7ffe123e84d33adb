"""The Python user's first contact: one impulse call, a batch, and the compiled first load, against Pinocchio.

    .venv/bin/python bench/bench_python.py            # UR5-like, Panda-like, random 12 and 20 joints; writes bench/reports/python.md
    .venv/bin/python bench/bench_python.py --quick    # fewer repeats, also writes it
    .venv/bin/python bench/bench_python.py --adam-python /path/to/venv/bin/python   # adds adam-robotics' casadi functions
    .venv/bin/python bench/bench_python.py --before adb109f   # also the loads with that revision's code, side by side

Side by side in one run, for the UR5-like and Panda-like arms (bench/urdf/) and the seeded
random spatial chains of 12 and 20 joints (``tests/support/randomarms.py`` ``spatial_arm(1400 + n, n)``,
as ``bench_impulse_scaling.py``), each derived for this run:

1. **One posture**: ``m.impulse(q, direction)`` with the default options on casadi's virtual
   machine, against the raw casadi call of the same function (``f(q, n, speed, e, 1/M_c)``,
   numpy in, DM out) and Pinocchio's Python call for the same quantity (crba + frame Jacobian
   + Cholesky, ``bench/run.py``'s formula). Target: ours at most 1.5x the raw call.
2. **10,000 postures**: ``m.impulse(Q, direction)`` through the default API, with nothing
   compiled (casadi's map over threads) and once a ``compiled=True`` load has left the impulse's
   library in the cache (the default API then runs it), against a Python loop over Pinocchio.
   ``Model.last_engine`` names the engine of each. Target: at least 3x the Pinocchio loop.
3. **Compiled first load**: a fresh process runs ``ik.load(path, compiled=True).impulse(q, n)``
   from an empty cache (the time inside the process, after ``import impulsekit``), then a
   second process with the cache the first left, and ``ik.load(path).impulse(q, n)`` (nothing
   compiled) in a fresh process. Targets: 3 s at 7 joints, 10 s at 20. The compiled single
   call against Pinocchio's Python call: at least 3x faster.
4. **Optimisation level** of the compiled runtime: the impulse's unit compiled at -O1, -O2 and
   -O3 (wall and CPU seconds of the compiler) and its time per case in the C batch loop
   (one thread), interleaved rounds: the measurement behind ``impulsekit.compiled.OPT_LEVEL``.

Every contender is first checked to give the same impulse (relative 1e-12, and the compiled C
to 1e-14 of the virtual machine); a disagreement exits with status 1. A missed target is
marked MISSED (exit status 0). The machine is shared: every figure to compare is a ratio from
this one run.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
URDF = BENCH / "urdf"
for p in (str(ROOT), str(BENCH)):
    if p not in sys.path:
        sys.path.insert(0, p)

from harness import machine, mark  # noqa: E402

import impulsekit as ik  # noqa: E402
import impulsekit.compiled as rc  # noqa: E402

SPEED, MASS = 0.6, 0.35
SEED = 1400  # spatial_arm(SEED + n, n), as bench_impulse_scaling.py
LEVELS = ("-O1", "-O2", "-O3")


@dataclass
class Arm:
    key: str
    label: str
    urdf_text: str
    contact_link: str
    contact_xyz: tuple[float, float, float]
    n: int


def arms() -> list[Arm]:
    from tests.support.randomarms import spatial_arm

    out = [
        Arm("ur5_like", "UR5-like", (URDF / "ur5_like.urdf").read_text(), "wrist_3_link", (0.0, 0.0823, 0.0), 6),
        Arm("panda_like", "Panda-like", (URDF / "panda_like.urdf").read_text(), "panda_link7", (0.0, 0.0, 0.107), 7),
    ]
    for n in (12, 20):
        a = spatial_arm(SEED + n, n=n)
        out.append(Arm(f"spatial{n}", f"random, {n} joints", a.urdf, a.contact_link, tuple(float(v) for v in a.contact_xyz), n))
    return out


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def derive_arm(arm: Arm, work: Path) -> Path:
    from impulsekit.modeling.derive import derive
    from impulsekit.modeling.spec import load_spec

    urdf = work / f"{arm.key}.urdf"
    urdf.write_text(arm.urdf_text)
    out = work / "models" / arm.key
    t0 = time.perf_counter()
    derive(load_spec(urdf, contact_link=arm.contact_link, contact_xyz=arm.contact_xyz), out)
    log(f"{arm.key}: derived in {time.perf_counter() - t0:.1f} s")
    return out


def pinocchio_impulse(arm: Arm):
    import pinocchio as pin

    model = pin.buildModelFromXML(arm.urdf_text)
    body = model.getFrameId(arm.contact_link)
    frame = model.frames[body]
    placement = frame.placement * pin.SE3(np.eye(3), np.array(arm.contact_xyz))
    fid = model.addFrame(pin.Frame("contact_point", frame.parentJoint, body, placement, pin.FrameType.OP_FRAME))
    data = model.createData()
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def impulse(q: np.ndarray, n: np.ndarray) -> float:
        pin.crba(model, data, q)
        w = pin.computeFrameJacobian(model, data, q, fid, world)[:3].T @ n  # G^T n
        pin.cholesky.decompose(model, data)
        x = pin.cholesky.solve(model, data, w.copy())  # I*^-1 G^T n
        return SPEED / (float(w @ x) + 1.0 / MASS)

    return impulse, pin.__version__


def postures(m, count: int, rng) -> np.ndarray:
    lo, hi = m.limits[:, 0], m.limits[:, 1]
    lo, hi = np.where(np.isfinite(lo), lo, -3.0), np.where(np.isfinite(hi), hi, 3.0)
    return lo + (hi - lo) * rng.uniform(0.05, 0.95, size=(count, m.n))


def per_call(fn, items, rounds: int) -> float:
    """Best of ``rounds`` of the mean time per call over ``items``, seconds."""
    best = float("inf")
    for _ in range(rounds):
        t0 = time.perf_counter()
        for it in items:
            fn(it)
        best = min(best, (time.perf_counter() - t0) / len(items))
    return best


def best_of(fn, rounds: int) -> float:
    best = float("inf")
    for _ in range(rounds):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


_FIRST = """
import json, sys, time
t0 = time.perf_counter()
import impulsekit as ik
t1 = time.perf_counter()
m = ik.load(sys.argv[1], compiled=sys.argv[4] == "compiled")
t2 = time.perf_counter()
f = m.impulse(json.loads(sys.argv[2]), json.loads(sys.argv[3]))
t3 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "load": t2 - t1, "load_and_call": t3 - t1, "compiled": m.compiled, "impulse": f,
                  "built": m._compiled.built if m._compiled else []}))
"""


def first_load(path: Path, q: list[float], n: list[float], cache: Path, compiled: bool = True, code: Path | None = None) -> dict:
    """``ik.load(path, compiled=...).impulse(q, n)`` in a fresh process with ``$IMPULSEKIT_CACHE`` = ``cache``.

    ``code``: a folder holding another revision's ``impulsekit`` (:func:`bench_paper.export_revision`), put first on the path.
    """
    env = {**os.environ, "IMPULSEKIT_CACHE": str(cache)}
    if code is not None:
        env["PYTHONPATH"] = str(code)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", _FIRST, str(path), json.dumps(q), json.dumps(n), "compiled" if compiled else "vm"],
                          env=env, capture_output=True, text=True)  # fmt: skip
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr[-2000:])
    out = json.loads(proc.stdout)
    out["wall"] = wall
    return out


def opt_levels(m, work: Path, rounds: int, cases: int) -> dict:
    """The impulse's library at each level: compiler wall and CPU seconds, ns per case (one thread), interleaved."""
    from impulsekit.codegen.package import EXPORT_JSON, render
    from impulsekit.codegen.plan import plan_export
    from impulsekit.codegen.threaded_loop import KEY_PLACEHOLDER, render_runtime

    cc = rc.find_compiler()
    prefix = rc.library_prefix(m.name)
    files = render(plan_export(rc.model_artifact(m), prefix=prefix, functions=["impulse"]))
    info = json.loads(files[EXPORT_JSON])
    table = rc._function_table(info)
    files["rt.c"] = render_runtime(prefix, table).replace(KEY_PLACEHOLDER, "bench")
    tmp = work / f"levels-{m.name}"
    tmp.mkdir(parents=True, exist_ok=True)
    for k, v in files.items():
        (tmp / k).write_text(v)
    unit = next(s for s in info["sources"] if s.endswith("_impulse.c"))
    rng = np.random.default_rng(3)
    Q = postures(m, cases, rng)
    ins = {"q": Q, "direction": np.array([[0.48, 0.6, 0.64]]), "speed": np.array([[SPEED]]), "restitution": np.array([[0.0]]),
           "workpiece_inverse_mass": np.array([[1 / MASS]])}  # fmt: skip
    out, libs = {}, {}
    for level in LEVELS:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run([*cc, level, "-std=c99", "-fPIC", "-c", unit, "-o", f"u{level}.o"], cwd=tmp, check=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run([*cc, level, "-std=c99", "-fPIC", "-pthread", "-shared", "-o", f"lib{level}.so", f"u{level}.o", info["sources"][0], "rt.c", "-lm"],
                       cwd=tmp, check=True)  # fmt: skip
        lib = tmp / f"lib{level}.so"
        libs[level] = rc.CompiledLibrary(rc.Build(lib, "bench", prefix, {e["name"]: e for e in table}, False, rc.file_sha256(lib)), threads=1)
        out[level] = {"compile_wall": wall, "compile_cpu": (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime), "ns": []}
    ref = m.impulse(Q, (0.48, 0.6, 0.64))
    for level, lib in libs.items():
        got = lib.evaluate("impulse", ins, cases)["impulse"].reshape(-1)
        out[level]["agree"] = float(np.max(np.abs(got - ref)) / np.max(np.abs(ref)))
    for _ in range(rounds):  # interleaved: the machine's load hits every level alike
        for level, lib in libs.items():
            t0 = time.perf_counter()
            lib.evaluate("impulse", ins, cases)
            out[level]["ns"].append((time.perf_counter() - t0) / cases * 1e9)
    for level in LEVELS:
        out[level]["ns_best"] = min(out[level]["ns"])
        out[level]["ns_median"] = statistics.median(out[level]["ns"])
    return out


_ADAM = """
import json, sys, time
import casadi as ca
import numpy as np
t0 = time.perf_counter()
from adam.casadi import KinDynComputations
urdf, joints, link, xyz = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3], json.loads(sys.argv[4])
kd = KinDynComputations(urdf, joints)
n = len(joints)
H = ca.SX.eye(4)
q = ca.SX.sym("q", n)
M = kd.mass_matrix_fun()(H, q)[6:, 6:]
T = kd.forward_kinematics_fun(link)(H, q)
J = kd.jacobian_fun(link)(H, q)[:3, 6:]
# the contact point at xyz in the link: its linear Jacobian adds omega x (R xyz)
Jw = kd.jacobian_fun(link)(H, q)[3:6, 6:]
r = T[:3, :3] @ ca.DM(xyz)
G = J - ca.skew(r) @ Jw
d = ca.SX.sym("direction", 3)
w = G.T @ d
mob = ca.dot(w, ca.solve(M, w))
speed, e, inv = ca.SX.sym("speed"), ca.SX.sym("restitution"), ca.SX.sym("workpiece_inverse_mass")
f = ca.Function("adam_impulse", [q, d, speed, e, inv], [(1 + e) * speed / (mob + inv), mob], {"cse": True})
t1 = time.perf_counter()
qs = json.loads(sys.argv[5])
vals = [float(f(np.array(qq), np.array([0.48, 0.6, 0.64]), 0.6, 0.0, 1 / 0.35)[0]) for qq in qs]
print(json.dumps({"instructions": f.n_instructions(), "build_s": t1 - t0, "impulse": vals}))
"""


def adam_row(python: str, arm: Arm, m, work: Path, qs: np.ndarray) -> dict:
    urdf = work / f"{arm.key}.urdf"
    joints = [j.split("/", 1)[1] for j in m.independent]
    proc = subprocess.run([python, "-c", _ADAM, str(urdf), json.dumps(joints), arm.contact_link, json.dumps(list(arm.contact_xyz)),
                           json.dumps(qs.tolist())], capture_output=True, text=True)  # fmt: skip
    if proc.returncode != 0:
        return {"error": proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else f"status {proc.returncode}"}
    return json.loads(proc.stdout)


def bench_arm(arm: Arm, work: Path, args, errors: list[str]) -> dict:
    path = derive_arm(arm, work)
    m = ik.load(path)
    m._backend._find_kernel = None  # nothing compiled yet: what a fresh installation runs (the cached library is measured below)
    f = m.function("impulse")
    pin_imp, pin_version = pinocchio_impulse(arm)
    rng = np.random.default_rng(arm.n)
    Q = postures(m, args.batch, rng)
    n = np.array([0.48, 0.6, 0.64])
    direction = tuple(n.tolist())
    row = {"key": arm.key, "label": arm.label, "n": m.n, "pin_version": pin_version}
    row["instructions"] = f.n_instructions()
    # the same numbers first
    worst = 0.0
    for q in Q[:16]:
        a, b, c = m.impulse(q, direction), float(f(q, n, SPEED, 0.0, 1 / MASS)[0]), pin_imp(q, n)
        worst = max(worst, abs(a - b) / b, abs(a - c) / c)
    row["agree"] = worst
    if not worst <= 1e-12:
        errors.append(f"{arm.key}: ours, the raw call and Pinocchio disagree by {worst:.2e}")
    items = list(Q[: args.single])
    rounds = args.repeats
    row["single_ours"] = per_call(lambda q: m.impulse(q, direction), items, rounds)
    row["single_raw"] = per_call(lambda q: f(q, n, SPEED, 0.0, 1 / MASS), items, rounds)
    row["single_pin"] = per_call(lambda q: pin_imp(q, n), items, rounds)
    row["single_ours_list"] = per_call(lambda q: m.impulse(q, direction), [q.tolist() for q in items], rounds)
    # batch, nothing compiled
    m.impulse(Q, direction)
    row["batch_vm_engine"] = m.last_engine
    vm_out = m.impulse(Q, direction)
    row["batch_vm"] = best_of(lambda: m.impulse(Q, direction), max(2, rounds // 2))
    row["batch_pin"] = best_of(lambda: [pin_imp(q, n) for q in Q], max(2, rounds // 2))
    ref = np.array([pin_imp(q, n) for q in Q[:200]])
    worst = float(np.max(np.abs(vm_out[:200] - ref) / ref))
    if not worst <= 1e-12:
        errors.append(f"{arm.key}: batch against Pinocchio {worst:.2e}")
    # compiled: first load from an empty cache in a fresh process, then a second process
    cache = work / f"cache-{arm.key}"
    q0, n0 = Q[0].tolist(), n.tolist()
    first = first_load(path, q0, n0, cache)
    second = first_load(path, q0, n0, cache)
    row["first_load"], row["second_load"] = first, second
    row["plain_load"] = first_load(path, q0, n0, work / f"cache-{arm.key}-none", compiled=False)  # an empty cache: the VM alone
    if args.before_code is not None:  # the same three in the revision's code, right after (an empty cache of its own)
        bcache = work / f"cache-{arm.key}-before"
        row["before"] = {"first_load": first_load(path, q0, n0, bcache, code=args.before_code),
                         "second_load": first_load(path, q0, n0, bcache, code=args.before_code),
                         "plain_load": first_load(path, q0, n0, work / f"cache-{arm.key}-none", compiled=False, code=args.before_code)}
        for k, v in row["before"].items():
            if v["impulse"] != row[k]["impulse"]:
                errors.append(f"{arm.key}: {k}: impulse {row[k]['impulse']!r} here, {v['impulse']!r} in {args.before}")
    if abs(first["impulse"] - m.impulse(Q[0], direction)) > 1e-14 * abs(first["impulse"]):
        errors.append(f"{arm.key}: compiled first-load impulse {first['impulse']!r} vs VM {m.impulse(Q[0], direction)!r}")
    os.environ["IMPULSEKIT_CACHE"] = str(cache)
    try:
        c = ik.load(path, compiled=True)
        row["single_compiled"] = per_call(lambda q: c.impulse(q, direction), items, rounds)
        m2 = ik.load(path)  # the default API, with the impulse's library fresh in the cache
        m2.impulse(Q, direction)
        row["batch_cached_engine"] = m2.last_engine
        got = m2.impulse(Q, direction)
        row["batch_cached"] = best_of(lambda: m2.impulse(Q, direction), max(2, rounds // 2))
        cw = float(np.max(np.abs(got - vm_out) / np.abs(vm_out)))
        row["compiled_vs_vm"] = cw
        if not cw <= 1e-14:
            errors.append(f"{arm.key}: compiled batch vs VM {cw:.2e}")
    finally:
        os.environ.pop("IMPULSEKIT_CACHE", None)
    if args.adam_python:
        row["adam"] = adam_row(args.adam_python, arm, m, work, Q[:8])
        if "impulse" in row["adam"]:
            aw = float(np.max(np.abs(np.array(row["adam"]["impulse"]) - m.impulse(Q[:8], direction)) / m.impulse(Q[:8], direction)))
            row["adam"]["agree"] = aw
            if not aw <= 1e-12:
                errors.append(f"{arm.key}: adam disagrees by {aw:.2e}")
    if arm.n in (7, 20) or args.levels_all:
        row["levels"] = opt_levels(m, work, max(3, rounds), args.level_cases)
    log(f"{arm.key}: single {row['single_ours'] * 1e6:.1f} / raw {row['single_raw'] * 1e6:.1f} / pin {row['single_pin'] * 1e6:.1f} us; "
        f"batch {row['batch_vm'] * 1e3:.1f} ({row['batch_vm_engine']}) / cached {row['batch_cached'] * 1e3:.1f} / pin {row['batch_pin'] * 1e3:.1f} ms; "
        f"first load {first['load_and_call']:.2f} s, second {second['load_and_call']:.2f} s")  # fmt: skip
    return row


def render_report(rows: list[dict], args, mach: str, load_end: str, elapsed: float) -> str:
    import casadi as ca

    cmd = (".venv/bin/python bench/bench_python.py" + (" --quick" if args.quick else "") + (" --adam-python PY" if args.adam_python else "")
           + (f" --before {args.before}" if args.before else "") + (f" --only {' '.join(args.only)}" if args.only else ""))
    L = [
        "# The Python call, the batch and the compiled first load, against Pinocchio",
        "",
        f"Generated by `{cmd}` in {elapsed:.0f} s (generated: do not edit). Machine: {mach}; load average at the end {load_end}.",
        f"Python {sys.version.split()[0]}, casadi {ca.__version__}, numpy {np.__version__}, pinocchio {rows[0]['pin_version']}. "
        "The machine is shared: compare the ratios, measured side by side in this run, not the absolute times.",
        "",
        "| | " + " | ".join(r["label"] for r in rows) + " |",
        "|---|" + "---|" * len(rows),
    ]

    def line(title, cells):
        L.append(f"| {title} | " + " | ".join(cells) + " |")

    line("casadi instructions of the impulse" + (", ours / adam" if args.adam_python else ""),
         [f"{r['instructions']:,}" + (f" / {r['adam']['instructions']:,}" if "instructions" in r.get("adam", {}) else "") for r in rows])
    if args.adam_python:
        line("adam's build in process, s", [f"{r['adam']['build_s']:.2f}" if "build_s" in r.get("adam", {}) else r.get("adam", {}).get("error", "-") for r in rows])
    line("**one posture**: `m.impulse(q, n)` / raw casadi call / Pinocchio, us",
         [f"**{r['single_ours'] * 1e6:.1f}** / {r['single_raw'] * 1e6:.1f} / {r['single_pin'] * 1e6:.1f}" for r in rows])
    line("ours / raw casadi call (target <= 1.5)", [f"{r['single_ours'] / r['single_raw']:.2f} {mark(r['single_ours'] <= 1.5 * r['single_raw'])}" for r in rows])
    line("`m.impulse(q, n)` with q a list, us", [f"{r['single_ours_list'] * 1e6:.1f}" for r in rows])
    line(f"**{args.batch:,} postures**, nothing compiled: `m.impulse(Q, n)` / Pinocchio loop, ms",
         [f"**{r['batch_vm'] * 1e3:.1f}** / {r['batch_pin'] * 1e3:.1f} ({r['batch_pin'] / r['batch_vm']:.1f}x)" for r in rows])
    line("its engine (`Model.last_engine`)", [r["batch_vm_engine"] for r in rows])
    line(f"**{args.batch:,} postures**, the impulse's library in the cache: `m.impulse(Q, n)` / Pinocchio loop, ms",
         [f"**{r['batch_cached'] * 1e3:.1f}** / {r['batch_pin'] * 1e3:.1f} ({r['batch_pin'] / r['batch_cached']:.1f}x)" for r in rows])
    line("its engine", [r["batch_cached_engine"] for r in rows])
    line("batch at least 3x the Pinocchio loop: nothing compiled / library cached",
         [f"{mark(r['batch_pin'] >= 3 * r['batch_vm'])} / {mark(r['batch_pin'] >= 3 * r['batch_cached'])}" for r in rows])
    line("**`ik.load(path, compiled=True).impulse(q, n)`, empty cache**, s (in the process, after the import)",
         [f"**{r['first_load']['load_and_call']:.2f}**" for r in rows])
    line("the same, whole process (with `import impulsekit`), s", [f"{r['first_load']['wall']:.2f}" for r in rows])
    targets = {7: 3.0, 20: 10.0}
    line("target (3 s at 7 joints, 10 s at 20)",
         [f"<= {targets[r['n']]:g} s: {mark(r['first_load']['load_and_call'] <= targets[r['n']])}" if r["n"] in targets else "-" for r in rows])
    line("a second process, the cache found, s", [f"{r['second_load']['load_and_call']:.2f}" for r in rows])
    line("`ik.load(path).impulse(q, n)`, nothing compiled, fresh process, s (the load / the call)",
         [f"{r['plain_load']['load_and_call']:.2f} ({r['plain_load']['load']:.2f} / {r['plain_load']['load_and_call'] - r['plain_load']['load']:.2f})"
          for r in rows])  # fmt: skip
    if args.before:
        for key, title in (("first_load", "compiled first load, empty cache"), ("second_load", "compiled, second process"),
                           ("plain_load", "`ik.load(path)` and the call")):  # fmt: skip
            line(f"{title}: this tree / {args.before}, s (ratio)",
                 [f"{r[key]['load_and_call']:.2f} / {r['before'][key]['load_and_call']:.2f} ({r['before'][key]['load_and_call'] / r[key]['load_and_call']:.1f}x)"
                  if "before" in r else "-" for r in rows])  # fmt: skip
    line("libraries built by the first load", [", ".join(r["first_load"]["built"]) for r in rows])
    line("compiled single call / Pinocchio, us (target: 3x faster)",
         [f"{r['single_compiled'] * 1e6:.2f} / {r['single_pin'] * 1e6:.2f} ({r['single_pin'] / r['single_compiled']:.1f}x) {mark(r['single_pin'] >= 3 * r['single_compiled'])}"
          for r in rows])  # fmt: skip
    line("agreement: ours vs raw call and Pinocchio / compiled C vs VM", [f"{r['agree']:.1e} / {r['compiled_vs_vm']:.1e}" for r in rows])
    L += [
        "",
        "- **one posture**: best of the mean over the same postures (ndarray q, a tuple direction, the default options: soft",
        "  workpiece, e = 0). The raw call is `m.function(\"impulse\")(q, n, 0.6, 0.0, 1 / 0.35)`: what the casadi function costs",
        "  from Python with numpy in and DM out. Pinocchio: `pin.crba`, `pin.computeFrameJacobian` (LOCAL_WORLD_ALIGNED),",
        "  `pin.cholesky.decompose`/`solve`, then the same formula.",
        "- **batches**: best of the rounds; *nothing compiled* is the default API with an empty cache (casadi's map with",
        "  `\"thread\"` parallelisation); *library cached* is the default API after a `compiled=True` load has built the impulse's",
        "  library (the batch runs it, verified and keyed by its C, its compiler and its flags).",
        "- **first load**: a fresh process and an empty `$IMPULSEKIT_CACHE`; the load checks every file of the folder (sha256,",
        "  the record's head and operations: `core.casadi_record.read_header`), builds the impulse's function alone",
        "  (`core.artifact.LazyFunctions`) and its library (its units compiled in parallel); every other function and library",
        "  at its first call. *Nothing compiled*: the same in a fresh process without `compiled=True` (the load, then the",
        "  first call, which builds the impulse's function).",
    ]
    if args.before:
        L += [f"- **{args.before}**: that revision's `runtime/` (`git archive`, as `bench_paper.py --before`) run the same way,",
              "  right after this tree's, in the same run, on the same model folders, each with an empty cache of its own."]
    lv = [r for r in rows if "levels" in r]
    if lv:
        L += ["", "## Optimisation level of the compiled runtime (the impulse's unit)", "",
              "Compiler wall and CPU seconds for the unit alone, and the C batch loop's time per case on one thread (best and median of "
              "interleaved rounds); agreement with the virtual machine.", "",
              "| model | level | compile wall s | compile CPU s | ns per case, best (median) | vs VM |", "|---|---|---|---|---|---|"]  # fmt: skip
        for r in lv:
            for level, v in r["levels"].items():
                L.append(f"| {r['label']} | {level} | {v['compile_wall']:.2f} | {v['compile_cpu']:.2f} | {v['ns_best']:.0f} ({v['ns_median']:.0f}) | {v['agree']:.1e} |")
        L += ["", f"The runtime compiles at `{rc.OPT_LEVEL}` (`impulsekit.compiled.OPT_LEVEL`)."]
    return "\n".join(L) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    ap.add_argument("--only", nargs="*", help="arm keys (ur5_like panda_like spatial12 spatial20)")
    ap.add_argument("--adam-python", help="a Python with adam-robotics installed: adds adam's casadi impulse (instructions, build time)")
    ap.add_argument("--levels-all", action="store_true", help="the optimisation levels at every size (default 7 and 20 joints)")
    ap.add_argument("--before", nargs="?", const="adb109f", default=None,
                    help="also time the loads with git revision REV's code, side by side (default adb109f: before the lazy functions)")
    ap.add_argument("--out", type=Path, default=BENCH / "reports" / "python.md")
    args = ap.parse_args(argv)
    args.repeats = 3 if args.quick else 7
    args.single = 300 if args.quick else 1000
    args.batch = 10_000
    args.level_cases = 20_000
    t0 = time.perf_counter()
    mach = machine()
    errors: list[str] = []
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-python-") as tmp:
        args.before_code = None
        if args.before:
            from bench_paper import export_revision

            args.before_code = export_revision(args.before, Path(tmp) / "before")
            if args.before_code is None:
                args.before = None
        for arm in arms():
            if args.only and arm.key not in args.only:
                continue
            rows.append(bench_arm(arm, Path(tmp), args, errors))
    load_end = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    text = render_report(rows, args, mach, load_end, time.perf_counter() - t0)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(text)
    for e in errors:
        log(f"DISAGREE: {e}")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
