"""Build time of the exported C package (one translation unit per function), against its targets.

    .venv/bin/python bench/bench_cbuild.py                      # writes bench/reports/cbuild.md
    .venv/bin/python bench/bench_cbuild.py --sizes 3 7 --robots panda --out /tmp/cbuild.md

For random spatial serial chains (``tests/support/randomarms.py`` ``spatial_arm(seed=n, n=n)``) and robot
chains of example-robot-data (``tests/support/robots.py``), each derived in process with
``impulsekit.modeling.derive.derive``: the C package, built from scratch with ``make -j2`` (gcc,
the Makefile's default ``-O2``). Every compile goes through bench/cbuild_cc.py, which logs its wall and CPU time,
so one build gives the package's wall time, its CPU time and each unit's share. Each built shared
library's impulse is checked against casadi's virtual machine before its time counts.

This machine is shared: the wall time of a build depends on the load (listed); the CPU time
much less. "Two free cores" is the least wall time ``make -j2`` can take with the measured CPU
times: max(longest unit, total / 2).

The comparison with the old one-file layout (every function in one source compiled twice) was
measured once, side by side, when the layout changed; its figures stand in the report's text
(``HISTORY`` below) rather than as live code importing codegen internals.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
for p in (str(ROOT), str(BENCH)):
    if p not in sys.path:
        sys.path.insert(0, p)

from impulsekit.codegen.package import EXPORT_JSON, render  # noqa: E402
from impulsekit.codegen.plan import plan_export  # noqa: E402
from impulsekit.core.artifact import load_artifact  # noqa: E402

TARGETS = {7: 10.0, 12: 60.0, "humanoid": 60.0}
"""make wall-time targets on two cores, s (issue 14): 7 and 12 joints, and the 10-DOF humanoid arm."""
HUMANOID = "g1_arm"
"""The 10-DOF humanoid arm: Unitree G1's waist and right arm (no talos chain of tests/support/robots.py has 10 joints)."""
ROBOT_JOINTS = {"panda": 7, HUMANOID: 10}


def derive_random(n: int, out: Path) -> Path:
    from impulsekit.modeling.derive import derive
    from impulsekit.modeling.spec import load_spec
    from tests.support.randomarms import spatial_arm

    arm = spatial_arm(seed=n, n=n)
    derive(load_spec(arm.urdf_path(), **arm.derive_kwargs()), out, max_joints=None)
    return out


def derive_robot(label: str, out: Path) -> Path:
    from impulsekit.modeling.derive import derive
    from impulsekit.modeling.spec import load_spec
    from tests.support.robots import CHAINS, robots_root

    root = robots_root()
    if root is None:
        raise SystemExit("example-robot-data is not installed")
    rel, tip = next((rel, tip) for lab, rel, tip in CHAINS if lab == label)
    derive(load_spec(root / rel, tip=tip), out, max_joints=None)
    return out


def build(files: dict[str, str], where: Path, jobs: int) -> dict:
    """Write the package, ``make -j<jobs>`` it through the timing wrapper; wall, CPU and each unit's times."""
    where.mkdir(parents=True)
    for name, text in files.items():
        (where / name).write_text(text)
    log = where / "cbuild.jsonl"
    cc = f"{sys.executable} {BENCH / 'cbuild_cc.py'} {shutil.which('gcc') or 'cc'}"
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.run(["make", "-C", str(where), f"-j{jobs}", f"CC={cc}", "all"], capture_output=True, text=True,
                          env={**os.environ, "CBUILD_LOG": str(log)})  # fmt: skip
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"make failed in {where}:\n{proc.stderr[-2000:]}")
    steps = [json.loads(ln) for ln in log.read_text().splitlines()]
    units: dict[str, dict] = {}
    for s in steps:
        u = units.setdefault(s["source"] or "(links)", {"cpu": 0.0, "wall": 0.0})
        u["cpu"] += s["cpu"]
        u["wall"] += s["wall"]
    cpu = sum(s["cpu"] for s in steps)
    longest = max(s["cpu"] for s in steps)
    return {"wall": wall, "cpu": cpu, "free": max(longest, cpu / jobs), "units": units, "load": (load0, os.getloadavg()[0])}


def check_impulse(pkg: Path, prefix: str, art, plan) -> float:
    """Relative difference of the built library's impulse and casadi's at the example posture (must be <= 1e-12)."""
    lib = ctypes.CDLL(str(pkg / f"lib{prefix}.so"))
    fn = getattr(lib, f"{prefix}_impulse")
    d = ctypes.POINTER(ctypes.c_double)
    fn.argtypes = [d, d, ctypes.c_double, ctypes.c_double, ctypes.c_double, d, d, d]
    q = np.array(plan.example_posture, dtype=float)
    n = np.zeros(art.task_dim)
    n[0] = 1.0
    out, mob = ctypes.c_double(), ctypes.c_double()
    assert fn(q.ctypes.data_as(d), n.ctypes.data_as(d), 0.6, 0.0, 1 / 0.35, ctypes.byref(out), ctypes.byref(mob), None) == 0
    want = float(art.functions["impulse"](q, n, 0.6, 0.0, 1 / 0.35)[0])
    diff = abs(out.value - want) / abs(want)
    if not diff <= 1e-12:
        raise SystemExit(f"{pkg}: the C impulse {out.value!r} differs from casadi's {want!r}")
    return diff


def measure(label: str, kind: str, joints: int, model: Path, tmp: Path, jobs: int) -> dict:
    art = load_artifact(model)
    plan = plan_export(art, origin="derive")
    row = {"label": label, "kind": kind, "joints": joints,
           "instructions": {cf.name: cf.instructions for cf in plan.functions}}  # fmt: skip
    new_files = render(plan)
    row["lines"] = sum(t.count("\n") for n, t in new_files.items() if n.endswith(".c"))
    row["new"] = build({k: v for k, v in new_files.items() if k != EXPORT_JSON}, tmp / f"{label}_new", jobs)
    check_impulse(tmp / f"{label}_new", plan.prefix, art, plan)
    shutil.rmtree(tmp / f"{label}_new", ignore_errors=True)
    return row


def _target(row: dict):
    return TARGETS.get("humanoid") if row["label"] == HUMANOID else TARGETS.get(row["joints"]) if row["kind"] == "random" else None


HISTORY = """## Against the old one-file layout (measured once, at 81a60b3)

When the package moved to one translation unit per function, both layouts were built side by side from
the same casadi functions (`make -j2`, load 6.6 to 24.0 on 2 cores). The old layout put every function in
one source and compiled it twice (static and `-fPIC`); its renderer has since been removed, so these
figures are a record, not re-measured. CPU time old / new: 1.5 (3 joints), 2.0 (6), 1.7 (7), 1.8 (panda),
2.4 (9), 1.9 (g1_arm, 10), 2.3 (12). A factor of 2 is the old Makefile compiling its file twice; the rest
(up to 1.2x at 9 and 12 joints) is the one-file unit itself."""
"""The old-vs-new comparison, kept as text: the code that built the old layout is gone."""


def report(rows: list[dict], args, per_function: dict | None) -> str:
    gcc = subprocess.run(["gcc", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    head = subprocess.run(["git", "-C", str(ROOT), "log", "-1", "--format=%h %s"], capture_output=True, text=True).stdout.strip()
    loads = [x for r in rows for x in r["new"]["load"]]
    L = [
        "# C package build time: one translation unit per function",
        "",
        f"Generated by `{' '.join(['.venv/bin/python bench/bench_cbuild.py', *sys.argv[1:]])}` on "
        f"{platform.machine()}, {os.cpu_count()} cores, {gcc}; code at `{head[:100]}`.",
        "",
        f"Each package is built from scratch with `make -j{args.jobs}` (target `all`: static and shared library and the example; "
        "the Makefile's default `-O2 -std=c99 -pedantic -Wall -Wextra`): one unit per function plus a common one, each "
        "compiled once with `-fPIC` for both libraries. Each library's impulse agrees with casadi's to 1e-12.",
        "",
        f"The machine is shared with other jobs: the 1-minute load average was {min(loads):.1f} to {max(loads):.1f} during the builds "
        f"(on {os.cpu_count()} cores), so a wall time here is several times what it is on a free machine. The CPU time "
        "(user + system of every compiler run) depends far less on the load; **two free cores** is the least wall time "
        f"`make -j{args.jobs}` can take with those CPU times, max(longest unit, total / {args.jobs}).",
        "",
        "| model | joints | C lines | wall s | CPU s | on two free cores s | target s |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        n = r["new"]
        t = _target(r)
        verdict = "-" if t is None else f"<= {t:g}: {'met' if n['free'] <= t else 'MISSED'}"
        L.append(f"| {r['label']} | {r['joints']} | {r['lines']:,} | {n['wall']:.1f} | {n['cpu']:.1f} | {n['free']:.1f} | {verdict} |")
    if per_function:
        r = per_function
        total = r["new"]["cpu"]
        L += [
            "",
            f"## Where the build goes: each unit at {r['joints']} joints ({r['label']}, new layout)",
            "",
            "CPU time of each unit's compile (gcc -O2, one unit alone per compiler run), its share of the package's CPU time and "
            "the casadi instruction count of its function.",
            "",
            "| unit | instructions | CPU s | share |",
            "|---|---|---|---|",
        ]
        prefix = f"{r['prefix']}_"
        for src, u in sorted(r["new"]["units"].items(), key=lambda kv: -kv[1]["cpu"]):
            fname = src[len(prefix):-2] if src.startswith(prefix) else ""
            inst = r["instructions"].get(fname)
            L.append(f"| {src} | {inst if inst is not None else '-'} | {u['cpu']:.2f} | {100 * u['cpu'] / total:.0f} % |")
    L += ["", HISTORY]
    return "\n".join(L) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[3, 6, 7, 9, 12], help="joint counts of the random spatial chains")
    ap.add_argument("--robots", nargs="*", default=["panda", HUMANOID], help="labels of tests/support/robots.py CHAINS")
    ap.add_argument("--per-function", type=int, default=12, help="list each unit's compile time at this random chain size")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=BENCH / "reports" / "cbuild.md")
    args = ap.parse_args()
    rows, per_function = [], None
    with tempfile.TemporaryDirectory(prefix="bench_cbuild_") as tmpname:
        tmp = Path(tmpname)
        models = [("random", n, f"random_arm_{n}") for n in args.sizes] + [("robot", lab, lab) for lab in args.robots]
        models.sort(key=lambda m: m[1] if m[0] == "random" else ROBOT_JOINTS.get(m[1], 99))  # small first: a partial run says most
        for kind, what, label in models:
            t0 = time.perf_counter()
            model = derive_random(what, tmp / label) if kind == "random" else derive_robot(what, tmp / label)
            joints = len(load_artifact(model).joints)
            print(f"{label}: {joints} joints derived in {time.perf_counter() - t0:.1f} s", flush=True)
            row = measure(label, kind, joints, model, tmp, args.jobs)
            row["prefix"] = load_artifact(model).name
            rows.append(row)
            n = row["new"]
            print(f"{label}: wall {n['wall']:.1f} s cpu {n['cpu']:.1f} s", flush=True)
            if kind == "random" and what == args.per_function:
                per_function = row
            args.out.write_text(report(rows, args, per_function))  # after every model: a long run leaves its partial table
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
