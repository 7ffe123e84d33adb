"""Benchmarks of parametric models and design optimisation, measured in one run; writes bench/reports/design.md.

    .venv/bin/python bench/bench_design.py [--quick]

1. Derive of the parametric human arm (bench/specs/human_arm_6p.toml: three lengths and three
   masses as parameters) against the numeric one (modeling/specs/human_arm.toml), in-process,
   alternated, median of the repeats: target ratio <= 1.5.
2. The two-length design example (examples/human_arm_design.toml, the paper's
   test workspace as 4 x 5 cell centres, upper + fore <= 0.59 m): IPOPT with exact derivatives
   (casadi) against scipy's SLSQP on the same NLP with finite-difference gradients, one start
   each from the same point (the defaults and the existing optimiser's postures): target <= 5 s.
3. A 10-parameter problem over 50 workspace points (bench/specs/human_arm_10p.toml: lengths,
   densities, centres of mass and the shoulder height; length and mass budgets): the same pair,
   target <= 60 s for IPOPT.

Each design row reports the objective both reached (SLSQP may stop early or fail: said so; stopped at
its iteration limit, its time is a lower bound of what it needs).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

ROOT = Path(__file__).resolve().parents[1]
for p in (ROOT, ROOT / "bench"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

import harness  # noqa: E402

import impulsekit as ik  # noqa: E402
from impulsekit.design import DesignProblem  # noqa: E402
from impulsekit.design.posture import Impact  # noqa: E402
from impulsekit.modeling.derive import derive  # noqa: E402
from impulsekit.modeling.spec import load_spec  # noqa: E402

REPORT = ROOT / "bench" / "reports" / "design.md"


def cells(x0, x1, nx, y0, y1, ny):
    step = lambda a, b, n: [a + (b - a) * (k + 0.5) / n for k in range(n)]  # noqa: E731
    return [[x, y] for x in step(x0, x1, nx) for y in step(y0, y1, ny)]


def derive_times(repeats: int) -> tuple[list[float], list[float]]:
    num, par = [], []
    specs = (load_spec(ROOT / "modeling/specs/human_arm.toml"), load_spec(ROOT / "bench/specs/human_arm_6p.toml"))
    for spec in specs:  # warm-up: imports and sympy's caches, not timed
        with tempfile.TemporaryDirectory() as tmp:
            derive(spec, Path(tmp) / spec.name)
    for _ in range(repeats):
        for spec, out in zip(specs, (num, par)):
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                derive(spec, Path(tmp) / spec.name)
                out.append(time.perf_counter() - t0)
    return num, par


def slsqp(prob: DesignProblem, x0: np.ndarray, maxiter: int) -> tuple[float, float, str]:
    """The same NLP through SLSQP, gradients by finite differences (scipy's default): (seconds, mean impulse, status)."""
    eq = prob.lbg == prob.ubg
    lo_i = ~eq & np.isfinite(prob.lbg)
    hi_i = ~eq & np.isfinite(prob.ubg)

    def g(x):
        return np.asarray(prob.evaluate(x)[2], float).ravel()

    cons = [{"type": "eq", "fun": lambda x: g(x)[eq] - prob.lbg[eq]},
            {"type": "ineq", "fun": lambda x: np.concatenate([g(x)[lo_i] - prob.lbg[lo_i], prob.ubg[hi_i] - g(x)[hi_i]])}]
    bounds = [(None if not math.isfinite(a) else a, None if not math.isfinite(b) else b) for a, b in zip(prob.lbx, prob.ubx)]
    t0 = time.perf_counter()
    r = minimize(lambda x: -float(prob.evaluate(x)[0]), x0, method="SLSQP", bounds=bounds, constraints=cons,
                 options={"maxiter": maxiter, "ftol": 1e-10})
    dt = time.perf_counter() - t0
    viol = max(float(np.abs(g(r.x)[eq] - prob.lbg[eq]).max(initial=0.0)), 0.0)
    status = ("converged" if r.success else f"stopped: {r.message}") + f", max task-point violation {viol:.1e} m"
    return dt, -float(r.fun), status


def design_row(name: str, prob: DesignProblem, target: float, maxiter: int) -> list[str]:
    t0 = time.perf_counter()
    Q0 = prob.posture_starts(np.array(prob.model.parameters.defaults))
    t_start = time.perf_counter() - t0
    x0 = np.concatenate([np.array(prob.model.parameters.defaults), Q0.ravel()])
    t0 = time.perf_counter()
    res = prob.solve(1, postures=Q0)
    t_ipopt = time.perf_counter() - t0
    t_sl, f_sl, status = slsqp(prob, x0, maxiter)
    total = t_start + t_ipopt
    return [f"| {name} | {len(prob.points)} | {prob.n_p} | {t_start:.2f} + {t_ipopt:.2f} = {total:.2f} s | {res.objective:.6f} | "
            f"{t_sl:.2f} s | {f_sl:.6f} ({status}) | {t_sl / t_ipopt:.1f}x / {t_sl / total:.1f}x | {total:.2f} <= {target:g} s {harness.mark(total <= target)} |"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    args = ap.parse_args()
    lines = ["# Parametric models and design", "", f"Machine: {harness.machine()}", "",
             "Command: `.venv/bin/python bench/bench_design.py`" + (" (--quick)" if args.quick else ""), ""]
    num, par = derive_times(2 if args.quick else 5)
    ratio = statistics.median(par) / statistics.median(num)
    lines += ["## Derive: parametric (6 parameters) against numeric", "",
              "| model | median derive | repeats |", "|---|---|---|",
              f"| human_arm (numeric) | {statistics.median(num):.3f} s | {len(num)} |",
              f"| human_arm_6p (3 lengths, 3 masses as p) | {statistics.median(par):.3f} s | {len(par)} |", "",
              f"Ratio {ratio:.2f} (target <= 1.5) {harness.mark(ratio <= 1.5)}", "",
              "A parametric model keeps the LDL^T form of the impulse functions: derive does not build and count the "
              "articulated-body forms the numeric model chooses between (they read the spec's numbers in floats).", ""]
    with tempfile.TemporaryDirectory() as tmp:
        two = ik.load(derive(load_spec(ROOT / "examples/human_arm_design.toml"), Path(tmp) / "two"))
        ten = ik.load(derive(load_spec(ROOT / "bench/specs/human_arm_10p.toml"), Path(tmp) / "ten"))
        # warm-up, not timed: the optimiser's import and first NLP build
        DesignProblem(two, [[0.5, -0.3]], Impact.of(two)).posture_starts(np.array(two.parameters.defaults))
        rows = ["## Design: IPOPT (exact derivatives) against SLSQP (finite differences), one start each from the same point", "",
                "| problem | points | parameters | ours: posture starts + IPOPT | mean F (N s) | SLSQP-FD | its mean F | SLSQP-FD time / IPOPT's / our total | target |",
                "|---|---|---|---|---|---|---|---|---|"]
        rows += design_row("human_arm_design, paper workspace, upper + fore <= 0.59", DesignProblem(
            two, cells(0.35, 0.65, 4, -0.4, 0.4, 5), Impact.of(two), budgets=["upper + fore <= 0.59"]), 5.0, 300)
        rows += design_row("human_arm_10p, 5 x 10 points, length and mass budgets", DesignProblem(
            ten, cells(0.35, 0.65, 5, -0.4, 0.4, 10), Impact.of(ten), budgets=["upper + fore + hand <= 1.09", "total_mass <= 5.074"]),
            60.0, 60 if args.quick else 100)
    lines += rows + ["", "Not measured here: the parametric 7-joint arm's impulse in C against the numeric one's (the issue's "
                     "1.3x target); the parametric C takes p as one more input array of the same generated code."]
    REPORT.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
