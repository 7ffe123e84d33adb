"""Per-start cost of the posture NLP against IPOPT's own time, and the cost of solve_points' polishes, side by side in one run.

    .venv/bin/python bench/bench_nlp.py                    # rewrites bench/reports/nlp.md (a few minutes)
    .venv/bin/python bench/bench_nlp.py --quick            # fewer rounds
    .venv/bin/python bench/bench_nlp.py --before REV       # also the code of git revision REV (default 922e66e)

For two problems (the bundled planar human arm in the paper's box, and a spatial UR5-like arm
derived from ``bench/urdf/ur5_like.urdf`` into a temporary folder, contact in a box), each of the
16 Halton starts ``skip = 0..15`` is solved, interleaved over rounds, as:

1. **ours, one start**: the public call ``PostureOptimizer(model).solve(constraints, starts=1, skip=i)``
   with the default options (validation, seeds, projection, IPOPT, the answer; the analysis
   around it is computed when first read);
2. **IPOPT's own time**: the same NLP (the optimiser's own casadi nlpsol, with ``record_time``)
   solved from the posture our IPOPT started from (``StartResult.x0``) right after, casadi's
   ``t_proc_total`` / ``t_wall_total``; it must take the same iterations to the same answer.
   Start by start, each variant timed (1; 1 followed by ``to_dict()`` of the result, every field
   read; the floor: projection, IPOPT, status) is followed by 2, and the ratio of each is taken
   against the 2 that followed it;
3. **direct nlpsol, same start** (a pass of its own after those): the same NLP built here with ``casadi.nlpsol`` straight from the
   model's generated ``impulse`` and ``contact_position`` functions (objective n^T G I*^-1 G^T n,
   rows the contact point, bounds the joint limits; the same IPOPT options) and timed around
   ``solver(...)`` alone, from the same start;
4. **direct nlpsol, raw seed**: the same from the Halton point itself (no projection): the
   iterations the projection saves;
5. **ours, 16 starts**: ``solve(constraints, starts=16)`` per start (the batched projection and
   screening descent, 16 IPOPT solves, one result).

**Polishes**: the impulse-optimal posture policy (``impulsekit.optimize.policy``, as ``impulsekit
paper`` runs it) on a grid of the human arm's workspace (``solve_points``: screening, then IPOPT
polishes per point), CPU time, IPOPT iterations and polishes, and the answers compared between
the two codes.

The machine is shared with other jobs: every time is a median, reported both as wall time and
as the thread's CPU time (``time.thread_time``, which a preempted process does not accrue);
ratios are taken within one round, then their median.  ``--before REV`` runs the same public
calls on that revision's code (exported with ``git archive`` into a temporary folder) in
alternation with this tree's, in separate processes.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "reports" / "nlp.md"
DEFAULT_BEFORE = "922e66e"
PLANAR = ("human_arm", ((0.35, -0.4), (0.65, 0.4)))
SPATIAL_BOX = ((0.3, -0.3, 0.1), (0.6, 0.3, 0.5))
GRID = ((0.3, 0.66), (-0.45, 0.41), 0.02)  # x range, y range, step (m): the human arm's paper grid at twice its step


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


# ----------------------------------------------------------------------------- the worker


def _direct_solver(model, box, options):
    """The posture NLP built directly with casadi nlpsol from the model's generated functions."""
    import casadi as ca

    N, m = model.n_joints, model.task_dim
    q = ca.SX.sym("q", N)
    n = [1.0] + [0.0] * (m - 1)
    _, mob = model.function("impulse")(q, n, 0.6, 0.0, 1.0 / 0.35)
    x = model.function("contact_position")(q)
    solver = ca.nlpsol("direct", "ipopt", {"x": q, "f": mob, "g": x}, {**options, "record_time": True})
    lim = [tuple(map(float, r)) for r in model.joint_limits]
    # a revolute joint whose range covers a full turn is unbounded (as the optimiser states)
    types = model.all_joint_types
    lbx = [-math.inf if t == "revolute" and hi - lo >= 2 * math.pi - 1e-9 else lo for (lo, hi), t in zip(lim, types)]
    ubx = [math.inf if t == "revolute" and hi - lo >= 2 * math.pi - 1e-9 else hi for (lo, hi), t in zip(lim, types)]
    return solver, dict(lbx=lbx, ubx=ubx, lbg=list(box[0]), ubg=list(box[1]))


def _timed(f, *a, **kw):
    w, c = time.perf_counter(), time.thread_time()
    r = f(*a, **kw)
    return r, time.perf_counter() - w, time.thread_time() - c


def _solve_read(opt, cons, skip):
    """One start, then every field of its result read."""
    return opt.solve(cons, starts=1, skip=skip).to_dict()


def _floor(task, seed):
    """What any one-start solve must do: project its seed (the Halton point our solve started from), IPOPT through its buffer
    from there, read its status (stats)."""
    nlp, v = task.nlp, task.values
    X, _ = nlp.project(seed, task.p, task.lo_f, task.hi_f, v.lbx, v.ubx)
    nlp.solve_buffered(X[0], *task.fixed.inputs, None, None)
    return nlp.solve_buffered.stats()["return_status"]


def _floor_ipopt(task, x0):
    """IPOPT through the optimiser's buffer from a given start, and its status (stats): the floor without the projection."""
    task.nlp.solve_buffered(x0, *task.fixed.inputs, None, None)
    return task.nlp.solve_buffered.stats()["return_status"]


def _own_solver(opt, cons):
    """The optimiser's own nlpsol of this task (built with record_time) and its inputs but x0."""
    from impulsekit.optimize.task import resolve_task

    v = resolve_task(opt.model, cons)
    nlp = opt.nlp(v.structure)
    lbg, ubg = nlp.bounds_g(v)
    return nlp.solver, dict(p=nlp.pack(v), lbx=v.lbx, ubx=v.ubx, lbg=lbg, ubg=ubg)


def worker(models: dict, rounds: int, direct: bool) -> dict:
    """Measure every problem with the importable impulsekit; returns the raw samples."""
    import numpy as np

    import impulsekit as ik
    from impulsekit.optimize import Box, Constraints, PostureOptimizer
    from impulsekit.optimize.settings import IPOPT_OPTIONS

    out = {}
    for label, (where, box) in models.items():
        model = ik.load(where)
        cons = Constraints(region=Box(*box))
        opt = PostureOptimizer(model)  # as a user runs it
        opt.solve(cons, starts=16)  # builds the problem
        own = PostureOptimizer(model, {"record_time": True})
        own_solver, own_args = _own_solver(own, cons)
        ds, dargs = _direct_solver(model, box, IPOPT_OPTIONS) if direct else (None, None)
        S = {k: [] for k in ("wall", "cpu", "ipopt_wall", "ipopt_cpu", "own_call_cpu", "own_iters", "iters", "direct_wall", "direct_cpu",
                             "direct_ipopt_wall", "direct_ipopt_cpu", "direct_iters", "raw_wall", "raw_cpu", "raw_iters", "agree", "agree_f",
                             "same_path", "own_agree", "batch_wall", "batch_cpu", "batch_iters", "read_cpu", "read_ipopt_cpu",
                             "floor_cpu", "floor_ipopt_cpu", "bare_cpu", "bare_ipopt_cpu")}
        period = np.array([2 * math.pi if t == "revolute" else math.inf for t in model.all_joint_types])

        def dist(a, b, period=period):
            dq = np.abs(np.asarray(a).ravel() - b)
            return float(np.max(np.where(np.isfinite(period), np.abs((dq + period / 2) % np.where(np.isfinite(period), period, 1.0) - period / 2), dq)))

        task = opt._task(cons, "x", 0.6, "soft", 0.0) if direct else None  # this tree's internals, for the floor
        for i in range(16):  # every solver used once from every start before the timings: none is timed on its first calls
            s0 = opt.solve(cons, starts=1, skip=i).starts[0]
            own_solver(x0=s0.x0, **own_args)
            if ds is not None:
                ds(x0=s0.x0, **dargs)
                ds(x0=s0.q0, **dargs)
        for _ in range(rounds):
            X = []
            for i in range(16):  # start by start: each variant, then IPOPT alone on our own NLP from the same start (so each follows IPOPT)
                r, w, c = _timed(opt.solve, cons, starts=1, skip=i)
                S["wall"].append(w)
                S["cpu"].append(c)
                S["iters"].append(r.iterations)
                s0 = r.starts[0]
                d, _, c2 = _timed(own_solver, x0=s0.x0, **own_args)
                st = own_solver.stats()
                S["ipopt_wall"].append(st["t_wall_total"])
                S["ipopt_cpu"].append(st["t_proc_total"])
                S["own_call_cpu"].append(c2)
                S["own_iters"].append(st["iter_count"])
                X.append((r, s0, d["x"]))  # compared after the round: no numpy of ours between the timed calls
                _, w, c = _timed(_solve_read, opt, cons, i)  # ours with every field of the result read (to_dict)
                S["read_cpu"].append(c)
                own_solver(x0=s0.x0, **own_args)
                S["read_ipopt_cpu"].append(own_solver.stats()["t_proc_total"])
                if task is not None:  # this tree only: the floor (projection, IPOPT, stats), and the same without the projection
                    _, w, c = _timed(_floor, task, s0.q0[None, :])
                    S["floor_cpu"].append(c)
                    own_solver(x0=s0.x0, **own_args)
                    S["floor_ipopt_cpu"].append(own_solver.stats()["t_proc_total"])
                    _, w, c = _timed(_floor_ipopt, task, s0.x0)
                    S["bare_cpu"].append(c)
                    own_solver(x0=s0.x0, **own_args)
                    S["bare_ipopt_cpu"].append(own_solver.stats()["t_proc_total"])
            S["own_agree"] += [dist(x, s0.q) if r.success else math.nan for r, s0, x in X]
            for i in range(16 if ds is not None else 0):  # pass 3: the direct nlpsol from the same start, and from the raw seed
                r, s0, _ = X[i]
                d, w, c = _timed(ds, x0=s0.x0, **dargs)
                S["direct_wall"].append(w)
                S["direct_cpu"].append(c)
                S["direct_ipopt_wall"].append(ds.stats()["t_wall_total"])
                S["direct_ipopt_cpu"].append(ds.stats()["t_proc_total"])
                S["direct_iters"].append(ds.stats()["iter_count"])
                dq = dist(d["x"], s0.q)
                S["agree"].append(dq if r.success else math.nan)
                S["agree_f"].append(abs(float(d["f"]) - s0.objective) / max(abs(s0.objective), 1e-300) if r.success else math.nan)
                S["same_path"].append(float(bool(r.success) and dq <= 1e-8))
                d, w, c = _timed(ds, x0=s0.q0, **dargs)
                S["raw_wall"].append(w)
                S["raw_cpu"].append(c)
                S["raw_iters"].append(ds.stats()["iter_count"])
            r, w, c = _timed(opt.solve, cons, starts=16)
            S["batch_wall"].append(w / 16)
            S["batch_cpu"].append(c / 16)
            S["batch_iters"].append(r.iterations / 16)
        out[label] = S
    return out


def polish_worker(rounds: int) -> dict:
    """The impulse-optimal policy's postures on the human arm's grid (solve_points), ``rounds`` times."""
    import numpy as np

    import impulsekit as ik
    import impulsekit.optimize.posture_optimizer as P
    from impulsekit.optimize.policy import ImpulseOptimalPostures
    from impulsekit.posture import presets

    model = ik.load("human_arm")
    (x0, x1), (y0, y1), h = GRID
    x, y = np.meshgrid(np.arange(x0, x1, h), np.arange(y0, y1, h))
    T = np.c_[x.ravel(), y.ravel()]
    counts, run = [], P.PostureOptimizer._run

    calls = []

    def counted(self, fx, x0, *a, **kw):  # count and time the polishes (each an IPOPT solve and its answer's check)
        c = time.thread_time()
        r = run(self, fx, x0, *a, **kw)
        counts.append(time.thread_time() - c)
        calls.append((fx, np.array(x0, dtype=float)))
        return r

    P.PostureOptimizer._run = counted
    S = {"cpu": [], "wall": [], "iters": [], "polishes": [], "polish_cpu": [], "points": len(T)}
    for _ in range(rounds):
        counts.clear()
        sol = ImpulseOptimalPostures(model, presets(model)["impulse_optimal"])  # a fresh optimiser: nothing built or remembered
        sol.optimizer.solve_points(T[:1], sol.constraints, direction=sol.direction, workpiece_mass="soft", screen=sol.screen)  # builds it
        counts.clear()
        w, c = time.perf_counter(), time.process_time()  # every thread: the screening's map runs on several
        pr = sol.optimizer.solve_points(T, sol.constraints, direction=sol.direction, workpiece_mass="soft", screen=sol.screen)
        w, c = time.perf_counter() - w, time.process_time() - c
        S["cpu"].append(c)
        S["polish_cpu"].append(sum(counts))
        S["wall"].append(w)
        S["iters"].append(int(pr.iterations.sum()))
        S["polishes"].append(len(counts))
        S["impulse"] = np.where(pr.success, pr.impulse, 0.0).tolist()
        S["q"] = np.where(pr.success[:, None], pr.q, 0.0).tolist()
        S["ok"] = pr.success.tolist()
    P.PostureOptimizer._run = run
    nlp = calls[0][0].nlp
    if hasattr(nlp, "polish_buffered"):  # replay the last call's polishes with both barriers, interleaved, in this process
        A, B = nlp.solve_buffered, nlp.polish_buffered
        S["replay"] = {"default_cpu": 0.0, "polish_cpu": 0.0, "default_iters": 0, "polish_iters": 0, "n": 0, "dq": 0.0}
        R = S["replay"]
        for fx, x0 in calls[-S["polishes"][-1]:]:
            c = time.thread_time()
            qa = A(x0, *fx.inputs, None, None)[0]
            R["default_cpu"] += time.thread_time() - c
            R["default_iters"] += A.stats()["iter_count"]
            c = time.thread_time()
            qb = B(x0, *fx.inputs, None, None)[0]
            R["polish_cpu"] += time.thread_time() - c
            R["polish_iters"] += B.stats()["iter_count"]
            R["n"] += 1
            if A.stats()["success"] and B.stats()["success"]:
                R["dq"] = max(R["dq"], float(np.max(np.abs(qa - qb))))
    return S


# ----------------------------------------------------------------------------- the driver


def export_revision(rev: str, dest: Path) -> Path | None:
    """``git archive`` of rev's runtime/ and generated/ laid out as the package ``impulsekit`` under dest."""
    try:
        tar = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "runtime", "generated"], check=True, capture_output=True).stdout
    except (subprocess.CalledProcessError, FileNotFoundError) as e:
        log(f"  --before {rev}: not available ({e}); skipped")
        return None
    raw = dest / "raw"
    raw.mkdir(parents=True)
    subprocess.run(["tar", "-x", "-C", str(raw)], input=tar, check=True)
    pkg = dest / "pkg"
    pkg.mkdir()
    (raw / "runtime").rename(pkg / "impulsekit")
    (raw / "generated").rename(pkg / "impulsekit" / "generated")
    return pkg


def run_worker(pythonpath: Path | None, models: dict, rounds: int, direct: bool, polish: bool = False) -> dict:
    env = dict(os.environ)
    if pythonpath is not None:
        env["PYTHONPATH"] = str(pythonpath)
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as f:
        path = f.name
    cmd = [sys.executable, __file__, "--worker", path, "--rounds", str(rounds), "--models", json.dumps(models)] + (["--direct"] if direct else []) \
        + (["--polish"] if polish else [])
    subprocess.run(cmd, check=True, env=env, cwd=tempfile.gettempdir())
    data = json.loads(Path(path).read_text())
    os.unlink(path)
    return data


def med(a) -> float:
    a = [x for x in a if not (isinstance(x, float) and math.isnan(x))]
    return statistics.median(a) if a else math.nan


def ratio(a, b) -> float:
    """Median over the rounds of (median of a in the round) / (median of b in the round), 16 samples a round."""
    r = [med(a[i:i + 16]) / med(b[i:i + 16]) for i in range(0, min(len(a), len(b)), 16) if med(b[i:i + 16]) > 0]
    return med([x for x in r if x > 0]) if r else math.nan


def summarise(S: dict) -> dict:
    out = {k: med(v) for k, v in S.items()}
    out["ratio_wall_ipopt"] = ratio(S["wall"], S["ipopt_wall"])
    out["ratio_cpu_ipopt"] = ratio(S["cpu"], S["ipopt_cpu"])
    out["ratio_read_ipopt"] = ratio(S["read_cpu"], S["read_ipopt_cpu"]) if S.get("read_cpu") else math.nan
    out["ratio_floor_ipopt"] = ratio(S["floor_cpu"], S["floor_ipopt_cpu"]) if S.get("floor_cpu") else math.nan
    out["ratio_bare_ipopt"] = ratio(S["bare_cpu"], S["bare_ipopt_cpu"]) if S.get("bare_cpu") else math.nan
    out["same_iters"] = sum(a == b for a, b in zip(S["iters"], S["own_iters"])) / len(S["iters"])
    out["own_agree_max"] = max((x for x in S["own_agree"] if not math.isnan(x)), default=math.nan)
    if S["direct_wall"]:
        out["ratio_cpu_direct"] = ratio(S["cpu"], S["direct_cpu"])
        out["ratio_wall_direct"] = ratio(S["wall"], S["direct_wall"])
        out["ratio_batch_direct_cpu"] = med(S["batch_cpu"]) / med(S["direct_cpu"])
        out["ratio_raw_cpu"] = ratio(S["cpu"], S["raw_cpu"])
        out["same_path"] = sum(S["same_path"]) / len(S["same_path"])
        same = [a for a, p in zip(S["agree_f"], S["same_path"]) if p and not math.isnan(a)]
        out["agree_same_path_max"] = max(same, default=math.nan)
    return out


def write_readme(args, after: dict, before: dict | None, pol: dict, seconds: float, load0: str) -> str:
    import casadi as ca
    import numpy as np

    cmd = "python bench/bench_nlp.py" + (" --quick" if args.quick else "") + (f" --before {args.before}" if args.before else "")
    L = ["# Per-start cost of the posture NLP against IPOPT's own time; the polishes of solve_points", "",
         "Generated by `bench/bench_nlp.py` (do not edit by hand). Reproduce from the repository root with", "",
         "```", ".venv/bin/python bench/bench_nlp.py --before 922e66e   # rewrites this file", "```", "",
         f"This file: `{cmd}`, {time.strftime('%Y-%m-%d %H:%M:%S')}, whole run {seconds:.0f} s.", "",
         f"- Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, load average at start {load0} "
         "(shared with other jobs: wall times include waiting for a core, CPU times do not; ratios are per round, then the median).",
         f"- Software: Python {platform.python_version()}, casadi {ca.__version__} (IPOPT, MUMPS), numpy {np.__version__}.",
         "- Problems: human arm (planar, bundled) in the paper's box; a UR5-like spatial arm (`bench/urdf/ur5_like.urdf`, derived "
         "into a temporary folder) with the contact in the box [0.3, 0.6] x [-0.3, 0.3] x [0.1, 0.5] m; +x, 0.6 m/s, soft (0.35 kg). "
         "Each of the 16 Halton starts (skip 0..15), interleaved over the rounds.", ""]
    target = 1.15
    L += ["## One start against IPOPT's own time", "",
          "| problem | code | ours, one start (CPU / wall) | IPOPT's own `t_proc_total` / `t_wall_total`, same NLP and start | "
          "ours / IPOPT's own (CPU, wall) | target <= 1.15x (CPU) | ours with every field read / IPOPT's own (CPU) | "
          "floor (projection, IPOPT, stats) / IPOPT's own (CPU); without the projection | "
          "direct nlpsol call, same start (CPU) | ours / direct call (CPU) | ours / direct call from the raw seed (CPU) | "
          "ours, 16 starts, per start / direct call | IPOPT iterations: ours / raw seed (direct) |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for label in after:
        rows = [("this tree", after[label])] + ([(f"before ({args.before})", before[label])] if before else [])
        for code, s in rows:
            direct = "ratio_cpu_direct" in s
            ok = ("PASS" if s["ratio_cpu_ipopt"] <= target else "**MISSED**")
            L.append(f"| {label} | {code} | {s['cpu'] * 1e3:.2f} / {s['wall'] * 1e3:.2f} ms | {s['ipopt_cpu'] * 1e3:.2f} / {s['ipopt_wall'] * 1e3:.2f} ms | "
                     f"{s['ratio_cpu_ipopt']:.2f}x, {s['ratio_wall_ipopt']:.2f}x | {ok} | {s.get('ratio_read_ipopt', math.nan):.2f}x | "
                     + (f"{s['ratio_floor_ipopt']:.2f}x; {s['ratio_bare_ipopt']:.2f}x | " if not math.isnan(s.get("ratio_floor_ipopt", math.nan)) else "- | ")
                     + (f"{s['direct_cpu'] * 1e3:.2f} ms | {s['ratio_cpu_direct']:.2f}x | {s['ratio_raw_cpu']:.2f}x | {s['ratio_batch_direct_cpu']:.2f}x | "
                        f"{s['iters']:.1f} / {s['raw_iters']:.1f} |" if direct else f"- | - | - | - | {s['iters']:.1f} / - |"))
    L += ["", "- **ours, one start**: `PostureOptimizer(model).solve(constraints, starts=1, skip=i)` with the default options, the whole public call "
          "(the answer: status, impulse, posture, mobility, every start's outcome; the analysis around it, i.e. contact point, internal "
          "impulses, active constraints and their sensitivities, local optima, message, is computed when first read).",
          "- **with every field read**: the same call followed by `to_dict()` of its result (every field), timed together, and "
          "followed by IPOPT's own in the same way.",
          "- **floor**: what any one-start solve must do, timed the same way: the projection of its Halton seed, IPOPT through "
          "the optimiser's zero-copy buffer, and `stats()` for its return status and iterations (this tree only; internal calls); "
          "then the same without the projection, from the projected start.",
          "- **Order**: within a round, start by start, each variant (ours; ours with every field read; the floor; the floor without the "
          "projection) is followed by IPOPT's own from the same start, and is divided by that; every variant follows an IPOPT solve, as "
          "in a batch of solves. The direct nlpsol runs in a pass of its own after them. Every solver is used once from every start "
          "before the timings. The spread between processes (memory layout) is as large as the effects measured: the rounds are "
          "spread over several fresh processes (blocks), alternating with the revision before.",
          "- **IPOPT's own**: right after each of those calls, the optimiser's own nlpsol of the same task (an optimiser built with "
          "`record_time`) solved the ordinary way from the posture our IPOPT started from (`StartResult.x0`): casadi's `t_proc_total` / "
          "`t_wall_total`, which cover IPOPT and the evaluations of the NLP's functions but not casadi's set-up of the call. "
          "It took the same iterations as ours in "
          + "; ".join(f"{k}: {v['same_iters']:.0%} of the starts (answers within {v['own_agree_max']:.1e} rad)" for k, v in after.items()) + ".",
          "- **direct nlpsol call**: the same NLP built in this script from the model's generated functions (not the optimiser's code), "
          "the whole `solver(...)` call timed from the same start (casadi's set-up included); it reached our answer (every joint within "
          "1e-8 rad) in " + "; ".join(f"{k}: {v['same_path']:.0%} of the starts" for k, v in after.items() if "same_path" in v)
          + " (the two expression graphs round differently; on the UR5-like arm a path that drifts apart can end elsewhere on the line of "
          "optima the last joint makes).",
          "- **raw seed**: the direct solver from the Halton point itself: what the projection of the starts saves in IPOPT iterations.",
          "- **What is left**: " + "; ".join(
              f"{k}: ours {v['ratio_cpu_ipopt']:.2f}x of IPOPT's own, of which the floor is {v['ratio_floor_ipopt']:.2f}x "
              f"(IPOPT through casadi and its status alone {v['ratio_bare_ipopt']:.2f}x, the projection the rest) and our own code "
              f"{v['ratio_cpu_ipopt'] - v['ratio_floor_ipopt']:+.2f}x; the projection saves {v['raw_iters'] - v['iters']:.1f} IPOPT iterations "
              f"(one start costs {v['ratio_raw_cpu']:.2f}x a direct nlpsol call from the raw seed)"
              for k, v in after.items() if "ratio_raw_cpu" in v) + ".",
          "- **16 starts**: `solve(constraints, starts=16)` divided by 16, against the direct call's median per start.", ""]
    if pol:
        (x0, x1), (y0, y1), h = GRID
        L += ["## The polishes of solve_points (the impulse-optimal policy's maps)", "",
              f"The impulse-optimal posture policy on the human arm at {pol['after']['points']} grid points (x {x0}..{x1 - h:.2f} m, y {y0}..{y1 - h:.2f} m, "
              f"step {h} m: `impulsekit paper` solves its maps at 0.01 m), as the policy calls it: "
              "`solve_points(targets, constraints, direction=policy.optimize, workpiece_mass=\"soft\", screen=24)` (+x) on an optimiser built beforehand "
              "(screening of 24 Halton seeds per point, answers carried between neighbours, IPOPT polishes). CPU time of the call is the "
              "process's (the screening's map over large batches runs on every core); the polishes' is the calling thread's, summed over "
              "each polish (`PostureOptimizer._run`: IPOPT and the check of its answer).", "",
              "| code | CPU / wall per call | IPOPT iterations | polishes (IPOPT solves) | iterations per polish | CPU of the polishes, total / per polish |",
              "|---|---|---|---|---|---|"]
        for code, S in (("this tree", pol["after"]), (f"before ({args.before})", pol.get("before"))):
            if not S:
                continue
            it, npol = med(S["iters"]), med(S["polishes"])
            pc = med(S["polish_cpu"])
            L.append(f"| {code} | {med(S['cpu']):.2f} / {med(S['wall']):.2f} s | {it:.0f} | {npol:.0f} | {it / npol:.2f} | {pc:.2f} s / {pc / npol * 1e3:.2f} ms |")
        if pol.get("before"):
            a, b = pol["after"], pol["before"]
            ok_a, ok_b = np.array(a["ok"]), np.array(b["ok"])
            both = ok_a & ok_b
            fa, fb = np.array(a["impulse"])[both], np.array(b["impulse"])[both]
            dq = np.max(np.abs(np.array(a["q"])[both] - np.array(b["q"])[both])) if both.any() else math.nan
            pair = [x / y for x, y in zip(a["polish_cpu"], b["polish_cpu"])]
            pcall = [x / y for x, y in zip(a["cpu"], b["cpu"])]
            L += ["", f"- This tree / before, median of the {len(pair)} consecutive pairs (the codes alternate call by call): CPU of the polishes "
                  f"{med(pair):.2f}x, CPU of the whole call {med(pcall):.2f}x; IPOPT iterations {med(a['iters']) / med(b['iters']):.2f}x.",
                  f"- The answers: the same points solved ({int(ok_a.sum())} of {len(ok_a)} in this tree, {int(ok_b.sum())} before, "
                  f"{int((ok_a != ok_b).sum())} differ); F_imp within {np.max(np.abs(fa - fb) / np.abs(fb)):.1e} relative, every joint within {dq:.1e} rad."]
        reps = pol["after"].get("replays", [])
        if reps:
            r = [x["polish_cpu"] / x["default_cpu"] for x in reps]
            it = [x["polish_iters"] / x["default_iters"] for x in reps]
            L.append(f"- **Side by side in one process**: each call's {reps[0]['n']} polishes replayed from the same starts with IPOPT's default "
                     f"barrier (`IPOPT_OPTIONS`, mu_init 1e-2) and with the polishes' (`POLISH_OPTIONS`), interleaved polish by polish: CPU "
                     f"{med(r):.2f}x (median over the {len(r)} calls; {min(r):.2f}-{max(r):.2f}x), IPOPT iterations {med(it):.2f}x; where both "
                     f"converged, the answers within {max(x['dq'] for x in reps):.1e} rad.")
        L.append("")
    return "\n".join(L) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer rounds")
    ap.add_argument("--before", nargs="?", const=DEFAULT_BEFORE, default=None, help=f"also measure git revision REV (default {DEFAULT_BEFORE})")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    ap.add_argument("--rounds", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--models", help=argparse.SUPPRESS)
    ap.add_argument("--direct", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--polish", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        if args.polish:
            Path(args.worker).write_text(json.dumps(polish_worker(args.rounds)))
            return 0
        models = {k: (v[0], tuple(map(tuple, v[1]))) for k, v in json.loads(args.models).items()}
        Path(args.worker).write_text(json.dumps(worker(models, args.rounds, args.direct)))
        return 0
    t0 = time.perf_counter()
    load0 = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    rounds, blocks, pblocks = (2, 2, 2) if args.quick else (6, 4, 8)
    with tempfile.TemporaryDirectory(prefix="impulsekit-bench-nlp-") as tmp:
        tmp = Path(tmp)
        ur5 = tmp / "ur5_like"
        log("deriving the UR5-like arm ...")
        subprocess.run([sys.executable, "-m", "impulsekit", "derive", str(ROOT / "bench" / "urdf" / "ur5_like.urdf"), "--out", str(ur5)],
                       check=True, capture_output=True)
        models = {"human arm (planar, 3 joints)": (PLANAR[0], PLANAR[1]), "UR5-like (spatial, 6 joints)": (str(ur5), SPATIAL_BOX)}
        base = export_revision(args.before, tmp / "before") if args.before else None
        acc_a: dict = {}
        acc_b: dict = {}
        pol: dict = {}

        def add(acc, S):
            for kk, v in S.items():
                if kk == "replay":
                    acc.setdefault("replays", []).append(v)
                elif isinstance(v, list) and kk not in ("q", "impulse", "ok"):
                    acc.setdefault(kk, []).extend(v)
                else:
                    acc[kk] = v

        for b in range(blocks):  # alternate this tree and the revision before, block by block
            log(f"block {b + 1}/{blocks}: this tree ...")
            for k, S in run_worker(None, models, rounds, True).items():
                add(acc_a.setdefault(k, {}), S)
            if base is not None:
                log(f"block {b + 1}/{blocks}: {args.before} ...")
                for k, S in run_worker(base, models, rounds, False).items():
                    add(acc_b.setdefault(k, {}), S)
        for b in range(pblocks):  # the polishes: one call each, the two codes alternating
            log(f"polishes {b + 1}/{pblocks} ...")
            add(pol.setdefault("after", {}), run_worker(None, {}, 1, False, polish=True))
            if base is not None:
                add(pol.setdefault("before", {}), run_worker(base, {}, 1, False, polish=True))
    after = {k: summarise(S) for k, S in acc_a.items()}
    before = {k: summarise(S) for k, S in acc_b.items()} if acc_b else None
    text = write_readme(args, after, before, pol, time.perf_counter() - t0, load0)
    OUT.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
