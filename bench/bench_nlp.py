"""Per-start cost of the posture NLP against IPOPT's own time, measured side by side in one run.

    .venv/bin/python bench/bench_nlp.py            # rewrites bench/README_nlp.md (about 2 minutes)
    .venv/bin/python bench/bench_nlp.py --quick    # fewer rounds
    .venv/bin/python bench/bench_nlp.py --before REV   # also the code of git revision REV (default 07036ae)

For two problems (the bundled planar human arm in the paper's box, and a spatial UR5-like arm
derived from ``bench/urdf/ur5_like.urdf`` into a temporary folder, contact in a box), each of the
16 Halton starts ``skip = 0..15`` is solved, interleaved over rounds, as:

1. **ours, one start**: the public call ``PostureOptimizer(model).solve(constraints, starts=1, skip=i)``
   (validation, seeds, projection, IPOPT, the result with active constraints and multipliers);
2. **IPOPT inside that call**: casadi's ``t_wall_total`` / ``t_proc_total`` of the solve
   (``record_time``);
3. **direct nlpsol, same start**: the same NLP built here with ``casadi.nlpsol`` straight from the
   model's generated ``impulse`` and ``contact_position`` functions (objective n^T G I*^-1 G^T n,
   rows the contact point, bounds the joint limits; the same IPOPT options) and timed around
   ``solver(...)`` alone, started where our IPOPT started (``StartResult.x0``); its answer must be
   ours;
4. **direct nlpsol, raw seed**: the same from the Halton point itself (no projection): the
   iterations the projection saves;
5. **ours, 16 starts**: ``solve(constraints, starts=16)`` per start (the batched projection and
   screening descent, 16 IPOPT solves, one result).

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
OUT = ROOT / "bench" / "README_nlp.md"
DEFAULT_BEFORE = "07036ae"
PLANAR = ("human_arm", ((0.35, -0.4), (0.65, 0.4)))
SPATIAL_BOX = ((0.3, -0.3, 0.1), (0.6, 0.3, 0.5))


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
        opt = PostureOptimizer(model, {"record_time": True})
        opt.solve(cons, starts=16)  # builds the problem
        nlp = next(iter(opt._nlps.values()))
        nlp_solver = getattr(nlp, "solve_buffered", nlp.solver)  # whichever evaluated the last solve (its stats)
        ds, dargs = _direct_solver(model, box, IPOPT_OPTIONS) if direct else (None, None)
        S = {k: [] for k in ("wall", "cpu", "ipopt_wall", "ipopt_cpu", "iters", "direct_wall", "direct_cpu", "direct_ipopt_wall", "direct_ipopt_cpu",
                             "direct_iters", "raw_wall", "raw_cpu", "raw_iters", "agree", "agree_f", "same_path", "batch_wall", "batch_cpu", "batch_iters")}
        period = np.array([2 * math.pi if t == "revolute" else math.inf for t in model.all_joint_types])
        for _ in range(rounds):
            res = []
            for i in range(16):  # ours, then the direct solver, each over the 16 starts (each warm in the caches)
                r, w, c = _timed(opt.solve, cons, starts=1, skip=i)
                st = nlp_solver.stats()
                S["wall"].append(w)
                S["cpu"].append(c)
                S["ipopt_wall"].append(st.get("t_wall_total", 0.0))  # 0 when evaluated through a buffer (not timed)
                S["ipopt_cpu"].append(st.get("t_proc_total", 0.0))
                S["iters"].append(r.iterations)
                res.append(r)
            if ds is None:
                continue
            for r in res:
                s0 = r.starts[0]
                d, w, c = _timed(ds, x0=s0.x0, **dargs)
                S["direct_wall"].append(w)
                S["direct_cpu"].append(c)
                S["direct_ipopt_wall"].append(ds.stats()["t_wall_total"])
                S["direct_ipopt_cpu"].append(ds.stats()["t_proc_total"])
                S["direct_iters"].append(ds.stats()["iter_count"])
                dq = np.abs(np.asarray(d["x"]).ravel() - s0.q)
                dq = np.where(np.isfinite(period), np.abs((dq + period / 2) % np.where(np.isfinite(period), period, 1.0) - period / 2), dq)
                S["agree"].append(float(np.max(dq)) if r.success else math.nan)
                S["agree_f"].append(abs(float(d["f"]) - s0.objective) / max(abs(s0.objective), 1e-300) if r.success else math.nan)
                S["same_path"].append(float(bool(r.success) and float(np.max(dq)) <= 1e-8))
            for r in res:
                s0 = r.starts[0]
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


def run_worker(pythonpath: Path | None, models: dict, rounds: int, direct: bool) -> dict:
    env = dict(os.environ)
    if pythonpath is not None:
        env["PYTHONPATH"] = str(pythonpath)
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as f:
        path = f.name
    cmd = [sys.executable, __file__, "--worker", path, "--rounds", str(rounds), "--models", json.dumps(models)] + (["--direct"] if direct else [])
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
    if S["direct_wall"]:  # IPOPT's own time: the direct solver's timers, same NLP, same start, same iterations
        S = dict(S, ipopt_wall=S["direct_ipopt_wall"], ipopt_cpu=S["direct_ipopt_cpu"])
        out.update(ipopt_wall=med(S["ipopt_wall"]), ipopt_cpu=med(S["ipopt_cpu"]))
    out["ratio_wall_ipopt"] = ratio(S["wall"], S["ipopt_wall"])
    out["ratio_cpu_ipopt"] = ratio(S["cpu"], S["ipopt_cpu"])
    if S["direct_wall"]:
        out["ratio_wall_direct"] = ratio(S["wall"], S["direct_wall"])
        out["ratio_cpu_direct"] = ratio(S["cpu"], S["direct_cpu"])
        out["ratio_batch_direct_cpu"] = med(S["batch_cpu"]) / med(S["direct_cpu"])
        out["ratio_batch_direct_wall"] = med(S["batch_wall"]) / med(S["direct_wall"])
        out["ratio_raw_cpu"] = ratio(S["cpu"], S["raw_cpu"])
        out["agree_max"] = max((x for x in S["agree"] if not math.isnan(x)), default=math.nan)
        out["agree_f_max"] = max((x for x in S["agree_f"] if not math.isnan(x)), default=math.nan)
        out["same_path"] = sum(S["same_path"]) / len(S["same_path"])
        same = [a for a, p in zip(S["agree_f"], S["same_path"]) if p and not math.isnan(a)]
        out["agree_same_path_max"] = max(same, default=math.nan)
    return out


def write_readme(args, after: dict, before: dict | None, seconds: float, load0: str) -> str:
    import casadi as ca
    import numpy as np

    cmd = "python bench/bench_nlp.py" + (" --quick" if args.quick else "") + (f" --before {args.before}" if args.before else "")
    L = ["# Per-start cost of the posture NLP against IPOPT's own time", "",
         "Generated by `bench/bench_nlp.py` (do not edit by hand). Reproduce from the repository root with", "",
         "```", ".venv/bin/python bench/bench_nlp.py            # rewrites this file", "```", "",
         f"This file: `{cmd}`, {time.strftime('%Y-%m-%d %H:%M:%S')}, whole run {seconds:.0f} s.", "",
         f"- Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, load average at start {load0} "
         "(shared with other jobs: wall times include waiting for a core, CPU times do not; ratios are per round, then the median).",
         f"- Software: Python {platform.python_version()}, casadi {ca.__version__} (IPOPT, MUMPS), numpy {np.__version__}.",
         "- Problems: human arm (planar, bundled) in the paper's box; a UR5-like spatial arm (`bench/urdf/ur5_like.urdf`, derived "
         "into a temporary folder) with the contact in the box [0.3, 0.6] x [-0.3, 0.3] x [0.1, 0.5] m; +x, 0.6 m/s, soft (0.35 kg). "
         "Each of the 16 Halton starts (skip 0..15), interleaved over the rounds.", ""]
    target = 1.15
    L += ["## Summary", "", "| problem | code | ours, one start (CPU / wall) | IPOPT's own `t_proc_total` / `t_wall_total` | "
          "ours / IPOPT's own (CPU, wall) | direct nlpsol, same start (CPU / wall) | ours / direct (CPU, wall) | "
          "ours, 16 starts, per start / direct | IPOPT iterations: ours / direct from the raw seed | target <= 1.15x |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for label in after:
        a = after[label]
        rows = [("this tree", a)] + ([(f"before ({args.before})", before[label])] if before else [])
        for code, s in rows:
            direct = "direct_cpu" in s and not math.isnan(s.get("direct_cpu", math.nan))
            dcol = f"{s['direct_cpu'] * 1e3:.2f} / {s['direct_wall'] * 1e3:.2f} ms" if direct else "-"
            rcol = f"{s['ratio_cpu_direct']:.2f}x, {s['ratio_wall_direct']:.2f}x" if direct else "-"
            bcol = f"{s['ratio_batch_direct_cpu']:.2f}x CPU, {s['ratio_batch_direct_wall']:.2f}x wall" if direct else "-"
            icol = f"{s['iters']:.1f} / {s['raw_iters']:.1f}" if direct else f"{s['iters']:.1f} / -"
            ok = "-" if not direct else ("PASS" if s["ratio_cpu_direct"] <= target else "**MISSED**") + " (vs direct, CPU)"
            L.append(f"| {label} | {code} | {s['cpu'] * 1e3:.2f} / {s['wall'] * 1e3:.2f} ms | {s['ipopt_cpu'] * 1e3:.2f} / {s['ipopt_wall'] * 1e3:.2f} ms | "
                     f"{s['ratio_cpu_ipopt']:.2f}x, {s['ratio_wall_ipopt']:.2f}x | {dcol} | {rcol} | {bcol} | {icol} | {ok} |")
    L += ["", "## What is measured", "",
          "- **ours, one start**: `PostureOptimizer(model).solve(constraints, starts=1, skip=i)`, the whole public call.",
          "- **IPOPT's own**: casadi's `t_proc_total` / `t_wall_total` (`record_time`) of the direct nlpsol below, solving the same "
          "NLP from the same start in the same iterations (this tree evaluates its solver through casadi's zero-copy buffer, "
          "which keeps no timers; for the code before, the timers of its own solve). "
          "A casadi call of an nlpsol costs about 0.1-0.2 ms more than its own `t_proc_total` (measured on a 3-variable NLP as "
          "well: it is casadi's and IPOPT's set-up per call, outside that timer), which the direct nlpsol column includes.",
          "- **direct nlpsol, same start**: the NLP built in this script from the model's generated functions (not the optimiser's "
          "code), timed around `solver(...)` alone, from the posture our IPOPT started from; "
          + "per problem, the fraction of starts where it reached our answer (every joint within 1e-8 rad), and the largest relative "
          "objective difference on those: "
          + "; ".join(f"{k}: {v['same_path']:.0%}, {v['agree_same_path_max']:.1e}" for k, v in after.items() if "same_path" in v)
          + ". The two expression graphs round differently (ours has n and the region as parameters); on the UR5-like arm a path "
          "that drifts apart by rounding can end at another point of the line of optima the last joint makes (it turns the tool "
          "about the contact point), or in another basin. The planar arm's paths are the same.",
          "- **raw seed**: the same direct solver from the Halton point itself: what the projection of the starts saves in IPOPT iterations.",
          "- **16 starts**: `solve(constraints, starts=16)` divided by 16 (batched projection and screening descent of the starts, "
          "16 IPOPT solves, the result), against the direct nlpsol's median per start.", ""]
    return "\n".join(L) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer rounds")
    ap.add_argument("--before", nargs="?", const=DEFAULT_BEFORE, default=None, help=f"also measure git revision REV (default {DEFAULT_BEFORE})")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    ap.add_argument("--rounds", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--models", help=argparse.SUPPRESS)
    ap.add_argument("--direct", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        models = {k: (v[0], tuple(map(tuple, v[1]))) for k, v in json.loads(args.models).items()}
        Path(args.worker).write_text(json.dumps(worker(models, args.rounds, args.direct)))
        return 0
    t0 = time.perf_counter()
    load0 = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    rounds, blocks = (2, 2) if args.quick else (5, 3)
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
        for b in range(blocks):  # alternate this tree and the revision before, block by block
            log(f"block {b + 1}/{blocks}: this tree ...")
            for k, S in run_worker(None, models, rounds, True).items():
                for kk, v in S.items():
                    acc_a.setdefault(k, {}).setdefault(kk, []).extend(v)
            if base is not None:
                log(f"block {b + 1}/{blocks}: {args.before} ...")
                for k, S in run_worker(base, models, rounds, False).items():
                    for kk, v in S.items():
                        acc_b.setdefault(k, {}).setdefault(kk, []).extend(v)
    after = {k: summarise(S) for k, S in acc_a.items()}
    before = {k: summarise(S) for k, S in acc_b.items()} if acc_b else None
    text = write_readme(args, after, before, time.perf_counter() - t0, load0)
    OUT.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
