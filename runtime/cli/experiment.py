"""Subcommand ``experiment`` of the command line: measured forces against the model (paper section 5.2)."""

from __future__ import annotations

import math
import os
import re

from impulsekit.cli.common import MODEL_HELP, emit_json, floats
from impulsekit.core import sizes
from impulsekit.core.destination import atomic_file, check_output, record_outputs
from impulsekit.core.errors import InputError

STROKE_HELP = (
    "the sawing stroke as KEY=VALUE terms, comma-separated: y=HEIGHT (m, required), x=X0:X1 (m, default 0.30:0.40), "
    "speed=V (m/s, default 0.1), period=T (default 2s), start=T|auto (time of the first cut on the record's clock, default auto: "
    "detected), cycles=K|all (strokes analysed, default all). A bare number is the height. Defaults: the paper's testbed"
)

_NUM_UNIT = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([^\d\s.+-][^\s]*)?\s*$")


def parse_quantity(text: str, what: str, units: dict[str, float], default_unit: str) -> float:
    """'10ms' -> 0.01; a bare number is in ``default_unit``.

    Parameters
    ----------
    text : str
        A number with an optional unit.
    what : str
        The option named in errors.
    units : dict of str to float
        Each unit's factor to SI (matched case-insensitively when not exact).
    default_unit : str
        The unit of a bare number.

    Returns
    -------
    float
        The value in SI units.

    Raises
    ------
    InputError
        Not a number, an unknown unit, or a non-finite value.
    """
    m = _NUM_UNIT.match(str(text))
    if not m:
        raise InputError(f"{what}: expected a number with an optional unit ({', '.join(units)}), got {text!r}")
    value, unit = float(m.group(1)), m.group(2) or default_unit
    key = unit if unit in units else {k.lower(): k for k in units}.get(unit.lower())
    if key is None:
        raise InputError(f"{what}: expected a unit among {', '.join(units)}, got {unit!r} in {text!r}")
    v = value * units[key]
    if not math.isfinite(v):
        raise InputError(f"{what}: expected a finite value, got {text!r}")
    return v


def parse_duration(text: str, what: str) -> float:
    """A duration with an optional unit (``TIME_UNITS``) in s; a bare number is in s.

    Parameters
    ----------
    text : str
        The value, e.g. ``10ms``.
    what : str
        The option named in errors.

    Returns
    -------
    float
        The duration, s.
    """
    from impulsekit.experiment import TIME_UNITS

    return parse_quantity(text, what, TIME_UNITS, "s")


LENGTH_UNITS = {"m": 1.0, "mm": 1e-3, "cm": 1e-2}
SPEED_UNITS = {"m/s": 1.0, "mm/s": 1e-3, "cm/s": 1e-2}


def parse_stroke(text: str):
    """``y=-0.25,x=0.30:0.40,speed=0.1,period=2s,start=auto,cycles=all`` (or ``-0.25``) -> Stroke.

    Parameters
    ----------
    text : str
        The ``--stroke`` value: keys y (or height), x, speed (or v), period (or t), start (or t0),
        cycles; quantities may carry units.

    Returns
    -------
    Stroke
        The stroke.

    Raises
    ------
    InputError
        Nothing given, an unknown key or bad value, or no height.
    """
    from impulsekit.experiment import Stroke

    text = text.strip()
    if not text:
        raise InputError("--stroke: expected y=HEIGHT[,x=X0:X1][,speed=V][,period=T][,start=T|auto][,cycles=K], got nothing")
    kw: dict = {}
    terms = [t.strip() for t in text.split(",") if t.strip()]
    if len(terms) == 1 and "=" not in terms[0]:
        terms = [f"y={terms[0]}"]
    for term in terms:
        key, eq, val = term.partition("=")
        key, val = key.strip().lower(), val.strip()
        if not eq or not val:
            raise InputError(f"--stroke: expected KEY=VALUE (keys y, x, speed, period, start, cycles), got {term!r}")
        if key in ("y", "height"):
            kw["height"] = parse_quantity(val, "--stroke y", LENGTH_UNITS, "m")
        elif key == "x":
            parts = val.split(":") if ":" in val else val.split("..")
            if len(parts) != 2:
                raise InputError(f"--stroke x: expected X0:X1 in m, got {val!r}")
            kw["x0"], kw["x1"] = (parse_quantity(p, "--stroke x", LENGTH_UNITS, "m") for p in parts)
        elif key in ("speed", "v"):
            kw["speed"] = parse_quantity(val, "--stroke speed", SPEED_UNITS, "m/s")
        elif key in ("period", "t"):
            kw["period"] = parse_duration(val, "--stroke period")
        elif key in ("start", "t0"):
            kw["start"] = None if val.lower() == "auto" else parse_duration(val, "--stroke start")
        elif key == "cycles":
            if val.lower() == "all":
                kw["cycles"] = None
            elif val.isdigit() and int(val) >= 1:
                kw["cycles"] = int(val)
            else:
                raise InputError(f"--stroke cycles: expected a positive whole number or all, got {val!r}")
        else:
            raise InputError(f"--stroke: unknown key {key!r} (keys y, x, speed, period, start, cycles)")
    if "height" not in kw:
        raise InputError("--stroke: expected the stroke height y=HEIGHT (m), e.g. --stroke y=-0.25")
    return Stroke(**kw)


def parse_quiet(text: str):
    """``--quiet``: ``auto``, ``none`` or ``T0:T1``.

    Parameters
    ----------
    text : str
        The option's value.

    Returns
    -------
    str or None or (float, float)
        ``"auto"``, None, or the interval in s.

    Raises
    ------
    InputError
        Anything else.
    """
    t = text.strip().lower()
    if t == "auto":
        return "auto"
    if t == "none":
        return None
    parts = text.split(":")
    if len(parts) != 2:
        raise InputError(f"--quiet: expected auto, none or T0:T1, got {text!r}")
    return tuple(parse_duration(p, "--quiet") for p in parts)


def _columns(text: str | None):
    if text is None:
        return None
    cols = [c.strip() for c in text.split(",") if c.strip()]
    if len(cols) not in (2, 3):
        raise InputError(f"--force-columns: expected 2 or 3 columns (Fx,Fy[,Fz]) by name or number, got {text!r}")
    return cols


def cmd_experiment(args) -> int:
    from impulsekit.experiment import analyse_experiment, read_forces, title
    from impulsekit.model import load

    model = load(args.model)
    stroke = parse_stroke(args.stroke)
    window = parse_duration(args.window, "--window")
    quiet = parse_quiet(args.quiet)
    max_gap = parse_duration(args.max_gap, "--max-gap") if args.max_gap else None
    d_saw = parse_quantity(args.d_saw, "--d-saw", LENGTH_UNITS, "m")
    sizes.check_floor(d_saw, "--d-saw", sizes.MIN_D_SAW, "m", "chips per stroke")
    sizes.check_floor(window, "--window", sizes.MIN_WINDOW, "s", "windows per record")
    direction = floats(args.direction, "--direction") if args.direction else None
    if direction is not None and len(direction) not in (2, 3):
        raise InputError(f"--direction: expected 2 or 3 components, got {len(direction)}")
    if args.mass is not None:
        from impulsekit.model import workpiece_inverse_mass

        workpiece_inverse_mass(args.mass)  # validates
    for opt, p in (("--plot", args.plot), ("--csv", args.csv)):
        if p:
            check_output(p, opt, inputs=[args.forces])
    if args.plot:
        from impulsekit.plotting.base import check_figure_name

        check_figure_name(args.plot, "--plot")
    if args.plot and args.csv and os.path.abspath(args.plot) == os.path.abspath(args.csv):
        raise InputError(f"--plot and --csv: both name {args.csv}; choose two files")
    record = read_forces(args.forces, time_column=args.time_column, force_columns=_columns(args.force_columns),
                         time_unit=args.time_unit, force_unit=args.force_unit, header=not args.no_header)
    res = analyse_experiment(model, record, stroke, window=window, direction=direction, quiet=quiet, max_gap=max_gap,
                             nominal_mass=args.mass, policy=args.policy, d_saw=d_saw)
    files = []
    if args.csv:
        with atomic_file(args.csv, "--csv") as tmp:  # whole or not there (a full disk leaves no truncated table)
            res.to_csv(tmp)
        files.append(str(args.csv))
    if args.plot:
        from impulsekit.plotting.experiment import plot_experiment

        with atomic_file(args.plot, "--plot") as tmp:
            plot_experiment(res, tmp)
        files.append(str(args.plot))
    record_outputs(files)
    if args.json:
        from impulsekit.cli.common import workpiece_json

        emit_json(res.to_dict() | {"workpiece": workpiece_json(args.mass) if args.mass is not None else None, "title": title(res), "files": files})
        return 0
    print(_report(res))
    for f in files:
        print(f"  wrote {f}")
    return 0


def _pm(e) -> str:
    return f"{e.mass:.4g} kg +- {e.std:.2g} (95 %: {e.interval[0]:.4g}..{e.interval[1]:.4g})"


def _report(res) -> str:
    from impulsekit.experiment import title

    rec, s = res.record, res.stroke
    smp = rec.sampling()
    L = [title(res), f"  forces: {rec.source}" + (" (synthetic data: its header says so; not a measurement)" if rec.synthetic else " (measured)")]
    cols = "columns " + ", ".join(f"{k} {v!r} ({rec.units[k]})" for k, v in rec.columns.items())
    spacing = "uniform" if smp["uniform"] else f"non-uniform: spacing {smp['min_spacing'] * 1e3:.3g}..{smp['max_spacing'] * 1e3:.3g} ms"
    L.append(f"    {smp['samples']} samples, {smp['start']:.4g}..{smp['end']:.4g} s, {smp['rate']:.5g} Hz ({spacing}); {cols}")
    if rec.dropped_rows or res.gaps:
        L.append(f"    {len(rec.dropped_rows)} rows with a missing force cell dropped; {len(res.gaps)} gaps longer than {res.max_gap * 1e3:.3g} ms")
    b = res.bias
    if b is None:
        L.append("  bias: none removed (--quiet none)")
    else:
        L.append(f"  bias: ({', '.join(f'{v:.4g}' for v in b.value)}) N +- ({', '.join(f'{v:.2g}' for v in b.stderr)}) N, time-weighted mean over "
                 f"{b.interval[0]:.4g}..{b.interval[1]:.4g} s ({b.samples} samples{', before the first cut' if b.automatic else ''}), removed")
    L.append(f"  stroke: {s.describe()}; first cut at {s.start:.4f} s ({'detected' if res.start_detected else 'given'}), {s.cycles} stroke(s) analysed")
    L.append(f"  windows: {res.window * 1e3:g} ms along {[round(float(v), 4) for v in res.direction]}, from the first cut; chip every "
             f"{res.chip_interval * 1e3:.4g} ms (d_saw {res.d_saw * 1e3:g} mm): {res.chips_per_window:.4g} chip(s) per window; "
             f"{int(res.fit.sum())} cutting windows fitted")
    L.append("  effective mass M_c:")
    ls = res.least_squares
    L.append(f"    least squares                  {_pm(ls)}")
    if res.per_stroke:
        L.append("      per stroke: " + ", ".join(f"{p['mass']:.4g} +- {p['std']:.2g}" for p in res.per_stroke))
    arm = res.arm_effective_mass
    if res.direct is not None:
        fc = res.mean_cutting_force
        L.append(f"    direct, eqs. (8)-(9)           {_pm(res.direct)}   F_c = {fc['value']:.4g} N +- {fc['std']:.2g}")
        L.append(f"    direct, corrected for the arm  {_pm(res.direct_corrected)}   arm's effective mass {arm['min']:.4g}..{arm['max']:.4g} kg")
        L.append("      (eqs. (8)-(9) take the chip to the full saw speed, so they measure the reduced mass of arm and chip)")
    c = res.comparison["identified"]
    L.append(f"  model vs {'synthetic data' if rec.synthetic else 'measurement'} over {c['windows']} cutting windows:")
    L.append(f"    identified M_c {ls.mass:.4g} kg: rms error {c['rms_error']:.3g} N s ({c['relative_rms_error']:.1%} of the mean "
             f"{c['mean_measured']:.4g} N s), model/{rec.kind} {c['mean_ratio_model_over_measured']:.4f}")
    if "nominal" in res.comparison:
        n = res.comparison["nominal"]
        L.append(f"    nominal M_c {n['mass']:.4g} kg:    rms error {n['rms_error']:.3g} N s ({n['relative_rms_error']:.1%}), "
                 f"model/{rec.kind} {n['mean_ratio_model_over_measured']:.4f}")
    if "return_stroke_rms" in res.comparison:
        L.append(f"    return strokes (model 0): rms {res.comparison['return_stroke_rms']:.3g} N s per window")
    for w in res.warnings:
        L.append(f"  warning: {w}")
    return "\n".join(L)


def register(sub) -> None:
    """Add the ``experiment`` subcommand.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's subcommands.
    """
    e = sub.add_parser(
        "experiment", help="measured sawing forces against the model; identify the effective mass (section 5.2)",
        description="Integrate measured forces over fixed windows into an impulse profile, lay the model's stroke profile beside it "
                    "(Figs. 9b/c, 10b/c) and identify the workpiece's effective mass M_c by least squares and by eqs. (8)-(9).")
    e.add_argument("model", metavar="MODEL", help=MODEL_HELP + " (e.g. testbed)")
    e.add_argument("forces", metavar="FORCES.csv",
                   help="CSV: a header naming time and Fx, Fy[, Fz] with units (e.g. 'time [ms],Fx [N],Fy [N]'); # lines are comments")
    e.add_argument("--stroke", required=True, metavar="y=H[,x=X0:X1,speed=V,period=T,start=T,cycles=K]", help=STROKE_HELP)
    e.add_argument("--window", default="10ms", metavar="DURATION", help="integration window, e.g. 10ms or 0.01 (s; default 10ms)")
    e.add_argument("--direction", metavar="NX,NY[,NZ]",
                   help="cutting direction in the sensor's frame (default the stroke's, +x); negate it if the sensor reports the reaction")
    e.add_argument("--mass", metavar="KG|soft|hard", help="nominal effective mass to compare with (e.g. the paper's soft 0.35 or hard 0.7)")
    e.add_argument("--policy", metavar="POLICY", help="posture policy of the model (default straight_wrist)")
    e.add_argument("--quiet", default="auto", metavar="auto|none|T0:T1",
                   help="where to estimate the sensor offset: auto (the record before the first cut), none, or T0:T1 (s)")
    e.add_argument("--max-gap", metavar="DURATION", help="longer sample spacings are gaps; windows touching one are left out (default 4 median spacings)")
    e.add_argument("--d-saw", default="1mm", metavar="LENGTH", help="tooth pitch d_saw (default 1mm, the paper's)")
    e.add_argument("--time-column", metavar="NAME|N", help="the time column by header name or 1-based number (default: t/time)")
    e.add_argument("--force-columns", metavar="X,Y[,Z]", help="the force columns by name or number (default: Fx, Fy[, Fz])")
    e.add_argument("--time-unit", metavar="UNIT", help="unit of the time column if the header gives none (s, ms, us)")
    e.add_argument("--force-unit", metavar="UNIT", help="unit of the force columns if the header gives none (N, mN, kN, lbf, kgf, ozf)")
    e.add_argument("--no-header", action="store_true", help="the file has no header row (give the columns by number and the units)")
    e.add_argument("--plot", metavar="OUT.png", help="write the measured and modelled impulse profiles")
    e.add_argument("--csv", metavar="OUT.csv", help="write the windows: measured, model, cut fraction")
    e.add_argument("--json", action="store_true", help="print one JSON object on stdout (its schema: impulsekit/schemas/experiment.schema.json)")
    e.set_defaults(func=cmd_experiment)
