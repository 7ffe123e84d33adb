"""``impulsekit sensitivity`` and ``impulsekit design``: the impulse's sensitivity to a parametric model's parameters, and impulse-optimal design."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

from impulsekit.cli.common import add_mass_arg, direction_arg, emit_json, floats, floats_n, mass_arg, print_files, workpiece_json
from impulsekit.core.errors import InputError, UsageError

PAPER_WORKSPACE = ((0.35, 0.65), (-0.4, 0.4))
"""The paper's test workspace (x, y ranges, m)."""


def _params(items, what: str = "--param") -> dict[str, float]:
    out = {}
    for item in items or []:
        for part in item.replace(",", " ").split():
            name, eq, value = part.partition("=")
            if not eq:
                raise UsageError(f"{what}: expected NAME=VALUE, got {part!r}")
            try:
                out[name] = float(value)
            except ValueError:
                raise UsageError(f"{what}: {name}: expected a number, got {value!r}") from None
    return out


def _bounds(items) -> dict[str, tuple[float, float]]:
    out = {}
    for item in items or []:
        name, eq, rng = item.partition("=")
        lo, colon, hi = rng.partition(":")
        try:
            a, b = float(lo), float(hi)
        except ValueError:
            a = b = math.nan
        if not eq or not colon or not (math.isfinite(a) and math.isfinite(b)):
            raise UsageError(f"--bounds: expected NAME=LOWER:UPPER, got {item!r}")
        out[name] = (a, b)
    return out


def _task_points(args, dim: int) -> list[list[float]]:
    """The task points: --point (repeatable), --stroke X0,Y0:X1,Y1:N, or --workspace paper|X0:X1,Y0:Y1,NX,NY."""
    given = [k for k in ("point", "stroke", "workspace") if getattr(args, k)]
    if len(given) != 1:
        raise UsageError("design: expected exactly one of --point, --stroke and --workspace")
    if args.point:
        return [floats_n(p, "--point", dim) for p in args.point]
    if args.stroke:
        parts = args.stroke.split(":")
        if len(parts) != 3 or not parts[2].strip().isdigit() or int(parts[2]) < 2:
            raise UsageError(f"--stroke: expected X0,Y0:X1,Y1:N (N >= 2 points along the line), got {args.stroke!r}")
        a, b, n = floats_n(parts[0], "--stroke start", dim), floats_n(parts[1], "--stroke end", dim), int(parts[2])
        return [[a[c] + (b[c] - a[c]) * k / (n - 1) for c in range(dim)] for k in range(n)]
    w = args.workspace.strip()
    if dim != 2:
        raise UsageError("--workspace: a planar model's region (use --point for a spatial one)")
    if w == "paper":
        (x0, x1), (y0, y1), nx, ny = *PAPER_WORKSPACE, 4, 5
    else:
        try:
            xs, ys, nx, ny = w.split(",")
            (x0, x1), (y0, y1), nx, ny = (float(v) for v in xs.split(":")), (float(v) for v in ys.split(":")), int(nx), int(ny)
        except ValueError:
            raise UsageError(f"--workspace: expected paper or X0:X1,Y0:Y1,NX,NY, got {args.workspace!r}") from None
        if nx < 1 or ny < 1 or nx * ny > 400:
            raise UsageError(f"--workspace: expected 1 to 400 points, got {nx} x {ny}")
    step = lambda a, b, n: [a + (b - a) * (k + 0.5) / n for k in range(n)]  # noqa: E731  (cell centres)
    return [[x, y] for x in step(x0, x1, nx) for y in step(y0, y1, ny)]


def cmd_sensitivity(args) -> int:
    with tempfile.TemporaryDirectory(prefix="impulsekit-sensitivity-") as tmp:
        return _sensitivity(args, _model_for(args.model, Path(tmp)))


def _task_json(model, d, args, mass, defaulted) -> dict:
    return {"model": model.name, "direction": d, "speed_m_s": args.speed, "workpiece": workpiece_json(mass, defaulted),
            "restitution": args.restitution}


def _sensitivity(args, model) -> int:
    from impulsekit.design import impulse_sensitivity, optimal_impulse_sensitivity

    params = _params(args.param)
    d, _ = direction_arg(args.direction, model.task_dim)
    mass, defaulted = mass_arg(args)
    if (args.q is None) == (args.point is None):
        raise UsageError("sensitivity: expected exactly one of --q (posture fixed) and --point (posture re-optimised)")
    kw = dict(direction=d, speed=args.speed, workpiece_mass=mass, restitution=args.restitution, params=params)
    if args.q is not None:
        q = floats(args.q, "--q")
        if len(q) != model.n:
            raise InputError(f"--q: expected {model.n} joint values ({', '.join(model.independent)}), got {len(q)}")
        s = impulse_sensitivity(model, q, **kw)
    else:
        s = optimal_impulse_sensitivity(model, floats_n(args.point, "--point", model.task_dim), **kw)
    files = []
    if args.figure:
        from impulsekit.plotting.design import plot_tornado

        files.append(str(plot_tornado(s, args.figure, f"{model.name}: relative sensitivity of F_imp ({s.mode})")))
    if args.json:
        emit_json(_task_json(model, d, args, mass, defaulted) | s.to_dict(model.joints) | {"files": files})
        return 0
    print(f"{model.name}: F_imp = {s.impulse:.6g} N s, {s.mode}, posture [{', '.join(f'{v:.4g}' for v in s.posture)}]")
    extra = s.fixed_gradient is not None
    print(f"  {'parameter':<14}{'value':>10} {'unit':<6}{'dF/dp (N s/unit)':>18}{'(p/F) dF/dp':>14}" + (f"{'posture fixed':>16}" if extra else ""))
    for k, name in enumerate(s.names):
        row = f"  {name:<14}{s.params[k]:>10.4g} {s.units[k]:<6}{s.gradient[k]:>18.6g}{s.relative[k]:>14.4f}"
        print(row + (f"{s.fixed_gradient[k]:>16.6g}" if extra else ""))
    print_files(files)
    return 0


def _model_for(spec: str, tmp: Path):
    """A model folder or name as it is; a TOML spec derived into ``tmp`` first."""
    from impulsekit.model import load

    if spec.endswith(".toml"):
        from impulsekit.modeling.derive import derive
        from impulsekit.modeling.spec import load_spec

        return load(derive(load_spec(spec), tmp / "model"))
    return load(spec)


def cmd_design(args) -> int:
    from impulsekit.core.destination import atomic_file, check_output, record_outputs
    from impulsekit.design import DesignProblem
    from impulsekit.design.posture import Impact
    from impulsekit.design.spec_text import with_values

    if args.write_spec:
        if not args.spec.endswith(".toml"):
            raise UsageError("--write-spec: only for a TOML spec (the design is written back into its [parameters] table)")
        check_output(args.write_spec, "--write-spec", inputs=[args.spec])
    mass, defaulted = mass_arg(args)
    with tempfile.TemporaryDirectory(prefix="impulsekit-design-") as tmp:
        model = _model_for(args.spec, Path(tmp))
        d, _ = direction_arg(args.direction, model.task_dim)
        points = _task_points(args, model.task_dim)
        task = Impact.of(model, d, args.speed, mass, args.restitution, args.cutting_force)
        res = DesignProblem(model, points, task, budgets=args.budget or (), efforts=not args.no_efforts, bounds=_bounds(args.bounds),
                            fixed=_params(args.fix, "--fix")).solve(args.starts)
        front = _pareto(args, model, points, task) if args.pareto else None
    files = []
    if front is not None and args.figure:
        from impulsekit.plotting.design import plot_pareto

        what = args.pareto.partition("=")[0]
        files.append(str(plot_pareto(front, args.figure, f"{model.name}: best mean F_imp over {len(points)} points against {what}",
                                     xlabel="total mass, kg" if what == "total_mass" else what)))
    if args.write_spec:
        text = with_values(Path(args.spec).read_text(encoding="utf-8"), res.param_dict, args.spec)
        with atomic_file(args.write_spec, "--write-spec") as tmp_path:
            tmp_path.write_text(text, encoding="utf-8")
        record_outputs([args.write_spec])
        files.append(args.write_spec)
    if args.json:
        extra = {} if front is None else {"pareto": [{"bound": p.bound, "total_mass_kg": None if p.result is None else p.result.total_mass,
                                                     "mean_impulse_Ns": None if p.result is None else p.result.objective,
                                                     "parameters": None if p.result is None else p.result.param_dict} for p in front]}
        emit_json(_task_json(model, d, args, mass, defaulted) | res.to_dict(model.joints) | {"cutting_force_N": args.cutting_force}
                  | extra | {"files": files})
        return 0
    t = model.parameters
    print(f"{model.name}: mean F_imp {res.objective:.6g} N s over {len(points)} task point{'s' if len(points) != 1 else ''} "
          f"({res.converged}/{res.starts} starts converged, {res.seconds:.2f} s)")
    print(f"  {'parameter':<14}{'optimum':>10}{'default':>10} {'unit':<6}{'bounds':>16}")
    for k, name in enumerate(res.names):
        print(f"  {name:<14}{res.params[k]:>10.4g}{t.defaults[k]:>10.4g} {t.units[k]:<6}{f'[{t.lower[k]:g}, {t.upper[k]:g}]':>16}")
    print(f"  total mass {res.total_mass:.4g} kg" + "".join(f"; {b}: {v:.4g}" for b, v in res.budgets))
    if res.active:
        print("  active constraints (multiplier: d(mean F)/d(bound), N s per unit):")
        for a in res.active:
            print(f"    {a.name}: {a.value:.6g} at {a.bound:g}, multiplier {a.multiplier:.4g}")
    else:
        print("  no inequality constraint is active")
    if front is not None:
        print(f"  Pareto front, {args.pareto.partition('=')[0]} <= bound (each an optimum with the budgets above):")
        for p in front:
            if p.result is None:
                print(f"    {p.bound:>8.4g}: no design within the bounds meets it")
            else:
                print(f"    {p.bound:>8.4g}: mean F_imp {p.result.objective:.6g} N s, total mass {p.result.total_mass:.4g} kg, "
                      + ", ".join(f"{n} {v:.4g}" for n, v in p.result.param_dict.items()))
    print_files(files)
    return 0


def _pareto(args, model, points, task):
    """``--pareto EXPR=LO:HI:N``: the front over N bounds from LO to HI."""
    from impulsekit.design.pareto import pareto_front

    what, eq, rng = args.pareto.partition("=")
    parts = rng.split(":")
    try:
        lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
    except (ValueError, IndexError):
        lo = hi = math.nan
        n = 0
    if not eq or len(parts) != 3 or not (math.isfinite(lo) and math.isfinite(hi) and lo < hi) or not 2 <= n <= 50:
        raise UsageError(f"--pareto: expected EXPR=LO:HI:N (2 <= N <= 50 bounds, e.g. total_mass=4:6.5:6), got {args.pareto!r}")
    bounds = [lo + (hi - lo) * k / (n - 1) for k in range(n)]
    return pareto_front(model, points, task, bounds, what.strip(), budgets=args.budget or (), efforts=not args.no_efforts)


def register(sub) -> None:
    """Add the ``sensitivity`` and ``design`` subcommands.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's subcommands.
    """
    s = sub.add_parser("sensitivity", help="dF_imp/dp of a parametric model, posture fixed (--q) or re-optimised at a task point (--point)",
                       description="The derivative of the impulse measure F_imp (eq. 19) with respect to each parameter of a model "
                       "derived from a spec with a [parameters] table: at a posture held fixed (--q; a closed chain's dependent joints follow "
                       "the closure), or with the posture re-optimised at a task point (--point; envelope theorem through the posture NLP's "
                       "multipliers, beside the fixed-posture value). Exact derivatives (casadi), with the relative sensitivity (p/F) dF/dp.")
    s.add_argument("model", metavar="MODEL", help="a parametric model (name or derived folder), or a TOML spec with [parameters] (derived into a temporary folder first)")
    s.add_argument("--q", metavar="Q1,Q2,...", help="the posture (independent joints, rad or m), held fixed")
    s.add_argument("--point", metavar="X,Y[,Z]", help="a task point, m: the posture re-optimised there (impulse-optimal within joint limits)")
    s.add_argument("--param", action="append", metavar="NAME=VALUE", help="a parameter value (repeatable; default the model's defaults)")
    s.add_argument("--direction", metavar="NX,NY[,NZ]", help="contact normal / saw direction (default +x)")
    s.add_argument("--speed", type=float, default=0.6, metavar="V", help="contact speed, m/s (default 0.6)")
    add_mass_arg(s)
    s.add_argument("--restitution", type=float, default=0.0, metavar="E", help="coefficient of restitution (default 0)")
    s.add_argument("--figure", metavar="PNG", help="also draw the relative sensitivities as a tornado chart into this file")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.set_defaults(func=cmd_sensitivity)

    d = sub.add_parser("design", help="impulse-optimal design: the parameters and postures that maximise the mean impulse over task points",
                       description="Maximise the mean impulse F_imp over task points (each with its own posture) over a parametric model's "
                       "parameters and the postures together: joint limits, effort limits on the holding torque (gravity and the cutting "
                       "load), parameter bounds and budgets; IPOPT with exact derivatives, multi-start. SPEC is a TOML spec with a "
                       "[parameters] table (derived into a temporary folder first) or a derived parametric model.")
    d.add_argument("spec", metavar="SPEC", help="a TOML spec with [parameters], or a derived parametric model (name or folder)")
    d.add_argument("--point", action="append", metavar="X,Y[,Z]", help="a task point, m (repeatable)")
    d.add_argument("--stroke", metavar="X0,Y0:X1,Y1:N", help="N points along a stroke line from (X0, Y0) to (X1, Y1), m")
    d.add_argument("--workspace", metavar="paper|X0:X1,Y0:Y1,NX,NY",
                   help="an NX x NY grid of cell centres over a planar region; paper: 0.35 <= x <= 0.65, -0.4 <= y <= 0.4 m, 4 x 5")
    d.add_argument("--budget", action="append", metavar="'EXPR <= VALUE'",
                   help="a budget over the parameters and total_mass (kg), e.g. 'upper + fore <= 0.59' (repeatable)")
    d.add_argument("--bounds", action="append", metavar="NAME=LO:HI", help="tighter bounds of a parameter than the spec's (repeatable)")
    d.add_argument("--fix", action="append", metavar="NAME=VALUE", help="hold a parameter at a value (repeatable; all held: the postures alone)")
    d.add_argument("--direction", metavar="NX,NY[,NZ]", help="contact normal / saw direction (default +x)")
    d.add_argument("--speed", type=float, default=0.6, metavar="V", help="contact speed, m/s (default 0.6)")
    add_mass_arg(d)
    d.add_argument("--restitution", type=float, default=0.0, metavar="E", help="coefficient of restitution (default 0)")
    d.add_argument("--cutting-force", type=float, default=0.0, metavar="N", help="the workpiece's push back along -n in the effort limits, N (default 0)")
    d.add_argument("--no-efforts", action="store_true", help="do not bound the holding torques by the joints' effort limits")
    d.add_argument("--starts", type=int, default=6, metavar="N", help="parameter starts: the defaults and Halton points (default 6)")
    d.add_argument("--pareto", metavar="EXPR=LO:HI:N",
                   help="also sweep the budget EXPR <= B over N bounds from LO to HI (e.g. total_mass=4:6.5:6): the Pareto front")
    d.add_argument("--figure", metavar="PNG", help="with --pareto: draw the front into this file")
    d.add_argument("--write-spec", metavar="FILE", help="write SPEC with the optimum as its parameters' defaults (derive it to get the arm)")
    d.add_argument("--json", action="store_true", help="print one JSON object")
    d.set_defaults(func=cmd_design)
