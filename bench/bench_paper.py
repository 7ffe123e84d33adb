"""Wall and CPU time of ``impulsekit paper``, fresh (empty caches) and warm (second run), in subprocesses.

    .venv/bin/python bench/bench_paper.py                 # rewrites bench/reports/paper.md (a few minutes)
    .venv/bin/python bench/bench_paper.py --rounds 1      # one fresh and one warm run
    .venv/bin/python bench/bench_paper.py --before 07036ae   # also that revision's code, the same way
    .venv/bin/python bench/bench_paper.py --venv DIR      # the `impulsekit` of another (e.g. freshly pip-installed) venv

What "fresh" means here: a new interpreter with a throwaway, empty ``HOME``, ``XDG_CACHE_HOME``
and ``MPLCONFIGDIR`` (no matplotlib font cache, no impulsekit cache of any kind, no
``~/.config``), started in an empty working directory; the installed package and its bytecode
are those of the environment (``pip install .`` compiles the bytecode at install time, as an
editable install has it after its first run). "Warm" is a second run with the same HOME, so
matplotlib's font list built by the first run is reused. Each round gets a new HOME.

Reported per case: the median wall time and the CPU time (user + system of the command and
every process it started and waited for, from ``getrusage``), and the machine's load average:
the machine is shared, so wall time includes waiting for a core while CPU time does not. The
printed report (findings (a)-(c), d, testbed and dual-arm readings) of every run is compared
with the first one's: they must be the same, line for line (only "done in" and the folder differ).
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "reports" / "paper.md"
TARGET = 10.0


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def run_once(cmd: list[str], home: Path, out: Path, env_extra: dict | None = None) -> dict:
    """One ``impulsekit paper --out OUT`` with HOME and the caches under ``home``."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("XDG_", "MPL", "IMPULSEKIT_"))}
    env |= {"HOME": str(home), "XDG_CACHE_HOME": str(home / ".cache"), "XDG_CONFIG_HOME": str(home / ".config"),
            "MPLCONFIGDIR": str(home / ".config" / "matplotlib")} | (env_extra or {})
    work = home / "work"
    work.mkdir(exist_ok=True)
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([*cmd, "paper", "--out", str(out)], cwd=work, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} paper failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    report = [line for line in proc.stdout.splitlines() if not line.startswith(("done in", "figures, CSV files"))]
    return {"wall": wall, "cpu": (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime), "report": report,
            "load": os.getloadavg()[0]}


def measure(label: str, cmd: list[str], rounds: int, tmp: Path, env_extra: dict | None = None) -> dict:
    fresh, warm = [], []
    for r in range(rounds):
        home = tmp / f"{label}-home-{r}"
        home.mkdir()
        log(f"{label}: round {r + 1}/{rounds}, fresh ...")
        fresh.append(run_once(cmd, home, tmp / f"{label}-out-{r}-fresh", env_extra))
        log(f"  {fresh[-1]['wall']:.1f} s wall, {fresh[-1]['cpu']:.1f} s CPU; warm ...")
        warm.append(run_once(cmd, home, tmp / f"{label}-out-{r}-warm", env_extra))
        log(f"  {warm[-1]['wall']:.1f} s wall, {warm[-1]['cpu']:.1f} s CPU")
        shutil.rmtree(home, ignore_errors=True)
    return {"fresh": fresh, "warm": warm}


def export_revision(rev: str, dest: Path) -> Path | None:
    try:
        tar = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "runtime", "generated"], check=True, capture_output=True).stdout
    except (subprocess.CalledProcessError, FileNotFoundError) as e:
        log(f"--before {rev}: not available ({e}); skipped")
        return None
    raw = dest / "raw"
    raw.mkdir(parents=True)
    subprocess.run(["tar", "-x", "-C", str(raw)], input=tar, check=True)
    pkg = dest / "pkg"
    pkg.mkdir()
    (raw / "runtime").rename(pkg / "impulsekit")
    (raw / "generated").rename(pkg / "impulsekit" / "generated")
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(pkg)], check=True)  # bytecode, as an install has it
    return pkg


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=2, help="fresh + warm pairs per code (default 2)")
    ap.add_argument("--venv", help="use DIR/bin/impulsekit (e.g. a venv made with `python -m venv` and `pip install .`)")
    ap.add_argument("--before", nargs="?", const="07036ae", default=None, help="also time git revision REV's code (default 07036ae)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    load0 = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    cmd = [str(Path(args.venv) / "bin" / "impulsekit")] if args.venv else [sys.executable, "-m", "impulsekit"]
    results = {}
    with tempfile.TemporaryDirectory(prefix="impulsekit-bench-paper-") as tmp:
        tmp = Path(tmp)
        results["this tree"] = measure("this", cmd, args.rounds, tmp)
        if args.before:
            pkg = export_revision(args.before, tmp / "before")
            if pkg is not None:
                results[f"before ({args.before})"] = measure("before", [sys.executable, "-m", "impulsekit"], args.rounds, tmp,
                                                             {"PYTHONPATH": str(pkg)})
    first = results["this tree"]["fresh"][0]["report"]
    same = all(r["report"] == first for res in results.values() for case in res.values() for r in case)
    load1 = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    med = statistics.median
    L = ["# `impulsekit paper`: fresh and warm", "", "Generated by `bench/bench_paper.py` (do not edit by hand). Reproduce from the repository root with", "",
         "```", ".venv/bin/python bench/bench_paper.py            # rewrites this file", "```", "",
         f"This file: `python bench/bench_paper.py --rounds {args.rounds}" + (f" --venv {args.venv}" if args.venv else "")
         + (f" --before {args.before}" if args.before else "") + f"`, {time.strftime('%Y-%m-%d %H:%M:%S')}, whole run {time.perf_counter() - t0:.0f} s.", "",
         f"- Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, load average {load0} at the start and {load1} at the end "
         "(shared with other jobs: wall time includes waiting for a core; CPU time is user + system of every process of the run).",
         f"- Command: `{' '.join(Path(c).name if i == 0 else c for i, c in enumerate(cmd))} paper --out DIR`; Python {platform.python_version()}.",
         "- Fresh: a new, empty HOME, XDG_CACHE_HOME and MPLCONFIGDIR (no matplotlib font cache, no impulsekit cache), an empty working "
         "directory; warm: the second run with that HOME. Installed bytecode is used in both (pip compiles it at install).",
         f"- The printed report (every finding, measure and verdict) is {'the same in every run' if same else '**NOT the same in every run**'}"
         + (" of both codes." if len(results) > 1 else "."), "",
         f"| code | fresh: wall (median) | fresh: CPU | warm: wall | warm: CPU | load average during the runs | target: fresh <= {TARGET:g} s |",
         "|---|---|---|---|---|---|---|"]
    for code, res in results.items():
        fw, fc = med(r["wall"] for r in res["fresh"]), med(r["cpu"] for r in res["fresh"])
        ww, wc = med(r["wall"] for r in res["warm"]), med(r["cpu"] for r in res["warm"])
        loads = [r["load"] for case in res.values() for r in case]
        ok = "PASS" if fw <= TARGET else ("**MISSED**" + (f" (CPU {fc:.1f} s)" if fc <= TARGET else ""))
        L.append(f"| {code} | {fw:.1f} s | {fc:.1f} s | {ww:.1f} s | {wc:.1f} s | {min(loads):.1f}-{max(loads):.1f} | {ok} |")
    L += ["", "On 2 idle cores the wall time of this tree is about its CPU time less the part the second process runs beside the first "
          "(the impulse-optimal policy's human-arm maps and the work at their best stroke height, :mod:`impulsekit.studies.second_process`; the first process draws every figure); on a loaded machine it is longer.", ""]
    OUT.write_text("\n".join(L) + "\n")
    print("\n".join(L))
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
