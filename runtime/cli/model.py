"""Subcommands ``derive``, ``impulse`` and ``models``: make a model, evaluate it at one
posture (eqs. 12, 19), and list the models the search path can see."""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

from impulsekit.cli.common import MODEL_HELP, emit_json, floats, floats_n, fmt
from impulsekit.core.errors import ImpulsekitError, InputError

# ----------------------------------------------------------------------------- derive


def cmd_derive(args) -> int:
    from impulsekit.modeling.export import derive
    from impulsekit.modeling.spec import load_spec

    xyz = tuple(floats_n(args.contact_xyz, "--contact-xyz", 3)) if args.contact_xyz else None
    spec = load_spec(args.spec, contact_link=args.contact_link, contact_xyz=xyz, tip=args.tip)
    for note in spec.notes:  # what reading the spec lumped, locked or left unlimited
        print(f"{spec.name}: {note}", file=sys.stderr)
    out = Path(args.out) if args.out else Path("generated") / spec.name
    t0 = time.perf_counter()

    def progress(msg: str) -> None:
        if not args.quiet:
            print(f"[{time.perf_counter() - t0:6.2f} s] {spec.name}: {msg}", file=sys.stderr, flush=True)

    path = derive(spec, out, progress=progress)
    print(f"{spec.name}: {len(spec.joints)} joints, wrote {path} in {time.perf_counter() - t0:.2f} s")
    return 0


# ----------------------------------------------------------------------------- impulse


def _impulse_inputs(args, model) -> tuple[list[float], list[float]]:
    q = floats(args.q, "--q")
    if len(q) != model.n:
        raise InputError(f"--q: expected {model.n} joint values ({', '.join(model.independent)}), got {len(q)}")
    d = floats(args.direction, "--direction") if args.direction else [1.0] + [0.0] * (model.task_dim - 1)
    if len(d) != model.task_dim:
        raise InputError(f"--direction: expected {model.task_dim} components, got {len(d)}")
    if math.sqrt(sum(x * x for x in d)) < 1e-12:
        raise InputError(f"--direction: expected a non-zero vector, got {args.direction}")
    if not math.isfinite(args.speed) or args.speed < 0:
        raise InputError(f"--speed: expected a non-negative speed in m/s, got {args.speed}")
    return q, d


def cmd_impulse(args) -> int:
    from impulsekit.model import MATERIALS, load, workpiece_inverse_mass

    model = load(args.model)
    q, d = _impulse_inputs(args, model)
    workpiece_inverse_mass(args.mass)  # validates before the evaluation
    rep = model.impulse_report(q, d, speed=args.speed, workpiece_mass=args.mass, restitution=args.restitution)
    inv = workpiece_inverse_mass(args.mass)
    result = {
        "model": model.name,
        "joints": dict(zip(model.independent, q)),
        "direction": d,
        "speed": args.speed,
        "workpiece_mass": math.inf if inv == 0 else 1.0 / inv,
        "material": args.mass if args.mass in MATERIALS else None,
        "restitution": args.restitution,
        "impulse": rep.impulse,
        "impulse_vector": rep.impulse_vector,
        "arm_effective_mass": rep.effective_mass,
        "velocity_jump": rep.velocity_jump,
        "contact_point": model.contact_position(q),
        "singular": rep.singular,
    }
    if args.json:
        emit_json(result)
        return 0
    mass = "rigid wall" if inv == 0 else f"{1 / inv:g} kg"
    print(f"{model.name} at q = [{', '.join(f'{v:g}' for v in q)}], contact point {fmt(result['contact_point'])} m")
    print(f"  direction {fmt(d)}  speed {args.speed:g} m/s  workpiece {mass}  restitution {args.restitution:g}")
    print(f"  impulse F_imp       {rep.impulse:.6g} N s")
    print(f"  arm effective mass  {rep.effective_mass:.6g} kg")
    print(f"  impulse vector      {fmt(rep.impulse_vector)} N s (on the arm)")
    print(f"  joint velocity jump {fmt(rep.velocity_jump)}")
    if rep.singular:
        print("  singular: the arm cannot move along this direction at this posture")
    return 0


# ----------------------------------------------------------------------------- models


def _describe(path: Path) -> dict:
    """What a model folder holds (loaded and verified); a folder that fails to load says why."""
    from impulsekit.model import load

    try:
        m = load(path)
    except ImpulsekitError as exc:
        return {"error": "; ".join(exc.lines())}
    return {"joints": list(m.joints), "independent": list(m.independent), "closed": bool(m.closed), "planar": bool(m.planar)}


def _summary(e: dict) -> str:
    if "error" in e:
        return f"cannot be loaded: {e['error']}"
    kind = "planar" if e["planar"] else "spatial"
    if e["closed"]:
        return f"closed chain, {len(e['joints'])} joints, {len(e['independent'])} independent ({', '.join(e['independent'])}), {kind}"
    return f"{len(e['joints'])} joints ({', '.join(e['joints'])}), {kind}"


def _entries() -> list[dict]:
    """One entry per model folder, in search order. A folder reached through two entries of
    the search path (./generated is the bundled folder in a source checkout) is listed once,
    with every origin."""
    from impulsekit.catalog import visible_models

    found = visible_models()
    winner = {f.name: f for f in found if f.wins}
    entries: dict[tuple[str, str], dict] = {}
    for f in found:
        key = (f.name, str(f.path))
        if key in entries:
            entries[key]["also_found_as"].append(f.origin)
            continue
        e = {"name": f.name, "origin": f.origin, "also_found_as": [], "path": str(f.path), "wins": f.wins,
             "shadowed_by": None if f.wins else str(winner[f.name].path)}
        entries[key] = e | _describe(f.path) if f.wins else e
    return list(entries.values())


def cmd_models(args) -> int:
    from impulsekit.catalog import search_path

    models = _entries()
    roots = [{"origin": origin, "path": str(folder.resolve())} for origin, folder in search_path()]
    if args.json:
        emit_json({"search_path": roots, "models": models})
        return 0
    print("search path, first wins: " + "; ".join(f"{r['origin']} {r['path']}" for r in roots))
    if not models:
        print("no models found (derive one with impulsekit derive SPEC)")
    for e in models:
        what = _summary(e) if e["wins"] else f"shadowed by {e['shadowed_by']}"
        origin = " = ".join([e["origin"], *e["also_found_as"]])
        print(f"{e['name']} [{origin}] {e['path']}: {what}")
    return 0


# ----------------------------------------------------------------------------- registration


def register(sub) -> None:
    d = sub.add_parser("derive", help="derive a model from a spec (TOML or URDF) into generated/<model>/",
                       description="Validate SPEC, derive the symbolic KIC model and write its casadi functions and manifest.")
    d.add_argument("spec", metavar="SPEC", help="spec file: .toml (DESIGN.md section 5) or .urdf (one serial chain)")
    d.add_argument("--out", metavar="DIR", help="output directory (default: generated/<model>/)")
    d.add_argument("--contact-link", metavar="LINK", help="URDF only: link carrying the contact point (default: the tip); "
                   "it also picks the branch of a URDF tree when --tip is not given")
    d.add_argument("--tip", metavar="LINK", help="URDF only: the chain runs from the root link to LINK (default: the contact link, "
                   "or the only leaf); links off that path are lumped into the chain, moving ones locked at 0")
    d.add_argument("--contact-xyz", metavar="X,Y,Z", help="URDF only: contact point in that link's frame (default 0,0,0)")
    d.add_argument("--quiet", action="store_true", help="no progress lines")
    d.set_defaults(func=cmd_derive)

    i = sub.add_parser("impulse", help="impulse at one posture (eqs. 12, 19)",
                       description="Evaluate the impulse measure F_imp, the impulse vector and the arm's effective mass at a posture.")
    i.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    i.add_argument("--q", required=True, metavar="Q1,Q2,...", help="joint values (rad or m), one per joint")
    i.add_argument("--direction", metavar="NX,NY[,NZ]", help="contact normal / saw direction (default +x)")
    i.add_argument("--speed", type=float, default=0.6, metavar="V", help="contact speed along the direction, m/s (default 0.6)")
    i.add_argument("--mass", default="wall", metavar="KG|soft|hard|wall",
                   help="workpiece effective mass: kg, soft (0.35), hard (0.7) or wall (rigid, default)")
    i.add_argument("--restitution", type=float, default=0.0, metavar="E", help="coefficient of restitution in [0, 1] (default 0)")
    i.add_argument("--json", action="store_true", help="print one JSON object")
    i.set_defaults(func=cmd_impulse)

    mo = sub.add_parser("models", help="list every model the search path can see, where it was found and which one wins",
                        description="List the models found, in search order: each folder of $IMPULSEKIT_PATH, then ./generated, "
                        "then the models bundled with impulsekit. When two folders hold a model of the same name the first wins; "
                        "the others are listed as shadowed by it.")
    mo.add_argument("--json", action="store_true", help="print one JSON object (search_path, models)")
    mo.set_defaults(func=cmd_models)
