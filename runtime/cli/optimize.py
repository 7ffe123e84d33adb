"""Subcommands ``optimize``, ``stroke`` and ``sweep`` of the command line.

Exit status: 0 with an answer; 1 when the optimisation has none (infeasible, unbounded
impulse against a rigid wall, or no start converged: the reason on stderr, and with
``--json`` the result object with ``success: false`` on stdout); 2 for bad input (one line,
nothing written).
"""

from __future__ import annotations

import json
import math
import os
import sys
import tempfile
from pathlib import Path

from impulsekit.core.errors import InputError
from impulsekit.core.jsonout import json_safe

EXIT_NO_ANSWER = 1


# ----------------------------------------------------------------------------- argument parsing


def _floats(text: str, what: str) -> list[float]:
    from impulsekit.cli import floats

    return floats(text, what)


def parse_box(text: str, model):
    from impulsekit.optimize import Box

    v = _floats(text, "--box")
    dims = (4,) if model.planar else (4, 6)
    if len(v) not in dims:
        raise InputError(f"--box: expected {' or '.join(map(str, dims))} numbers XMIN,XMAX,YMIN,YMAX{'' if model.planar else '[,ZMIN,ZMAX]'}, got {len(v)}")
    lo, hi = v[0::2], v[1::2]
    for k, (a, b) in enumerate(zip(lo, hi)):
        if not a < b:
            ax = "XYZ"[k]
            raise InputError(f"--box: expected {ax}MIN < {ax}MAX, got {a:g} and {b:g}")
    return Box(tuple(lo), tuple(hi))


def parse_polygon(text: str, model):
    from impulsekit.optimize import Polytope

    if not model.planar:
        raise InputError("--polygon: for planar models (a spatial region is a --box)")
    v = _floats(text, "--polygon")
    if len(v) < 6 or len(v) % 2:
        raise InputError(f"--polygon: expected at least 3 vertices X1,Y1,X2,Y2,X3,Y3,..., got {len(v)} numbers")
    return Polytope.from_vertices([(v[i], v[i + 1]) for i in range(0, len(v), 2)])


def parse_point(text: str, model):
    from impulsekit.optimize import Point

    v = _floats(text, "--point")
    if len(v) != model.task_dim:
        raise InputError(f"--point: expected {model.task_dim} coordinates, got {len(v)}")
    return Point(tuple(v))


def parse_limits(text: str, model):
    """``LO:HI,LO:HI,...`` one pair per joint, every joint of a closed chain (``*`` keeps the spec's), LO < HI."""
    parts = [t.strip() for t in text.split(",")]
    if len(parts) != model.n_joints:
        raise InputError(f"--limits: expected {model.n_joints} LO:HI pairs ({', '.join(model.joints)}), got {len(parts)}")
    out = []
    for j, (part, spec) in enumerate(zip(parts, model.joint_limits)):
        if part == "*":
            out.append((float(spec[0]), float(spec[1])))
            continue
        lo_s, sep, hi_s = part.partition(":")
        try:
            lo, hi = float(lo_s), float(hi_s)
        except ValueError:
            lo = hi = math.nan
        if not sep or math.isnan(lo) or math.isnan(hi):
            raise InputError(f"--limits: expected LO:HI (or *) for {model.joints[j]}, got {part!r}")
        if not lo < hi:
            raise InputError(f"--limits: expected LO < HI for {model.joints[j]}, got {lo:g}:{hi:g}")
        out.append((lo, hi))
    return out


def parse_direction(text: str | None, model):
    if text is None:
        return "x"
    t = text.strip().lower()
    if t in ("tool", "+tool", "-tool"):
        return t
    v = _floats(text, "--direction")
    if len(v) != model.task_dim:
        raise InputError(f"--direction: expected {model.task_dim} components (or tool / -tool), got {len(v)}")
    if math.sqrt(sum(x * x for x in v)) < 1e-12:
        raise InputError(f"--direction: expected a non-zero vector, got {text}")
    return v


def parse_internal(force: list[str] | None, moment: list[str] | None, model):
    from impulsekit.optimize import InternalBound, joint_index

    bounds: dict[int, dict] = {}
    for opt, items, kind in (("--max-force", force, "force"), ("--max-moment", moment, "moment")):
        for item in items or []:
            for term in [t for t in item.split(",") if t.strip()]:
                name, sep, val = term.partition("=")
                try:
                    lim = float(val)
                except ValueError:
                    lim = math.nan
                if not sep or not (math.isfinite(lim) and lim > 0):
                    raise InputError(f"{opt}: expected JOINT=LIMIT with a positive limit, got {term!r}")
                j = joint_index(model, name, opt)
                if kind in bounds.get(j, {}):
                    raise InputError(f"{opt}: two limits for {model.joints[j]}")
                bounds.setdefault(j, {})[kind] = lim
    return tuple(InternalBound(j, force=b.get("force"), moment=b.get("moment")) for j, b in sorted(bounds.items()))


def parse_constraints(args, model):
    from impulsekit.optimize import Constraints

    region = None
    given = [(o, getattr(args, o, None)) for o in ("box", "polygon", "point")]
    given = [(o, v) for o, v in given if v is not None]
    if len(given) > 1:
        raise InputError(f"region: expected one of --box, --polygon, --point, got {', '.join('--' + o for o, _ in given)}")
    if given:
        o, val = given[0]
        region = {"box": parse_box, "polygon": parse_polygon, "point": parse_point}[o](val, model)
    limits = parse_limits(args.limits, model) if args.limits else None
    if args.fix:
        from impulsekit.optimize import joint_index

        limits = {model.joints[j]: tuple(v) for j, v in enumerate(limits)} if limits is not None else {}
        for item in args.fix:
            for term in [t for t in item.split(",") if t.strip()]:
                name, sep, val = term.partition("=")
                try:
                    x = float(val)
                except ValueError:
                    x = math.nan
                if not sep or not math.isfinite(x):
                    raise InputError(f"--fix: expected JOINT=VALUE with a finite value, got {term!r}")
                limits[model.joints[joint_index(model, name, "--fix")]] = (x, x)
    tool = None
    if args.tool_angle:
        if not model.planar:
            raise InputError("--tool-angle: for planar models")
        v = _floats(args.tool_angle, "--tool-angle")
        if len(v) != 2 or not v[0] <= v[1] or v[1] - v[0] >= 2 * math.pi:
            raise InputError(f"--tool-angle: expected LO,HI in rad with LO <= HI < LO + 2 pi, got {args.tool_angle}")
        tool = (v[0], v[1])
    internal = parse_internal(args.max_force, args.max_moment, model)
    return Constraints(limits=limits, region=region, tool_angle=tool, internal=internal)


def _task(args, model) -> dict:
    from impulsekit.model import workpiece_inverse_mass

    workpiece_inverse_mass(args.mass)  # validates
    if not (math.isfinite(args.speed) and args.speed >= 0):
        raise InputError(f"--speed: expected a non-negative speed in m/s, got {args.speed}")
    if not 0 <= args.restitution <= 1:
        raise InputError(f"--restitution: expected a coefficient in [0, 1], got {args.restitution}")
    if args.starts < 1:
        raise InputError(f"--starts: expected at least 1 start, got {args.starts}")
    return {"direction": parse_direction(args.direction, model), "speed": args.speed, "workpiece_mass": args.mass, "restitution": args.restitution}


def _out_dir(args) -> Path | None:
    if not args.out:
        return None
    p = Path(args.out)
    if p.exists() and not p.is_dir():
        raise InputError(f"--out: expected a directory, got the file {p}")
    return p


class _Writer:
    """Files written to temporaries and moved into place only when everything succeeded."""

    def __init__(self, out: Path | None):
        self.out = out
        self.pending: list[tuple[Path, Path]] = []
        self.tmp = None

    def path(self, name: str) -> Path:
        if self.tmp is None:
            self.out.mkdir(parents=True, exist_ok=True)
            self.tmp = Path(tempfile.mkdtemp(prefix=".impulsekit-", dir=self.out))
        p = self.tmp / name
        self.pending.append((p, self.out / name))
        return p

    def commit(self) -> list[str]:
        done = []
        for tmp, final in self.pending:
            if tmp.exists():
                os.replace(tmp, final)
                done.append(str(final))
        self.discard()
        return done

    def discard(self) -> None:
        if self.tmp is not None and self.tmp.exists():
            for p in self.tmp.iterdir():
                p.unlink()
            self.tmp.rmdir()
        self.tmp = None


# ----------------------------------------------------------------------------- optimize


def cmd_optimize(args) -> int:
    from impulsekit.cli import emit_json
    from impulsekit.model import load
    from impulsekit.optimize import PostureOptimizer

    model = load(args.model)
    cons = parse_constraints(args, model)
    task = _task(args, model)
    out = _out_dir(args)
    opt = PostureOptimizer(model)
    res = opt.solve(cons, starts=args.starts, **task)
    files: list[str] = []
    if out is not None:
        w = _Writer(out)
        try:
            tag = f"{model.name}_optimum"
            d = res.to_dict()
            w.path(f"{tag}.json").write_text(json.dumps(json_safe(d), indent=2) + "\n")
            res.to_csv(w.path(f"{tag}_starts.csv"))
            if res.success and model.planar and not args.no_figure:
                from impulsekit.plotting import optimize as plots_optimize

                grid = plots_optimize.optimum_map(opt, res, cons, task, step=args.map_step)
                plots_optimize.plot_optimum(model, res, grid, w.path(f"{tag}.png"), region=cons.region)
            files = w.commit()
        finally:
            w.discard()
    d = res.to_dict() | {"files": files}
    if args.json:
        emit_json(d)
    else:
        _print_optimum(model, res, task)
        for f in files:
            print(f"  wrote {f}")
    if not res.success:
        print(f"impulsekit optimize: {res.status}: {res.message}", file=sys.stderr)
        return EXIT_NO_ANSWER
    return 0


def _print_optimum(model, res, task) -> None:
    from impulsekit.analysis import material_label

    n_ok = sum(s.success for s in res.starts)
    head = (f"{model.name}: {res.status}; {len(res.starts)} starts, {n_ok} converged, {len(res.local_optima)} distinct local optima, "
            f"{res.iterations} IPOPT iterations, {res.seconds * 1e3:.0f} ms")
    print(head)
    print(f"  constraints: {res.constraints['summary']}")
    if not (res.success or res.status == "unbounded"):
        print(f"  no answer: {res.message}")
        return
    print(f"  impulse F_imp {res.impulse:.6g} N s  ({material_label(task['workpiece_mass'])}, {task['speed']:g} m/s along {_fmt(res.direction)})")
    print("  posture " + "  ".join(f"{j} {v:.5g}" for j, v in zip(model.joints, res.q)))
    tool = f", tool angle {res.orientation:.5g} rad" if model.planar else ""
    print(f"  contact point {_fmt(res.contact_point)} m{tool}; arm effective mass along n {res.arm_effective_mass:.5g} kg")
    if all(math.isfinite(v) for v in res.internal_force):
        print("  internal impulse |F| " + "  ".join(f"{j} {v:.4g}" for j, v in zip(model.joints, res.internal_force)) + " N s")
    if res.active:
        print("  active constraints (dF_imp / d bound):")
        for a in res.active:
            print(f"    {a.name:<44} {a.impulse_sensitivity:+.4g}")
    else:
        print("  no constraint is active: an interior optimum")


def _fmt(v) -> str:
    return "[" + ", ".join(f"{x:.5g}" for x in v) + "]"


# ----------------------------------------------------------------------------- stroke


def cmd_stroke(args) -> int:
    from impulsekit.cli import emit_json
    from impulsekit.model import load
    from impulsekit.optimize import StrokeOptimizer

    model = load(args.model)
    cons = parse_constraints(args, model)
    task = _task(args, model)
    if args.direction is None:
        task["direction"] = None
    x = _floats(args.x, "--x")
    if len(x) != 2 or x[0] == x[1]:
        raise InputError(f"--x: expected two different numbers X0,X1, got {args.x}")
    if args.points < 2:
        raise InputError(f"--points: expected at least 2, got {args.points}")
    h = _floats(args.height, "--height")
    if len(h) == 1:
        h = [h[0], h[0]]
    if len(h) != 2 or not h[0] <= h[1]:
        raise InputError(f"--height: expected YMIN,YMAX with YMIN <= YMAX (or one height), got {args.height}")
    step = None
    if args.max_step:
        sv = _floats(args.max_step, "--max-step")
        if len(sv) not in (1, model.n) or any(v <= 0 for v in sv):
            raise InputError(f"--max-step: expected one positive bound or {model.n} (one per joint), got {args.max_step}")
        step = sv[0] if len(sv) == 1 else sv
    out = _out_dir(args)
    so = StrokeOptimizer(model)
    res = so.solve((x[0], x[1]), args.points, tuple(h), cons, objective=args.objective, max_step=step, starts=args.starts, **task)
    files: list[str] = []
    if out is not None:
        w = _Writer(out)
        try:
            tag = f"{model.name}_stroke"
            w.path(f"{tag}.json").write_text(json.dumps(json_safe(res.to_dict()), indent=2) + "\n")
            res.to_csv(w.path(f"{tag}.csv"))
            if res.success and model.planar and not args.no_figure:
                from impulsekit.plotting import optimize as plots_optimize

                grid = plots_optimize.stroke_map(so.posture, res, cons, task, step=args.map_step)
                plots_optimize.plot_stroke(model, res, grid, w.path(f"{tag}.png"))
            files = w.commit()
        finally:
            w.discard()
    d = res.to_dict() | {"files": files}
    if args.json:
        emit_json(d)
    else:
        n_ok = sum(s["success"] for s in res.starts)
        print(f"{model.name}: stroke of {args.points} points, x {x[0]:g}..{x[1]:g} m, height in [{h[0]:g}, {h[1]:g}] m, {args.objective} F_imp: "
              f"{res.status}; {len(res.starts)} starts, {n_ok} converged, {res.iterations} IPOPT iterations, {res.seconds:.2f} s")
        if res.success:
            print(f"  best height {res.height:.5g} m: mean F_imp {res.mean:.6g} N s, minimum {res.minimum:.6g} N s")
            ch = abs(res.posture_change).max(axis=0)
            print("  largest posture change between neighbouring points: " + "  ".join(f"{j} {v:.4g}" for j, v in zip(model.joints, ch)))
            if res.active:
                kinds = {}
                for a in res.active:
                    kinds[a.kind] = kinds.get(a.kind, 0) + 1
                print("  active constraints: " + ", ".join(f"{k} x{v}" for k, v in kinds.items()))
        for f in files:
            print(f"  wrote {f}")
    if not res.success:
        print(f"impulsekit stroke: {res.status}: {res.message}", file=sys.stderr)
        return EXIT_NO_ANSWER
    return 0


# ----------------------------------------------------------------------------- sweep


class _Bar:
    """A progress bar on stderr (a redrawn line on a terminal, a line per 10% otherwise)."""

    def __init__(self, enabled: bool):
        self.enabled = enabled
        self.tty = sys.stderr.isatty()
        self.last = -1

    def __call__(self, done: int, total: int, elapsed: float, note: str = "") -> None:
        if not self.enabled or total == 0:
            return
        frac = done / total
        eta = elapsed / done * (total - done) if done else math.nan
        bar = "#" * int(30 * frac)
        line = f"[{bar:<30}] {done}/{total} cases  {elapsed:6.1f} s  ETA {eta:5.1f} s {note}"
        if self.tty:
            print("\r" + line, end="" if done < total else "\n", file=sys.stderr, flush=True)
        elif int(frac * 10) != self.last or done == total:
            self.last = int(frac * 10)
            print(line, file=sys.stderr, flush=True)


def cmd_sweep(args) -> int:
    from impulsekit.cli import emit_json
    from impulsekit.sweep import load_sweep, run_sweep

    sweep = load_sweep(args.sweep)
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers: expected at least 1, got {args.workers}")
    out = Path(args.out) if args.out else sweep.output
    bar = _Bar(not (args.no_progress or args.json))
    summary = run_sweep(sweep, out, workers=args.workers, scheduler=args.scheduler, restart=args.restart, progress=bar)
    if args.json:
        emit_json(summary.to_dict())
    else:
        print(f"sweep {sweep.name}: {summary.total} cases, {summary.skipped} already done, {summary.ran} run in {summary.seconds:.1f} s "
              f"({summary.by_status_text()})")
        print(f"  results: {summary.jsonl}  summary table: {summary.csv}")
    return 0


# ----------------------------------------------------------------------------- registration


def _constraint_args(p, region: bool = True) -> None:
    if region:
        g = p.add_argument_group("region of the contact point (one of)")
        g.add_argument("--box", metavar="XMIN,XMAX,YMIN,YMAX[,ZMIN,ZMAX]", help="axis-aligned box, m")
        g.add_argument("--polygon", metavar="X1,Y1,X2,Y2,...", help="convex polygon by its vertices, m (planar)")
        g.add_argument("--point", metavar="X,Y[,Z]", help="the contact pinned at a point, m")
    p.add_argument("--limits", metavar="LO:HI,LO:HI,...", help="joint limits overriding the spec's, one pair per joint (* keeps one), rad or m")
    p.add_argument("--fix", action="append", metavar="JOINT=VALUE", help="hold a joint at a value, rad or m (repeatable; e.g. wrist=0)")
    p.add_argument("--tool-angle", metavar="LO,HI", help="planar: bounds on the tool (contact link) angle, rad")
    p.add_argument("--max-force", action="append", metavar="JOINT=LIMIT", help="bound on |internal force impulse| at a joint, N s (repeatable)")
    p.add_argument("--max-moment", action="append", metavar="JOINT=LIMIT", help="bound on |internal moment impulse| at a joint, N m s (repeatable)")


def _task_args(p, direction_help: str) -> None:
    p.add_argument("--direction", metavar="NX,NY[,NZ]|tool|-tool", help=direction_help)
    p.add_argument("--speed", type=float, default=0.6, metavar="V", help="contact speed along the direction, m/s (default 0.6)")
    p.add_argument("--mass", default="soft", metavar="KG|soft|hard|wall", help="workpiece effective mass (default soft, 0.35 kg)")
    p.add_argument("--restitution", type=float, default=0.0, metavar="E", help="coefficient of restitution (default 0)")


def register(sub) -> None:
    o = sub.add_parser(
        "optimize", help="the posture maximising the impulse under constraints (IPOPT, multi-start)",
        description="Maximise F_imp (eq. 19) over the joints with IPOPT (exact derivatives of the generated functions) from "
                    "deterministic Halton starts, under joint limits, a region of the contact point, tool angle bounds and "
                    "internal-impulse bounds. Exit status 1 when there is no answer (infeasible, unbounded against a wall).",
    )
    o.add_argument("model", metavar="MODEL", help="bundled model name or generated/<model>/ directory")
    _constraint_args(o)
    _task_args(o, "contact direction (default +x); tool / -tool: along the tool axis (the saw moves along its blade)")
    o.add_argument("--starts", type=int, default=16, metavar="N", help="multi-start seeds (default 16)")
    o.add_argument("--out", metavar="DIR", help="write the result as JSON, the starts as CSV and a figure into DIR")
    o.add_argument("--no-figure", action="store_true", help="with --out: skip the figure")
    o.add_argument("--map-step", type=float, metavar="M", help="grid step of the figure's impulse map, m (default: 1/40 of the region)")
    o.add_argument("--json", action="store_true", help="print one JSON object")
    o.set_defaults(func=cmd_optimize)

    s = sub.add_parser(
        "stroke", help="the best height and postures for a whole sawing stroke",
        description="Optimise the height of a horizontal sawing stroke and a posture at each of its points, maximising the mean or "
                    "the minimum F_imp along it, with optional limits on the posture change between neighbouring points.",
    )
    s.add_argument("model", metavar="MODEL", help="bundled model name or generated/<model>/ directory")
    s.add_argument("--x", default="0.35,0.65", metavar="X0,X1", help="the stroke from X0 to X1, m (default 0.35,0.65)")
    s.add_argument("--points", type=int, default=31, metavar="K", help="stroke points (default 31)")
    s.add_argument("--height", default="-0.4,0.4", metavar="YMIN,YMAX", help="bounds on the stroke height, m, or one height (default -0.4,0.4)")
    s.add_argument("--objective", choices=("mean", "min"), default="mean", help="maximise the mean (default) or the minimum F_imp")
    s.add_argument("--max-step", metavar="RAD[,RAD,...]", help="bound on the posture change between neighbouring points, per joint")
    _constraint_args(s, region=False)
    _task_args(s, "contact direction (default along the stroke); tool / -tool: along the tool axis")
    s.add_argument("--starts", type=int, default=8, metavar="N", help="multi-start seeds (default 8)")
    s.add_argument("--out", metavar="DIR", help="write the result as JSON and CSV and a figure into DIR")
    s.add_argument("--no-figure", action="store_true", help="with --out: skip the figure")
    s.add_argument("--map-step", type=float, metavar="M", help="grid step of the figure's impulse map, m")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.set_defaults(func=cmd_stroke)

    w = sub.add_parser(
        "sweep", help="many optimisations from a sweep file (parallel, resumable)",
        description="Run every case of SWEEP.toml (models x regions x directions x materials) in parallel over local processes, "
                    "or on a Dask cluster with --scheduler; results are appended to a JSON-lines file as they finish, so a "
                    "sweep that is interrupted resumes where it stopped. See examples/sweep.toml.",
    )
    w.add_argument("sweep", metavar="SWEEP.toml")
    w.add_argument("--out", metavar="FILE.jsonl", help="results file (default: the sweep file's output, or SWEEP.jsonl beside it)")
    w.add_argument("--workers", type=int, metavar="N", help="local worker processes (default: one per core)")
    w.add_argument("--scheduler", metavar="ADDRESS", help="run on the Dask cluster at ADDRESS (e.g. tcp://host:8786)")
    w.add_argument("--restart", action="store_true", help="discard earlier results instead of resuming")
    w.add_argument("--no-progress", action="store_true", help="no progress bar")
    w.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    w.set_defaults(func=cmd_sweep)
