"""Single-arm against dual-arm sawing over the paper's workspace (the comparison the paper
left as ongoing work, section 6).

The dual arm (``dual_arm``) is the single arm of Table 1 with a second arm gripping the same
saw. For a fair comparison both move the saw the same way: the left arm takes the posture
the single arm's policy gives for each contact point, the right arm follows from the
closure (assembled, elbow within its limits). The difference in impulse is then the second
arm's inertia alone.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from impulsekit.analysis import ImpulseMap, grid
from impulsekit.core.errors import InputError
from impulsekit.core.jsonout import json_safe
from impulsekit.model import load
from impulsekit.optimize.policy import posture_solver
from impulsekit.studies.paper import HUMAN


def compare(out: str | Path | None = None, policy: str = "straight_wrist", step: float = 0.01, figures: bool = True,
            progress: Callable[[str], None] | None = None) -> dict:
    """Maps of F_imp for the single and the dual arm, soft and hard; ratios; figure and table.

    The single arm's posture policy places the dual arm's left arm; the closure assembles the
    rest, and every mean is over the grid points both reach (the human-arm workspace of the paper,
    0.6 m/s along +x). The wall (rigid workpiece) is evaluated beside soft and hard.

    Parameters
    ----------
    out : str or pathlib.Path, optional
        Folder for the figure, the maps (CSV) and ``single_vs_dual_arm.json``; None computes only.
    policy : str, default "straight_wrist"
        The single arm's posture policy.
    step : float, default 0.01
        Grid step of the workspace maps, m.
    figures : bool, default True
        Draw ``single_vs_dual_arm.png`` (with ``out``).
    progress : callable, optional
        Called with a message as each stage starts.

    Returns
    -------
    dict
        The policy, step, region, reachable fractions, and per material the mean F_imp (N s) of
        each arm and their ratio in the upper and lower regions, and the ratio's range.

    Raises
    ------
    InputError
        If the dual arm's independent joints are not the left arm's.
    """
    progress = progress or (lambda msg: None)
    single, dual = load("human_arm"), load("dual_arm")
    left = [dual.joints.index(j.replace("arm/", "left/")) for j in single.joints]
    if [dual.independent[k] for k in range(len(left))] != [dual.joints[i] for i in left]:
        raise InputError("dual_arm: expected the left arm's joints as the independent set")
    solver = posture_solver(single, policy)
    x, y = grid(*HUMAN["x"], step), grid(*HUMAN["y"], step)
    X, Y = np.meshgrid(x, y)
    targets = np.c_[X.ravel(), Y.ravel()]
    progress("single-arm postures")
    sol = solver.solve(targets)
    q = sol.q[sol.reachable]
    progress("dual-arm assembly")
    asm = dual.assemble(q)
    both = np.zeros(len(targets), dtype=bool)
    both[np.flatnonzero(sol.reachable)[asm.assembled]] = True
    res: dict = {"posture_policy": policy, "step": step, "region": {"x": list(HUMAN["x"]), "y": list(HUMAN["y"])},
                 "reachable_single": float(sol.reachable.mean()), "reachable_dual": float(both.mean()), "materials": {}}
    maps = {}
    for mat in ("soft", "hard", "wall"):
        vals = {}
        for label, model in (("single", single), ("dual", dual)):
            v = np.full(len(targets), np.nan)
            if model is single:
                v[both] = model.impulse(sol.q[both], HUMAN["direction"], HUMAN["speed"], mat)
            else:
                v[both] = model.impulse(None, HUMAN["direction"], HUMAN["speed"], mat, joints=asm.joints[asm.assembled])
            vals[label] = v.reshape(X.shape)
            post = np.full((len(targets), model.n_joints), np.nan)
            post[both] = sol.q[both] if model is single else asm.joints[asm.assembled]
            maps[(mat, label)] = ImpulseMap(model.name, solver.policy, x, y, vals[label], both.reshape(X.shape),
                                            post.reshape(X.shape + (model.n_joints,)), HUMAN["direction"], HUMAN["speed"], mat, 0.0)
        ratio = vals["dual"] / vals["single"]
        entry = {}
        for region, sel in (("upper", Y > 0), ("lower", Y < 0), ("all", np.ones_like(Y, dtype=bool))):
            ok = sel & both.reshape(X.shape)
            entry[region] = {
                "mean_single": float(np.mean(vals["single"][ok])) if ok.any() else math.nan,
                "mean_dual": float(np.mean(vals["dual"][ok])) if ok.any() else math.nan,
                "mean_ratio": float(np.mean(ratio[ok])) if ok.any() else math.nan,
            }
        finite = np.isfinite(ratio)
        entry["ratio_range"] = [float(np.min(ratio[finite])), float(np.max(ratio[finite]))] if finite.any() else [math.nan, math.nan]
        res["materials"][mat] = entry
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        if figures:
            from impulsekit.plotting import figures as plots

            progress("figures")
            plots.plot_dual_comparison(maps, out / "single_vs_dual_arm.png",
                                       f"single vs dual-arm sawing at {HUMAN['speed']} m/s along +x, left-arm posture policy {policy}")
        for (mat, label), mp in maps.items():
            mp.to_csv(out / f"{label}_arm_{mat}_map.csv")
        (out / "single_vs_dual_arm.json").write_text(json.dumps(json_safe(res), indent=2) + "\n")
    return res


def table(res: dict) -> str:
    """The printed table of :func:`compare`: mean F_imp per material and region, single, dual and ratio.

    Parameters
    ----------
    res : dict
        The result of :func:`compare`.

    Returns
    -------
    str
        The table, one line per material and region.
    """
    lines = [f"single vs dual-arm sawing (left-arm policy {res['posture_policy']}); mean F_imp [N s] over the points both reach",
             f"{'':18}{'single':>10}{'dual':>10}{'dual/single':>13}"]
    for mat in ("soft", "hard", "wall"):
        for region in ("upper", "lower"):
            e = res["materials"][mat][region]
            lines.append(f"  {mat:>5} {region:<10}{e['mean_single']:>10.4f}{e['mean_dual']:>10.4f}{e['mean_ratio']:>13.3f}")
    return "\n".join(lines)
