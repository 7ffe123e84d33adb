"""The combined controller step (``export-c --step``) against the four calls it replaces, measured side by side.

    .venv/bin/python bench/bench_cstep.py            # writes bench/reports/cstep.md
    .venv/bin/python bench/bench_cstep.py --quick    # fewer repetitions of the timing

For the planar human arm (bundled) and the 7-joint Panda-like arm (bench/urdf/panda_like.urdf,
derived for this run, contact 0.107 m along panda_link7's z), in double and in float: one program
per package calls, over the same 64 random postures within the limits, either ``<prefix>_step``
or ``cutting_dynamics``, ``contact_position``, ``contact_velocity`` and ``impulse`` (with the speed
``max(n . v / |n|, 0)`` the step computes, in C between the calls). Reported:

- instructions per call, counted by valgrind's callgrind (deterministic) over the loop only
  (``--toggle-collect``), the loop's own bookkeeping included in both;
- nanoseconds per call on the host (the best of several runs of each, alternated);
- the step's outputs against the separate calls' at every posture (relative, per output), which
  must agree (1e-12 in double, 1e-5 in float) or the script exits with status 1.

Both programs are built from the package's static library with the Makefile's default flags plus
``-fno-math-errno`` (``-O2 -std=c99 -fno-math-errno``), the flags a controller would use.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
for p in (str(ROOT), str(BENCH)):
    if p not in sys.path:
        sys.path.insert(0, p)

from harness import machine  # noqa: E402

from impulsekit.codegen.package import EXPORT_JSON, export_package  # noqa: E402
from impulsekit.codegen.step import PARTS  # noqa: E402
from impulsekit.compiled import model_artifact  # noqa: E402

POSTURES = 64
FLAGS = ["-O2", "-std=c99", "-fno-math-errno"]
ARMS = [
    ("human_arm", "planar human arm (3 joints)", None),
    ("panda_like", "Panda-like arm (7 joints)", (BENCH / "urdf" / "panda_like.urdf", "panda_link7", (0.0, 0.0, 0.107))),
]
REPORT = BENCH / "reports" / "cstep.md"


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def run(cmd, **kw) -> subprocess.CompletedProcess:
    proc = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(map(str, cmd))} failed:\n{proc.stdout}\n{proc.stderr}")
    return proc


def model_folder(key: str, source, tmp: Path):
    if source is None:
        return key
    from impulsekit.modeling.derive import derive
    from impulsekit.modeling.spec import load_spec

    urdf, link, xyz = source
    return derive(load_spec(urdf, contact_link=link, contact_xyz=xyz), tmp / "derived" / key)


def c_array(values, real: str) -> str:
    suffix = "f" if real == "float" else ""
    return "{" + ", ".join(f"{float(v)!r}{suffix}" for v in values) + "}"


def driver(prefix: str, real: str, info: dict, cases: list[dict]) -> str:
    """The benchmark program: ``check`` prints both ways' outputs; ``step N`` / ``separate N`` time N rounds."""
    fn = info["functions"]
    nq = fn["step"]["inputs"][0]["shape"][0]
    dim = fn["step"]["inputs"][3]["shape"][0]
    outs = [(a["name"], a["shape"][0] * a["shape"][1]) for a in fn["step"]["outputs"]]
    L = [
        "#define _POSIX_C_SOURCE 199309L",
        "#include <math.h>", "#include <stdio.h>", "#include <stdlib.h>", "#include <string.h>", "#include <time.h>",
        f'#include "{prefix}.h"',
        f"typedef {real} real;",
        f"#define K {len(cases)}",
        f"static const real Q[K][{nq}] = {{{', '.join(c_array(c['q'], real) for c in cases)}}};",
        f"static const real QD[K][{nq}] = {{{', '.join(c_array(c['qd'], real) for c in cases)}}};",
        f"static const real QDD[K][{nq}] = {{{', '.join(c_array(c['qdd'], real) for c in cases)}}};",
        f"static const real DIR[K][{dim}] = {{{', '.join(c_array(c['direction'], real) for c in cases)}}};",
        f"static const real FC = {c_array([12.0], real)[1:-1]}, E = 0, WIM = {c_array([1 / 0.35], real)[1:-1]};",
        "static real out[K][" + str(sum(n for _, n in outs)) + "];",
        f"static real work[{prefix.upper()}_WORK_MAX + 1];",
        "",
        "void run_step(int rounds);",
        "void run_step(int rounds) {",
        "  int r, k;",
        "  for (r = 0; r < rounds; ++r) for (k = 0; k < K; ++k) {",
        "    real *o = out[k];",
    ]
    offs, pos = {}, 0
    for name, n in outs:
        offs[name] = pos
        pos += n
    L.append(f"    {prefix}_step(Q[k], QD[k], QDD[k], DIR[k], FC, E, WIM, " + ", ".join(f"o + {offs[n]}" for n, _ in outs) + ", work);")
    L += [
        "  }",
        "}",
        "",
        "void run_separate(int rounds);",
        "void run_separate(int rounds) {",
        "  int r, k, i;",
        "  for (r = 0; r < rounds; ++r) for (k = 0; k < K; ++k) {",
        "    real *o = out[k], along = 0, norm = 0, speed;",
        f"    {prefix}_cutting_dynamics(Q[k], QD[k], QDD[k], DIR[k], FC, o + {offs['tau']}, work);",
        f"    {prefix}_contact_position(Q[k], o + {offs['contact_position']}, work);",
        f"    {prefix}_contact_velocity(Q[k], QD[k], o + {offs['contact_velocity']}, o + {offs['drift']}, work);",
        f"    for (i = 0; i < {dim}; ++i) {{ along += DIR[k][i] * o[{offs['contact_velocity']} + i]; norm += DIR[k][i] * DIR[k][i]; }}",
        f"    speed = along / {'sqrtf' if real == 'float' else 'sqrt'}(norm);",
        "    if (!(speed > 0)) speed = 0;",
        f"    {prefix}_impulse(Q[k], DIR[k], speed, E, WIM, o + {offs['impulse']}, o + {offs['mobility']}, work);",
        "  }",
        "}",
        "",
        "static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec; }",
        "",
        "int main(int argc, char **argv) {",
        "  int rounds = argc > 2 ? atoi(argv[2]) : 1, k, i;",
        "  double t0, t1;",
        '  if (argc > 1 && strcmp(argv[1], "check") == 0) {',
        "    static real a[K][sizeof out[0] / sizeof out[0][0]];",
        "    run_step(1); memcpy(a, out, sizeof out); run_separate(1);",
        f'    for (k = 0; k < K; ++k) {{ for (i = 0; i < {pos}; ++i) printf("%.17g %.17g ", (double)a[k][i], (double)out[k][i]); printf("\\n"); }}',
        "    return 0;",
        "  }",
        '  t0 = now(); if (strcmp(argv[1], "step") == 0) run_step(rounds); else run_separate(rounds); t1 = now();',
        '  printf("%.3f\\n", 1e9 * (t1 - t0) / ((double)rounds * K));',
        "  return 0;",
        "}",
    ]  # fmt: skip
    return "\n".join(L) + "\n"


def cases_for(model, rng: random.Random) -> list[dict]:
    out = []
    dim = model.task_dim
    for _ in range(POSTURES):
        q = [rng.uniform(float(lo) if math.isfinite(lo) else -math.pi, float(hi) if math.isfinite(hi) else math.pi) for lo, hi in model.limits]
        d = [rng.gauss(0, 1) for _ in range(dim)]
        out.append({"q": q, "qd": [rng.gauss(0, 1) for _ in q], "qdd": [rng.gauss(0, 1) for _ in q], "direction": d})
    return out


def callgrind(exe: Path, mode: str) -> int:
    """Instructions executed inside run_<mode>, one round over the postures (callgrind's Collected count)."""
    proc = subprocess.run(
        ["valgrind", "--tool=callgrind", f"--toggle-collect=run_{mode}", "--callgrind-out-file=/dev/null", str(exe), mode, "1"],
        capture_output=True, text=True,
    )  # fmt: skip
    m = re.search(r"Collected\s*:\s*(\d+)", proc.stderr)
    if proc.returncode != 0 or not m:
        raise SystemExit(f"callgrind failed:\n{proc.stderr}")
    return int(m.group(1))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer timing repetitions")
    args = ap.parse_args()
    if shutil.which("valgrind") is None:
        raise SystemExit("bench_cstep: valgrind is needed (Debian: apt-get install valgrind)")
    import impulsekit as ik

    rows, failures = [], []
    reps = 3 if args.quick else 7
    with tempfile.TemporaryDirectory(prefix="bench-cstep-") as tmpdir:
        tmp = Path(tmpdir)
        for key, label, source in ARMS:
            log(f"{key}: loading / deriving")
            folder = model_folder(key, source, tmp)
            model = ik.load(folder)
            cases = cases_for(model, random.Random(31))
            for real in ("double", "float"):
                log(f"{key} {real}: export, build, measure")
                pkg = export_package(model_artifact(folder), tmp / f"{key}_{real}", functions=list(PARTS), step=True, precision=real)
                info = json.loads((pkg / EXPORT_JSON).read_text())
                prefix = info["prefix"]
                run(["make", "-s", "-C", str(pkg), f"CFLAGS={' '.join(FLAGS)}", f"lib{prefix}.a"])
                (pkg / "bench.c").write_text(driver(prefix, real, info, cases))
                exe = pkg / "bench"
                run(["cc", *FLAGS, "-o", str(exe), str(pkg / "bench.c"), str(pkg / f"lib{prefix}.a"), "-lm"])
                values = [[float(x) for x in ln.split()] for ln in run([str(exe), "check"]).stdout.splitlines()]
                worst = 0.0
                for vals in values:
                    a, b = vals[0::2], vals[1::2]
                    scale = max(abs(x) for x in b) or 1.0
                    worst = max(worst, max(abs(x - y) for x, y in zip(a, b)) / scale)
                tol = 1e-12 if real == "double" else 1e-5
                if worst > tol:
                    failures.append(f"{key} {real}: step and separate calls differ by {worst:.2e} (> {tol:g})")
                ir = {mode: callgrind(exe, mode) / POSTURES for mode in ("step", "separate")}
                rounds = max(1, int(2e5 // (POSTURES * max(1.0, ir["separate"] / 1000))))
                ns = {"step": math.inf, "separate": math.inf}
                for _ in range(reps):
                    for mode in ns:
                        ns[mode] = min(ns[mode], float(run([str(exe), mode, str(rounds)]).stdout))
                step_f, parts = info["functions"]["step"], [info["functions"][p] for p in PARTS]
                rows.append({
                    "arm": label, "real": real, "ir_step": ir["step"], "ir_separate": ir["separate"], "ns_step": ns["step"],
                    "ns_separate": ns["separate"], "casadi_step": step_f["instructions"],
                    "casadi_separate": sum(p["instructions"] for p in parts), "worst": worst,
                })  # fmt: skip
                log(f"  {rows[-1]}")
    L = [
        "# The combined controller step against the calls it replaces",
        "",
        "Reproduce: `.venv/bin/python bench/bench_cstep.py` (this file). Machine: " + machine() + ".",
        "",
        f"Per call, over {POSTURES} random postures within the limits: `<prefix>_step` against `cutting_dynamics` + "
        "`contact_position` + `contact_velocity` + `impulse` (the speed along n computed in C between them). "
        "Instructions: valgrind callgrind, inside the loop only. Time: best of the runs, host. Built with "
        f"`{' '.join(FLAGS)}` from the package's static library.",
        "",
        "| arm | real | instructions, step | instructions, separate | ratio | ns, step | ns, separate | ratio | casadi instructions (step / separate) | step vs separate, max rel. diff. |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        L.append(
            f"| {r['arm']} | {r['real']} | {r['ir_step']:.0f} | {r['ir_separate']:.0f} | {r['ir_separate'] / r['ir_step']:.2f} | "
            f"{r['ns_step']:.0f} | {r['ns_separate']:.0f} | {r['ns_separate'] / r['ns_step']:.2f} | "
            f"{r['casadi_step']} / {r['casadi_separate']} | {r['worst']:.1e} |"
        )
    L += ["", "Ratio: separate / step (above 1: the step is cheaper)."]
    if failures:
        L += ["", "**FAILED**: " + "; ".join(failures)]
    REPORT.write_text("\n".join(L) + "\n")
    print("\n".join(L))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
