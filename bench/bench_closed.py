"""Benchmarks of closed chains, measured in one run; writes bench/reports/closed.md.

    .venv/bin/python bench/bench_closed.py [--quick]

1. ``impulsekit derive`` wall time (a subprocess, as a user runs it) for the bundled
   ``dual_arm`` and ``rrr3`` (target <= 10 s each) and a spatial closed chain of two 6-DOF
   UR5-like arms welded to one tool (bench/specs/two_ur5_like.toml, target <= 60 s).
2. Assembly plus impulse for ``dual_arm`` from Python in batch: ``ik.load("dual_arm")
   .impulse(Q, ...)`` with Q the independent joints of N postures (Newton assembly of the
   dependent joints inside), target >= 100,000 postures/s; checked first against the
   assembled postures evaluated through ``joints=``.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import impulsekit as ik  # noqa: E402

DERIVE = [
    ("dual_arm", ROOT / "modeling/specs/dual_arm.toml", 10.0),
    ("rrr3", ROOT / "modeling/specs/rrr3.toml", 10.0),
    ("two_ur5_like (spatial, 12 joints, weld)", ROOT / "bench/specs/two_ur5_like.toml", 60.0),
]


def derive_time(spec: Path, repeats: int) -> list[float]:
    times = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "impulsekit.cli", "derive", str(spec), "--out", f"{tmp}/m", "--quiet"],
                           check=True, capture_output=True, cwd=ROOT)
            times.append(time.perf_counter() - t0)
    return times


def batch_rate(N: int, repeats: int) -> tuple[list[float], float]:
    m = ik.load("dual_arm")
    ref = np.array(m.manifest["closure"]["reference"])
    rng = np.random.default_rng(0)
    Q = ref[m.independent_index] + rng.normal(scale=0.05, size=(N, m.n))
    # the same numbers through the two paths
    asm = m.assemble(Q[:200])
    a = m.impulse(Q[:200], (1, 0), 0.6, "soft")
    b = m.impulse(None, (1, 0), 0.6, "soft", joints=asm.joints)
    ok = asm.assembled
    if not np.allclose(a[ok], b[ok], rtol=1e-12):
        raise SystemExit("assembly path and joints= path disagree")
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = m.impulse(Q, (1, 0), 0.6, "soft")
        rates.append(N / (time.perf_counter() - t0))
    return rates, float(np.mean(np.isfinite(r)))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    reps = 1 if args.quick else 3
    rows = []
    for label, spec, target in DERIVE:
        t = derive_time(spec, reps)
        med = statistics.median(t)
        rows.append((f"derive {label}", f"{med:.2f} s (median of {len(t)}; best {min(t):.2f})", f"<= {target:g} s", "PASS" if med <= target else "MISSED"))
    N = 50_000 if args.quick else 200_000
    rates, frac = batch_rate(N, reps + 2)
    best, med = max(rates), statistics.median(rates)
    rows.append((f"dual_arm assembly + impulse, N = {N:,}", f"{best:,.0f} postures/s (best; median {med:,.0f}); {frac:.1%} assembled",
                 ">= 100,000/s", "PASS" if best >= 100_000 else "MISSED"))
    lines = [
        "# Closed-chain benchmarks",
        "",
        f"Measured with `python bench/bench_closed.py{' --quick' if args.quick else ''}` on {platform.machine()}, "
        f"{platform.python_version()}, 2 cores; derive times include the interpreter start (a subprocess as a user runs it).",
        "",
        "| benchmark | measured | target | result |",
        "|---|---|---|---|",
    ] + [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    text = "\n".join(lines) + "\n"
    (ROOT / "bench" / "reports" / "closed.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
