"""The paper's simulation (section 5.1, and the testbed of 5.2) reproduced from the bundled models.

``run_paper(out)`` writes the figures (Figs. 5, 6, 7, 9a and both readings of 10a), a CSV of
every map and profile and ``summary.json`` (with ``figures``: each figure of the paper, the file
that reproduces it, its posture policy and what differs from the paper's setup), and returns
the summary. The paper's findings are checked by numbers:

(a) the lower workspace gives more impulse than the upper (``lower_over_upper`` > 1);
(b) hard material gives more impulse than soft (``hard_over_soft`` > 1);
(c) the best sawing stroke runs along x at y around -0.3 m (``best_stroke_y``);
(d) the impulse geometry at the optimal posture is larger than at the non-optimal one, at
    Fig. 7's points (0.3, -0.3) and (0.3, -0.1) m under the policies that reach them; the
    same comparison inside the test workspace is kept as a sensitivity study;

for the testbed, the stroke at y = -0.25 m gives more impulse than at y = -0.35 m (Fig. 9a,
and Fig. 10a read as the single-arm testbed); and for the dual arm (Fig. 10a read as its
text says), the hard-material stroke at y = -0.3 m gives more than at y = -0.1 m.

The paper does not say how the redundant arm's posture is chosen (docs/guide/paper.md):
the main policy is ``straight_wrist``; every finding is also reported under
``horizontal_tool`` and under ``impulse_optimal`` (at every contact point the posture that
maximises F_imp within the joint limits, found by :mod:`impulsekit.optimize`).
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections.abc import Callable
from pathlib import Path

from impulsekit.analysis import stroke_profile
from impulsekit.core.errors import InputError
from impulsekit.core.jsonout import json_safe
from impulsekit.model import load
from impulsekit.optimize.policy import posture_solver
from impulsekit.posture import presets
from impulsekit.studies import paper_maps as ph
from impulsekit.studies import paper_points as pp
from impulsekit.studies.paper_figures import figure_index
from impulsekit.studies.paper_maps import ratio_or_nan

log = logging.getLogger(__name__)

HUMAN = {
    "model": "human_arm",
    "x": (0.35, 0.65),
    "y": (-0.4, 0.4),
    "step": 0.01,
    "speed": 0.6,
    "direction": (1.0, 0.0),
    "restitution": 0.0,
    "materials": {"soft": 0.35, "hard": 0.7},
    # Fig. 7 compares an optimal and a non-optimal posture at (0.3, -0.3) and (0.3, -0.1) m
    # (paper_points.PAPER_POINTS); x = 0.3 lies outside the paper's own test workspace, so the
    # sensitivity study repeats the comparison at the workspace centre x = 0.5 m with the best
    # stroke height against y = -0.1 m.
    "geometry_x": 0.5,
    "nonoptimal_y": -0.1,
    "expected_best_y": -0.3,
    "best_y_tolerance": 0.05,
}
TESTBED = {
    "model": "testbed",
    "speed": 0.1,
    "period": 2.0,
    "x": (0.30, 0.40),  # a 0.1 m cutting stroke: 0.1 m/s for half of the 2 s period
    "optimal_y": -0.25,
    "nonoptimal_y": -0.35,
}
DUAL_MODEL = "dual_arm"  # Fig. 10a's dual-arm reading
MAIN_POLICY = "straight_wrist"
OTHER_POLICY = "horizontal_tool"
OPTIMAL_POLICY = "impulse_optimal"  # impulsekit.optimize: F_imp maximised over the posture at each point


def analyse_human(model, policy: str, out: Path | None, figures: bool, progress: Callable[[str], None], cfg: dict = HUMAN,
                  dual=None) -> dict:
    """Maps, ratios, best stroke, geometry and profiles of the human arm under one policy.

    Given the ``dual`` model, also Fig. 10a's dual-arm reading under the same policy.

    Parameters
    ----------
    model : Model
        The human arm.
    policy : str
        The posture policy (a preset of the model).
    out : pathlib.Path or None
        Folder for the maps (CSV) and figures; None computes only.
    figures : bool
        Draw the figures (with ``out``).
    progress : callable
        Called with a message as each stage starts.
    cfg : dict, default HUMAN
        The study's settings (grid, direction, speed, materials, ...).
    dual : Model, optional
        The dual-arm model, for Fig. 10a's dual-arm reading.

    Returns
    -------
    dict
        The findings' numbers under ``policy``: map ratios, best stroke, paper points, geometry,
        profiles (and ``dual_arm``).
    """
    solver = ph.solver_for(model, policy)
    maps = ph.map_part(model, solver, cfg, out, figures, progress)
    fixed = ph.fixed_part(model, solver, cfg, out, figures, progress, dual=dual)
    return ph.assemble(maps, fixed, cfg, out, figures, policy == MAIN_POLICY)


def analyse_testbed(model, policy: str, out: Path | None, figures: bool, progress: Callable[[str], None]) -> dict:
    """The testbed's simulated impulse profiles (Fig. 9a, and Fig. 10a read as the single-arm testbed).

    The optimal and non-optimal strokes of ``TESTBED``, soft and hard.

    Parameters
    ----------
    model : Model
        The testbed model.
    policy : str
        The posture policy (a preset of the model).
    out : pathlib.Path or None
        Folder for the profiles (CSV) and figures; None computes only.
    figures : bool
        Draw the figures (with ``out``).
    progress : callable
        Called with a message as each stage starts.

    Returns
    -------
    dict
        Per material the mean F_imp per chip (N s) of each stroke and their ratio, and ``hard_over_soft``.
    """
    cfg = TESTBED
    solver = posture_solver(model, policy)
    res: dict = {"posture_policy": policy, "speed": cfg["speed"], "period": cfg["period"], "stroke_x": list(cfg["x"])}
    for mat in ("soft", "hard"):
        progress(f"testbed, {policy}: {mat} strokes")
        profs = []
        for label, py, style in (("optimal", cfg["optimal_y"], "-"), ("non-optimal", cfg["nonoptimal_y"], "--")):
            p = stroke_profile(model, py, *cfg["x"], speed=cfg["speed"], period=cfg["period"], workpiece_mass=mat, solver=solver)
            profs.append((label, p, style))
            res.setdefault(mat, {})[label] = {"y": py, "mean": p.mean(), "fully_reachable": p.fully_reachable()}
        r = res[mat]
        r["optimal_over_nonoptimal"] = ratio_or_nan(r["optimal"]["mean"], r["non-optimal"]["mean"])
        if out is not None:
            for label, p, _ in profs:
                p.to_csv(out / f"testbed_{policy}_{mat}_{label.replace('-', '')}_profile.csv")
            if figures:
                from impulsekit.plotting import figures as plots

                name, fig = ("fig9a_soft", "Fig. 9a") if mat == "soft" else ("fig10a_single_arm_hard", "Fig. 10a, single-arm reading")
                plots.plot_profiles(profs, out / f"testbed_{policy}_{name}_profiles.png",
                                    f"testbed: simulated impulse profile ({fig}), {mat} material")
    res["hard_over_soft"] = ratio_or_nan(res["hard"]["optimal"]["mean"], res["soft"]["optimal"]["mean"])
    return res


def _holds(value: float, ok: bool) -> bool | None:
    """None when the measure cannot be evaluated (NaN: e.g. a region unreachable under the policy)."""
    return None if not math.isfinite(value) else bool(ok)


def findings(h: dict, t: dict) -> list[dict]:
    """The paper's findings under one policy.

    Each has ``posture_policy`` and ``where`` it was evaluated; (d) at Fig. 7's points (None when
    the policy cannot reach them).

    Parameters
    ----------
    h : dict
        The human arm's result (:func:`analyse_human`).
    t : dict
        The testbed's result (:func:`analyse_testbed`).

    Returns
    -------
    list of dict
        One entry per finding: ``id``, ``claim``, ``posture_policy``, ``where``, ``measure``, ``holds``.
    """
    cfg, pol = HUMAN, h["posture_policy"]
    by = h["best_stroke_y"]
    ws = "the paper's test workspace, x 0.35..0.65 m, y -0.4..0.4 m"
    pts = " vs ".join(f"({p[0]:g}, {p[1]:g})" for _, p in pp.PAPER_POINTS)
    tb = TESTBED
    dual = h.get("dual_arm", {}).get("dual", {}).get("comparison", {})
    single = h.get("dual_arm", {}).get("single", {}).get("comparison", {})
    r_dual = dual.get("optimal_over_nonoptimal", math.nan)
    heights = " vs ".join(f"y = {y:g} m" for _, y in pp.DUAL_HEIGHTS)
    return [
        {"id": "a", "claim": "the lower workspace gives more impulse than the upper (soft material)", "posture_policy": pol, "where": ws,
         "measure": f"lower_over_upper = {h['lower_over_upper']:.3f}", "holds": _holds(h["lower_over_upper"], h["lower_over_upper"] > 1)},
        {"id": "b", "claim": "hard material gives more impulse than soft (lower workspace)", "posture_policy": pol, "where": ws,
         "measure": f"hard_over_soft = {h['hard_over_soft']:.3f}", "holds": _holds(h["hard_over_soft"], h["hard_over_soft"] > 1)},
        {"id": "c", "claim": f"the best stroke runs along x at y around {cfg['expected_best_y']} m", "posture_policy": pol, "where": ws,
         "measure": f"best_stroke_y = {by:.3f} m", "holds": _holds(by, abs(by - cfg["expected_best_y"]) <= cfg["best_y_tolerance"] + 1e-9)},
        {"id": "d", "claim": "the external ellipsoid for the optimal region is larger than that of the non-optimal region (Fig. 7)",
         "posture_policy": pol, "where": f"Fig. 7's points {pts} m",
         "measure": pp.paper_points_measure(h["paper_points"]), "holds": h["paper_points"]["holds"]},
        {"id": "testbed", "claim": f"testbed: the stroke at y = {tb['optimal_y']} m gives more impulse than at y = {tb['nonoptimal_y']} m "
         "(Fig. 9a; Fig. 10a read as the single-arm testbed)", "posture_policy": pol,
         "where": f"testbed stroke x {tb['x'][0]:g}..{tb['x'][1]:g} m at {tb['speed']:g} m/s",
         "measure": f"optimal/non-optimal = {t['soft']['optimal_over_nonoptimal']:.3f} (soft), {t['hard']['optimal_over_nonoptimal']:.3f} (hard)",
         "holds": _holds(t["soft"]["optimal_over_nonoptimal"] + t["hard"]["optimal_over_nonoptimal"],
                         t["soft"]["optimal_over_nonoptimal"] > 1 and t["hard"]["optimal_over_nonoptimal"] > 1)},
        {"id": "dual", "claim": f"dual arm, hard material: the stroke at {heights} gives more impulse at the optimal height (Fig. 10a read as its text says)",
         "posture_policy": pol, "where": f"{DUAL_MODEL} stroke x {cfg['x'][0]:g}..{cfg['x'][1]:g} m at {cfg['speed']:g} m/s, the chips both heights reach",
         "measure": (f"optimal/non-optimal = {r_dual:.3f} over {dual.get('common_chips', 0)} of {dual.get('chips', 0)} chips "
                     f"(single arm, same postures: {single.get('optimal_over_nonoptimal', math.nan):.3f})") if dual else "not evaluated",
         "holds": _holds(r_dual, r_dual > 1)},
    ]


def sensitivity_d(h: dict) -> dict:
    """Finding (d) inside the test workspace (x = 0.5 m, best stroke height vs y = -0.1 m).

    Parameters
    ----------
    h : dict
        The human arm's result under one policy (:func:`analyse_human`).

    Returns
    -------
    dict
        ``id``, ``posture_policy``, ``where``, ``measure`` and ``holds``.
    """
    return {"id": "d", "posture_policy": h["posture_policy"],
            "where": f"x = {HUMAN['geometry_x']:g} m, best stroke height y = {h['best_stroke_y']:.2f} m vs y = {HUMAN['nonoptimal_y']:g} m",
            "measure": _geom_measure(h), "holds": h.get("workspace_geometry_optimal_larger")}


def _geom_measure(h: dict) -> str:
    g = h.get("workspace_geometry", {})
    if "optimal" not in g or "non-optimal" not in g:
        return "not evaluated (a geometry point is unreachable)"
    o, n = g["optimal"], g["non-optimal"]
    spans = h.get("optimal_better_at_x_intervals", [])
    where = f"; with the chip the optimal height wins at {h.get('optimal_better_fraction', math.nan):.0%} of the x positions"
    if spans:
        where += " (x in " + ", ".join(f"{lo:.2f}..{hi:.2f}" for lo, hi in spans) + " m)"
    return (f"along the saw {o['along_saw_per_speed']['normalized_workpiece']:.3f} vs {n['along_saw_per_speed']['normalized_workpiece']:.3f} kg "
            f"with the chip, area of the eq. (17) geometry {o['area_normalized']:.3f} vs {n['area_normalized']:.3f}{where}")


def finding_d(per_policy: dict) -> dict:
    """Finding (d) at Fig. 7's points across the policies.

    Evaluated under those that reach both points (holds when it holds under each), with the
    reason for each policy that does not.

    Parameters
    ----------
    per_policy : dict
        Per policy name, its ``human_arm``, ``testbed`` and ``findings``.

    Returns
    -------
    dict
        Finding (d) with ``posture_policy`` (those reaching the points), ``not_reached``, ``measure`` and ``holds``.
    """
    ev = {p: v["human_arm"]["paper_points"] for p, v in per_policy.items()}
    reached = {p: r for p, r in ev.items() if r["holds"] is not None}
    missed = {p: r["reason"] for p, r in ev.items() if r["holds"] is None}
    base = next(f for f in next(iter(per_policy.values()))["findings"] if f["id"] == "d")
    measure = "; ".join(pp.paper_points_measure(r) for r in reached.values())
    if missed:
        measure += ("; " if measure else "") + "; ".join(f"{p} cannot reach them" for p in missed)
    return base | {"posture_policy": list(reached), "not_reached": missed, "measure": measure,
                   "holds": all(r["holds"] for r in reached.values()) if reached else None}


_CHILD: dict = {}  # in the second process: the human arm and its solver per policy, shared by its jobs


def _child_solver(policy: str) -> tuple:
    if policy not in _CHILD:
        model = load(HUMAN["model"])
        _CHILD[policy] = (model, ph.solver_for(model, policy))
    return _CHILD[policy]


def _maps_job(policy: str, out: Path | None, cfg: dict) -> tuple[dict, list[str]]:
    """:func:`~impulsekit.studies.paper_maps.maps_half` of ``policy`` in the second process: its
    result and its progress messages. It draws nothing (nor imports matplotlib): the first
    process draws the maps while this one goes on with :func:`_best_height_job`."""
    msgs: list[str] = []
    model, solver = _child_solver(policy)
    return ph.maps_half(model, solver, cfg, out, msgs.append), msgs


def _best_height_job(policy: str, cfg: dict, best_y: float) -> dict:
    """:func:`~impulsekit.studies.paper_maps.best_height_half` of ``policy`` in the second process."""
    model, solver = _child_solver(policy)
    return ph.best_height_half(model, solver, cfg, best_y)


def run_paper(out: str | Path | None = "paper_out", figures: bool = True, progress: Callable[[str], None] | None = None,
              step: float | None = None, workers: int | None = None) -> dict:
    """Run the whole reproduction; write into ``out`` (None: compute only).

    Parameters
    ----------
    out : str or pathlib.Path, optional, default "paper_out"
        The folder for the maps, profiles, figures and ``summary.json``; None computes only.
    figures : bool, default True
        Draw the figures.
    progress : callable, optional
        Called with a message as each stage starts.
    step : float, optional
        The grid step of the human arm's workspace maps, m; None keeps the paper's
        ``HUMAN["step"]`` (0.01 m). A coarser grid (e.g. 0.02 m) gives the same verdicts faster.
    workers : int, optional
        Processes to use (default: the usable cores). With 2 or more, the impulse-optimal policy's
        human-arm maps and what depends on them run in a second process beside the rest, and
        this one draws them (the same numbers and files; its progress messages arrive when its
        maps are done).

    Returns
    -------
    dict
        The summary: headline ratios, setup, findings, sensitivity, per-policy results, seconds
        (and ``files`` and ``figures`` with ``out``).

    Raises
    ------
    InputError
        If ``step`` is not a positive finite number.
    """
    t0 = time.perf_counter()
    progress = progress or (lambda msg: None)
    cfg = HUMAN if step is None else HUMAN | {"step": float(step)}
    if not (math.isfinite(cfg["step"]) and cfg["step"] > 0):
        raise InputError(f"paper: expected a positive grid step in m, got {step}")
    outp = Path(out) if out is not None else None
    if outp is not None:
        outp.mkdir(parents=True, exist_ok=True)
    human = load(HUMAN["model"])
    policies = [p for p in (MAIN_POLICY, OTHER_POLICY, OPTIMAL_POLICY) if p in presets(human)]
    from impulsekit.studies import second_process

    # the impulse-optimal maps take longer than the other policies together: in a second process,
    # started first, while this one does the rest, that policy's fixed points (Fig. 7's, the strokes) included
    nproc = second_process.usable_cores() if workers is None else int(workers)
    job = second_process.submit(_maps_job, OPTIMAL_POLICY, outp, cfg, workers=nproc) if OPTIMAL_POLICY in policies else None
    if job is not None:
        job.then(_best_height_job, lambda r: (OPTIMAL_POLICY, cfg, r[0]["findings"]["best_stroke_y"]))
        progress(f"human arm, {OPTIMAL_POLICY}: maps and the best height's stroke and geometry in a second process")
    testbed = load(TESTBED["model"])
    dual = load(DUAL_MODEL)
    humans, testbeds = {}, {}
    try:
        for pol in policies:
            if job is None or pol != OPTIMAL_POLICY:
                humans[pol] = analyse_human(human, pol, outp, figures, progress, cfg, dual=dual)
            testbeds[pol] = analyse_testbed(testbed, pol, outp, figures and pol == MAIN_POLICY, progress)
        if job is not None:
            fixed = ph.fixed_part(human, ph.solver_for(human, OPTIMAL_POLICY), cfg, outp, figures, progress, dual=dual)
            half, msgs = job.result()
            for msg in msgs:
                progress(msg)
            if outp is not None and figures:  # while the second process works at the best height
                progress(f"human arm, {OPTIMAL_POLICY}: figures of the maps")
                ph.map_figures(cfg, half, outp)
            part = ph.join_map_halves(half, job.next_result())
            if outp is not None and figures:
                ph.workspace_figure(human, part, outp)
            humans[OPTIMAL_POLICY] = ph.assemble(part, fixed, cfg, outp, figures, OPTIMAL_POLICY == MAIN_POLICY)
    except BaseException:
        if job is not None:
            job.cancel()
        raise
    per_policy = {pol: {"human_arm": humans[pol], "testbed": testbeds[pol], "findings": findings(humans[pol], testbeds[pol])} for pol in policies}
    main = per_policy[MAIN_POLICY]
    h = main["human_arm"]
    headline = [finding_d(per_policy) if f["id"] == "d" else f for f in main["findings"]]
    summary = {
        "paper": "Modeling of External Impulse via the Concept of an Effective Mass in Sawing Task, section 5",
        "posture_policy": MAIN_POLICY,
        "posture_policy_description": h["policy_description"],
        "lower_over_upper": h["lower_over_upper"],
        "hard_over_soft": h["hard_over_soft"],
        "best_stroke_y": h["best_stroke_y"],
        "setup": {"human_arm": dict(cfg), "testbed": dict(TESTBED), "paper_points": dict(pp.PAPER_POINTS),
                  "dual_arm": {"model": DUAL_MODEL, "heights": dict(pp.DUAL_HEIGHTS), "workpiece_mass": "hard"}},
        "findings": headline,
        "sensitivity": {"d": [sensitivity_d(v["human_arm"]) for v in per_policy.values()]},
        "human_arm": h,
        "testbed": main["testbed"],
        "other_policies": {p: v for p, v in per_policy.items() if p != MAIN_POLICY},
        "seconds": None,
    }
    summary["seconds"] = round(time.perf_counter() - t0, 2)
    if outp is not None:
        summary["files"] = sorted(p.name for p in outp.iterdir() if p.suffix in (".png", ".csv"))
        summary["figures"] = figure_index(summary, policies, MAIN_POLICY)
        (outp / "summary.json").write_text(json.dumps(json_safe(summary), indent=2, sort_keys=False) + "\n")
    return summary


def _verdict(holds: bool | None) -> str:
    return "HOLDS" if holds else "NOT EVALUATED" if holds is None else "DOES NOT HOLD"


def report(summary: dict) -> str:
    """The printed table: the findings under the main policy, and what changes under the other.

    Parameters
    ----------
    summary : dict
        The result of :func:`run_paper`.

    Returns
    -------
    str
        The table.
    """
    lines = []
    h, t = summary["human_arm"], summary["testbed"]
    lines.append(f"impulsekit paper: {summary['paper']}")
    lines.append(f"posture policy: {summary['posture_policy']} -- {summary['posture_policy_description']}")
    lines.append("")
    lines.append(f"{'human arm, 0.6 m/s along +x':<44}{'upper (y>0)':>14}{'lower (y<0)':>14}")
    mi = h["mean_impulse"]
    lines.append(f"{'  mean F_imp, soft (0.35 kg) [N s]':<44}{mi['soft_upper']:>14.4f}{mi['soft_lower']:>14.4f}")
    lines.append(f"{'  mean F_imp, hard (0.7 kg) [N s]':<44}{mi['hard_upper']:>14.4f}{mi['hard_lower']:>14.4f}")
    rf = h["reachable_fraction"]
    lines.append(f"{'  reachable grid points':<44}{rf['upper']:>13.0%} {rf['lower']:>13.0%}")
    lines.append(f"  best stroke along x (0.35..0.65 m): y = {h['best_stroke_y']:.2f} m, mean {h['best_stroke_mean_impulse']:.4f} N s (soft)")
    lines.append(f"testbed, 0.1 m/s, 2 s period, stroke x {t['stroke_x'][0]}..{t['stroke_x'][1]} m: mean F_imp per chip [N s]")
    for mat in ("soft", "hard"):
        r = t[mat]
        lines.append(f"  {mat}: y = {r['optimal']['y']} m {r['optimal']['mean']:.4f}, y = {r['non-optimal']['y']} m {r['non-optimal']['mean']:.4f}")
    d = h.get("dual_arm", {}).get("dual", {})
    if d:
        lines.append(f"dual arm, hard, {h['dual_arm']['speed']} m/s, stroke x {h['dual_arm']['stroke_x'][0]}..{h['dual_arm']['stroke_x'][1]} m: "
                     + ", ".join(f"y = {d[k]['y']:g} m {d[k]['mean']:.4f}" for k in ("optimal", "non-optimal")) + " N s")
    lines.append("")
    lines.append("findings of the paper:")
    for f in summary["findings"]:
        pol = f["posture_policy"] if isinstance(f["posture_policy"], str) else ", ".join(f["posture_policy"]) or "no policy"
        lines.append(f"  ({f['id']}) {f['claim']}: {_verdict(f['holds'])}")
        lines.append(f"      [{pol}; {f['where']}] {f['measure']}")
    lines.append("")
    lines.append("sensitivity study: finding (d) inside the test workspace instead of at Fig. 7's points:")
    for f in summary["sensitivity"]["d"]:
        lines.append(f"  {f['posture_policy']}: {_verdict(f['holds'])} at {f['where']}: {f['measure']}")
    for pol, v in summary["other_policies"].items():
        lines.append("")
        lines.append(f"under the posture policy {pol} ({v['human_arm']['policy_description']}):")
        for f, f0 in zip(v["findings"], summary["findings"]):
            change = "unchanged" if f["holds"] == f0["holds"] else ("now holds" if f["holds"] else "no longer holds" if f["holds"] is False else "cannot be evaluated")
            lines.append(f"  ({f['id']}) {_verdict(f['holds'])} ({f['measure']}) -- {change}")
        rf = v["human_arm"]["reachable_fraction"]
        lines.append(f"  reachable grid points: upper {rf['upper']:.0%}, lower {rf['lower']:.0%}")
    lines.append("")
    lines.append(f"done in {summary['seconds']} s")
    return "\n".join(lines)
