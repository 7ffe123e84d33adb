"""Benchmarks of the constrained posture optimisation (runtime/optimize.py), measured side by side in one run.

    .venv/bin/python bench/bench_optimize.py            # full run (about 2 minutes), rewrites bench/reports/optimize.md
    .venv/bin/python bench/bench_optimize.py --quick    # fewer repeats, also rewrites it

1. One posture optimisation of the human arm (paper box, joint limits; one start, the problem
   built once): the public call ``PostureOptimizer.solve(..., starts=1, skip=i)`` for the 16
   Halton starts i of the global run, interleaved over rounds. Target: median <= 2 ms.
2. The 16-start global optimisation on every test problem (human arm and testbed; boxes,
   a polygon, limits overridden, tool bounds, direction tied to the tool, an internal-impulse
   bound): median wall time, and the answer against the dense brute-force grid of the tests
   (``tests/optimize/test_posture_optimizer.py: grid_optimum``). Target: <= 40 ms, at least as good as
   the grid on every problem.
3. Against ``scipy.optimize.minimize(method="SLSQP")`` with finite-difference gradients, the
   objective and the contact-point constraints evaluated through Pinocchio (``bench/urdf/human_arm.urdf``),
   from the same 16 starts IPOPT gets: time per start, success rate (converged and feasible),
   best optimum. Targets: faster per start, 100 % success against theirs, optimum at least as good.
4. A sweep of 1,000 optimisations (2 models x 5 regions x 25 directions x 4 materials), warm-started
   across neighbouring cases, on the local processes (``impulsekit.sweep.run_sweep``, one per core),
   wall time including the worker start-up; 50 cases re-solved cold (16 starts) check that the
   warm starts lose nothing. Target: <= 20 s.
5. For information: ``impulsekit paper`` wall time (a subprocess), now with the impulse-optimal
   policy, and the 31 x 81 impulse-optimal map alone.

A missed target is reported as MISSED and the exit status stays 0; a result that is wrong (an
answer worse than the brute force, a constraint violated) exits with status 1.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from harness import machine, mark  # noqa: E402,F401  (bench/harness.py; mark and machine are re-exported to the scripts that import this one)

import impulsekit as ik  # noqa: E402
from impulsekit.optimize import Box, Constraints, InternalBound, Polytope, PostureOptimizer, resolve_limits, resolve_task  # noqa: E402
from impulsekit.sweep import case_constraints, load_sweep, read_results, run_sweep  # noqa: E402
from tests.support.brute_force import grid_optimum  # noqa: E402  (the brute-force reference of the tests)

PAPER = (0.35, 0.65, -0.4, 0.4)
POLY = Polytope.from_vertices([(0.35, -0.4), (0.65, -0.4), (0.65, 0.1), (0.4, 0.3)])
# (label, model, constraints, direction, workpiece mass, grid keyword arguments)
PROBLEMS = [
    ("human arm, paper box, +x, soft", "human_arm", Constraints(region=Box(PAPER[0::2], PAPER[1::2])), "x", 0.35, {"box": PAPER}),
    ("human arm, upper half, (0.8, -0.6), hard", "human_arm", Constraints(region=Box((0.35, 0.0), (0.65, 0.4))), (0.8, -0.6), 0.7,
     {"box": (0.35, 0.65, 0.0, 0.4)}),
    ("human arm, lower half, wrist +-0.3, shoulder -2..1 rad", "human_arm",
     Constraints(region=Box((0.35, -0.4), (0.65, 0.0)), limits={"wrist": (-0.3, 0.3), "shoulder": (-2.0, 1.0)}), "x", 0.35,
     {"box": (0.35, 0.65, -0.4, 0.0), "limits_over": {"wrist": (-0.3, 0.3), "shoulder": (-2.0, 1.0)}}),
    ("human arm, paper box, direction = tool axis, tool -0.4..0.2 rad", "human_arm",
     Constraints(region=Box(PAPER[0::2], PAPER[1::2]), tool_angle=(-0.4, 0.2)), "tool", 0.35, {"box": PAPER, "tool": (-0.4, 0.2)}),
    ("human arm, polygon, hard", "human_arm", Constraints(region=POLY), "x", 0.7, {"polygon": POLY}),
    ("human arm, paper box, wrist internal force <= 0.1 N s", "human_arm",
     Constraints(region=Box(PAPER[0::2], PAPER[1::2]), internal=(InternalBound("wrist", force=0.1),)), "x", 0.35,
     {"box": PAPER, "internal": [(2, 0.1)]}),
    ("testbed, stroke box, +x, soft", "testbed", Constraints(region=Box((0.30, -0.35), (0.40, -0.2))), "x", 0.35,
     {"box": (0.30, 0.40, -0.35, -0.2)}),
    ("testbed, wide box, -y, hard, tool -1..0.5 rad", "testbed", Constraints(region=Box((0.2, -0.3), (0.5, 0.3)), tool_angle=(-1.0, 0.5)),
     (0.0, -1.0), 0.7, {"box": (0.2, 0.5, -0.3, 0.3), "tool": (-1.0, 0.5)}),
]
SLSQP_PROBLEMS = [0, 1, 2, 4]  # box / polygon regions and joint limits: what the Pinocchio objective expresses directly


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)






# ----------------------------------------------------------------------------- 1. one start


def bench_single(rounds: int) -> dict:
    model = ik.load("human_arm")
    opt = PostureOptimizer(model)
    cons = PROBLEMS[0][2]
    opt.solve(cons, starts=16)  # builds the problem
    wall, ipopt, iters = [], [], []
    for _ in range(rounds):
        for i in range(16):
            t0 = time.perf_counter()
            r = opt.solve(cons, starts=1, skip=i)
            wall.append(time.perf_counter() - t0)
            ipopt.append(r.starts[0].seconds)
            iters.append(r.starts[0].iterations)
    med = statistics.median(wall)
    out = dict(median=med, best=min(wall), p90=float(np.percentile(wall, 90)), ipopt_median=statistics.median(ipopt),
               iterations=statistics.median(iters), n=len(wall), ok=med <= 2e-3)
    log(f"  one start: median {med * 1e3:.2f} ms (IPOPT alone {out['ipopt_median'] * 1e3:.2f} ms, {out['iterations']:.0f} iterations)")
    return out


# ----------------------------------------------------------------------------- 2. 16 starts vs the grid


def bench_global(rounds: int, errors: list[str]) -> list[dict]:
    opts = {}
    rows = []
    for label, name, cons, d, mass, gk in PROBLEMS:
        opt = opts.setdefault(name, PostureOptimizer(ik.load(name)))
        model = opt.model
        res = opt.solve(cons, direction=d, workpiece_mass=mass, starts=16)
        times = []
        for _ in range(rounds):
            t0 = time.perf_counter()
            opt.solve(cons, direction=d, workpiece_mass=mass, starts=16)
            times.append(time.perf_counter() - t0)
        lim = resolve_limits(model, gk.get("limits_over"))
        t0 = time.perf_counter()
        Fg, qg, resolution = grid_optimum(model, d, mass, box=gk.get("box"), polygon=gk.get("polygon"), limits=lim, tool=gk.get("tool"),
                                          internal=gk.get("internal", ()))
        t_grid = time.perf_counter() - t0
        reached = res.success and res.impulse >= Fg - 1e-9
        within = res.success and res.impulse - Fg <= 2 * resolution + 1e-9
        if not (reached and within):
            errors.append(f"{label}: optimum {res.impulse:.9g} against the grid's {Fg:.9g} (resolution {resolution:.2g})")
        med = statistics.median(times)
        rows.append(dict(label=label, median=med, best=min(times), impulse=res.impulse, grid=Fg, resolution=resolution, reached=reached,
                         within=within, grid_s=t_grid, ok=med <= 0.040 and reached, iterations=res.iterations,
                         converged=sum(s.success for s in res.starts), optima=len(res.local_optima)))
        log(f"  16 starts, {label}: {med * 1e3:.1f} ms, F {res.impulse:.6f} vs grid {Fg:.6f}")
    return rows


# ----------------------------------------------------------------------------- 3. SLSQP over Pinocchio


def pinocchio_problem(cons: Constraints, direction, mass: float):
    import pinocchio as pin

    pm = pin.buildModelFromUrdf(str(BENCH / "urdf" / "human_arm.urdf"))
    data = pm.createData()
    fid = pm.getFrameId("saw_tip")
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    n = np.asarray(direction if not isinstance(direction, str) else (1.0, 0.0), float)
    n = n / np.linalg.norm(n)
    inv = 1.0 / mass

    def den(q):  # n^T G I*^-1 G^T n + 1/M_c, the same objective IPOPT minimises
        pin.crba(pm, data, q)
        w = pin.computeFrameJacobian(pm, data, q, fid, world)[:2].T @ n
        pin.cholesky.decompose(pm, data)
        return float(w @ pin.cholesky.solve(pm, data, w.copy())) + inv

    def contact(q):
        pin.framesForwardKinematics(pm, data, q)
        return data.oMf[fid].translation[:2].copy()

    reg = cons.region
    if isinstance(reg, Box):
        lo, hi = np.asarray(reg.lower), np.asarray(reg.upper)

        def ineq(q):
            x = contact(q)
            return np.r_[x - lo, hi - x]
    else:
        A, b = np.asarray(reg.A), np.asarray(reg.b)

        def ineq(q):
            return b - A @ contact(q)

    return den, contact, ineq


def bench_slsqp(errors: list[str]) -> list[dict]:
    from scipy.optimize import minimize

    model = ik.load("human_arm")
    opt = PostureOptimizer(model)
    rows = []
    for idx in SLSQP_PROBLEMS:
        label, _, cons, d, mass, _ = PROBLEMS[idx]
        res = opt.solve(cons, direction=d, workpiece_mass=mass, starts=16)
        totals = []
        for _ in range(5):  # the median of several calls: one call is at the mercy of the shared machine
            t0 = time.perf_counter()
            res = opt.solve(cons, direction=d, workpiece_mass=mass, starts=16)
            totals.append(time.perf_counter() - t0)
        ours_total = statistics.median(totals)
        v = resolve_task(model, cons, d, 0.6, mass, 0.0)
        bounds = [(None if not math.isfinite(a) else a, None if not math.isfinite(b) else b) for a, b in zip(v.lbx, v.ubx)]
        den, contact, ineq = pinocchio_problem(cons, d, mass)
        # the seeds our solve drew, and the starts IPOPT got from them (projected and moved downhill)
        nlp = opt.nlp(v.structure)
        p = nlp.pack(v)
        lbg, ubg = nlp.bounds_g(v)
        seeds = np.array([s.q0 for s in res.starts])
        X0, _ = nlp.project(seeds, p, lbg[: nlp.n_feas], ubg[: nlp.n_feas], v.lbx, v.ubx, descend=True)
        # the same quantity: the two objectives agree at the starts
        worst = max(abs(den(x) - 0.6 / model.impulse(x, v.direction, 0.6, mass)) for x in X0[:4])
        if worst > 1e-9:
            errors.append(f"SLSQP {label}: Pinocchio and runtime objectives disagree by {worst:.2e}")
        def run_slsqp(starts, den=den, ineq=ineq, bounds=bounds):
            out = []
            t0 = time.perf_counter()
            for x0 in starts:
                t1 = time.perf_counter()
                r = minimize(den, x0, method="SLSQP", bounds=bounds, constraints=[{"type": "ineq", "fun": ineq}],
                             options={"maxiter": 200, "ftol": 1e-12})
                dt = time.perf_counter() - t1
                feas = bool(np.all(ineq(r.x) >= -1e-6)) and all((a is None or r.x[i] >= a - 1e-9) and (b is None or r.x[i] <= b + 1e-9)
                                                               for i, (a, b) in enumerate(bounds))
                ok = bool(r.success) and feas
                out.append(dict(ok=ok, F=0.6 / r.fun if ok else -np.inf, t=dt, nit=r.nit, nfev=r.nfev))
            return out, time.perf_counter() - t0

        raw, raw_total = run_slsqp(seeds)  # (a) the Halton seeds our solve drew (it projects them itself)
        pre, pre_total = run_slsqp(X0)  # (b) the projected and descended starts IPOPT actually started from
        ours_ok = sum(s.success for s in res.starts)
        row = dict(label=label, ours_per_start=ours_total / 16, ours_ipopt_per_start=statistics.median([s.seconds for s in res.starts]),
                   ours_success=ours_ok, ours_F=res.impulse,
                   raw_per_start=raw_total / 16, raw_success=sum(r["ok"] for r in raw), raw_F=max(r["F"] for r in raw),
                   raw_nfev=statistics.median(r["nfev"] for r in raw),
                   pre_per_start=pre_total / 16, pre_success=sum(r["ok"] for r in pre), pre_F=max(r["F"] for r in pre),
                   pre_nfev=statistics.median(r["nfev"] for r in pre))
        row["ok_speed"] = row["ours_per_start"] < row["raw_per_start"]
        row["ok_success"] = ours_ok == 16
        row["ok_optimum"] = res.impulse >= max(row["raw_F"], row["pre_F"]) - 1e-9
        rows.append(row)
        log(f"  SLSQP, {label}: ours {row['ours_per_start'] * 1e3:.2f} ms/start {ours_ok}/16; SLSQP from the seeds "
            f"{row['raw_per_start'] * 1e3:.2f} ms/start {row['raw_success']}/16, from IPOPT's starts {row['pre_per_start'] * 1e3:.2f} ms/start "
            f"{row['pre_success']}/16; F {res.impulse:.6f} vs {row['raw_F']:.6f} / {row['pre_F']:.6f}")
    return rows


# ----------------------------------------------------------------------------- 4. sweep


SWEEP = """
name = "bench_1000"
materials = ["soft", "hard", 0.5, 1.0]
direction_angles_deg = { start = 0, stop = -60, count = 25 }
starts = 16
warm_starts = 2
chunk = 25
[[model]]
name = "human_arm"
[[model]]
name = "testbed"
[[region]]
name = "upper"
box = [0.35, 0.65, 0.0, 0.4]
[[region]]
name = "lower"
box = [0.35, 0.65, -0.4, 0.0]
[[region]]
name = "whole"
box = [0.35, 0.65, -0.4, 0.4]
[[region]]
name = "triangle"
polygon = [[0.35, -0.4], [0.65, -0.4], [0.5, 0.0]]
[[region]]
name = "pinned"
point = [0.4, -0.25]
"""


def bench_sweep(errors: list[str]) -> dict:
    with tempfile.TemporaryDirectory(prefix="impulsekit-sweep-") as tmp:
        f = Path(tmp) / "bench.toml"
        f.write_text(SWEEP)
        sw = load_sweep(f)
        cases = sw.cases()
        t0 = time.perf_counter()
        summary = run_sweep(sw, Path(tmp) / "bench.jsonl")
        wall = time.perf_counter() - t0
        res = read_results(Path(tmp) / "bench.jsonl")
    # warm starts lose nothing: 50 cases re-solved cold with 16 starts
    rng = np.random.default_rng(3)
    pick = rng.choice(len(cases), 50, replace=False)
    opts = {}
    worse = 0
    for i in pick:
        c = cases[i]
        opt = opts.setdefault(c["model"], PostureOptimizer(ik.load(c["model"])))
        cold = opt.solve(case_constraints(c), direction=c["direction"], workpiece_mass=c["material"], speed=c["speed"], starts=16)
        got = res[c["key"]]["result"]
        if cold.success and not (got["success"] and got["impulse"] >= cold.impulse * (1 - 1e-7)):
            worse += 1
    warm = sum(1 for r in res.values() if r["result"].get("warm_started"))
    out = dict(cases=len(cases), wall=wall, statuses=summary.statuses, warm=warm, checked=len(pick), worse=worse, workers=os.cpu_count(),
               ok=wall <= 20.0 and summary.ran == len(cases))
    if worse:
        errors.append(f"sweep: {worse} of {len(pick)} warm-started cases worse than a cold 16-start solve")
    log(f"  sweep: {len(cases)} cases in {wall:.1f} s ({summary.by_status_text()}), {warm} warm-started; {worse}/{len(pick)} worse than cold")
    return out


# ----------------------------------------------------------------------------- 5. paper


def bench_paper() -> dict:
    from impulsekit.analysis import grid, impulse_map

    with tempfile.TemporaryDirectory(prefix="impulsekit-paper-") as tmp:
        exe = Path(sys.executable).with_name("impulsekit")
        cmd = [str(exe)] if exe.is_file() else [sys.executable, "-m", "impulsekit.cli"]
        t0 = time.perf_counter()
        proc = subprocess.run([*cmd, "paper", "--out", tmp], cwd=ROOT, capture_output=True, text=True)
        wall = time.perf_counter() - t0
    model = ik.load("human_arm")
    t0 = time.perf_counter()
    mp = impulse_map(model, grid(0.35, 0.65, 0.01), grid(-0.4, 0.4, 0.01), "impulse_optimal", workpiece_mass="soft")
    t_map = time.perf_counter() - t0
    out = dict(wall=wall, ok=proc.returncode == 0 and wall <= 60, map_s=t_map, reachable=float(mp.reachable.mean()), rc=proc.returncode)
    log(f"  paper: {wall:.1f} s; impulse-optimal map 31 x 81 in {t_map:.1f} s")
    return out


# ----------------------------------------------------------------------------- report


def render(args, mach: str, elapsed: float, single: dict, glob: list[dict], slsqp: list[dict], sweep: dict, paper: dict, errors) -> str:
    import casadi as ca
    import pinocchio
    import scipy

    cmd = ".venv/bin/python bench/bench_optimize.py" + (" --quick" if args.quick else "")
    L = ["# Benchmarks of the constrained posture optimisation", ""]
    L += ["Generated by `bench/bench_optimize.py` (do not edit by hand). Reproduce from the repository root with", "", "```",
          ".venv/bin/python bench/bench_optimize.py          # full run, rewrites this file",
          ".venv/bin/python bench/bench_optimize.py --quick  # fewer repeats", "```", ""]
    L.append(f"This file: `{cmd}`, {time.strftime('%Y-%m-%d %H:%M:%S')}, whole run {elapsed:.0f} s.")
    L.append("")
    L.append(f"- Machine: {mach}.")
    L.append(f"- Software: Python {platform.python_version()}, casadi {ca.__version__} (IPOPT, MUMPS), numpy {np.__version__}, "
             f"scipy {scipy.__version__}, pinocchio {pinocchio.__version__}.")
    L.append("- The machine is shared: timings move by +-30 % between runs; medians are reported, best in parentheses.")
    L.append("")
    L.append("## Summary")
    L.append("")
    L.append("| # | benchmark | measured | target | result |")
    L.append("|---|---|---|---|---|")
    L.append(f"| 1 | one posture optimisation, human arm, one start, built once | {single['median'] * 1e3:.2f} ms median "
             f"(best {single['best'] * 1e3:.2f}; IPOPT alone {single['ipopt_median'] * 1e3:.2f}) | <= 2 ms | {mark(single['ok'])} |")
    worst = max(glob, key=lambda r: r["median"])
    reached = sum(r["reached"] and r["within"] for r in glob)
    L.append(f"| 2 | 16-start global optimisation, slowest of {len(glob)} problems | {worst['median'] * 1e3:.1f} ms median | <= 40 ms | "
             f"{mark(all(r['median'] <= 0.040 for r in glob))} |")
    L.append(f"| 2 | ... reaching the brute-force grid optimum | {reached} of {len(glob)} problems | every problem | {mark(reached == len(glob))} |")
    sp = all(r["ok_speed"] for r in slsqp)
    ss = all(r["ok_success"] for r in slsqp)
    so = all(r["ok_optimum"] for r in slsqp)
    ratio = statistics.median(r["raw_per_start"] / r["ours_per_start"] for r in slsqp)
    L.append(f"| 3 | per start vs SLSQP + FD over Pinocchio, same seeds ({len(slsqp)} problems) | {ratio:.1f}x faster (median of problems) | "
             f"faster on every problem | {mark(sp)} |")
    L.append(f"| 3 | success rate, ours vs SLSQP (same seeds) | {sum(r['ours_success'] for r in slsqp)}/{16 * len(slsqp)} vs "
             f"{sum(r['raw_success'] for r in slsqp)}/{16 * len(slsqp)} | 100 % | {mark(ss)} |")
    L.append(f"| 3 | optimum at least as good as SLSQP's best | {sum(r['ok_optimum'] for r in slsqp)} of {len(slsqp)} problems | every problem | {mark(so)} |")
    L.append(f"| 4 | sweep of {sweep['cases']:,} optimisations, {sweep['workers']} local processes | {sweep['wall']:.1f} s | <= 20 s | {mark(sweep['ok'])} |")
    L.append(f"| 5 | `impulsekit paper` (information; with the impulse-optimal policy) | {paper['wall']:.1f} s | under a minute | {mark(paper['ok'])} |")
    L.append("")
    if errors:
        L.append("**Errors (wrong results):** " + "; ".join(errors))
        L.append("")
    L.append("## 1. One posture optimisation")
    L.append("")
    L.append("`PostureOptimizer(ik.load(\"human_arm\")).solve(Constraints(region=Box((0.35, -0.4), (0.65, 0.4))), starts=1, skip=i)`")
    L.append(f"for the 16 Halton starts i = 0..15 of the global run, {single['n'] // 16} rounds interleaved ({single['n']} calls); the problem")
    L.append("is built before the timing (its first solve). The whole public call: validation, the batched projection and descent of the")
    L.append("start, the IPOPT solve (exact Hessian), the result with active constraints and multipliers. Direction +x, 0.6 m/s, soft (0.35 kg).")
    L.append("")
    L.append("| measure | value |")
    L.append("|---|---|")
    L.append(f"| median wall time per call | {single['median'] * 1e3:.2f} ms |")
    L.append(f"| best / 90th percentile | {single['best'] * 1e3:.2f} / {single['p90'] * 1e3:.2f} ms |")
    L.append(f"| IPOPT alone (inside the call), median | {single['ipopt_median'] * 1e3:.2f} ms |")
    L.append(f"| IPOPT iterations, median | {single['iterations']:.0f} |")
    L.append("")
    L.append("## 2. 16-start global optimisation against the brute-force grid")
    L.append("")
    L.append("`solve(constraints, starts=16)`, median of the rounds. The grid is the tests' reference: every shape (elbow x wrist,")
    L.append("100 x 90 points) with the first joint swept over 360 values by rotating the contact point and the direction (the arm is")
    L.append("the same arm rotated), the same constraints applied to every grid posture; `resolution` is the largest change of F_imp")
    L.append("to a grid neighbour of the grid's best posture. Reached: optimum >= grid optimum - 1e-9 N s, and no more than twice the")
    L.append("resolution above it.")
    L.append("")
    L.append("| problem | median | best | F_imp (ours) | F_imp (grid) | resolution | reached | converged starts | local optima | IPOPT iterations |")
    L.append("|---|---|---|---|---|---|---|---|---|---|")
    for r in glob:
        L.append(f"| {r['label']} | {r['median'] * 1e3:.1f} ms | {r['best'] * 1e3:.1f} ms | {r['impulse']:.6f} | {r['grid']:.6f} | "
                 f"{r['resolution']:.1e} | {'yes' if r['reached'] and r['within'] else '**no**'} | {r['converged']}/16 | {r['optima']} | {r['iterations']} |")
    L.append("")
    L.append("## 3. Against SLSQP with finite-difference gradients")
    L.append("")
    L.append("`scipy.optimize.minimize(den, x0, method=\"SLSQP\", bounds=joint limits, constraints=[contact point in the region],")
    L.append("options={\"maxiter\": 200, \"ftol\": 1e-12})` with `jac` not given (scipy's 2-point finite differences); `den` is the")
    L.append("same objective IPOPT minimises, n^T G I*^-1 G^T n + 1/M_c, and the region constraint uses the same contact point, both")
    L.append("computed through **Pinocchio** (`crba`, `computeFrameJacobian(LOCAL_WORLD_ALIGNED)`, Cholesky; `framesForwardKinematics`) on")
    L.append("`bench/urdf/human_arm.urdf`; the two objectives agree to 1e-9 at the starts (checked). Success: the solver reports success")
    L.append("and the answer satisfies the bounds and the region (1e-6). Ours per start: the whole 16-start `solve` call / 16 (seed")
    L.append("selection, projection, descent, IPOPT, result). Two sets of starts for SLSQP:")
    L.append("")
    L.append("- **same seeds** (the targets): the 16 Halton points our `solve` drew, as they are -- our method projects them onto the")
    L.append("  feasible set and moves them downhill before IPOPT; SLSQP starts from them directly;")
    L.append("- **IPOPT's starts** (for information): the projected and descended points IPOPT itself started from, given to SLSQP too.")
    L.append("")
    L.append("| problem | ours per start | (IPOPT alone) | ours success | SLSQP per start, same seeds | success | fun. evals | SLSQP per start, IPOPT's starts | success | fun. evals | F_imp ours | best F_imp SLSQP (seeds / IPOPT's starts) |")
    L.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in slsqp:
        L.append(f"| {r['label']} | {r['ours_per_start'] * 1e3:.2f} ms | ({r['ours_ipopt_per_start'] * 1e3:.2f} ms) | {r['ours_success']}/16 | "
                 f"{r['raw_per_start'] * 1e3:.2f} ms | {r['raw_success']}/16 | {r['raw_nfev']:.0f} | {r['pre_per_start'] * 1e3:.2f} ms | "
                 f"{r['pre_success']}/16 | {r['pre_nfev']:.0f} | {r['ours_F']:.6f} | {r['raw_F']:.6f} / {r['pre_F']:.6f} |")
    L.append("")
    L.append("## 4. Sweep of 1,000 optimisations")
    L.append("")
    L.append("`run_sweep` (what `impulsekit sweep` runs) over human arm and testbed x 5 regions (upper, lower, whole paper box, a")
    L.append("triangle, a pinned point) x 25 directions (0 to -60 deg) x 4 materials (0.35, 0.7, 0.5, 1 kg), in chunks of 25")
    L.append("neighbouring cases: the first of a chunk from 16 Halton starts, each next one from the distinct local optima of the case")
    L.append(f"before (up to 4) plus 2 fresh starts. Local processes (spawned), {sweep['workers']} of them; the wall time includes their start-up,")
    L.append("the JSON-lines writes and the CSV table.")
    L.append("")
    L.append("| measure | value |")
    L.append("|---|---|")
    L.append(f"| cases | {sweep['cases']:,} ({', '.join(f'{k} {v}' for k, v in sweep['statuses'].items())}) |")
    L.append(f"| wall time | {sweep['wall']:.1f} s ({sweep['wall'] / sweep['cases'] * 1e3:.1f} ms per case) |")
    L.append(f"| warm-started cases | {sweep['warm']} |")
    L.append(f"| cold 16-start re-solves of {sweep['checked']} random cases better than the sweep's answer | {sweep['worse']} |")
    L.append("")
    L.append("## 5. `impulsekit paper`")
    L.append("")
    L.append(f"`impulsekit paper --out TMPDIR` as a subprocess: {paper['wall']:.1f} s (exit status {paper['rc']}), with the three posture")
    L.append("policies straight_wrist, horizontal_tool and impulse_optimal. The impulse-optimal map of the human arm over the paper's")
    L.append(f"31 x 81 grid alone: {paper['map_s']:.1f} s ({paper['map_s'] / 2511 * 1e3:.2f} ms per point; {paper['reachable']:.0%} reachable): 24 screening")
    L.append("seeds per point projected and moved downhill in one batched casadi call, candidates carried between neighbouring points,")
    L.append("IPOPT polishing the best (and any other basin within 25 % of it); the map is solved once for both materials.")
    L.append("")
    return "\n".join(L)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="fewer repeats")
    p.add_argument("--readme", default=str(BENCH / "reports" / "optimize.md"))
    p.add_argument("--no-readme", action="store_true")
    args = p.parse_args(argv)
    rounds_single, rounds_global = (5, 5) if args.quick else (25, 15)
    t0 = time.perf_counter()
    mach = machine()
    errors: list[str] = []
    log("1. one posture optimisation")
    single = bench_single(rounds_single)
    log("2. 16-start global optimisation vs the brute-force grid")
    glob = bench_global(rounds_global, errors)
    log("3. SLSQP over Pinocchio")
    slsqp = bench_slsqp(errors)
    log("4. sweep of 1,000 optimisations")
    sweep = bench_sweep(errors)
    log("5. impulsekit paper")
    paper = bench_paper()
    elapsed = time.perf_counter() - t0
    text = render(args, mach, elapsed, single, glob, slsqp, sweep, paper, errors)
    summary = text.split("## Summary")[1].split("## 1.")[0]
    print(summary.strip())
    if not args.no_readme:
        Path(args.readme).write_text(text + "\n")
        log(f"wrote {args.readme}")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
