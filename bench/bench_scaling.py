"""Scaling benchmark: derive, C package and impulse evaluation against the joint count (issue 14).

    .venv/bin/python bench/bench_scaling.py                      # 3, 6, 7, 9, 12, 15, 20, 30 joints
    .venv/bin/python bench/bench_scaling.py --quick              # 3, 6, 7 joints, 1 repeat (a few minutes)
    .venv/bin/python bench/bench_scaling.py --joints 3,6,12 --timeout 1200 --max-make-joints 12
    .venv/bin/python bench/bench_scaling.py --resume             # reuse the finished rows of bench/scaling_rows.json

For each joint count n, a seeded random spatial serial chain (tests/support/randomarms.py `spatial_arm`:
revolute joints with one prismatic, a fixed joint, a massless link and a tool link), then four
stages, each in its own subprocess with a time limit (``--timeout``; a stage past it is killed and
written as "> S s", the rest of the row goes on where it can):

1. derive: ``impulsekit.modeling.derive.derive(spec, out, max_joints=None)`` on the URDF, timed in
   the child (in process; the child's wall time with start-up is recorded too) and its peak RSS
   (``wait4``); the model folder's size and the lines of its C package (``c/*.c``, ``c/*.h``).
2. direct: instructions of ``impulsekit.load(out).function("impulse")`` against two direct CasADi
   SX builds of the same quantity from the URDF, both ending in the same hand-written LDL^T:
   bench/run.py ``crba_spatial`` (the composite-rigid-body algorithm in world coordinates, the
   issue's "direct CasADi SX (CRBA + LDL^T)", the "direct" of the tables) and ``hand_spatial``
   (the joint-space inertia as a sum over bodies of J^T M J with casadi's Jacobians, "sum over
   bodies"), after checking all give the same impulse.
3. make: ``make -j2`` of the model's C package (its own Makefile, default target and flags),
   up to ``--max-make-joints`` joints.
4. C time: bench/c/impulse_loop.c over ``impulsekit.compiled.export_c(model, functions=["impulse"])``
   (bench/bench_c.py ``build_c_loop``, -O3), the same loop over casadi's C code of the direct builds
   (bench/c/casadi_impulse.c adapts its calling convention) and Pinocchio's C++
   (bench/c/pinocchio_impulse.cpp, crba + computeFrameJacobian + Cholesky; built once by
   bench/bench_c.py and cached), interleaved, on the same postures, after checking all of them
   against the direct CRBA build evaluated by casadi.

Rows are written to bench/scaling_rows.json as they finish (``--rows`` to choose the file), and
bench/reports/scaling.md and bench/reports/scaling.png are rewritten after every row. A disagreement
between contenders exits with status 1; a missed target is reported as MISSED (status 0).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
CSRC = BENCH / "c"
for p in (str(ROOT), str(BENCH)):
    if p not in sys.path:
        sys.path.insert(0, p)

import scaling_report as report  # noqa: E402
from harness import machine  # noqa: E402  (bench/harness.py)

DEFAULT_JOINTS = (3, 6, 7, 9, 12, 15, 20, 30)
QUICK_JOINTS = (3, 6, 7)
SEED = 14000  # the arm of n joints is spatial_arm(SEED + n, n)
SPEED, MASS, RESTITUTION = 0.6, 0.35, 0.0
TOL_SAME = 1e-12  # a C translation against the casadi function it was generated from
TOL_CROSS = 1e-9  # two formulations of the same impulse (ours, direct, Pinocchio)


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def arm_of(n: int):
    from tests.support.randomarms import spatial_arm

    return spatial_arm(SEED + n, n)


def write_json(path: Path, data) -> None:
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    tmp.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    tmp.replace(path)


# ----------------------------------------------------------------------------- stages (children)


def folder_size_mb(path: Path) -> float:
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file()) / 1e6


def c_lines(cdir: Path) -> int:
    return sum(f.read_bytes().count(b"\n") for f in sorted(cdir.rglob("*")) if f.suffix in (".c", ".h") and f.is_file())


def stage_derive(work: Path, n: int) -> dict:
    """Derive the n-joint arm into work/model (in process, timed)."""
    t0 = time.perf_counter()
    from impulsekit.modeling.derive import derive
    from impulsekit.modeling.spec import load_spec

    t_import = time.perf_counter() - t0
    arm = arm_of(n)
    urdf = work / "arm.urdf"
    urdf.write_text(arm.urdf)
    t1 = time.perf_counter()
    spec = load_spec(urdf, **arm.derive_kwargs())
    out = derive(spec, work / "model", max_joints=None)
    t_derive = time.perf_counter() - t1
    return {"derive_s": t_derive, "import_s": t_import, "model_mb": folder_size_mb(out), "c_lines": c_lines(out / "c")}


def direct_functions(work: Path, n: int) -> dict:
    """The direct CasADi SX builds (bench/run.py): "direct" CRBA + LDL^T, "direct_sum" sum over bodies of J^T M J + LDL^T."""
    from run import crba_spatial, hand_spatial

    arm = arm_of(n)
    urdf = work / "arm.urdf"
    return {"direct": crba_spatial(urdf, arm.contact_link, arm.contact_xyz)["ldl"],
            "direct_sum": hand_spatial(urdf, arm.contact_link, arm.contact_xyz)["ldl"]}  # fmt: skip


def stage_direct(work: Path, n: int) -> dict:
    """Instructions of our impulse and of the direct build, after checking they agree."""
    import numpy as np

    import impulsekit as ik

    t0 = time.perf_counter()
    fns = direct_functions(work, n)
    out = {"direct_build_s": time.perf_counter() - t0, "errors": [], "worst": {}}
    if (work / "model" / "manifest.json").is_file():
        fns["ours"] = ik.load(work / "model").function("impulse")
    for name, f in fns.items():
        out[f"{name}_instr"] = int(f.n_instructions())
    rng = np.random.default_rng(n)
    worst = dict.fromkeys(fns, 0.0)
    for q in arm_of(n).random_q(rng, 20):
        args = dict(q=q, direction=rng.normal(size=3), speed=rng.uniform(0.1, 2.0), restitution=rng.uniform(0, 1),
                    workpiece_inverse_mass=rng.uniform(0, 3))  # fmt: skip
        want = fns["direct"](**args)
        for name, f in fns.items():
            got = f(**args)
            for o in ("impulse", "mobility"):
                worst[name] = max(worst[name], abs(float(got[o]) - float(want[o])) / abs(float(want[o])))
    out["worst"] = worst
    for name, w in worst.items():
        if not w <= TOL_CROSS:
            out["errors"].append(f"{name} and the direct CRBA build disagree (max relative difference {w:.2e} > {TOL_CROSS:g})")
    return out


def build_direct_loop(direct, pkg: Path, flags: list[str]) -> Path:
    """casadi's C of the direct build, the adapter and impulse_loop.c, as separate translation units."""
    import casadi as ca

    pkg.mkdir(parents=True)
    cg = ca.CodeGenerator("direct.c", {"with_header": True})
    cg.add(direct)
    cg.generate(str(pkg) + os.sep)
    cc = shutil.which(os.environ.get("CC", "cc")) or "cc"
    defs = [f"-DCASADI_FN={direct.name()}", f"-DCASADI_SZ_ARG={direct.sz_arg()}", f"-DCASADI_SZ_RES={direct.sz_res()}",
            f"-DCASADI_SZ_IW={direct.sz_iw()}", '-DCASADI_HEADER="direct.h"']  # fmt: skip
    objs = []
    for src in (pkg / "direct.c", CSRC / "casadi_impulse.c"):
        obj = pkg / (src.stem + ".o")
        run([cc, *flags, *defs, f"-I{pkg}", f"-I{CSRC}", "-c", str(src), "-o", str(obj)])
        objs.append(str(obj))
    exe = pkg / "impulse_loop"
    run([cc, *flags, '-DIK_HEADER="casadi_impulse.h"', "-DIK_IMPULSE=casadi_impulse", f"-DIK_WORK={direct.sz_w()}",
         f"-DIK_NQ={direct.size1_in(0)}", "-DIK_TASK=3", f"-I{CSRC}", str(CSRC / "impulse_loop.c"), *objs, "-o", str(exe), "-lm"])  # fmt: skip
    return exe


def run(cmd: list[str]) -> subprocess.CompletedProcess:
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))} failed ({proc.returncode}):\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}")
    return proc


def stage_ctime(work: Path, n: int, pin_exe: str, repeats: int, rounds: int, postures: int) -> dict:
    """C loops of ours, the direct build and Pinocchio's C++ on the same postures, checked, then interleaved."""
    import numpy as np
    from bench_c import C_FLAGS, build_c_loop

    import impulsekit as ik

    arm = arm_of(n)
    rng = np.random.default_rng(1000 + n)
    Q = arm.random_q(rng, postures)
    qfile = work / "postures.bin"
    np.ascontiguousarray(Q).tofile(qfile)
    d = rng.normal(size=3)
    direction = d / np.linalg.norm(d)
    fns = direct_functions(work, n)
    want = np.array([float(fns["direct"](q, direction, SPEED, RESTITUTION, 1.0 / MASS)[0]) for q in Q])
    pin_model, fid = arm.pinocchio()
    pin_file = work / "arm.pinocchio.bin"
    pin_model.saveToBinary(str(pin_file))
    frame = pin_model.frames[fid].name
    contenders = {k: [str(build_direct_loop(f, work / f"{k}_c", C_FLAGS))] for k, f in fns.items()}
    contenders["pin"] = [pin_exe, str(pin_file), frame]
    tol = {"direct": TOL_SAME, "direct_sum": TOL_CROSS, "pin": TOL_CROSS, "ours": TOL_CROSS}
    if (work / "model" / "manifest.json").is_file():
        model = ik.load(work / "model")
        contenders = {"ours": [str(build_c_loop(model, f"arm{n}", 3, work / "ours_c", C_FLAGS, "O3"))], **contenders}
    tail = [str(SPEED), str(RESTITUTION), str(1.0 / MASS), *map(repr, map(float, direction))]

    def call(name: str, n_rounds: int) -> tuple[dict, np.ndarray]:
        out = work / f"{name}.out"
        base = contenders[name]
        mid = [str(qfile), str(out), str(n_rounds)] + (["standard"] if name == "pin" else [])
        return json.loads(run([*base[:1], *base[1:], *mid, *tail]).stdout), np.fromfile(out)

    res = {"errors": [], "worst": {}, "postures": postures, "rounds": rounds, "repeats": repeats, "flags": " ".join(C_FLAGS)}
    for name in contenders:
        got = call(name, 1)[1]
        worst = float(np.max(np.abs(got - want) / np.abs(want)))
        res["worst"][name] = worst
        if not worst <= tol[name]:
            res["errors"].append(f"{name} C and the direct build disagree (max relative difference {worst:.2e} > {tol[name]:g})")
    times: dict[str, list[dict]] = {k: [] for k in contenders}
    for _ in range(repeats):  # interleaved: machine noise hits every contender
        for name in contenders:
            times[name].append(call(name, rounds)[0])
    res["best_ns"] = {k: min(t["best_ns"] for t in v) for k, v in times.items()}
    res["median_ns"] = {k: sorted(t["median_ns"] for t in v)[len(v) // 2] for k, v in times.items()}
    return res


def child_main(argv: list[str]) -> int:
    """``bench_scaling.py --stage NAME --n N --work DIR [...]``: one stage, its result to DIR/NAME.json."""
    p = argparse.ArgumentParser()
    p.add_argument("--stage", required=True, choices=["derive", "direct", "ctime"])
    p.add_argument("--n", type=int, required=True)
    p.add_argument("--work", type=Path, required=True)
    p.add_argument("--pin-exe", default="")
    p.add_argument("--repeats", type=int, default=1)
    p.add_argument("--rounds", type=int, default=20)
    p.add_argument("--postures", type=int, default=1024)
    a = p.parse_args(argv)
    if a.stage == "derive":
        out = stage_derive(a.work, a.n)
    elif a.stage == "direct":
        out = stage_direct(a.work, a.n)
    else:
        out = stage_ctime(a.work, a.n, a.pin_exe, a.repeats, a.rounds, a.postures)
    write_json(a.work / f"{a.stage}.json", out)
    return 0


# ----------------------------------------------------------------------------- the parent


def peak_of(pid: int) -> float:
    """VmHWM (peak resident set) of a live process, MB; 0 if unknown."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except (OSError, ValueError):
        pass
    return 0.0


def run_limited(cmd: list[str], timeout: float, max_rss_mb: float, log_file: Path, cwd: Path | None = None) -> dict:
    """Run ``cmd`` in its own process group; kill the group past ``timeout`` s or ``max_rss_mb``.

    Returns {"status": "ok" | "timeout" | "memory" | "error", "wall_s", "rss_mb", ...}; the child's
    stdout and stderr go to ``log_file`` (an error quotes its tail).
    """
    t0 = time.perf_counter()
    with open(log_file, "wb") as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, cwd=cwd, start_new_session=True)
    status, rss = None, 0.0
    try:
        while True:
            pid, code, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                proc.returncode = os.waitstatus_to_exitcode(code)
                rss = max(rss, usage.ru_maxrss / 1024)  # Linux: kB
                break
            rss = max(rss, peak_of(proc.pid))
            elapsed = time.perf_counter() - t0
            if elapsed > timeout or rss > max_rss_mb:
                status = "timeout" if elapsed > timeout else "memory"
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
                break
            time.sleep(0.2)
    except BaseException:  # Ctrl-C of the benchmark: its own session would outlive it
        if proc.returncode is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        raise
    wall = time.perf_counter() - t0
    if status == "timeout":
        return {"status": status, "limit_s": timeout, "wall_s": wall, "rss_mb": rss}
    if status == "memory":
        return {"status": status, "limit_mb": max_rss_mb, "wall_s": wall, "rss_mb": rss}
    if proc.returncode != 0:
        tail = log_file.read_text(errors="replace").strip().splitlines()[-12:]
        return {"status": "error", "message": f"exit status {proc.returncode}: " + " | ".join(tail)[-1500:], "wall_s": wall, "rss_mb": rss}
    return {"status": "ok", "wall_s": wall, "rss_mb": rss}


def run_stage(name: str, n: int, work: Path, args, extra: list[str] = ()) -> dict:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--stage", name, "--n", str(n), "--work", str(work), *extra]
    st = run_limited(cmd, args.timeout, args.max_rss_mb, work / f"{name}.log")
    if st["status"] == "ok":
        st.update(json.loads((work / f"{name}.json").read_text()))
    return st


def measure_row(n: int, args, work: Path, pin_exe: str, save) -> dict:
    """All four stages of one joint count; ``save(row)`` after each."""
    work.mkdir(parents=True)
    row = {"n": n, "seed": SEED + n, "key": args.key, "partial": True}
    log(f"{n} joints: derive")
    row["derive"] = run_stage("derive", n, work, args)
    save(row)
    have_model = row["derive"]["status"] == "ok"
    log(f"{n} joints: direct build and instruction counts")
    row["direct"] = run_stage("direct", n, work, args)
    save(row)
    if not have_model:
        row["make"] = {"status": "skipped", "reason": "no model"}
    elif n > args.max_make_joints:
        row["make"] = {"status": "skipped", "reason": f"more than --max-make-joints {args.max_make_joints}"}
    else:
        log(f"{n} joints: make -j2 of the C package")
        row["make"] = run_limited(["make", "-j2"], args.timeout, args.max_rss_mb, work / "make.log", cwd=work / "model" / "c")
        if row["make"]["status"] == "ok":
            row["make"]["make_s"] = row["make"]["wall_s"]
    save(row)
    log(f"{n} joints: C time, ours / direct / Pinocchio")
    extra = ["--pin-exe", pin_exe, "--repeats", str(args.repeats), "--rounds", str(args.rounds), "--postures", str(args.postures)]
    row["ctime"] = run_stage("ctime", n, work, args, extra)
    row["partial"] = False
    save(row)
    return row


def git(*a: str) -> str:
    """git's output in the repository ("unknown" without git or outside a checkout)."""
    try:
        proc = subprocess.run(["git", "-C", str(ROOT), *a], capture_output=True, text=True)
    except OSError:
        return "unknown"
    return proc.stdout.strip() if proc.returncode == 0 else "unknown"


MEASURED_CODE = ["runtime", "modeling", "pyproject.toml", "tests/support/randomarms.py", "bench/bench_c.py", "bench/run.py", "bench/c"]
"""The code measured and the comparators (not the README or figure written, so committing those keeps --resume working)."""
METHOD = 1
"""How this script measures a row: bump it when a change to the stages above makes old rows incomparable."""


def code_hash() -> str:
    """sha256 of the files of MEASURED_CODE tracked by git, as they are on disk now (uncommitted edits count)."""
    import hashlib

    h = hashlib.sha256()
    for name in git("ls-files", "--cached", "--others", "--exclude-standard", "--", *MEASURED_CODE).splitlines():
        f = ROOT / name
        h.update(name.encode() + b"\0" + (f.read_bytes() if f.is_file() else b"") + b"\0")
    return h.hexdigest()[:16]


def code_state() -> str:
    """The commit measured, and whether the measured code differs from it on disk."""
    dirty = git("status", "--porcelain", "--", *MEASURED_CODE) not in ("", "unknown")
    return git("rev-parse", "HEAD") + (" with uncommitted changes" if dirty else "")


def settings_key(args) -> dict:
    """What a cached row must share with this run to be reused by --resume."""
    return {"code": code_hash(), "method": METHOD, "seed": SEED, "repeats": args.repeats, "rounds": args.rounds, "postures": args.postures}


def reusable(row: dict, args) -> bool:
    """A finished row of the same code and settings whose time limits were no shorter than this run's."""
    if row.get("partial") or row.get("key") != args.key:
        return False
    for stage in ("derive", "direct", "make", "ctime"):
        st = row.get(stage) or {}
        if st.get("status") == "error" or (st.get("status") == "timeout" and st["limit_s"] < args.timeout):
            return False
    make = row.get("make") or {}
    return not (make.get("status") == "skipped" and row["n"] <= args.max_make_joints and row["derive"]["status"] == "ok")


def versions() -> str:
    import casadi
    import numpy
    import pinocchio
    import sympy

    cc = shutil.which(os.environ.get("CC", "cc")) or "cc"
    ver = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()
    return (f"Python {platform.python_version()}, casadi {casadi.__version__}, sympy {sympy.__version__}, numpy {numpy.__version__}, "
            f"pinocchio {pinocchio.__version__}; C compiler: {ver[0] if ver else cc}")  # fmt: skip


def render(rows: list[dict], meta: dict) -> str:
    L = [
        "# Scaling benchmark: derive, C package and impulse evaluation against the joint count",
        "",
        "Generated by `bench/bench_scaling.py` (do not edit by hand); the rows are in `bench/scaling_rows.json`. Reproduce from the",
        "repository root with",
        "",
        "```",
        ".venv/bin/python bench/bench_scaling.py                 # 3, 6, 7, 9, 12, 15, 20, 30 joints (--timeout 600 per stage)",
        ".venv/bin/python bench/bench_scaling.py --quick         # 3, 6, 7 joints, 1 repeat",
        ".venv/bin/python bench/bench_scaling.py --resume        # reuse the finished rows of bench/scaling_rows.json",
        "```",
        "",
        f"This file: `{meta['command']}`, started {meta['started']}, {meta['elapsed_s']:.0f} s.",
        "",
        f"- Code: commit {meta['commit']}, measured code {', '.join(sorted({r.get('key', {}).get('code', '?') for r in rows}))} (sha256 prefix of {', '.join(MEASURED_CODE)})"
        + (f"; {meta['note']}" if meta.get("note") else "") + ".",
        f"- Machine: {meta['machine']}; load average at the end {meta['load_end']}.",
        f"- Software: {meta['versions']}.",
        f"- Settings: per-stage time limit {meta['timeout']:g} s, `make` up to {meta['max_make_joints']} joints, C timing "
        f"{meta['postures']} postures x {meta['rounds']} rounds, {meta['repeats']} interleaved repeat(s), best round; flags `{meta['flags']}`.",
        "",
        "![scaling](scaling.png)",
        "",
        "## The table of issue 14",
        "",
        *report.main_table(rows),
        "",
        "derive s: `impulsekit.modeling.derive.derive` timed inside its child process (after the imports); `-`: not run (see",
        "the settings), `> S s`: killed at the stage's time limit.",
        "",
        "## Ratios, memory and start-up",
        "",
        *report.ratio_table(rows),
        "",
        "## Growth exponents (log-log least squares; `-` where an end of the range was not measured)",
        "",
        *report.exponent_table(rows),
        "",
        "## Targets",
        "",
        *report.verdict_table(rows),
        "",
        "The 10-DOF humanoid arm's `make` and the human arm's 6x over Pinocchio are measured elsewhere (`bench/bench_robots.py`,",
        "`bench/bench_c.py`).",
        "",
    ]
    bad = report.problems(rows)
    if bad:
        L += ["## Problems (the comparison is not valid where listed)", "", *[f"- {b}" for b in bad], ""]
    L += [
        "## Method",
        "",
        *[line.strip() for line in (__doc__ or "").split("\n\n", 2)[2].splitlines()],
        "",
    ]
    return "\n".join(L)


def publish(rows: list[dict], meta: dict, args, elapsed_s: float | None = None, load_end: str | None = None) -> None:
    """Rewrite the rows file (with the run's description), the README and the figure from the rows so far."""
    elapsed_s = time.perf_counter() - meta["t0"] if elapsed_s is None else elapsed_s
    load_end = ", ".join(f"{x:.2f}" for x in os.getloadavg()) if load_end is None else load_end
    meta = {**{k: v for k, v in meta.items() if k != "t0"}, "elapsed_s": elapsed_s, "load_end": load_end}
    write_json(Path(args.rows), {"format": 1, "meta": meta, "rows": sorted(rows, key=lambda r: r["n"])})
    if args.no_readme:
        return
    Path(args.readme).write_text(render(rows, meta) + "\n")
    from scaling_plot import plot

    plot(rows, Path(args.png), f"impulsekit scaling, random spatial chains ({meta['started']}, commit {meta['commit'][:10]})")


def render_only(args) -> int:
    """Rewrite the README and the figure from the rows file and the run description stored in it."""
    data = json.loads(Path(args.rows).read_text())
    if "meta" not in data:
        log(f"{args.rows}: no run description (field 'meta'); re-run the benchmark")
        return 2
    meta = {**data["meta"], "t0": time.perf_counter() - data["meta"]["elapsed_s"]}
    args.rows = str(Path(args.rows).with_suffix(".rendered.tmp"))  # publish() rewrites the rows: not the original
    publish(data["rows"], meta, args, elapsed_s=data["meta"]["elapsed_s"], load_end=data["meta"]["load_end"])
    Path(args.rows).unlink()
    return 0


def parse(argv: list[str] | None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="3, 6, 7 joints, 1 repeat, fewer postures")
    p.add_argument("--joints", help="comma-separated joint counts (default 3,6,7,9,12,15,20,30)")
    p.add_argument("--timeout", type=float, default=600.0, help="seconds per stage before it is killed (default 600)")
    p.add_argument("--max-make-joints", type=int, default=12, help="run `make` of the whole C package up to this many joints (default 12)")
    p.add_argument("--max-rss-mb", type=float, default=4096.0, help="kill a stage whose resident memory passes this (default 4096 MB)")
    p.add_argument("--repeats", type=int, help="interleaved C timing repeats (default 5; --quick 1)")
    p.add_argument("--resume", action="store_true", help="reuse finished rows of --rows made by the same commit and settings")
    p.add_argument("--rows", default=str(BENCH / "scaling_rows.json"), help="the JSON rows file (default bench/scaling_rows.json)")
    p.add_argument("--readme", default=str(BENCH / "reports" / "scaling.md"))
    p.add_argument("--png", default=str(BENCH / "reports" / "scaling.png"))
    p.add_argument("--no-readme", action="store_true", help="write the rows only")
    p.add_argument("--note", default="", help="a remark on the code measured, printed beside the commit (e.g. 'pre-change baseline')")
    p.add_argument("--render", action="store_true", help="measure nothing: rewrite the README and the figure from --rows")
    args = p.parse_args(argv)
    try:
        joints = [int(x) for x in args.joints.split(",")] if args.joints else list(QUICK_JOINTS if args.quick else DEFAULT_JOINTS)
    except ValueError:
        p.error(f"--joints: expected comma-separated integers, got {args.joints!r}")
    if any(j < 2 for j in joints):
        p.error(f"--joints: every joint count must be at least 2, got {joints}")
    args.joints = sorted(set(joints))
    args.repeats = args.repeats or (1 if args.quick else 5)
    args.rounds, args.postures = (20, 1024) if args.quick else (50, 2048)
    args.key = settings_key(args)
    return args


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if "--stage" in argv:
        return child_main(argv)
    args = parse(argv)
    if args.render:
        return render_only(args)
    from bench_c import build_pinocchio_program

    meta = {"t0": time.perf_counter(), "started": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "commit": code_state(), "note": args.note,
            "command": " ".join([".venv/bin/python bench/bench_scaling.py", *argv]), "machine": machine(), "versions": versions(),
            "timeout": args.timeout, "max_make_joints": args.max_make_joints, "postures": args.postures, "rounds": args.rounds,
            "repeats": args.repeats, "flags": "-O3 -std=c99 -pedantic -Wall -Wextra (C timing), the Makefile's own (make)"}  # fmt: skip
    old = {}
    if args.resume and Path(args.rows).is_file():
        old = {r["n"]: r for r in json.loads(Path(args.rows).read_text())["rows"]}
    rows = {n: r for n, r in old.items() if n not in args.joints and r.get("key") == args.key}  # same code: kept in the table
    pin_exe, _ = build_pinocchio_program()
    with tempfile.TemporaryDirectory(prefix="impulsekit-bench-scaling-") as tmp:
        for n in args.joints:
            if n in old and reusable(old[n], args):
                log(f"{n} joints: reused from {args.rows}")
                rows[n] = old[n]
                continue

            def save(row, n=n):
                rows[n] = row
                publish(list(rows.values()), meta, args)

            measure_row(n, args, Path(tmp) / f"n{n}", str(pin_exe), save)
    final = list(rows.values())
    for line in report.verdict_table(final):
        print(line)
    bad = report.problems(final)
    for b in bad:
        print(f"ERROR: {b}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
