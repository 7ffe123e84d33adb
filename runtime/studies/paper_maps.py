"""The human arm's part of the paper's reproduction under one posture policy, in pieces that
may run in two processes.

:func:`maps_half` computes the soft and hard workspace maps and findings a-c from them;
:func:`best_height_half` what needs the best stroke height (the sensitivity study of d, the
stroke there); :func:`join_map_halves` joins the two (:func:`map_part` does all three in
turn). :func:`fixed_part` computes what lies at fixed points (Fig. 7's points, the stroke at the
non-optimal height, Fig. 10a's dual-arm strokes). The pieces share nothing but the posture
solver's answers (a :class:`~impulsekit.studies.paper_points.CachedSolver`, which only saves
repeated work: every answer depends on its targets alone), so :mod:`impulsekit.studies.paper`
may compute the impulse-optimal maps and the best height in a second process while the first
does the rest and draws (:func:`map_figures`, :func:`workspace_figure`); :func:`assemble`
gives the same result, key for key, as :func:`~impulsekit.studies.paper.analyse_human`
computing everything in one process.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from impulsekit.analysis import grid, impulse_map, intervals, stroke_profile
from impulsekit.core.errors import InputError
from impulsekit.optimize.policy import posture_solver
from impulsekit.studies import paper_points as pp


def ratio_or_nan(a: float, b: float) -> float:
    """``a / b``, or nan when ``b`` is 0 or either is not finite (a summary's ratios of mean impulses).

    Parameters
    ----------
    a, b : float
        Numerator and denominator.

    Returns
    -------
    float
        The ratio, or nan.
    """
    return a / b if b and math.isfinite(a) and math.isfinite(b) else math.nan


def _map_findings(soft, hard, policy: str, description: str) -> dict:
    """Ratios of the soft and hard maps (findings a, b) and the best stroke height (c)."""
    upper, lower = soft.region("upper"), soft.region("lower")
    both = soft.reachable & lower
    res: dict = {
        "posture_policy": policy,
        "policy_description": description,
        "reachable_fraction": {"upper": float(np.mean(soft.reachable[upper])), "lower": float(np.mean(soft.reachable[lower]))},
        "mean_impulse": {
            "soft_upper": soft.mean(upper), "soft_lower": soft.mean(lower),
            "hard_upper": hard.mean(upper), "hard_lower": hard.mean(lower),
        },
        "lower_over_upper": ratio_or_nan(soft.mean(lower), soft.mean(upper)),
        "hard_over_soft": float(np.mean(hard.impulse[both] / soft.impulse[both])) if both.any() else math.nan,
        "max_impulse_soft": dict(zip(("x", "y", "impulse"), soft.argmax())),
    }
    try:
        res["best_stroke_y"], res["best_stroke_mean_impulse"] = soft.best_stroke()
    except InputError:
        res["best_stroke_y"], res["best_stroke_mean_impulse"] = math.nan, math.nan
    return res


def _geometry(model, solver, cfg: dict, res: dict) -> list:
    """Sensitivity study of finding (d): the geometry at the best stroke height against y = -0.1 m
    at the workspace centre; fills ``res["workspace_geometry"]``."""
    gx = cfg["geometry_x"]
    geoms = []
    for label, gy in (("optimal", res["best_stroke_y"]), ("non-optimal", cfg["nonoptimal_y"])):
        if not math.isfinite(gy):
            continue
        sol = solver.solve(np.array([[gx, gy]]))
        if not sol.reachable[0]:
            continue
        entry, g = pp.geometry_entry(model, sol.q[0], (gx, gy), cfg)
        res.setdefault("workspace_geometry", {})[label] = entry
        geoms.append((f"{label} region (x, y) = ({gx:g}, {gy:.2f})", g))
    return geoms


def _rows_compared(soft, cfg: dict, best_y: float) -> dict:
    """The comparison at every x of the workspace, from the map rows nearest the best and the
    non-optimal height (the sensitivity study of d); empty without a best height."""
    if not math.isfinite(best_y):
        return {}
    io = int(np.argmin(abs(soft.y - best_y)))
    inn = int(np.argmin(abs(soft.y - cfg["nonoptimal_y"])))
    ok = soft.reachable[io] & soft.reachable[inn]
    better = ok & (soft.impulse[io] > soft.impulse[inn])
    return {"optimal_better_at_x": [float(v) for v in soft.x[better]],
            "optimal_better_at_x_intervals": intervals(soft.x, better),  # gaps stay visible
            "optimal_better_fraction": float(better.sum() / ok.sum()) if ok.any() else math.nan}


def solver_for(model, policy: str) -> pp.CachedSolver:
    """The posture solver both halves use: the policy's, remembering its answers.

    Parameters
    ----------
    model : Model
        The human arm.
    policy : str
        The posture policy (a preset of the model).

    Returns
    -------
    CachedSolver
        Both maps, the strokes and the dual arm's left arm share its points.
    """
    return pp.CachedSolver(posture_solver(model, policy))


def maps_half(model, solver, cfg: dict, out: Path | None, progress: Callable[[str], None]) -> dict:
    """The soft and hard maps, findings a-c from them and the map rows' comparison; writes the maps (CSV).

    Parameters
    ----------
    model : Model
        The human arm.
    solver : CachedSolver
        The policy's solver (:func:`solver_for`).
    cfg : dict
        The study's settings (grid, direction, speed, materials, ...).
    out : pathlib.Path or None
        Folder for the maps; None computes only.
    progress : callable
        Called with a message as each stage starts.

    Returns
    -------
    dict
        ``findings`` (the map ratios and best stroke ``best_stroke_y``, m), ``rows`` (the
        optimal against the non-optimal map row) and ``maps`` (per material the
        :class:`~impulsekit.analysis.ImpulseMap`).
    """
    policy = solver.policy.name
    x = grid(*cfg["x"], cfg["step"])
    y = grid(*cfg["y"], cfg["step"])
    maps = {}
    for mat in cfg["materials"]:
        progress(f"human arm, {policy}: {mat} map")
        maps[mat] = impulse_map(model, x, y, solver=solver, direction=cfg["direction"], speed=cfg["speed"], workpiece_mass=mat)
    res = _map_findings(maps["soft"], maps["hard"], policy, solver.policy.description)
    if out is not None:
        for mat, mp in maps.items():
            mp.to_csv(out / f"human_arm_{policy}_{mat}_map.csv")
    return {"findings": res, "rows": _rows_compared(maps["soft"], cfg, res["best_stroke_y"]), "maps": maps}


def best_height_half(model, solver, cfg: dict, best_y: float) -> dict:
    """What needs the best stroke height: the geometry there and at the non-optimal height (the
    sensitivity study of d), and the soft stroke at the best height.

    Parameters
    ----------
    model : Model
        The human arm.
    solver : CachedSolver
        The policy's solver (:func:`solver_for`).
    cfg : dict
        The study's settings.
    best_y : float
        The soft map's best stroke height, m (NaN: none).

    Returns
    -------
    dict
        ``workspace_geometry`` (per reachable height its Fig. 7 numbers), ``geometries`` (its
        (label, geometry) pairs, for the figure) and ``optimal_profile`` (a
        :class:`~impulsekit.analysis.StrokeProfile`, or None without a best height).
    """
    ws: dict = {"best_stroke_y": best_y}
    geoms = _geometry(model, solver, cfg, ws)
    ok = math.isfinite(best_y)
    prof = stroke_profile(model, best_y, *cfg["x"], speed=cfg["speed"], workpiece_mass="soft", solver=solver) if ok else None
    return {"workspace_geometry": ws.get("workspace_geometry"), "geometries": geoms, "optimal_profile": prof}


def join_map_halves(maps: dict, best: dict) -> dict:
    """:func:`maps_half` and :func:`best_height_half` as one result, in the order one process computes them.

    Parameters
    ----------
    maps : dict
        :func:`maps_half`'s result.
    best : dict
        :func:`best_height_half`'s result at its best stroke height.

    Returns
    -------
    dict
        ``findings``, ``workspace`` (the sensitivity study of d), ``optimal_profile``, ``maps``
        and ``workspace_geometries``: what :func:`assemble` and :func:`map_figures` take.
    """
    ws: dict = {} if best["workspace_geometry"] is None else {"workspace_geometry": best["workspace_geometry"]}
    ws |= maps["rows"]
    gm = ws.get("workspace_geometry", {})
    ws["workspace_geometry_optimal_larger"] = (
        pp.geometry_larger(gm["optimal"], gm["non-optimal"]) if "optimal" in gm and "non-optimal" in gm else None
    )
    return {"findings": maps["findings"], "workspace": ws, "optimal_profile": best["optimal_profile"], "maps": maps["maps"],
            "workspace_geometries": best["geometries"]}


def map_part(model, solver, cfg: dict, out: Path | None, figures: bool, progress: Callable[[str], None]) -> dict:
    """The maps and what depends on them (:func:`maps_half` and :func:`best_height_half`, joined);
    with ``figures``, draws them (:func:`map_figures`, :func:`workspace_figure`).

    Parameters
    ----------
    model : Model
        The human arm.
    solver : CachedSolver
        The policy's solver (:func:`solver_for`).
    cfg : dict
        The study's settings (grid, direction, speed, materials, ...).
    out : pathlib.Path or None
        Folder for the maps and figures; None computes only.
    figures : bool
        Draw the figures (with ``out``).
    progress : callable
        Called with a message as each stage starts.

    Returns
    -------
    dict
        :func:`join_map_halves`'s result.
    """
    half = maps_half(model, solver, cfg, out, progress)
    part = join_map_halves(half, best_height_half(model, solver, cfg, half["findings"]["best_stroke_y"]))
    if out is not None and figures:
        progress(f"human arm, {solver.policy.name}: figures of the maps")
        map_figures(cfg, part, out)
        workspace_figure(model, part, out)
    return part


def map_figures(cfg: dict, part: dict, out: Path) -> None:
    """Figs. 5, 6: the maps and their surfaces.

    Parameters
    ----------
    cfg : dict
        The study's settings (the speed in the surfaces' title).
    part : dict
        :func:`maps_half`'s or :func:`join_map_halves`'s result (its ``findings`` and ``maps``).
    out : pathlib.Path
        The folder of the figures.
    """
    from impulsekit.plotting import figures as plots

    res, maps = part["findings"], part["maps"]
    policy = res["posture_policy"]
    tag = f"human_arm_{policy}"
    soft, hard = maps["soft"], maps["hard"]
    plots.plot_map(soft, out / f"{tag}_fig5a_soft_upper.png", region="upper")
    plots.plot_map(soft, out / f"{tag}_fig5b_soft_lower.png", region="lower", stroke="best")
    plots.plot_map(hard, out / f"{tag}_fig6_hard_lower.png", region="lower", stroke=(res["best_stroke_y"], "best stroke height of the soft map"))
    plots.plot_map_surface(
        [("(a) soft, upper region", soft, "upper"), ("(b) soft, lower region", soft, "lower"), ("hard, lower region", hard, "lower")],
        out / f"{tag}_fig5_fig6_surfaces.png",
        f"human arm: external impulse at {cfg['speed']} m/s along +x, posture policy {policy}",
    )


def workspace_figure(model, part: dict, out: Path) -> None:
    """The sensitivity study of Fig. 7 (the geometry at the best and the non-optimal height), when both are drawn.

    Parameters
    ----------
    model : Model
        The human arm.
    part : dict
        :func:`join_map_halves`'s result.
    out : pathlib.Path
        The folder of the figure.
    """
    geoms = part["workspace_geometries"]
    if not geoms:
        return
    from impulsekit.plotting import figures as plots

    policy = part["findings"]["posture_policy"]
    held = part["workspace"]["workspace_geometry_optimal_larger"]
    plots.plot_geometry(model, geoms, out / f"human_arm_{policy}_fig7_sensitivity_geometry.png",
                        f"human arm: Fig. 7's comparison inside the test workspace (sensitivity study), policy {policy}\n"
                        + ("(d) holds here" if held else "(d) does not hold here" if held is False else "(d) not evaluated here"))


def fixed_part(model, solver, cfg: dict, out: Path | None, figures: bool, progress: Callable[[str], None], dual=None) -> dict:
    """What lies at fixed points: Fig. 7's points (drawn), the soft stroke at the non-optimal
    height and, given the ``dual`` model, Fig. 10a's dual-arm strokes.

    Parameters
    ----------
    model : Model
        The human arm.
    solver : CachedSolver
        The policy's solver (:func:`solver_for`).
    cfg : dict
        The study's settings (the non-optimal height, speed, stroke range, ...).
    out : pathlib.Path or None
        Folder for the figures; None computes only.
    figures : bool
        Draw Fig. 7 at the paper's points (with ``out``).
    progress : callable
        Called with a message as each stage starts.
    dual : Model, optional
        The dual-arm model.

    Returns
    -------
    dict
        ``paper_points`` (finding d there, a dict), ``nonoptimal_profile`` (a
        :class:`~impulsekit.analysis.StrokeProfile`) and ``dual`` (the profiles of
        :func:`~impulsekit.studies.paper_points.dual_stroke_profiles`, or None).
    """
    policy = solver.policy.name
    progress(f"human arm, {policy}: Fig. 7's points and the stroke at y = {cfg['nonoptimal_y']:g} m")
    pts, geoms = pp.at_paper_points(model, solver, cfg)
    if out is not None and figures and geoms:
        from impulsekit.plotting import figures as plots

        verdict = "optimal larger: (d) holds" if pts["holds"] else "optimal not larger: (d) does not hold"
        o, n = (pts["geometry"][k]["along_saw_per_speed"]["normalized_workpiece"] for k in ("optimal", "non-optimal"))
        plots.plot_geometry(model, geoms, out / f"human_arm_{policy}_fig7_geometry.png",
                            f"human arm: normalised external impulse geometry at Fig. 7's points, policy {policy}\n"
                            f"along the saw with the chip {o:.3f} vs {n:.3f} kg; {verdict}")
    py = cfg["nonoptimal_y"]
    prof = stroke_profile(model, py, *cfg["x"], speed=cfg["speed"], workpiece_mass="soft", solver=solver) if math.isfinite(py) else None
    profs = None
    if dual is not None:
        progress(f"dual arm, {policy}: hard strokes (Fig. 10a)")
        profs = pp.dual_stroke_profiles(dual, model, solver, cfg, "hard")
    return {"paper_points": pts, "nonoptimal_profile": prof, "dual": profs}


def assemble(maps: dict, fixed: dict, cfg: dict, out: Path | None, figures: bool, dual_figure: bool) -> dict:
    """The result of both halves, in the order one process computes it; draws the stroke profiles and writes Fig. 10a's dual arm.

    Parameters
    ----------
    maps : dict
        :func:`map_part`'s result.
    fixed : dict
        :func:`fixed_part`'s result (the same policy).
    cfg : dict
        The study's settings.
    out : pathlib.Path or None
        Folder for the profiles (CSV) and figures; None computes only.
    figures : bool
        Draw the stroke profiles (with ``out``).
    dual_figure : bool
        Also draw Fig. 10a's dual-arm reading (with ``out``).

    Returns
    -------
    dict
        The findings' numbers under the policy: map ratios, best stroke, paper points, geometry,
        profiles (and ``dual_arm``).
    """
    res = dict(maps["findings"])
    res["paper_points"] = fixed["paper_points"]
    res |= maps["workspace"]
    policy = res["posture_policy"]
    profiles = []
    for label, p, style in (("optimal", maps["optimal_profile"], "-"), ("non-optimal", fixed["nonoptimal_profile"], "--")):
        if p is not None:
            profiles.append((label, p, style))
            res.setdefault("stroke_mean_impulse", {})[label] = {"y": p.height, "mean": p.mean(), "fully_reachable": p.fully_reachable()}
    if out is not None and figures and profiles:
        from impulsekit.plotting import figures as plots

        plots.plot_profiles(profiles, out / f"human_arm_{policy}_stroke_profiles.png", "human arm: impulse profile of a sawing stroke")
    if fixed["dual"] is not None:
        res["dual_arm"] = _fig10_dual(fixed["dual"], cfg, out, figures and dual_figure, policy)
    return res


def _fig10_dual(profs: dict, cfg: dict, out: Path | None, figures: bool, policy: str) -> dict:
    """Fig. 10a read as its text says: the dual arm sawing hard material at the optimal and the
    non-optimal height; CSV per stroke, the figure with the single arm's strokes beside."""
    name = profs["dual"]["optimal"].model
    res: dict = {"model": name, "posture_policy": policy, "workpiece_mass": "hard", "speed": cfg["speed"], "stroke_x": list(cfg["x"]),
                 "left_arm": "the single arm's posture under the policy; the right arm from the closure"}
    for key in ("dual", "single"):
        d, o, n = profs[key], profs[key]["optimal"], profs[key]["non-optimal"]
        res[key] = {lab: {"y": p.height, "mean": p.mean(), "fully_reachable": p.fully_reachable()} for lab, p in d.items()}
        res[key]["comparison"] = pp.compare_profiles(o, n)
    if out is not None:
        for lab, p in profs["dual"].items():
            p.to_csv(out / f"{name}_{policy}_hard_{lab.replace('-', '')}_profile.csv")
        if figures:
            from impulsekit.plotting import figures as plots

            lines = [(f"dual arm, {lab}", p, st) for (lab, p), st in zip(profs["dual"].items(), ("-", "--"))]
            lines += [(f"single arm, {lab}", p, st) for (lab, p), st in zip(profs["single"].items(), (":", "-."))]
            c = res["dual"]["comparison"]
            plots.plot_profiles(lines, out / f"{name}_{policy}_fig10a_hard_profiles.png",
                                f"dual arm ({name}): simulated impulse profile, hard material (Fig. 10a, dual-arm reading)\n"
                                f"optimal/non-optimal over the {c['common_chips']} chips both heights reach: {c['optimal_over_nonoptimal']:.3f}")
    return res
