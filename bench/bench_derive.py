"""Derive time and memory against the joint count, new and old derivation side by side; writes bench/reports/derive.md.

    .venv/bin/python bench/bench_derive.py                                   # 3 ... 30 joints, new only
    .venv/bin/python bench/bench_derive.py --big                             # ... and 60 joints
    .venv/bin/python bench/bench_derive.py --old-python ../old/.venv/bin/python --old-max 20
    .venv/bin/python bench/bench_derive.py --sizes 60 --save big.json          # one size alone ...
    .venv/bin/python bench/bench_derive.py --merge big.json --old-python ...  # ... merged into a full run

Each size is one random spatial serial chain (``tests/support/randomarms.py`` ``spatial_arm(1, n)``: one
prismatic joint, a fixed joint mid-chain, a massless link, a tool link) derived **in process**
by ``impulsekit.modeling.derive.derive`` in a fresh subprocess per size (so the peak RSS,
``resource.getrusage``, is that size's alone); the time excludes the interpreter start and the
imports. ``--old-python`` names an interpreter whose ``impulsekit`` is another checkout (the
old derivation); each size then runs old and new one after the other, and where both finish
every function of the two models is compared at random inputs (a disagreement above 1e-10
relative exits with status 1: the benchmark would compare different things).

Targets (issue 14): growth exponent log(t12/t6)/log 2 <= 2.5; 30 joints <= 60 s; 60 joints
finishes in <= 300 s within 2 GB of peak RSS.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SIZES = [3, 6, 9, 12, 15, 20, 30]
TIMEOUT = 3600.0


def worker(n: int, out: str) -> None:
    """Derive spatial_arm(1, n) into ``out``; print one JSON line (seconds by stage, peak RSS, sizes)."""
    import resource

    sys.path.insert(0, os.getcwd())
    from impulsekit.modeling.derive import derive
    from impulsekit.modeling.spec import load_spec
    from tests.support.randomarms import spatial_arm

    arm = spatial_arm(1, n=n)
    spec = load_spec(arm.urdf_path(), **arm.derive_kwargs())
    marks: dict[str, float] = {}
    c0 = time.process_time()
    t0 = time.perf_counter()

    def progress(msg: str) -> None:
        stage = "translation" if msg.startswith(("translation", "reduction")) else "files" if msg.startswith("files") else None
        if stage and stage not in marks:
            marks[stage] = time.perf_counter() - t0

    derive(spec, out, progress=progress, max_joints=None)
    total = time.perf_counter() - t0
    cpu = time.process_time() - c0
    manifest = json.loads((Path(out) / "manifest.json").read_text())
    size = sum(p.stat().st_size for p in Path(out).rglob("*") if p.is_file())
    print(json.dumps({
        "n": n, "seconds": total, "cpu": cpu, "symbolic": marks.get("translation", math.nan),
        "functions": marks.get("files", math.nan) - marks.get("translation", math.nan), "files": total - marks.get("files", math.nan),
        "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, "model_mb": size / 1e6,
        "instructions": sum(int(e["instructions"]) for e in manifest["functions"].values()),
        # 0: not derived (above 30 moving joints by default, bench/reports/derive_memory.md)
        "inertia_power_instructions": int(manifest["functions"].get("inertia_power", {}).get("instructions", 0)),
    }))  # fmt: skip


def run(python: str, root: Path, n: int, out: str) -> dict | None:
    """One size in a fresh subprocess of ``python`` with ``root`` as the working directory (its tests/support/randomarms.py)."""
    try:
        p = subprocess.run([python, str(Path(__file__).resolve()), "--worker", str(n), "--out", out], cwd=root,
                           capture_output=True, text=True, timeout=TIMEOUT)  # fmt: skip
    except subprocess.TimeoutExpired:
        return {"n": n, "timeout": True}
    if p.returncode != 0:
        print(p.stderr[-2000:], file=sys.stderr)
        return {"n": n, "failed": p.stderr.strip().splitlines()[-1] if p.stderr.strip() else f"exit {p.returncode}"}
    return json.loads(p.stdout.strip().splitlines()[-1])


def compare(a: Path, b: Path, seed: int = 0) -> float:
    """Largest relative difference of every function of models a and b at random inputs."""
    import casadi as ca
    import numpy as np

    rng = np.random.default_rng(seed)
    worst = 0.0
    for name in json.loads((a / "manifest.json").read_text())["functions"]:
        fa = ca.Function.deserialize((a / f"{name}.casadi").read_text())
        fb = ca.Function.deserialize((b / f"{name}.casadi").read_text())
        for _ in range(3):
            args = [rng.uniform(-1, 1, fa.size_in(i)) for i in range(fa.n_in())]
            for x, y in zip(fa.call(args), fb.call(args)):
                x, y = np.array(x), np.array(y)
                if y.size:
                    worst = max(worst, float(np.max(np.abs(x - y)) / max(1.0, float(np.max(np.abs(y))))))
    return worst


def exponent(rows: dict[int, dict], a: int, b: int, key: str = "seconds") -> float:
    ra, rb = rows.get(a), rows.get(b)
    if not ra or not rb or key not in ra or key not in rb:
        return math.nan
    return math.log(rb[key] / ra[key]) / math.log(b / a)


def cell(r: dict | None, key: str, fmt: str) -> str:
    if r is None:
        return "-"
    if r.get("timeout"):
        return f"> {TIMEOUT:.0f} s"
    if "failed" in r:
        return "failed"
    return format(r[key], fmt)


def report(new: dict, old: dict, diffs: dict, args, wall: float) -> str:
    sizes = sorted(set(new) | set(old))
    e612, e1230 = exponent(new, 6, 12), exponent(new, 12, 30)
    c612 = exponent(new, 6, 12, "cpu")
    lines = [
        "# Derive time and memory against the joint count", "",
        "Generated by `bench/bench_derive.py` (do not edit by hand). Reproduce from the repository root with", "",
        "```", ".venv/bin/python " + " ".join(shlex.quote(a) for a in sys.argv), "```", "",
        f"This file: {time.strftime('%Y-%m-%d %H:%M:%S')}, whole run {wall:.0f} s. Machine: {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, load average at start {', '.join(f'{x:.2f}' for x in args.load)} (shared machine: times are noisy; "
        "old and new of one size run one after the other).", "",
        "Random spatial serial chains (`tests/support/randomarms.py` `spatial_arm(1, n)`), `impulsekit.modeling.derive.derive` in process, "
        "one fresh subprocess per size and derivation; time without interpreter start and imports; peak RSS of that subprocess.", "",
        "## Targets", "",
        "| target | measured | result |", "|---|---|---|",
    ]
    verdict = lambda ok: "PASS" if ok else "MISSED"  # noqa: E731
    lines.append(f"| growth exponent log(t12/t6)/log 2 <= 2.5 | {e612:.2f} wall, {c612:.2f} CPU | {verdict(e612 <= 2.5)} wall, {verdict(c612 <= 2.5)} CPU |")
    for n, limit, mb in ((30, 60, None), (60, 300, 2048)):
        if n in new:
            r = new[n]
            ok_mb = mb is None or r.get("rss_mb", math.inf) <= mb
            mem = f", {cell(r, 'rss_mb', '.0f')} MB" if mb else ""
            lines.append(f"| {n} joints <= {limit} s{' within 2 GB' if mb else ''} | {cell(r, 'seconds', '.1f')} s wall, {cell(r, 'cpu', '.1f')} s CPU{mem} | "
                         f"{verdict(r.get('seconds', math.inf) <= limit and ok_mb)} wall, {verdict(r.get('cpu', math.inf) <= limit and ok_mb)} CPU |")  # fmt: skip
    lines += ["", f"Growth exponent 12 -> 30 joints: {e1230:.2f} wall, {exponent(new, 12, 30, 'cpu'):.2f} CPU. "
              "CPU time (of the deriving process) is the steadier measure on a shared machine: wall time there includes waiting for a core."]
    if old:
        lines.append(f"Old derivation, log(t12/t6)/log 2: {exponent(old, 6, 12):.2f} wall, {exponent(old, 6, 12, 'cpu'):.2f} CPU.")
    lines += ["", "## By size", "",
              "| joints | derive s | CPU s | sympy s | translation + casadi s | files s (serialize, C package) | peak RSS MB | model MB | instructions (all functions) | `inertia_power` instructions | old derive s | old CPU s | old peak RSS MB | old instructions | new / old CPU | max rel. difference |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for n in sizes:
        r, o = new.get(n), old.get(n)
        ratio = f"{r['cpu'] / o['cpu']:.2f}" if r and o and "cpu" in o and "cpu" in r else "-"
        d = f"{diffs[n]:.1e}" if n in diffs else "-"
        lines.append(f"| {n} | {cell(r, 'seconds', '.2f')} | {cell(r, 'cpu', '.2f')} | {cell(r, 'symbolic', '.2f')} | {cell(r, 'functions', '.2f')} | {cell(r, 'files', '.2f')} | "
                     f"{cell(r, 'rss_mb', '.0f')} | {cell(r, 'model_mb', '.1f')} | {cell(r, 'instructions', ',')} | {cell(r, 'inertia_power_instructions', ',')} | "
                     f"{cell(o, 'seconds', '.2f')} | {cell(o, 'cpu', '.2f')} | {cell(o, 'rss_mb', '.0f')} | {cell(o, 'instructions', ',')} | {ratio} | {d} |")  # fmt: skip
    lines += ["", "`-`: not run (the old derivation only up to `--old-max` joints)."]
    for n, path in sorted(getattr(args, "merged", {}).items()):
        lines.append(f"{n} joints: measured by an earlier run of this script on the same machine, merged from `{Path(path).name}` (`--merge`).")
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--big", action="store_true", help="also 60 joints")
    ap.add_argument("--sizes", type=lambda s: [int(x) for x in s.split(",")], default=None, help="comma-separated joint counts")
    ap.add_argument("--old-python", help="interpreter of the old checkout (its impulsekit), run side by side")
    ap.add_argument("--old-max", type=int, default=20, help="largest size run with --old-python")
    ap.add_argument("--output", default=str(ROOT / "bench" / "reports" / "derive.md"))
    ap.add_argument("--save", help="also write the measured rows to this JSON file (after every size)")
    ap.add_argument("--merge", action="append", default=[], help="rows of an earlier run (a --save file, or one --worker line "
                    "for the new derivation); their sizes are not run again, and the report says they were merged")
    ap.add_argument("--worker", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--out", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker is not None:
        worker(args.worker, args.out)
        return 0
    args.load = os.getloadavg()
    sizes = args.sizes or SIZES + ([60] if args.big else [])
    old_root = None
    if args.old_python:
        where = subprocess.run([args.old_python, "-c", "import impulsekit, pathlib; print(pathlib.Path(impulsekit.__file__).resolve().parents[1])"],
                               capture_output=True, text=True, check=True)  # fmt: skip
        old_root = Path(where.stdout.strip())
    t0 = time.perf_counter()
    new, old, diffs = {}, {}, {}
    args.merged = {}
    for path in args.merge:
        data = json.loads(Path(path).read_text())
        data = {"new": {data["n"]: data}} if "n" in data else data
        for key, into in (("new", new), ("old", old), ("diffs", diffs)):
            into.update({int(k): v for k, v in data.get(key, {}).items()})
        args.merged.update({int(k): path for k in data.get("new", {})})
    status = 0
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            if n in new:
                continue
            new[n] = run(sys.executable, ROOT, n, f"{tmp}/new{n}")
            print(f"{n:3d} joints new: {new[n]}", flush=True)
            if old_root and n <= args.old_max:
                old[n] = run(args.old_python, old_root, n, f"{tmp}/old{n}")
                print(f"{n:3d} joints old: {old[n]}", flush=True)
                if "seconds" in new[n] and "seconds" in old[n]:
                    diffs[n] = compare(Path(f"{tmp}/new{n}"), Path(f"{tmp}/old{n}"))
                    if diffs[n] > 1e-10:
                        print(f"{n} joints: old and new models differ by {diffs[n]:.2e}", file=sys.stderr)
                        status = 1
            Path(args.output).write_text(report(new, old, diffs, args, time.perf_counter() - t0))  # after every size
            if args.save:
                Path(args.save).write_text(json.dumps({"new": new, "old": old, "diffs": diffs}, indent=1))
    Path(args.output).write_text(report(new, old, diffs, args, time.perf_counter() - t0))
    print(f"wrote {args.output}")
    return status


if __name__ == "__main__":
    sys.exit(main())
