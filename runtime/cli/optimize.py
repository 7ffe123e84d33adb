"""Subcommands ``optimize`` and ``stroke``: the impulse-optimal posture and sawing stroke (IPOPT).

Exit status: 0 with an answer; 1 when the optimisation has none (infeasible, unbounded
impulse against a rigid wall, or no start converged: the reason on stderr, and with
``--json`` the result object with ``success: false`` on stdout); 2 for bad input (one line,
nothing written).
"""

from __future__ import annotations

import json
import math
import sys

from impulsekit.cli.common import (
    JSON_HELP,
    MODEL_HELP,
    OUT_HELP,
    Writer,
    add_line_args,
    emit_json,
    floats,
    fmt,
    line_arg,
    out_dir,
    print_files,
    workpiece_json,
    workpiece_text,
)
from impulsekit.cli.constraints import add_constraint_args, add_task_args, parse_constraints, task_from_args
from impulsekit.core import sizes
from impulsekit.core.errors import InputError
from impulsekit.core.jsonout import json_clean

EXIT_NO_ANSWER = 1

OPT_UNITS = {"impulse, mean_impulse, min_impulse, *.impulse": "N s", "joints": "rad or m (per joint type)", "contact_point, height": "m",
             "tool_angle": "rad", "arm_effective_mass": "kg", "internal_impulse.*.force": "N s", "internal_impulse.*.moment": "N m s",
             "task.speed": "m/s", "seconds": "s"}


# ----------------------------------------------------------------------------- optimize


def cmd_optimize(args) -> int:
    from impulsekit.model import load
    from impulsekit.optimize import PostureOptimizer

    model = load(args.model)
    cons = parse_constraints(args, model)
    task = task_from_args(args, model)
    out = out_dir(args, create=False)
    opt = PostureOptimizer(model)
    res = opt.solve(cons, starts=args.starts, **task)
    files: list[str] = []
    d = result_json(model, res.to_dict(), task, args.mass_defaulted)
    if out is not None:
        w = Writer(out)
        try:
            tag = f"{model.name}_optimum"
            w.path(f"{tag}.json").write_text(json.dumps(json_clean(d), indent=2) + "\n")
            res.to_csv(w.path(f"{tag}_starts.csv"))
            if res.success and not args.no_figure:
                if model.planar:
                    from impulsekit.plotting import optimize as plots_optimize

                    grid = plots_optimize.optimum_map(opt, res, cons, task, step=args.map_step)
                    plots_optimize.plot_optimum(model, res, grid, w.path(f"{tag}.png"), region=cons.region)
                else:
                    from impulsekit.plotting import spatial

                    spatial.plot_optimum_3d(model, res, w.path(f"{tag}.png"), region=cons.region)
            files = w.commit()
        finally:
            w.discard()
    d = d | {"files": files}
    if args.json:
        emit_json(d)
    else:
        _print_optimum(model, res, task, args.mass_defaulted)
        print_files(files)
    if not res.success:
        # the reason once, on stderr (the text output above does not repeat it)
        print(f"impulsekit optimize: {res.status}: {res.message}", file=sys.stderr)
        return EXIT_NO_ANSWER
    return 0


def result_json(model, d: dict, task: dict, defaulted: bool) -> dict:
    """An optimisation result as the schema family writes it.

    The workpiece as ``{"name", "mass_kg"}``, postures as joint-name-to-value objects.

    Parameters
    ----------
    model : Model
        The loaded model (its joint names).
    d : dict
        The result's ``to_dict()``.
    task : dict
        The task (:func:`~impulsekit.cli.constraints.task_from_args`).
    defaulted : bool
        Whether the workpiece is the default.

    Returns
    -------
    dict
        A copy with ``workpiece``, ``units`` and the local optima's postures by joint name.
    """
    d = dict(d)
    t = dict(d.get("task", {}))
    t.pop("workpiece_mass", None)
    d["task"] = t
    d["workpiece"] = workpiece_json(task["workpiece_mass"], defaulted)
    d["units"] = OPT_UNITS
    names = list(model.joints)
    if "local_optima" in d:
        d["local_optima"] = [{("joints" if k == "q" else k): (dict(zip(names, v)) if k == "q" else v) for k, v in o.items()}
                             for o in d["local_optima"]]
    return d


def _print_optimum(model, res, task, defaulted: bool = False) -> None:
    n_ok = sum(s.success for s in res.starts)
    head = (f"{model.name}: {res.status}; {len(res.starts)} starts, {n_ok} converged, {len(res.local_optima)} distinct local optima, "
            f"{res.iterations} IPOPT iterations, {res.seconds * 1e3:.0f} ms")
    print(head)
    print(f"  constraints: {res.constraints['summary']}")
    if not (res.success or res.status == "unbounded"):
        print(f"  workpiece {workpiece_text(task['workpiece_mass'], defaulted)}; no answer (the reason is on stderr)")
        return
    print(f"  impulse F_imp {res.impulse:.6g} N s  (workpiece {workpiece_text(task['workpiece_mass'], defaulted)}, {task['speed']:g} m/s along {fmt(res.direction, 5)})")
    print("  posture " + "  ".join(f"{j} {v:.5g}" for j, v in zip(model.joints, res.q)))
    tool = f", tool angle {res.orientation:.5g} rad" if model.planar else ""
    print(f"  contact point {fmt(res.contact_point, 5)} m{tool}; arm effective mass along n {res.arm_effective_mass:.5g} kg")
    if all(math.isfinite(v) for v in res.internal_force):
        print("  internal impulse |F| " + "  ".join(f"{j} {v:.4g}" for j, v in zip(model.joints, res.internal_force)) + " N s")
    if res.active_constraints:
        print("  active constraints (dF_imp / d bound):")
        for a in res.active_constraints:
            print(f"    {a.name:<44} {a.impulse_sensitivity:+.4g}")
    else:
        print("  no constraint is active: an interior optimum")


# ----------------------------------------------------------------------------- stroke


def cmd_stroke(args) -> int:
    from impulsekit.model import load
    from impulsekit.optimize import StrokeOptimizer

    model = load(args.model)
    cons = parse_constraints(args, model)
    task = task_from_args(args, model)
    if args.direction is None:
        task["direction"] = None
    line = line_arg(args, model, task["direction"])
    x = [line.x0, line.x1]
    if args.points < 2:
        raise InputError(f"--points: expected at least 2, got {args.points}")
    sizes.check_count(args.points, "--points", sizes.MAX_POINTS, "stroke points", "one NLP over all of them")
    h = floats(args.height, "--height")
    if len(h) == 1:
        h = [h[0], h[0]]
    if len(h) != 2 or not h[0] <= h[1]:
        raise InputError(f"--height: expected YMIN,YMAX with YMIN <= YMAX (or one height), got {args.height}")
    step = "auto"
    if args.max_step and args.max_step.strip().lower() in ("auto", "none"):
        step = None if args.max_step.strip().lower() == "none" else "auto"
    elif args.max_step:
        sv = floats(args.max_step, "--max-step")
        if len(sv) not in (1, model.n) or any(v <= 0 for v in sv):
            raise InputError(f"--max-step: expected one positive bound or {model.n} (one per joint), got {args.max_step}")
        step = sv[0] if len(sv) == 1 else sv
    out = out_dir(args, create=False)
    so = StrokeOptimizer(model)
    res = so.solve((x[0], x[1]), args.points, tuple(h), cons, objective=args.objective, max_step=step, starts=args.starts, **task,
                   origin=line.origin, axis=line.axis, normal=line.height_axis)
    files: list[str] = []
    d = result_json(model, res.to_dict(), task, args.mass_defaulted) | {"line": line.to_dict()}
    if out is not None:
        w = Writer(out)
        try:
            tag = f"{model.name}_stroke"
            w.path(f"{tag}.json").write_text(json.dumps(json_clean(d), indent=2) + "\n")
            res.to_csv(w.path(f"{tag}.csv"))
            if res.success and not args.no_figure:
                if model.planar:
                    from impulsekit.plotting import optimize as plots_optimize

                    grid = plots_optimize.stroke_map(so.posture, res, cons, task, step=args.map_step)
                    plots_optimize.plot_stroke(model, res, grid, w.path(f"{tag}.png"))
                else:
                    from impulsekit.plotting import spatial

                    spatial.plot_stroke_3d(model, res, w.path(f"{tag}.png"))
            files = w.commit()
        finally:
            w.discard()
    d = d | {"files": files}
    if args.json:
        emit_json(d)
    else:
        n_ok = sum(s["success"] for s in res.starts)
        print(f"{model.name}: stroke of {args.points} points, s {x[0]:g}..{x[1]:g} m, height in [{h[0]:g}, {h[1]:g}] m, {args.objective} F_imp: "
              f"{res.status}; {len(res.starts)} starts, {n_ok} converged, {res.iterations} IPOPT iterations, {res.seconds:.2f} s")
        print(f"  {line.describe()}")
        print(f"  workpiece {workpiece_text(task['workpiece_mass'], args.mass_defaulted)}")
        if res.success:
            print(f"  best height {res.height:.5g} m: mean F_imp {res.mean:.6g} N s, minimum {res.minimum:.6g} N s")
            ch = abs(res.posture_change).max(axis=0)
            print("  largest posture change between neighbouring points: " + "  ".join(f"{j} {v:.4g}" for j, v in zip(model.joints, ch)))
            bound = res.constraints["max_step"]
            if bound is None:
                print("  posture change between neighbouring points unbounded (--max-step none): the postures may jump from one branch "
                      "to another between them")
            else:
                print("  posture change bounded by " + "  ".join(f"{j} {b:.4g}" for j, b in zip(model.joints, bound) if math.isfinite(b))
                      + (" (--max-step auto, the default)" if step == "auto" else ""))
            if res.active_constraints:
                kinds = {}
                for a in res.active_constraints:
                    kinds[a.kind] = kinds.get(a.kind, 0) + 1
                print("  active constraints: " + ", ".join(f"{k} x{v}" for k, v in kinds.items()))
            at = [a.name for a in res.active_constraints if a.kind == "posture_change"]
            for name in at[:5]:  # where the stroke swings as fast as the bound lets it (unbounded, it may jump there)
                print(f"  at its bound: {name}")
            if len(at) > 5:
                print(f"  ... and {len(at) - 5} more posture changes at their bound (--json lists them)")
        print_files(files)
    if not res.success:
        print(f"impulsekit stroke: {res.status}: {res.message}", file=sys.stderr)
        return EXIT_NO_ANSWER
    return 0


# ----------------------------------------------------------------------------- registration


def register(sub) -> None:
    """Add the ``optimize`` and ``stroke`` subcommands.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's subcommands.
    """
    o = sub.add_parser(
        "optimize", help="the posture maximising the impulse under constraints (IPOPT, multi-start)",
        description="Maximise F_imp (eq. 19) over the joints with IPOPT (exact derivatives of the generated functions) from "
                    "deterministic Halton starts, under joint limits, a region of the contact point, tool angle bounds and "
                    "internal-impulse bounds. Exit status 1 when there is no answer (infeasible, unbounded against a wall).",
    )
    o.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    add_constraint_args(o)
    add_task_args(o, "contact direction (default +x); tool / -tool: along the tool axis (the saw moves along its blade)")
    o.add_argument("--starts", type=int, default=16, metavar="N", help="multi-start seeds (default 16)")
    o.add_argument("--out", metavar="DIR", help=OUT_HELP.format(files="writes MODEL_optimum.json, MODEL_optimum_starts.csv and MODEL_optimum.png"))
    o.add_argument("--no-figure", action="store_true", help="with --out: skip the figure")
    o.add_argument("--map-step", type=float, metavar="M", help="grid step of the figure's impulse map, m (default: 1/40 of the region)")
    o.add_argument("--json", action="store_true", help=JSON_HELP.format(command="optimize"))
    o.set_defaults(func=cmd_optimize)

    s = sub.add_parser(
        "stroke", help="the best height and postures for a whole sawing stroke",
        description="Optimise the height of a straight sawing stroke (the points origin + s axis + height height-axis) and a posture at "
                    "each of its points, maximising the mean or the minimum F_imp along it, with optional limits on the posture change "
                    "between neighbouring points.",
    )
    s.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    add_line_args(s, direction=True)
    s.add_argument("--points", type=int, default=31, metavar="K", help="stroke points (default 31)")
    s.add_argument("--height", default="-0.4,0.4", metavar="HMIN,HMAX", help="bounds on the stroke height along --height-axis, m, or one height (default -0.4,0.4)")
    s.add_argument("--objective", choices=("mean", "min"), default="mean", help="maximise the mean (default) or the minimum F_imp")
    s.add_argument("--max-step", metavar="auto|none|RAD[,RAD,...]",
                   help="bound on the posture change between neighbouring points, per joint (default auto: every revolute joint's by "
                        "max(pi/4, 10 rad/m x the point spacing), so that the postures cannot jump between branches; none: unbounded); "
                        "where the bound binds, the output says so")
    add_constraint_args(s, region=False)
    add_task_args(s, "contact direction (default along the stroke); tool / -tool: along the tool axis")
    s.add_argument("--starts", type=int, default=8, metavar="N", help="multi-start seeds (default 8)")
    s.add_argument("--out", metavar="DIR", help=OUT_HELP.format(files="writes MODEL_stroke.json, MODEL_stroke.csv and MODEL_stroke.png"))
    s.add_argument("--no-figure", action="store_true", help="with --out: skip the figure")
    s.add_argument("--map-step", type=float, metavar="M", help="grid step of the figure's impulse map, m")
    s.add_argument("--json", action="store_true", help=JSON_HELP.format(command="stroke"))
    s.set_defaults(func=cmd_stroke)
