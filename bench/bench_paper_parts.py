"""CPU of the parts of ``impulsekit paper`` outside the optimiser: the figures and the posture IK, side by side.

    .venv/bin/python bench/bench_paper_parts.py                  # rewrites bench/reports/paper_parts.md (about a minute)
    .venv/bin/python bench/bench_paper_parts.py --before 922e66e  # the IK of that revision's code too

Figures: each kind the paper draws (a map, the 3-D surfaces, a Fig. 7 geometry, a stroke
profile), from the human arm's straight_wrist data, written once by ``savefig(...,
bbox_inches="tight")`` (the old writer: a layout draw, then the real one) and once by
:func:`impulsekit.plotting.base._save` (one draw), alternately in one process; the two PNGs
must be the same bytes. IK: :meth:`impulsekit.posture.PostureSolver.solve` on the paper's
map grid (2511 points) and a stroke (301 points), in a subprocess per code (this tree, and
``--before REV`` exported with ``git archive``); the postures, masks and reasons must be the
same. Every time is the smallest CPU time (``time.process_time``) of ``--rounds`` runs: the
machine is shared, and CPU time is what a ratio of two codes can be read from.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "reports" / "paper_parts.md"

IK_CODE = r"""
import json, sys, time
import numpy as np
from impulsekit.model import load
from impulsekit.posture import PostureSolver
from impulsekit.analysis import grid
rounds, dump = int(sys.argv[1]), sys.argv[2]
h = load("human_arm")
x, y = grid(0.35, 0.65, 0.01), grid(-0.4, 0.4, 0.01)
cases = {"map": np.array([[a, b] for b in y for a in x]), "stroke": np.c_[np.linspace(0.35, 0.65, 301), np.full(301, -0.3)]}
res, arrays = {}, {}
for pol in ("straight_wrist", "horizontal_tool"):
    s = PostureSolver(h, pol)
    for name, T in cases.items():
        ts = []
        for _ in range(rounds):
            t = time.process_time(); r = s.solve(T); ts.append(time.process_time() - t)
        res[f"{pol} {name} ({len(T)} points)"] = min(ts)
        arrays[f"{pol}_{name}_q"] = r.q
        arrays[f"{pol}_{name}_reachable"] = r.reachable
        arrays[f"{pol}_{name}_reason"] = np.array(r.reason)
np.savez(dump, **arrays)
print(json.dumps(res))
"""


def ik_times(env_path: str | None, rounds: int, dump: Path) -> dict:
    env = dict(os.environ) | ({"PYTHONPATH": env_path} if env_path else {})
    proc = subprocess.run([sys.executable, "-c", IK_CODE, str(rounds), str(dump)], capture_output=True, text=True, env=env, cwd=dump.parent)
    if proc.returncode != 0:
        raise SystemExit(proc.stderr[-2000:])
    return json.loads(proc.stdout)


def export_revision(rev: str, dest: Path) -> str:
    tar = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "runtime", "generated"], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=tar, check=True)
    (dest / "runtime").rename(dest / "impulsekit")
    (dest / "generated").rename(dest / "impulsekit" / "generated")
    return str(dest)


def figure_times(rounds: int, tmp: Path) -> dict:
    import numpy as np

    import impulsekit.plotting.figures as F
    from impulsekit.analysis import grid, impulse_map, stroke_profile
    from impulsekit.model import load
    from impulsekit.plotting import base
    from impulsekit.posture import PostureSolver
    from impulsekit.studies import paper_points as pp
    from impulsekit.studies.paper import HUMAN as cfg

    h = load("human_arm")
    s = pp.CachedSolver(PostureSolver(h, "straight_wrist"))
    soft = impulse_map(h, grid(*cfg["x"], cfg["step"]), grid(*cfg["y"], cfg["step"]), solver=s, speed=cfg["speed"], workpiece_mass="soft")
    prof = [(lab, stroke_profile(h, py, *cfg["x"], speed=cfg["speed"], solver=s), st) for lab, py, st in (("optimal", -0.31, "-"), ("non-optimal", -0.1, "--"))]
    geoms = [(lab, pp.geometry_entry(h, s.solve(np.array([[0.5, gy]])).q[0], (0.5, gy), cfg)[1]) for lab, gy in (("optimal", -0.31), ("non-optimal", -0.1))]

    def tight(fig, path):
        fig.savefig(path, dpi=base.DPI, bbox_inches="tight", metadata={"Software": "impulsekit", "Creation Time": None})
        return Path(path)

    kinds = {
        "map (Fig. 5b)": lambda p: F.plot_map(soft, p, region="lower", stroke="best"),
        "3-D surfaces (3 panels)": lambda p: F.plot_map_surface([("a", soft, "upper"), ("b", soft, "lower"), ("c", soft, "lower")], p, "t"),
        "geometry (Fig. 7, 2 postures)": lambda p: F.plot_geometry(h, geoms, p, "t"),
        "stroke profiles (2 lines)": lambda p: F.plot_profiles(prof, p, "t"),
    }
    out = {}
    for kind, draw in kinds.items():
        t_old, t_new = [], []
        for r in range(rounds + 1):  # the first round warms fonts and caches up
            for label, writer, acc in (("old", tight, t_old), ("new", base._save, t_new)):
                F._save = writer
                t = time.process_time()
                draw(tmp / f"{label}.png")
                if r:
                    acc.append(time.process_time() - t)
        F._save = base._save
        out[kind] = {"old": min(t_old), "new": min(t_new), "same_bytes": (tmp / "old.png").read_bytes() == (tmp / "new.png").read_bytes()}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--before", default=None, help="also time the IK of git revision REV")
    args = ap.parse_args()
    t0 = time.perf_counter()
    load0 = ", ".join(f"{v:.2f}" for v in os.getloadavg())
    with tempfile.TemporaryDirectory(prefix="impulsekit-bench-parts-") as tmp:
        tmp = Path(tmp)
        figs = figure_times(args.rounds, tmp)
        ik = {"this tree": ik_times(None, args.rounds, tmp / "this.npz")}
        same_ik = None
        if args.before:
            (tmp / "before").mkdir()
            ik[f"before ({args.before})"] = ik_times(export_revision(args.before, tmp / "before"), args.rounds, tmp / "before.npz")
            import numpy as np

            a, b = np.load(tmp / "this.npz"), np.load(tmp / "before.npz")
            same_ik = all(np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f") for k in a.files)
    load1 = ", ".join(f"{v:.2f}" for v in os.getloadavg())
    L = ["# `impulsekit paper`: the figures and the posture IK, side by side", "",
         "Generated by `bench/bench_paper_parts.py` (do not edit by hand). Reproduce from the repository root with", "",
         "```", ".venv/bin/python bench/bench_paper_parts.py --before 922e66e   # rewrites this file", "```", "",
         f"This file: `python bench/bench_paper_parts.py --rounds {args.rounds}" + (f" --before {args.before}" if args.before else "")
         + f"`, {time.strftime('%Y-%m-%d %H:%M:%S')}, whole run {time.perf_counter() - t0:.0f} s; {platform.processor() or platform.machine()}, "
         f"{os.cpu_count()} cores, load average {load0} at the start and {load1} at the end (a shared machine: CPU times, the smallest of "
         f"{args.rounds} runs).", "",
         "## Figures: `savefig(bbox_inches=\"tight\")` (a layout draw, then the real one) against `plotting.base._save` (one draw)", "",
         "| figure | tight savefig: CPU | `_save`: CPU | ratio | the same PNG bytes |", "|---|---|---|---|---|"]
    for kind, r in figs.items():
        L.append(f"| {kind} | {r['old']:.3f} s | {r['new']:.3f} s | {r['old'] / r['new']:.2f}x | {'yes' if r['same_bytes'] else '**NO**'} |")
    L += ["", "## Posture IK (`PostureSolver.solve`, human arm)", ""]
    codes = list(ik)
    L.append("| case | " + " | ".join(f"{c}: CPU" for c in codes) + (" | ratio |" if len(codes) > 1 else " |"))
    L.append("|---|" + "---|" * len(codes) + ("---|" if len(codes) > 1 else ""))
    for case in ik["this tree"]:
        row = f"| {case} | " + " | ".join(f"{ik[c][case]:.3f} s" for c in codes) + " |"
        if len(codes) > 1:
            row += f" {ik[codes[1]][case] / ik['this tree'][case]:.2f}x |"
        L.append(row)
    if same_ik is not None:
        L += ["", f"Postures, reachable masks and reasons of both codes: {'the same, bit for bit' if same_ik else '**NOT the same**'}."]
    L.append("")
    OUT.write_text("\n".join(L) + "\n")
    print("\n".join(L))
    ok = all(r["same_bytes"] for r in figs.values()) and same_ik is not False
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
