"""The stroke OCP's solve time against the same OCP written directly with casadi Opti, side by side in one run.

    .venv/bin/python bench/bench_trajectory.py          # rewrites bench/reports/trajectory.md
    .venv/bin/python bench/bench_trajectory.py --quick  # one round, prints only

Human arm, 40 knots, x 0.40..0.65 m, soft material, the spec's limits, objective "total".

1. cold: ``TrajectoryOptimizer(human_arm).solve(height=-0.3, knots=40)`` on a new optimiser
   (building the NLP, the constant-speed comparison, the start and the solve), target < 1 s;
   against ``OptiStroke`` (bench/opti_trajectory.py): building the Opti problem and solving it
   from the same start (the start's computation not counted for Opti).
2. re-solve: the built problem at other heights (-0.32, -0.28, -0.35, -0.31, -0.29), each from the
   previous answer, primal and dual, target < 0.2 s; against Opti re-solving with
   ``set_value`` and ``set_initial`` of the previous primal and dual answer.
Rounds interleave the two; medians are reported. Both must reach the same optimum.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for p in (ROOT, ROOT / "bench"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402
from opti_trajectory import OptiStroke  # noqa: E402

import impulsekit as ik  # noqa: E402
from impulsekit.optimize import TrajectoryOptimizer  # noqa: E402
from impulsekit.optimize.constant_speed import best_constant_speed, trapezoid_weights  # noqa: E402
from impulsekit.optimize.torque import ActuatorLimits  # noqa: E402

LINE, K, H0 = (0.40, 0.65), 40, -0.3
HEIGHTS = (-0.32, -0.28, -0.35, -0.31, -0.29)


def start(model, xk, h, lim):
    """The constant-speed start impulsekit uses (policy postures at 0.95 of the largest feasible speed, at most 1 m/s)."""
    base = best_constant_speed(model, xk, [h], lim)
    v = min(base.max_speed, 1.0) * 0.95
    s = base.at_speed(v)
    return np.full(K - 1, (LINE[1] - LINE[0]) / (K - 1) / v), s.q, s.qd, s.qdd, np.clip(s.tau, -lim.effort, lim.effort)


def one_round(m, xk, lim, z0):
    t = time.perf_counter()
    opt = TrajectoryOptimizer(m)
    r = opt.solve(x=LINE, height=H0, knots=K)
    ours_cold = time.perf_counter() - t
    t = time.perf_counter()
    ref = OptiStroke(m, xk, lim.effort, lim.velocity)
    ref_val, ref_it = ref.solve(H0, *z0)
    opti_cold = time.perf_counter() - t
    mean = lambda res: float(trapezoid_weights(K) @ res.impulse)  # noqa: E731  (the objective: F_imp per chip, trapezoid over the knots)
    ours_w, opti_w, agree, agree_w = [], [], abs(mean(r) - ref_val) / ref_val, []
    for h in HEIGHTS:
        t = time.perf_counter()
        r2 = opt.solve(x=LINE, height=h, knots=K, compare=False)
        ours_w.append(time.perf_counter() - t)
        t = time.perf_counter()
        v2, _ = ref.solve(h, *z0, warm=True)
        opti_w.append(time.perf_counter() - t)
        agree_w.append((mean(r2) - v2) / v2)
    return {"ours_cold": ours_cold, "opti_cold": opti_cold, "ours_warm": statistics.median(ours_w), "opti_warm": statistics.median(opti_w),
            "iters": (r.iterations, ref_it, r2.iterations), "agree": agree, "agree_w": agree_w, "status": (r.status, r2.status)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    load0 = os.getloadavg()
    t_all = time.perf_counter()
    m = ik.load("human_arm")
    xk = np.linspace(*LINE, K)
    lim = ActuatorLimits.from_model(m)
    z0 = start(m, xk, H0, lim)
    rounds = [one_round(m, xk, lim, z0) for _ in range(1 if args.quick else args.rounds)]
    med = {k: statistics.median(r[k] for r in rounds) for k in ("ours_cold", "opti_cold", "ours_warm", "opti_warm")}
    best = {k: min(r[k] for r in rounds) for k in med}
    agree = max(r["agree"] for r in rounds)
    aw = np.array([r["agree_w"] for r in rounds])
    it = rounds[0]["iters"]
    rows = [
        ("cold: build + compare + start + solve (Opti: build + solve)", "ours_cold", "opti_cold", 1.0),
        ("re-solve at another height, from the previous answer", "ours_warm", "opti_warm", 0.2),
    ]
    lines = ["| measure | impulsekit | casadi Opti | Opti / impulsekit | target | result |", "|---|---|---|---|---|---|"]
    for label, a, b, target in rows:
        ok = "PASS" if med[a] < target else "**MISSED**"
        lines.append(f"| {label} | {med[a]:.3f} s (best {best[a]:.3f}) | {med[b]:.3f} s (best {best[b]:.3f}) | {med[b] / med[a]:.1f}x | "
                     f"< {target:g} s | {ok} |")
    lines.append(f"\nIterations (first round): impulsekit cold {it[0]}, Opti cold {it[1]}, impulsekit re-solve {it[2]}. "
                 f"Same start, same problem: the cold optima (F_imp per chip, trapezoid over the knots) differ by at most {agree:.1e} "
                 f"(relative). Re-solves (impulsekit - Opti) / Opti per height {', '.join(map(str, HEIGHTS))}: "
                 f"{', '.join(f'{v:+.1e}' for v in np.median(aw, axis=0))} (median over rounds; each starts from its own previous answer, "
                 f"and the problem has several local optima). "
                 f"Status: {rounds[0]['status']}.")
    whole = time.perf_counter() - t_all
    table = "\n".join(lines)
    print(table)
    if args.quick:
        return
    cpu = next((ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines() if ln.startswith("model name")), "?")
    text = f"""# Benchmark of the stroke OCP (issue 15)

Generated by `bench/bench_trajectory.py` (do not edit by hand). Reproduce from the repository root with

```
.venv/bin/python bench/bench_trajectory.py           # {args.rounds} rounds, rewrites this file
.venv/bin/python bench/bench_trajectory.py --quick   # one round, prints only
```

This file: {time.strftime('%Y-%m-%d %H:%M:%S')}, whole run {whole:.0f} s, {len(rounds)} rounds (the two interleaved), medians.

- Machine: {cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, load average at start {load0[0]:.2f}, {load0[1]:.2f}, {load0[2]:.2f}
  (the machine is shared: timings move by tens of per cent between runs; the ratios move less).
- Software: Python {platform.python_version()}, casadi {ca.__version__} (IPOPT, MUMPS), numpy {np.__version__}.
- Problem: human arm, {K} knots, x {LINE[0]}..{LINE[1]} m at y = {H0} m (re-solves at {', '.join(map(str, HEIGHTS))}), soft (0.35 kg),
  the spec's effort and velocity limits, objective "total", exact Hessian.

{table}

How impulsekit gets there (`impulsekit.optimize.trajectory`): one knot's rows (line, torque, speed,
F_imp) and one segment's spline rows are SX functions, mapped over the knots in MX, so casadi
derives each once instead of expanding K copies (an all-SX build took 0.7 s of a 1.5 s cold solve);
the constant-speed comparison and start need one batched inverse kinematics (knots and their
neighbours at once) and rescale it to any speed without new IK; a re-solve starts from the previous
answer's primal and dual values with IPOPT's `warm_start_init_point` (a solver built once, on the
first re-solve) and falls back to the constant-speed start if that fails. The Opti reference calls
the generated functions per knot (MX call nodes) and re-solves with the same IPOPT options as its
first solve, started from the previous primal and dual answer (Opti's own `set_initial`).
"""
    (ROOT / "bench" / "reports" / "trajectory.md").write_text(text)
    print("wrote bench/reports/trajectory.md")


if __name__ == "__main__":
    main()
